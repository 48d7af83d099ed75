# Paper 002 (Gutierrez, Lewis & Lowe 1998), Fig. 9: step responses of PD, PID and PD + NN,
# with and without the extra friction. Step size and time are not given: [A] 0.05 rad at
# t = 0.5 s (SPEC.md 3(c)).
# For the instructor (tasks): each student's hub has its own Coulomb friction F_c in
# [0.30, 0.40] N m (variant; SPEC [A] 0.3; variants 1-3 draw 0.35, 0.33, 0.31). Measured at
# F_c = 0.30 / 0.35 / 0.40 [mrad]:
#   PD error at 2 s (pd_stall)      26.1 / 31.8 / 37.4   (F_c / (K_a Kv Lambda): 30 / 35 / 40)
#   PD error at 60 s                 3.3 /  5.3 /  7.5   (tanh friction: the stalled hub creeps)
#   PID max |e| over 3-20 s: Ki = 100  7.7 / 9.2 / 10.7;  Ki = 200  5.0 / 5.0 / 5.6;
#     best Ki about 170 / 200 / 230 (4.6 / 5.0 / 5.5); Ki = 300: 12.3 / 10.6 / 9.5
#   NN max |e| over 3-20 s           7.6 / 7.2 / 7.0;  over 50-60 s  0.67 / 0.80 / 0.94
#   PID (Ki = 100) max |e| 50-60 s   2.5 / 2.7 / 4.2
# Overshoot past 0.05 rad: NN 7.2-8.2, PID (Ki = 100) 6.4-7.7, PD 0. The paper has the NN's
# overshoot comparable to PD's and below PID's; here it is at PID's level or a little above.
# PD at 60 s with the extra friction: 16.6 / 18.3 / 19.8; NN max |e| 50-60 s: 1.8 / 1.9 / 2.0.
# The NN with its robust term off, or with Kv = 46 (F_c = 0.3): e(60 s) = -0.6 / 0.3 mrad.
title: "Flexible link step response: the NN as a smart integrator"
summary: >
  A 0.05 rad step of the hub. PD stops short, PID overshoots and creeps in, the network
  drives the steady-state error to almost zero, also against extra friction.
paper: "002"
steps:
  - title: "1. What you see"
    text: |
      Three links with the same gains step to $q_d = 0.05$ rad at $t = 0.5$ s. Solid:
      **PD + NN**; ghosts: **PD** and **PID**.
  - title: "2. Steady-state error"
    text: |
      PD cannot hold the target against the hub friction: with $K_v\Lambda = 200$ and
      $K_a = 0.05$ N m per unit, 0.3 N m of friction is worth 0.03 rad of error. PID
      overshoots more and removes the error only slowly (Fig. 9(c), (d)). The network,
      whose bias weight integrates $r$, takes the error to almost zero (Fig. 9(e)).

      Your hub's Coulomb friction $F_c$ is shown above. In this lab the friction is
      smooth, $F_c\tanh(\dot q/0.001)$, so a stalled hub still creeps: the PD error keeps
      shrinking slowly over the minute (for $F_c$ = 0.3 N m from about 26 mrad at 2 s to
      about 3 mrad at 60 s), where a real hub with stiction would stay put.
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
  - title: "3. Extra friction"
    text: |
      Switch **extra friction** on and press **reset**. The PD error gets worse, the PID
      hunts, the network still compensates (Fig. 9(f)). Watch the bending modes ring
      after the step and decay.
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
