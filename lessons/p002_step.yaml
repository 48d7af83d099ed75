# Paper 002 (Gutierrez, Lewis & Lowe 1998), Fig. 9: step responses of PD, PID and PD + NN,
# with and without the extra friction. Step size and time are not given: [A] 0.05 rad at
# t = 0.5 s (docs/models/p002_flexible_link.md (c)).
# For the instructor (tasks): each student's hub has its own Coulomb friction F_c in
# [0.30, 0.40] N m (variant; the model's [A] 0.3; variants 1-3 draw 0.35, 0.33, 0.31). Measured at
# F_c = 0.30 / 0.35 / 0.40 [mrad]:
#   PD error at 2 s (pd_stall)      26.1 / 31.8 / 37.4   (F_c / (K_a Kv Lambda): 30 / 35 / 40)
#   PD error at 60 s                 3.3 /  5.3 /  7.5   (tanh friction: the stalled hub creeps)
#   PID max |e| over 3-20 s: Ki = 100  7.7 / 9.2 / 10.7;  Ki = 200  5.0 / 5.0 / 5.6;
#     best Ki about 170 / 200 / 230 (4.6 / 5.0 / 5.5); Ki = 300: 12.3 / 10.6 / 9.5
#   NN max |e| over 3-20 s           7.6 / 7.2 / 7.0;  over 50-60 s  0.67 / 0.80 / 0.94
#   PID (Ki = 100) max |e| 50-60 s   2.5 / 2.7 / 4.2
# Overshoot past 0.05 rad: NN 7.2-8.2 (within 1.5 s), PID (Ki = 100) 6.4-7.7 (at 15-17 s),
# PD 0. The paper has the NN's overshoot comparable to PD's and below PID's; here it is at
# PID's level or a little above, and much sooner. Neither settles: both swing slowly
# about the target (NN -8 / +2.6 / -1.8 / +1.3 mrad at 1.6 / 8 / 18 / 30 s, PID -6.4 at
# 16 s, +4.1 at 40 s).
# PID tuned (Ki = 200), max |e| [mrad] over 3-10 / 10-20 / 50-60 s at F_c = 0.30-0.35:
#   PID 4.9-5.0 / 4.3-4.9 / 2.0, NN 7.2-7.6 / 2.3-2.7 / 0.7-0.8: the tuned PID is the tighter
#   over the first 10 s (the NN's overshoot), the NN from 10 s on.
# Extra friction (F_c = 0.30 / 0.35): PD e(2 s) 48.3 / 48.5 (0.5 N m of PD torque at 50 mrad
# against 0.6 N m of friction: the hub creeps about 1 mrad/s), e(60 s) 16.6 / 18.3 (19.8
# at 0.40). NN: overshoots to -7.9 / -8.4 mrad by 1.6 s and sticks below -7 mrad until
# about 5 s (the bias weight winds back meanwhile), then swings +3.7 / -2.8 / +2.2 mrad,
# max |e| 50-60 s 1.8 / 1.9 / 2.0. PID (Ki = 100): creeps in smoothly (e > 0 until about
# 7 s), swings past to -10.0 / -10.5 mrad at about 21 s and back to +7.2 at 52 s
# (max |e| 50-60 s 7.2 / 7.7); tuned Ki = 200: 4.7 / 5.0.
# The NN with its robust term off, or with Kv = 46 (F_c = 0.3): e(60 s) = -0.6 / 0.3 mrad.
title: "Flexible link step response: the NN as a smart integrator"
order: 20
summary: >
  A 0.05 rad step of the hub. PD stalls short and only creeps, PID and the network both
  overshoot and swing in slowly; a minute later the network is the closest, also against
  extra friction that nobody tuned for.
paper: "002"
steps:
  - title: "1. What you see"
    text: |
      Three links with the same gains step to $q_d = 0.05$ rad at $t = 0.5$ s. Solid:
      **PD + NN**; ghosts: **PD** and **PID**. The run starts by itself and pauses at
      60 s; the **numbers** table shows each run's error now and its largest error over
      the last 10 s.
    expect:
      - says: "the reference steps from 0 to 0.05 rad at t = 0.5 s"
        check: >
          max(abs(run.nn.q_d[0]), end=0.45 s) < 0.1 mrad
          and min(run.nn.q_d[0], start=0.55 s) > 49.9 mrad and max(run.nn.q_d[0]) < 50.1 mrad
        until: 5
  - title: "2. Steady-state error"
    text: |
      PD cannot hold the target against the hub friction: with $K_v\Lambda = 200$ and
      $K_a = 0.05$ N m per unit, 0.3 N m of friction is worth 0.03 rad of error, and the
      PD hub stalls short of the target without overshooting.

      Your hub's Coulomb friction $F_c$ is shown above. In this lab the friction is
      smooth, $F_c\tanh(\dot q/0.001)$, so a stalled hub still creeps: the PD error keeps
      shrinking slowly over the minute (for $F_c$ = 0.3 N m from about 26 mrad at 2 s to
      about 3 mrad at 60 s), where a real hub with stiction would stay put.

      PID and the network both remove the rest, and both overshoot (Fig. 9(c)-(e)). The
      PID creeps in and passes the target only after about 6 s, to about $-6$ mrad at
      15 s. The network, whose bias weight integrates $r$, overshoots sooner, to about
      $-8$ mrad within about a second of the step (a bigger overshoot than the paper
      shows), then swings in: after 50 s it is within 1 mrad, where the PID still swings
      by 2-3 mrad.
    expect:
      - says: "PD stalls short of the target, never overshoots, and creeps to well under a third of its 2 s error by 60 s"
        check: >
          at(run.pd.e[0], 2 s) > 20 mrad and min(run.pd.e[0]) > -0.5 mrad
          and final(run.pd.e[0]) < 0.3 * at(run.pd.e[0], 2 s)
      - says: "for F_c = 0.3: about 26 mrad at 2 s, about 3 mrad at 60 s"
        check: >
          at(run.pd.e[0], 2 s) > 23 mrad and at(run.pd.e[0], 2 s) < 29 mrad
          and final(run.pd.e[0]) > 2.5 mrad and final(run.pd.e[0]) < 4 mrad
        "on": lesson_values
      - says: "PID stays short of the target for the first 5 s, then overshoots past -4 mrad"
        check: "min(run.pid.e[0], start=0.5 s, end=5 s) > 1 mrad and min(run.pid.e[0]) < -4 mrad"
      - says: "the network overshoots past -5 mrad within 3 s of the start"
        check: "min(run.nn.e[0], end=3 s) < -5 mrad"
      - says: "after 50 s the network is within 1.2 mrad and less than half the PID's error"
        check: >
          max(abs(run.nn.e[0]), start=50 s) < 1.2 mrad
          and max(abs(run.nn.e[0]), start=50 s) < 0.5 * max(abs(run.pid.e[0]), start=50 s)
    tasks:
      - id: pd_stall
        kind: predict
        prompt: |
          Predict the **PD** error $e = q_d - q$ at **t = 2 s**, 1.5 s after the step, on
          your link (its $F_c$ is shown above).
        answer: "at(run.pd.e[0], 2 s)"
        unit: mrad
        duration: 3
        tolerance: {relative: 0.18}
        hints:
          - "The hub nearly stops where the PD torque $K_a K_v \\Lambda\\, e$ no longer beats the Coulomb friction."
          - "$e \\approx F_c / (K_a K_v \\Lambda)$ with $K_a K_v \\Lambda$ = 10 N m/rad; the creep takes a little off by 2 s."
        unlock: {seconds: 60}
      - id: pid_tuned
        kind: goal
        prompt: |
          Tune the PID with **Ki** alone: keep its error within **±6.5 mrad from t = 3 s
          to t = 20 s** (with Ki = 100 it is still about 8-11 mrad away at 3 s), with the extra
          friction off. Press **reset** after each change and let it run to t = 20 s.
        check: >
          max(abs(run.pid.e[0]), start=3 s, end=20 s) < 6.5 mrad
          and control.extra_friction == false
        at: 20
        solution: {ki: 200}
        hints:
          - >
            Too little Ki and the error is still creeping in at 3 s; too much and it
            overshoots past -6.5 mrad and hunts. Look in between, not at the ends.
          - "Ki = 200: reset and wait for t = 20 s."
  - title: "3. A PID tuned to your hub"
    text: |
      If you solved the task above, look again at the first seconds: a PID tuned to your
      hub's friction (about $K_i = 200$) is *tighter* than the network at first. From 3 s
      to 10 s it stays within about 5 mrad while the network sits near its $-8$ mrad
      overshoot. From about 10 s on the network is the closer of the two, and after 50 s
      it is within 1 mrad where the tuned PID is still about 2 mrad off.

      So the network does not beat a well-tuned PID from the first second. What it
      offers is that nobody had to tune it, and the next step changes the friction
      under both.
    settings: {ki: 200, extra_friction: false}
    expect:
      - says: "tuned PID (Ki = 200) is tighter than the NN over 3-10 s"
        check: "max(abs(run.pid.e[0]), start=3 s, end=10 s) < 0.8 * max(abs(run.nn.e[0]), start=3 s, end=10 s)"
        until: 20
      - says: "from 10 s on the NN is the closer, and after 50 s within 1.2 mrad against the PID's more than 1.5"
        check: >
          max(abs(run.nn.e[0]), start=10 s, end=20 s) < 0.8 * max(abs(run.pid.e[0]), start=10 s, end=20 s)
          and max(abs(run.nn.e[0]), start=50 s) < 1.2 mrad
          and max(abs(run.pid.e[0]), start=50 s) > 1.5 mrad
  - title: "4. Extra friction"
    text: |
      Switch **extra friction** on and press **reset**: 0.3 N m more Coulomb friction
      and some viscous friction. Watch the first 10 s:

      - **PD** barely moves: at the full 50 mrad error its torque, 0.5 N m, is below the
        $F_c$ + 0.3 N m of Coulomb friction, so the hub only creeps, about 1 mrad per second, and after a
        minute it is still about 17-20 mrad short.
      - **PID** creeps in smoothly while its integral builds, passes the target after
        about 7 s, swings past to about $-10$ mrad near 20 s and back to about $+7$ mrad
        near 50 s: a slow hunt around the target.
      - **The network** overshoots to about $-8$ mrad within about a second and *sticks*
        there for 3-4 s: the extra friction holds the hub while the bias weight winds
        back. Then it breaks loose, swings in smaller arcs and after 50 s stays within
        about 2 mrad, where the PID is still 7 mrad off (Fig. 9(f)). Even the PID tuned
        in step 3 (set **Ki = 200** and reset) ends more than twice as far off as the network.

      Watch the bending modes ring after the step and decay.
    settings: {extra_friction: true, ki: 100}
    expect:
      - says: "PD barely moves: still more than 45 mrad short at 2 s, only creeping by 10 s, more than 12 mrad short at 60 s"
        check: >
          at(run.pd.e[0], 2 s) > 45 mrad and at(run.pd.e[0], 10 s) > 35 mrad
          and final(run.pd.e[0]) > 12 mrad
      - says: "the NN overshoots and sticks below -6 mrad from 2 s to 5 s"
        check: "max(run.nn.e[0], start=2 s, end=5 s) < -6 mrad"
      - says: "PID creeps in without overshooting for 5 s, swings past -8 mrad during 10-30 s and back above +5 mrad after 40 s"
        check: >
          min(run.pid.e[0], start=0.5 s, end=5 s) > 3 mrad
          and min(run.pid.e[0], start=10 s, end=30 s) < -8 mrad
          and max(run.pid.e[0], start=40 s) > 5 mrad
      - says: "after 50 s the NN is within 2.5 mrad and less than a third of the PID's error"
        check: >
          max(abs(run.nn.e[0]), start=50 s) < 2.5 mrad
          and max(abs(run.nn.e[0]), start=50 s) < max(abs(run.pid.e[0]), start=50 s) / 3
      - says: "even the tuned PID (Ki = 200) ends more than twice as far off as the NN"
        check: "max(abs(run.pid.e[0]), start=50 s) > 2 * max(abs(run.nn.e[0]), start=50 s)"
        with: {ki: 200}
      - says: "the bending modes ring after the step and decay to under 1 % by 50 s (every run)"
        check: >
          max(abs(run.nn.delta[0]), start=50 s) < 0.01 * max(abs(run.nn.delta[0]), start=0.5 s, end=2.5 s)
          and max(abs(run.pd.delta[0]), start=50 s) < 0.01 * max(abs(run.pd.delta[0]), start=0.5 s, end=2.5 s)
          and max(abs(run.pid.delta[0]), start=50 s) < 0.01 * max(abs(run.pid.delta[0]), start=0.5 s, end=2.5 s)
    tasks:
      - id: why_nn_zero
        kind: choice
        prompt: |
          The network uses the same $K_v$ and $\Lambda$ as the PD, yet a minute after the
          step it is within about 1 mrad of the target (2 mrad with the extra friction),
          where the PD is still 3-8 mrad (17-20 mrad) short. Why?
        options:
          - id: integrates
            text: >
              Its tuning law integrates $r$: the bias weight of $\hat W$ grows as
              $F\int r\,dt$ as long as an error is left, so the network's output rises until
              it balances whatever friction there is. An integral action that nobody tuned
              to this friction.
          - id: robust
            text: >
              Its robustifying term $v = -K_z(\|\hat Z\| + Z_m)\,r$ is a high gain that
              overpowers the friction.
          - id: pretrained
            text: >
              The network starts with a model of the hub friction, learnt on the test bed
              before the run.
          - id: fast_loop
            text: >
              Its fast loop $u_F$ damps the beam, so the hub can slide freely to the
              target.
        correct: [integrates]
        hints:
          - "Which of these does the NN run have that the PD run lacks? The fast loop is the same in all three, and every weight starts at zero."
          - "$K_z Z_m = 10$ next to $K_v = 36$: where would a PD with $K_v = 46$ stall?"
        unlock: {seconds: 60}
experiment:
  system: flexible_link
  reference: {kind: step, amplitude: 0.05, t0: 0.5}
  controllers:
    nn: {kind: nn, gains: simulation}
    pd: {kind: pd}
    pid: {kind: pid}
  dt: 0.001
  duration: 60
  seed: 0
compare: [nn, pd, pid]
variants:
  - {path: friction.F_c, min: 0.3, max: 0.4, round: 2, show: true,
     label: "Hub Coulomb friction F_c of your link", unit: N m}
controls:
  - id: extra_friction
    label: Extra friction term
    path: friction.extra
    widget: toggle
  - id: ki
    label: PID integral gain Ki
    path: controller.Ki
    target: pid
    widget: slider
    min: 0
    max: 400
    step: 10
  - id: exaggeration
    label: Drawn bending (times)
    path: view.exaggeration
    widget: slider
    min: 0
    max: 50
    step: 1
plots:
  - {id: error, title: "Tracking error", signals: [e], unit: rad}
  - {id: angle, title: "Hub angle and reference", signals: [q, q_d], unit: rad}
  - {id: modes, title: "Modal amplitudes", signals: [delta], unit: m}
  - {id: control, title: "Controller output u", signals: [tau], unit: cmd}
numbers:
  - {label: "e now", signal: "e[0]", reduce: final, unit: mrad}
  - {label: "max |e|, last 10 s", signal: "e[0]", reduce: max_abs, last: 10, unit: mrad}
  - {label: "RMS e, last 10 s", signal: "e[0]", reduce: rms, last: 10, unit: mrad}
