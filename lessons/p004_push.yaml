# Paper 004 (Li, Liu & Yan 2005), Fig. 3c-d: a 1 N force along Z_m from t = 2 s gives
# only a small bump in the error. Robot and helix: SPEC.md 5(a), 5(c) [A].
# For the instructor (the page never shows this comment). Measured on seed 0 (the lesson's),
# robust gain K drawn per student in 30-100 N; self-test variants 1, 2, 3 = K 66, 48, 36.
#   The push and the arm's weight add up: the up-push of the paper LIFTS a hand that sags
#   ~20 mm under gravity (e_z(2 s) = -24 mm for the ghost at K = 50), so |x - x_d| goes DOWN
#   after 2 s. Pure push effect (z error with push minus without), 1 N, K = 50: annc peaks
#   +1.27 mm at 3.5 s and halves by ~7.5 s; the ghost holds +1.4-1.6 mm to 10 s.
#   Ghost z rise e_z(4 s) - e_z(2 s) with 10 N: K 30 / 50 / 100 -> 26.8 / 17.4 / 9.25 mm;
#     F / (Lambda (K_P + K / phi_b)) gives 25.0 / 16.7 / 9.09 (-7 % to -2 %).
#   Ghost mean e_z over 4-5 s with an up-push of 13.5 / 14 / 14.5 N: K 30: -0.5 / +0.5 / +1.6,
#     K 50: -0.9 / -0.1 / +0.7, K 100: -0.7 / -0.3 / +0.1 mm; with 1 N: -30 / -20 / -12 mm.
#     The force that cancels the sag does not depend on K: sag and lift scale alike.
#   Network off, push -10 N, e_z(4 s) - e_z(2 s): K 30 / 50 / 100 -> -18.9 / -13.8 / -8.1 mm;
#     with the controller knowing the force: +4.1 / +1.9 / +0.6 mm.
#   Raw vs normalised inputs (Gamma 1, 3, 10; K 30-100): |x - x_d| within 1.3 mm at every
#     instant, RMS over 2-10 s within 0.2 mm; the platform moves at most 0.14 m and the
#     wheels turn at most 1.7 rad in the 10 s, so no tanh saturates.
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
      Only the robust gain $K$ is your own: it is drawn per student (30-100 N) and shown
      with your variant. The numbers in the text below are for the paper's $K = 50$.
  - title: "2. How big is the bump?"
    text: |
      In the boundary layer the robust term acts like a gain $K/\varphi_b = 250$, so a
      force $F$ moves $r$ by about $F/(K_P + K/\varphi_b)$ and the hand by
      $F/(\Lambda(K_P + K/\varphi_b)) \approx 1.7$ mm for 1 N: smaller than the error the
      arm's own weight causes. Set **push strength** to 10 N to see it clearly.
      ($\varphi_b = 0.2$ m/s.) The plot shows the size $|x - x_d|$ of the error; the
      tasks below read its vertical part $e_z$ (negative: the hand is low), and each
      check tells you the value it measured.
    tasks:
      - id: bump_10n
        kind: predict
        prompt: |
          With the push at **10 N** (up), predict how far the **ghost's** hand rises in the
          2 s after the push starts: $e_z(4\ \mathrm{s}) - e_z(2\ \mathrm{s})$, in mm, with
          your own robust gain $K$.
        answer: "at(run.pid.e[2], 4 s) - at(run.pid.e[2], 2 s)"
        unit: mm
        settings: {fz: 10}
        duration: 4
        tolerance: {relative: 0.15}
        hints:
          - "Use the formula of this step with your own $K$, and $\\varphi_b = 0.2$ m/s."
          - "$10 / (2\\,(50 + K/0.2))$ m: with the paper's $K = 50$ that is 16.7 mm. The hand gets there with the time constant $1/\\Lambda = 0.5$ s, so by 4 s it is nearly all there."
        unlock: {seconds: 60}
      - id: counter_weight
        kind: goal
        prompt: |
          The ghost's hand hangs low under the arm's own weight. Find the **push** that
          holds it at the right height: the ghost's mean z error over **4-5 s** within
          **±2 mm**. Set the push, press reset and let it run to 5 s.
        check: "abs(mean(run.pid.e[2], start=4 s, end=5 s)) < 2 mm"
        at: 5
        solution: {fz: 14}
        hints:
          - "Which way does the hand sag, and which way does a positive push act?"
          - "A push lifts the hand by about 1.5 mm per newton at $K = 50$ (less for a stiffer robot); with the paper's 1 N push the ghost hangs about 20 mm low at 4-5 s (at $K = 50$). Try an up-push between 10 and 20 N, in steps of 0.5 N."
      - id: same_push_for_all
        kind: choice
        prompt: |
          Your classmates' robots have other robust gains $K$, so their ghosts sag more or
          less than yours. Which push holds *their* ghost at the right height over 4-5 s?
        options:
          - id: same
            text: "About the same push as yours: the sag and the lift of a push both scale with $1/(\\Lambda(K_P + K/\\varphi_b))$, so the push that cancels is the part of the arm's weight the controller does not carry yet, whatever $K$ is."
          - id: more_soft
            text: "A larger push for a smaller $K$: a softer robot sags more, so it needs more force to lift it back."
          - id: less_soft
            text: "A smaller push for a smaller $K$: a softer robot moves more per newton of push."
        correct: [same]
        hints:
          - "Write the sag as a force divided by a stiffness, and the lift of the push the same way."
        unlock: {seconds: 60}
  - title: "3. Who removes it?"
    text: |
      The integral term alone needs $\int r = F/K_I$, which it collects at the rate
      $r \approx F/300$: a time constant of 30 s. The network learns faster: its weights
      follow $\dot{\hat w} = -\Gamma r_k\,\partial\hat h_k/\partial\hat w$, so the push's
      effect halves about 6 s after the push (not within a second or two: the network
      needs a few seconds to learn it), several times faster than the integral term
      alone. Switch the **network** off and on.
    tasks:
      - id: sensor_only
        kind: goal
        prompt: |
          Switch the **network off** and push **down** with at least 10 N (push strength
          $\le -10$ N). Keep the hand from sinking: from 2 s, when the push starts, to 4 s
          its z error may fall by **at most 2 mm**. Set the controls, press reset and let
          it run to 4 s.
        check: >
          at(e[2], 4 s) - at(e[2], 2 s) > -2 mm
          and control.nn == false and control.fz <= -10 and control.force_on == true
        at: 4
        solution: {nn: false, fz: -10, knows: true}
        hints:
          - "With the network off, the integral term needs tens of seconds and the robust term only makes the robot stiffer. Which term of (12) can cancel a force the moment it appears?"
          - "The $-J^T F_{ext}$ term of (12) needs a force sensor: switch on **controller knows the force**."
  - title: "4. Inputs matter"
    text: |
      Set **network inputs** to raw: the network now sees the paper's raw inputs,
      including the wheel angles and the platform position, which grow without bound
      and, in a long enough run, saturate every tanh. The simulation specification
      expected learning to stall within this 10 s run; find out whether it does. Toggle
      **controller knows the force** to cancel $J^T F_{ext}$ exactly, as a force sensor
      would.
    tasks:
      - id: raw_inputs
        kind: choice
        prompt: |
          Switch the network inputs to **raw**, press reset and compare with normalised
          inputs over the 10 s (same $\Gamma$). What happens, and why?
        options:
          - id: same
            text: "Almost nothing changes: in one loop of the helix the platform moves about 14 cm and the wheels turn less than 2 rad, so the raw inputs stay where tanh still has a slope."
          - id: stalls
            text: "Learning stalls: the wheel angles and the platform position saturate every tanh, so the gradients vanish."
          - id: diverges
            text: "The weights blow up: the raw inputs are large, so with the same $\\Gamma$ every update is too big."
          - id: better
            text: "The network learns much faster: 28 inputs give it more to work with than the normalised ones."
        correct: [same]
        hints:
          - "Compare |x − x_d| and the network output norm with raw and with normalised inputs; then look at how far the platform actually drives in 10 s."
        unlock: {seconds: 60}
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
variants:
  - {path: controller.K, min: 30, max: 100, round: 0, show: true,
     label: "Robust gain K of your robot", unit: N}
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
