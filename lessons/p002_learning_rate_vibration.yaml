# Paper 002 (Gutierrez, Lewis & Lowe 1998), Sec. III-C and IV-B.3: "using a bigger value
# for the learning rates F and G improved the tracking performance (faster learning and
# less tracking error), but produced a worse transient response (more oscillatory) and
# more excitation of the flexible modes"; on the hardware F = 2 was used for that reason.
# For the instructor (tasks): each student's hub has its own Coulomb friction F_c in
# [0.25, 0.35] N m (variant; SPEC [A] 0.3). Measured at F_c = 0.25 / 0.30 / 0.35:
#   F, G        RMS e 10-15 s [mrad]   RMS q_f2 5-15 s [mrad]
#   20, 20        5.9 / 6.4 / 6.3       0.027 / 0.029 / 0.031
#   40, 40        2.1 / 2.0 / 2.0       0.027 / 0.029 / 0.032
#   50, 50        1.5 / 1.5 / 1.6       0.033 / 0.035 / 0.034
#   70, 70        0.9 / 0.9 / 0.9       0.039 / 0.043 / 0.056
#   100, 100      2.6 / 3.7 / 2.7       0.096 / 0.125 / 0.130
#   200, 200      0.4 / 1.0 / 1.5       0.21  / 0.18  / 0.20
#   500, 500      5.2 / 3.4 / 3.1       0.048 / 0.046 / 0.055 (bursts: 0.15 over 5-30 s)
# At F = G = 100, 30 % of the variance of the network output h_hat (5-30 s) lies in
# 8-12 Hz (6 % at 20), and it changes by up to 12.8 per 5 ms sample (2.9 at 20).
# F = 2, G = 20 on the solid (robust term on) ends at 12.1-17.4 mrad RMS over 50-60 s, the
# ghost (the same without the robust term) at 6.5-7.9: the robust term learns like a PD
# with Kv = 46 (the ghost with Kv = 46 gives the same 10 s RMS values within 0.4 mrad).
title: "Learning rate against vibration"
summary: >
  The network's learning rates F and G set how fast it learns the link, and how hard it
  shakes the beam while doing so. Raise them and watch both.
paper: "002"
steps:
  - title: "1. Two networks, two learning rates"
    text: |
      The solid link runs the NN with learning rates you set (start: the paper's
      simulation values $F = G = 20$), the ghost the paper's **hardware** set $F = 2$,
      $G = 20$ (no robust term). Both track $q_d = 0.05\sin(\pi t)$.

      Your link's hub has its own Coulomb friction $F_c$ (shown above); the numbers in
      the tasks are measured over $F_c$ = 0.25-0.35 N m.
  - title: "2. Slow and gentle"
    text: |
      With $F = 2$ the ghost learns slowly: after a minute its error is still 15-20 % of
      the reference. The paper chose it because "a bigger value produced a very
      oscillatory response" on the real beam.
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
      seconds, but watch **flexible modes**: the second mode $q_{f2}$ rings several
      times harder than with $F = G = 20$, and the control signal gets spiky. At a few
      hundred the error is tiny but the beam is shaken at every learning burst.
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
  - title: "4. Change the plant under it"
    text: |
      Toggle **extra friction** while the networks run. Both re-learn without retuning;
      the fast learner recovers sooner, and shakes the beam more doing it.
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
