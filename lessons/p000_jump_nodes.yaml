title: "Jump nodes: learning the friction jump"
summary: >
  Friction jumps at zero velocity. A network of smooth sigmoids can only round a jump off;
  Selmic & Lewis add a few 'jump-approximation' nodes that can represent it. Toggle them
  and watch the network's friction estimate and the error.
paper: "000"
steps:
  - title: "1. Two networks, one arm"
    text: |
      The solid arm runs the **augmented NN** (10 sigmoids plus jump nodes), the ghost the
      **standard NN** (10 sigmoids only). Both learn online from zero output weights,
      with $\dot{\hat W}_1 = S\hat\sigma r^T - S\hat\sigma'\hat V_1^T x r^T - kS\|r\|\hat W_1$.
    tasks:
      - id: ghost_error
        kind: predict
        prompt: |
          Before you watch the whole step: what RMS error will the **standard NN** (the
          ghost) leave on **joint 2** over the last two seconds, 8-10 s?
        answer: "rms(run.standard_nn.e[1], start=8 s, end=10 s)"
        unit: mrad
        tolerance: {relative: 0.5}
        hints:
          - "The augmented net ends within a few mrad; the standard NN has no fast layer at all."
        unlock: {seconds: 60}
  - title: "2. The jump basis"
    text: |
      A jump node of joint $j$ computes $\varphi_k(\dot q_j) = (1 - e^{-\dot q_j})^k$ for
      $\dot q_j \ge 0$ and $0$ below. $\varphi_0$ is the unit step: the only node that can
      carry the jump itself. Watch the plot **network's jump part** $W_2^T\varphi$: it
      builds the holding torque the joint needs.
  - title: "3. Switch the jump nodes off"
    text: |
      Slide **jump nodes per joint** to 0, even switch **fast bias row** off: the arm
      stays within a few mrad, because by now the sigmoid layer has learnt the holding
      torque too. The difference shows when learning starts from scratch. Set 0 jump
      nodes with the bias row on and press **reset**: the bias row of $W_2$
      ($\bar\varphi_0 = 1$, learnt at the fast rate $E$) alone ends the step within about
      1 mrad, as close as the full augmented net (measured over seeds 0-4). Switch the
      bias row off as well and reset: that is the standard NN, and the solid arm now
      moves exactly like the ghost. Jump nodes without the bias row leave 6-13 mrad. On
      this step it is the fast-learning bias, more than the jump, that does the work;
      the paper does not separate the two.
    tasks:
      - id: become_standard
        kind: goal
        prompt: |
          Turn the solid arm's augmented NN into the standard NN, from a reset: over
          0-5 s its RMS error on joint 1 must equal the ghost's to within 1 µrad.
        check: >
          abs(rms(run.augmented_nn.e[0], end=5 s) - rms(run.standard_nn.e[0], end=5 s)) < 1 urad
          and control.jump_nodes == 0 and control.fast_bias == false
        at: 5
        solution: {jump_nodes: 0, fast_bias: false}
        hints:
          - "Two controls make the difference between the two networks."
          - "Jump nodes to 0 **and** the fast bias row off, then press reset and let it run to 5 s."
      - id: late_switch
        kind: choice
        prompt: |
          Switched off at t = 8 s, the jump nodes and the bias row change the error by
          less than a mrad. Why?
        options:
          - id: learnt
            text: "By then the sigmoid layer $W_1$ has learnt the holding torque as well."
          - id: unused
            text: "The jump nodes were never used: their output weights stay zero."
          - id: no_friction
            text: "Friction vanishes once the arm has stopped."
        correct: [learnt]
        hints:
          - "Watch **weight norms**: what did $\\|W_1\\|$ do during the step?"
        unlock: {seconds: 45}
  - title: "4. Learning rate of the jump layer"
    text: |
      Change **E**, the learning rate of $W_2$ in (6.29). Too small and the jump is learnt
      slowly; very large rates make the weights ring. If the simulation diverges, the lab
      pauses and tells you which setting to lower.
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
controls:
  - id: jump_nodes
    label: Jump nodes per joint
    path: controller.jump_nodes
    target: augmented_nn
    widget: slider
    min: 0
    max: 4
    step: 1
    help: "0 nodes and no fast bias row is the standard NN"
  - id: fast_bias
    label: Fast bias row of W2
    path: controller.fast_bias
    target: augmented_nn
    widget: toggle
    help: "the bias of the jump layer, learnt at rate E (6.29)"
  - id: two_sided
    label: Two-sided jump nodes
    path: controller.two_sided
    target: augmented_nn
    widget: toggle
  - id: jump_basis
    label: Jump basis
    path: controller.jump_basis
    target: augmented_nn
    widget: select
    options:
      - {value: sigmoid_jump, label: "(1 - e^-x)^k  (4.22)"}
      - {value: polynomial, label: "x^k / k!  (4.8)"}
      - {value: sigmoid_ratio, label: "((1 - e^-x)/(1 + e^-x))^k  (4.46)"}
      - {value: tanh, label: "tanh(x)^k  (4.47)"}
  - id: learning_rate_e
    label: Learning rate E of the jump layer
    path: controller.E
    target: augmented_nn
    widget: number
    min: 0
    max: 1000000
    step: 5
    help: "the paper uses 35; try 1000000, then reset, to see what an unstable learning rate does"
  - id: learning_rate_s
    label: Learning rate S (both networks)
    path: controller.S
    widget: number
    min: 0
    max: 1000000
    step: 5
    help: "the paper uses 10"
plots:
  - {id: error, title: "Position error", signals: [e], unit: rad}
  - {id: friction, title: "True friction vs the network's jump part", signals: [f_friction, f_hat_jump], unit: "N m"}
  - {id: estimate, title: "f(x) of (2.8) vs the network output", signals: [f_true, f_hat], unit: "N m"}
  - {id: weights, title: "Weight norms", signals: [norm_W1, norm_W2, norm_V1]}
