# Paper 000's controllers on a sinusoidal reference q_d = (sin t, cos t) [A: SPEC 1(c)
# lists only the step; the sinusoid is the standard Lewis-book test]. The arm starts on
# the trajectory, so every error comes from friction, gravity and the unknown dynamics.
title: "Tracking a sinusoid through the friction jump"
summary: >
  q_d = (sin t, cos t): the joints reverse direction every few seconds and each reversal
  crosses the friction discontinuity at zero velocity.
paper: "000"
steps:
  - title: Reversals are where friction bites
    text: |
      Each time $\dot q_i$ changes sign, the friction torque jumps by about
      $2 \alpha_0 \approx 70$ N m. A smooth network must round this jump off; the jump
      nodes $\varphi_k(\dot q)$ represent it exactly.
  - title: Compare the errors
    text: |
      The whole-run RMS error orders PD > standard NN > augmented NN. Look at the error
      spikes at each velocity reversal.
experiment:
  system: two_link_arm
  reference: {kind: sinusoid, amplitude: [1.0, 1.0], omega: [1.0, 1.0], phase: [0.0, 1.5707963267948966]}
  controllers:
    pd: {kind: pd}
    standard_nn: {kind: nn, jump_nodes: 0, fast_bias: false}
    augmented_nn: {kind: nn, jump_nodes: 3}
  dt: 0.001
  duration: 20
  seed: 0
compare: [pd, standard_nn, augmented_nn]
controls:
  - id: omega
    label: Reference frequency
    path: reference.omega
    widget: slider
    min: 0.2
    max: 3.0
    step: 0.1
    unit: rad/s
plots:
  - {id: error, title: "Position errors", signals: [e], unit: rad}
  - {id: friction, title: "True friction vs network's jump part", signals: [f_friction, f_hat_jump], unit: "N m"}
