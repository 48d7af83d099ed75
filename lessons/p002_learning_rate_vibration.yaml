# Paper 002 (Gutierrez, Lewis & Lowe 1998), Sec. III-C and IV-B.3: "using a bigger value
# for the learning rates F and G improved the tracking performance (faster learning and
# less tracking error), but produced a worse transient response (more oscillatory) and
# more excitation of the flexible modes"; on the hardware F = 2 was used for that reason.
# For the instructor (tasks): each student's hub has its own Coulomb friction F_c in
# [0.25, 0.35] N m (variant; the model's [A] 0.3, docs/models/p002_flexible_link.md (d)).
# Measured at F_c = 0.25 / 0.30 / 0.35:
#   F, G        RMS e 10-15 s [mrad]   RMS q_f2 5-15 s [mrad]
#   20, 20        5.9 / 6.4 / 6.3       0.027 / 0.029 / 0.031
#   40, 40        2.1 / 2.0 / 2.0       0.027 / 0.029 / 0.032
#   50, 50        1.5 / 1.5 / 1.6       0.033 / 0.035 / 0.034
#   70, 70        0.9 / 0.9 / 0.9       0.039 / 0.043 / 0.056
#   100, 100      2.6 / 3.7 / 2.7       0.096 / 0.125 / 0.130
#   200, 200      0.4 / 1.0 / 1.5       0.21  / 0.18  / 0.20
#   400, 400      9.8 / 8.1 / 10.7      0.071 / 0.060 / 0.064 (burst later: see below)
#   500, 500      5.2 / 3.4 / 3.1       0.048 / 0.046 / 0.055 (bursts: 0.15 over 5-30 s)
# F = G = 400 (step 4), F_c = 0.30: RMS e per 2 s from t = 0: 3.9 3.4 4.1 5.0 6.3 7.4 8.4
# 11.9 10.6 3.1 0.8, then 0.2; ||W|| 5 -> 63 over 10-20 s; q_f2 peaks 1.1 / 0.8 / 1.4 mrad
# at 16-22 s at F_c = 0.25 / 0.30 / 0.35, where F = G = 20 peaks at 0.10-0.18 over 60 s.
# Over 5-15 s alone F = G = 400 looks gentler than 100 (q_f2 RMS 0.060-0.071 against
# 0.096-0.13) and less accurate (e 10-15 s 8-11 against 1.9-3.7): the burst comes later.
# 200 and 300 burst at 11-14 s. Step 5, extra friction at t = 30 s, F = G = 20: the solid's
# RMS e 30-32 s 6.1-6.5, 38-40 s about 2; the ghost 25 -> 33-34.5 mrad, 10.2-11.5 at
# 58-60 s (5.4-6.2 without the switch); q_f2 RMS 30-40 s 0.027-0.029 against 0.034-0.039
# over 20-30 s. At F = G = 100 the switch leaves 0.6-1.5 mrad over 30-32 s.
# At F = G = 100, 30 % of the variance of the network output h_hat (5-30 s) lies in
# 8-12 Hz (6 % at 20), and it changes by up to 12.8 per 5 ms sample (2.9 at 20).
# F = 2, G = 20 on the solid (robust term on) ends at 12.1-17.4 mrad RMS over 50-60 s, the
# ghost (the same without the robust term) at 6.5-7.9: the robust term learns like a PD
# with Kv = 46 (the ghost with Kv = 46 gives the same 10 s RMS values within 0.4 mrad).
title: "Learning rate against vibration"
order: 30
summary: >
  The network's learning rates F and G set how fast it learns the link, and how hard it
  shakes the beam while doing so. Raise them and watch both, over the whole run.
paper: "002"
steps:
  - title: "1. Two networks, two learning rates"
    text: |
      The solid link runs the NN with learning rates you set (start: the paper's
      simulation values $F = G = 20$), the ghost the paper's **hardware** set $F = 2$,
      $G = 20$ (no robust term). Both track $q_d = 0.05\sin(\pi t)$. The run starts by
      itself and pauses at 60 s; the **numbers** table shows each run's error over the
      last 5 s and how hard its second bending mode has rung.

      Your link's hub has its own Coulomb friction $F_c$ (shown above); the numbers in
      the tasks are measured over $F_c$ = 0.25-0.35 N m.
    expect:
      - says: "solid: F = G = 20; ghost: F = 2, G = 20"
        check: >
          control.learning_rate_f == 20 and control.learning_rate_g == 20
          and param.controller.F == 2 and param.controller.G == 20
        run: nn_hardware
        until: 0.1
  - title: "2. Slow and gentle"
    text: |
      With $F = 2$ the ghost learns slowly: for the first 20 s it is no better than a
      plain PD loop (about 32 mrad RMS, 90 % of the reference), and after a minute its
      error is still 15-20 % of the reference. The paper chose it because "a bigger
      value produced a very oscillatory response" on the real beam.
    settings: {learning_rate_f: 20, learning_rate_g: 20}
    expect:
      - says: "the ghost keeps more than 80 % of the reference's RMS over 10-20 s"
        check: "rms(run.nn_hardware.e[0], start=10 s, end=20 s) > 0.8 * rms(run.nn_hardware.q_d[0], start=10 s, end=20 s)"
        until: 20
      - says: "after a minute the ghost's error is still 12-25 % of the reference (RMS, last 5 s)"
        check: >
          rms(run.nn_hardware.e[0], last=5 s) > 0.12 * rms(run.nn_hardware.q_d[0], last=5 s)
          and rms(run.nn_hardware.e[0], last=5 s) < 0.25 * rms(run.nn_hardware.q_d[0], last=5 s)
    tasks:
      - id: same_rate_as_ghost
        kind: predict
        prompt: |
          Set **F = 2** on the solid link (G stays 20): it now learns at the ghost's rates.
          One difference is left: its robustifying term $v = -K_z(\|\hat Z\| + Z_m)\,r$
          (34), with $K_z = 0.2$ and $Z_m = 50$, is on (the paper's simulation set) and the
          ghost's is off (the hardware set). Predict the solid link's RMS error over
          **50-60 s**.
        answer: "rms(run.nn_tuned.e[0], start=50 s, end=60 s)"
        unit: mrad
        settings: {learning_rate_f: 2}
        tolerance: {relative: 0.3}
        hints:
          - >
            $v$ is proportional to $r$, like the PD term $K_v r$. How big is $K_z Z_m$
            next to $K_v = 36$, and what does a stiffer loop do to the $r$ the weights
            learn from?
          - >
            The robust term acts like raising $K_v$ from 36 to about 46, which slows the
            learning: at 50-60 s the solid link is about twice as far from zero as the ghost.
        unlock: {seconds: 60}
  - title: "3. Raise F and G"
    text: |
      Set **F** and **G** to 100 and press **reset**. The error falls within a few
      seconds (about 3 mrad RMS over 5-10 s, against about 11 at $F = G = 20$), but
      watch **second mode**: $q_{f2}$ rings several times harder than with
      $F = G = 20$, and the control signal gets spiky (compare **controller output**).
    settings: {learning_rate_f: 100, learning_rate_g: 100}
    expect:
      - says: "F = G = 100: RMS error over 5-10 s below 5 mrad"
        check: "rms(run.nn_tuned.e[0], start=5 s, end=10 s) < 5 mrad"
        until: 15
      - says: "F = G = 20: RMS error over 5-10 s above 8 mrad"
        check: "rms(run.nn_tuned.e[0], start=5 s, end=10 s) > 8 mrad"
        with: {learning_rate_f: 20, learning_rate_g: 20}
        until: 15
      - says: "F = G = 100: q_f2 RMS over 5-15 s above 80 urad (the task's limit is 60)"
        check: "rms(run.nn_tuned.q_f[1], start=5 s, end=15 s) > 0.08 mrad"
        until: 15
      - says: "F = G = 20: q_f2 RMS over 5-15 s below 40 urad"
        check: "rms(run.nn_tuned.q_f[1], start=5 s, end=15 s) < 0.04 mrad"
        with: {learning_rate_f: 20, learning_rate_g: 20}
        until: 15
      - says: "F = G = 100: u peaks above 19 over 5-15 s (about 16 at F = G = 20)"
        check: "max(abs(run.nn_tuned.tau[0]), start=5 s, end=15 s) > 19"
        until: 15
    tasks:
      - id: fast_but_gentle
        kind: goal
        prompt: |
          Find learning rates that learn fast without shaking the beam: the solid link's
          RMS error over 10-15 s **below 2.5 mrad** (about 6 mrad at F = G = 20), while the
          RMS of the second mode $q_{f2}$ over 5-15 s stays **below 0.06 mrad** = 60 µrad
          (about 30 µrad at F = G = 20). Set F and G, press **reset** and let it run to t = 15 s.
        check: >
          rms(run.nn_tuned.e[0], start=10 s, end=15 s) < 2.5 mrad
          and rms(run.nn_tuned.q_f[1], start=5 s, end=15 s) < 0.06 mrad
        at: 15
        solution: {learning_rate_f: 50, learning_rate_g: 50}
        hints:
          - "F = G = 20 is too slow and F = G = 100 already shakes the beam: try values in between, resetting each time."
          - "F = G = 50: reset and wait for t = 15 s. Watch the **second mode** plot."
      - id: why_shake
        kind: choice
        prompt: "Why does a faster-learning network shake the beam harder, though its tracking error is smaller?"
        options:
          - id: follows_ringing
            text: >
              With large F and G the weights change within a few 5 ms samples, fast
              enough to follow the 10 Hz wiggle that the ringing beam puts into the
              measured $r$; the network's output then wiggles at 10 Hz too and pumps the
              second mode.
          - id: bigger_error
            text: "The hub is pushed harder because the tracking error is larger while the network learns."
          - id: fast_loop
            text: "Larger F and G also raise the gains of the fast loop $u_F = 8 q_{f1} - 10 q_{f2}$."
          - id: less_damping
            text: "Fast learning lowers the effective PD gain $K_v$, so the beam is less damped."
        correct: [follows_ringing]
        hints:
          - "Compare the **controller output** plot at F = G = 20 and 100: how fast does u change from one sample to the next?"
        unlock: {seconds: 60}
  - title: "4. A few hundred: learning in bursts"
    text: |
      Faster is not simply better. Set **F = G = 400** and reset. The error drops to
      about 4 mrad within 2 s, but then grows again, to about 10 mrad by $t = 15$ s,
      while the network's output swells. Between about 10 and 20 s the weights grow
      five-fold (**weight norms**) in a burst that shakes the beam: $q_{f2}$ peaks near
      1 mrad around $t$ = 16-22 s, several times anything seen at $F = G = 20$ (read
      **max |q_f2|** in the numbers). Only after the burst is
      the error tiny, about 0.2 mrad. $F = G$ = 200 or 300 do the same a little sooner.

      Judged over 5-15 s alone, 400 would look *gentler* than 100 (a smaller $q_{f2}$)
      and less accurate. Watch the whole run before you judge a learning rate.
    settings: {learning_rate_f: 400, learning_rate_g: 400}
    expect:
      - says: "F = G = 400: RMS error over 2-4 s below 5 mrad, over 12-16 s more than twice that"
        check: >
          rms(run.nn_tuned.e[0], start=2 s, end=4 s) < 5 mrad
          and rms(run.nn_tuned.e[0], start=12 s, end=16 s) > 2 * rms(run.nn_tuned.e[0], start=2 s, end=4 s)
      - says: "F = G = 400: the weights grow more than three-fold between 5-10 s and 20-30 s, and q_f2 peaks above 0.5 mrad during 16-24 s"
        check: >
          mean(run.nn_tuned.norm_W[0], start=20 s, end=30 s) > 3 * mean(run.nn_tuned.norm_W[0], start=5 s, end=10 s)
          and max(abs(run.nn_tuned.q_f[1]), start=16 s, end=24 s) > 0.5 mrad
      - says: "F = G = 400: after the burst the RMS error over 30-60 s is below 0.5 mrad"
        check: "rms(run.nn_tuned.e[0], start=30 s) < 0.5 mrad"
      - says: "F = G = 400 over 5-15 s: q_f2 RMS below 80 urad (F = G = 100: above) and the error above 5 mrad"
        check: >
          rms(run.nn_tuned.q_f[1], start=5 s, end=15 s) < 0.08 mrad
          and rms(run.nn_tuned.e[0], start=10 s, end=15 s) > 5 mrad
        until: 15
      - says: "F = G = 20: q_f2 never passes 0.25 mrad"
        check: "max(abs(run.nn_tuned.q_f[1])) < 0.25 mrad"
        with: {learning_rate_f: 20, learning_rate_g: 20}
  - title: "5. Change the plant under it"
    text: |
      Back to $F = G = 20$: reset, and at about $t = 30$ s, the network learnt, switch
      **extra friction** on. Both networks re-learn without retuning. The solid link's
      error jumps to about 6 mrad and is back near 2 mrad within 10 s. The slow ghost
      jumps from about 25 mrad back to PD's level (about 33 mrad) and at 60 s is still
      about 10 mrad off.

      Re-learning a friction change does not shake the beam: $q_{f2}$ rings no harder
      after the switch than before. The shaking comes with the learning rate, not with
      the change. At $F = G = 100$ the solid link hardly notices the switch.
    settings: {learning_rate_f: 20, learning_rate_g: 20, extra_friction: false}
    expect:
      - says: "F = G = 20, switch at 30 s: the solid's error jumps (30-32 s) to more than twice the 26-30 s value and is below 3 mrad at 38-40 s"
        check: >
          rms(run.nn_tuned.e[0], start=30 s, end=32 s) > 2 * rms(run.nn_tuned.e[0], start=26 s, end=30 s)
          and rms(run.nn_tuned.e[0], start=38 s, end=40 s) < 3 mrad
        changes: [{at: 30, set: {extra_friction: true}}]
      - says: "the ghost jumps above 30 mrad and at the end is still more than 5 times the solid's error"
        check: >
          rms(run.nn_hardware.e[0], start=30 s, end=32 s) > 30 mrad
          and rms(run.nn_hardware.e[0], last=5 s) > 5 * rms(run.nn_tuned.e[0], last=5 s)
        changes: [{at: 30, set: {extra_friction: true}}]
      - says: "the solid's q_f2 over 30-40 s rings no harder than over 20-30 s"
        check: "rms(run.nn_tuned.q_f[1], start=30 s, end=40 s) < 1.1 * rms(run.nn_tuned.q_f[1], start=20 s, end=30 s)"
        changes: [{at: 30, set: {extra_friction: true}}]
      - says: "F = G = 100: the switch leaves the solid's RMS error over 30-32 s below 2 mrad"
        check: "rms(run.nn_tuned.e[0], start=30 s, end=32 s) < 2 mrad"
        with: {learning_rate_f: 100, learning_rate_g: 100}
        changes: [{at: 30, set: {extra_friction: true}}]
        until: 40
experiment:
  system: flexible_link
  reference: {kind: sinusoid, amplitude: 0.05, omega: 3.141592653589793}
  controllers:
    nn_tuned: {kind: nn, gains: simulation}
    nn_hardware: {kind: nn, gains: hardware}
  dt: 0.001
  duration: 60
  seed: 0
compare: [nn_tuned, nn_hardware]
variants:
  - {path: friction.F_c, min: 0.25, max: 0.35, round: 2, show: true,
     label: "Hub Coulomb friction F_c of your link", unit: N m}
controls:
  - id: learning_rate_f
    label: Learning rate F (of W)
    path: controller.F
    target: nn_tuned
    widget: slider
    min: 0
    max: 500
    step: 1
  - id: learning_rate_g
    label: Learning rate G (of V)
    path: controller.G
    target: nn_tuned
    widget: slider
    min: 0
    max: 500
    step: 1
  - id: extra_friction
    label: Extra friction term
    path: friction.extra
    widget: toggle
  - id: exaggeration
    label: Drawn bending (times)
    path: view.exaggeration
    widget: slider
    min: 0
    max: 50
    step: 1
plots:
  - {id: error, title: "Tracking error", signals: [e], unit: rad}
  - {id: modes, title: "Flexible modes q_f1, q_f2", signals: [q_f], unit: rad}
  - {id: mode2, title: "Second mode q_f2", signals: ["q_f[1]"], unit: rad}
  - {id: control, title: "Controller output u", signals: [tau], unit: cmd}
  - {id: weights, title: "Weight norms", signals: [norm_W, norm_V]}
numbers:
  - {label: "RMS e, last 5 s", signal: "e[0]", reduce: rms, last: 5, unit: mrad}
  - {label: "RMS e, whole run", signal: "e[0]", reduce: rms, unit: mrad}
  - {label: "max |q_f2|, whole run", signal: "q_f[1]", reduce: max_abs, unit: urad}
  - {label: "RMS q_f2, last 5 s", signal: "q_f[1]", reduce: rms, last: 5, unit: urad}
