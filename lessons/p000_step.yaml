# Paper 000 (Selmic & Lewis), Sec. 7, Figs. 7.2-7.4: a 1 rad step on both joints from
# rest, PD against the standard NN and the NN augmented with jump-approximation nodes.
title: "Paper 000 reproduced: step response of PD, standard NN and augmented NN"
summary: >
  The two-link arm of Selmic & Lewis with Stribeck friction steps to 1 rad on both joints.
  Three controllers with the same gains race side by side.
paper: "000"
steps:
  - title: What you see
    text: |
      Three copies of the same arm start horizontal, $q(0) = 0$, and must reach
      $q_d = (1, 1)$ rad. The solid arm is **PD**, the ghosts are the **standard NN** and
      the **augmented NN**. All three use $r = \dot e + \Lambda e$ with $\Lambda = 5$ and
      $K_v = 20$.
  - title: The claim of the paper
    text: |
      PD keeps a large steady-state error, the standard NN reduces it but leaves a
      visible error, and the NN with jump nodes is best (Figs. 7.2 and 7.3). Watch the
      error plot settle. In this simulation that holds on average over the random
      initial weights $V_1$ (seeds 0-9): on 9 of the 10 seeds per joint, while on one
      (seed 3) the standard net happens to stick closer on joint 2.
experiment:
  system: two_link_arm
  reference: {kind: step, amplitude: [1.0, 1.0]}
  controllers:
    pd: {kind: pd}
    standard_nn: {kind: nn, jump_nodes: 0, fast_bias: false}
    augmented_nn: {kind: nn, jump_nodes: 3}
  dt: 0.001
  duration: 10
  seed: 0
compare: [pd, standard_nn, augmented_nn]
controls:
  - id: jump_nodes
    label: Jump nodes per joint (augmented NN)
    path: controller.jump_nodes
    target: augmented_nn
    widget: slider
    min: 0
    max: 4
    step: 1
plots:
  - {id: error1, title: "Position error, joint 1", signals: ["e[0]"], unit: rad}
  - {id: error2, title: "Position error, joint 2", signals: ["e[1]"], unit: rad}
  - {id: torque, title: "Control torque", signals: [tau], unit: "N m"}
