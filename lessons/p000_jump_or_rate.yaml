# For the instructor (the page never shows this comment). Measured with the paper's
# settings over seeds 0-4, 10 s step of 1 rad (RMS error, mrad):
#                       joint 2, 8-10 s   joint 1, 1-3 s   same, no Coulomb (alpha0 = 0)
#   full (3 nodes, E=35)     3.5-5          188-227          261-294
#   bias row only (0 nodes)  0.4-1.2        348-390          449-516
#   jump nodes, no bias row  3.2-24         237-278          264-295
#   full with E = 10         9.5-31         372-413          424-451
#   standard NN              2.0-52         430-527          529-603
# The bias row at rate E ends the step; the rate E of the jump layer speeds the
# transient, with or without a friction jump. The paper does not separate the two.
title: "Is it the jump, or the learning rate?"
summary: >
  The augmented network of Selmic & Lewis beats the standard one on the step. It adds
  two things at once: jump-approximation nodes, and a second layer W2 (with a bias row)
  that learns at its own, faster rate E. Take them apart and find out which one does
  the work, with friction and without.
paper: "000"
steps:
  - title: "1. Two changes in one network"
    text: |
      The solid arm runs the **augmented NN**: 10 sigmoids (layer $W_1$, rate $S = 10$)
      plus a jump layer $W_2$ with 3 jump nodes per joint and a bias row
      $\bar\varphi_0 = 1$, all learnt at the rate $E = 35$ of (6.29). The ghost is the
      **standard NN**: the 10 sigmoids only. Both start from zero output weights.

      The paper credits the jump nodes, which can represent the friction jump at
      $\dot q = 0$. But $W_2$ also learns 3.5 times faster than $W_1$. Which of the two
      makes the difference? Measured over seeds 0-4 (10 s step of 1 rad), the augmented
      net ends within 0.2-5 mrad RMS over 8-10 s, the standard NN within 2-52 mrad.
    tasks:
      - id: predict_slow_e
        kind: predict
        prompt: |
          Keep the 3 jump nodes and the bias row, but lower **E** to 10, the rate of the
          sigmoid layer. Predict the RMS error of **joint 2** over 8-10 s.
        answer: "rms(e[1], start=8 s, end=10 s)"
        unit: mrad
        settings: {learning_rate_e: 10}
        tolerance: {relative: 0.5}
        hints:
          - "With E = 35 it is 3.5-5 mrad; the standard NN leaves 2-52 mrad."
        unlock: {seconds: 60}
  - title: "2. The bias row alone"
    text: |
      Slide **jump nodes per joint** to 0 and keep the **fast bias row** on: $W_2$ is
      now a single bias per joint, learnt at rate $E$. Reset and let it run to 10 s.
    tasks:
      - id: no_jump_nodes
        kind: goal
        prompt: |
          With **no jump nodes at all**, hold joint 2 within **2 mrad RMS over 8-10 s**.
        check: "rms(e[1], start=8 s, end=10 s) < 2 mrad and control.jump_nodes == 0"
        at: 10
        solution: {jump_nodes: 0}
        hints:
          - "Which part of $W_2$ is still there with 0 jump nodes, and how fast does it learn?"
          - "Set jump nodes to 0, leave the fast bias row on and E at 35, press reset and wait for t = 10 s."
  - title: "3. Slow the jump layer down"
    text: |
      Now do the opposite: keep all three jump nodes and the bias row, and take the
      speed away. The plot **position error** shows the transient of the first seconds.
    tasks:
      - id: slow_transient
        kind: goal
        prompt: |
          Keep **3 jump nodes** and the **bias row**, and make the augmented net's
          transient as slow as the standard NN's: RMS error of joint 1 over 1-3 s
          **above 400 mrad** (it is about 190-230 mrad as the paper sets it).
        check: >
          rms(e[0], start=1 s, end=3 s) > 400 mrad
          and control.jump_nodes == 3 and control.fast_bias == true
        at: 3
        solution: {learning_rate_e: 1}
        hints:
          - "Only one setting of the jump layer is not about its shape."
          - "Lower E (10 is not enough; try 1), reset and watch until t = 3 s."
  - title: "4. And without the jump?"
    text: |
      Set the Coulomb friction $\alpha_0$ of both joints to 0: the friction jump at
      $\dot q = 0$ is gone (the small Stribeck terms $\alpha_1, \alpha_2$ of about
      1 N m stay). Compare the augmented net with the standard one again, from a reset.
    tasks:
      - id: without_coulomb
        kind: choice
        prompt: |
          With $\alpha_0 = 0$ on both joints there is no jump to learn. What happens to
          the augmented net's lead in the transient (RMS error of joint 1 over 1-3 s)?
        options:
          - id: vanishes
            text: "It vanishes: the jump nodes only help when there is a friction jump."
          - id: stays
            text: "It stays: the jump layer helps because it learns fast, jump or no jump."
          - id: reverses
            text: "It reverses: without a jump, the jump nodes only add noise."
        correct: [stays]
        hints:
          - "Try it: set both α0 to 0, reset, and compare the solid arm with the ghost over the first 3 s."
        unlock: {seconds: 30}
      - id: what_carries
        kind: choice
        prompt: "On this step, what carries the augmented network's advantage?"
        options:
          - id: jump_basis
            text: "The jump basis $\\varphi_k(\\dot q)$, which can represent the friction jump."
          - id: fast_rate
            text: "The fast-learning layer $W_2$: its bias row ends the step, its rate E speeds the transient."
          - id: more_units
            text: "Just having more hidden units than the standard NN."
        correct: [fast_rate]
experiment:
  system: two_link_arm
  reference: {kind: step, amplitude: [1.0, 1.0]}
  controllers:
    augmented_nn: {kind: nn, jump_nodes: 3}
    standard_nn: {kind: nn, jump_nodes: 0, fast_bias: false}
  dt: 0.001
  duration: 10
  seed: 0
compare: [augmented_nn, standard_nn]
variants:
  - {path: friction.joint1.alpha0, min: 30, max: 40, round: 1, show: true,
     label: "Coulomb friction α0 of joint 1", unit: N m}
  - {path: friction.joint2.alpha0, min: 33, max: 43, round: 1, show: true,
     label: "Coulomb friction α0 of joint 2", unit: N m}
controls:
  - id: jump_nodes
    label: Jump nodes per joint
    path: controller.jump_nodes
    target: augmented_nn
    widget: slider
    min: 0
    max: 4
    step: 1
  - id: fast_bias
    label: Fast bias row of W2
    path: controller.fast_bias
    target: augmented_nn
    widget: toggle
  - id: learning_rate_e
    label: Learning rate E of W2
    path: controller.E
    target: augmented_nn
    widget: number
    min: 0
    max: 1000
    step: 1
    help: "the paper uses 35; the sigmoid layer learns at S = 10"
  - id: coulomb_joint1
    label: Coulomb friction α0, joint 1
    path: friction.joint1.alpha0
    widget: slider
    min: 0
    max: 60
    step: 1
    unit: N m
  - id: coulomb_joint2
    label: Coulomb friction α0, joint 2
    path: friction.joint2.alpha0
    widget: slider
    min: 0
    max: 60
    step: 1
    unit: N m
plots:
  - {id: error, title: "Position error", signals: [e], unit: rad}
  - {id: friction, title: "True friction vs the network's jump part", signals: [f_friction, f_hat_jump], unit: "N m"}
  - {id: weights, title: "Weight norms", signals: [norm_W1, norm_W2]}
