# Paper 004 (Li, Liu & Yan 2005), Fig. 3c-d: a 1 N force along Z_m from t = 2 s gives
# only a small bump in the error. Robot and helix: SPEC.md 5(a), 5(c) [A].
title: "Rejecting a push"
summary: >
  From t = 2 s a 1 N force pushes the end effector up. The PID and robust terms hold the
  hand; the network learns the push away. Compare the controller with and without it.
paper: "004"
steps:
  - title: "1. Two controllers"
    text: |
      Both runs use the paper's gains $K_P = 50$, $K_I = 10$, $K = 50$, $\Lambda = 2$ in
      $\tau = J_E^T[\hat h - K_P r - K_I\int r\,dt - K\,\mathrm{sat}(r/\varphi_b)]$. The solid
      robot adds the networks $\hat h$ (normalised inputs, $\Gamma = 1$); the ghost runs
      with the network off. The purple arrow appears when the force acts.
  - title: "2. How big is the bump?"
    text: |
      In the boundary layer the robust term acts like a gain $K/\varphi_b = 250$, so a
      force $F$ moves $r$ by about $F/(K_P + K/\varphi_b)$ and the hand by
      $F/(\Lambda(K_P + K/\varphi_b)) \approx 1.7$ mm for 1 N: smaller than the error the
      arm's own weight causes. Set **push strength** to 10 N to see it clearly.
  - title: "3. Who removes it?"
    text: |
      The integral term alone needs $\int r = F/K_I$, which it collects at the rate
      $r \approx F/300$: a time constant of 30 s. The network learns faster: its weights
      follow $\dot{\hat w} = -\Gamma r_k\,\partial\hat h_k/\partial\hat w$, so the push's
      effect halves about 6 s after the push (not within a second or two: the network
      needs a few seconds to learn it), several times faster than the integral term
      alone. Switch the **network** off and on.
  - title: "4. Inputs matter"
    text: |
      Set **network inputs** to raw: the network now sees the paper's raw inputs,
      including the wheel angles and the platform position, which grow without bound
      and saturate every tanh. Learning stalls. Toggle **controller knows the force**
      to cancel $J^T F_{ext}$ exactly, as a force sensor would.
experiment:
  system: mobile_manipulator
  force: {enabled: true, fz: 1.0, t_on: 2.0}
  controllers:
    annc: {kind: annc, inputs: normalised, Gamma: 1.0}
    pid: {kind: annc, nn: false}
  dt: 0.001
  substeps: 2
  duration: 10
  seed: 0
compare: [annc, pid]
controls:
  - id: force_on
    label: Push on
    path: force.enabled
    widget: toggle
  - id: fz
    label: Push strength (up)
    path: force.fz
    widget: slider
    min: -20
    max: 20
    step: 0.5
    unit: N
  - id: nn
    label: Network on
    path: controller.nn
    target: annc
    widget: toggle
  - id: inputs
    label: Network inputs
    path: controller.inputs
    target: annc
    widget: select
    options:
      - {value: normalised, label: "normalised (SPEC 5(d))"}
      - {value: raw, label: "raw (the paper's 28 inputs)"}
  - id: knows
    label: Controller knows the force
    path: controller.knows_force
    widget: toggle
  - id: gamma
    label: Learning rate Gamma
    path: controller.Gamma
    target: annc
    widget: number
    min: 0
    max: 10
    step: 0.1
    help: "the paper uses 0.01"
plots:
  - {id: error, title: "End-effector error |x - x_d|", signals: [e_norm], unit: m}
  - {id: force, title: "External force", signals: [f_ext], unit: N}
  - {id: nn, title: "Network output norm", signals: [norm_h_hat], unit: N}
  - {id: torque, title: "Torques", signals: [tau], unit: "N m"}
