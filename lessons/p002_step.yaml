# Paper 002 (Gutierrez, Lewis & Lowe 1998), Fig. 9: step responses of PD, PID and PD + NN,
# with and without the extra friction. Step size and time are not given: [A] 0.05 rad at
# t = 0.5 s (SPEC.md 3(c)).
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
  - title: "3. Extra friction"
    text: |
      Switch **extra friction** on and press **reset**. The PD error gets worse, the PID
      hunts, the network still compensates (Fig. 9(f)). Watch the bending modes ring
      after the step and decay.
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
