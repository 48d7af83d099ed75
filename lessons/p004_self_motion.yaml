# Paper 004 (Li, Liu & Yan 2005), Fig. 3b: the self-motion of a redundant mobile
# manipulator stays bounded under the task-space ANNC. The robot and the helix are the
# SPEC's assumptions (SPEC.md 5(a), 5(c)); the paper gives neither.
title: "Self-motion of a redundant robot"
summary: >
  A two-wheel platform carries a 3-joint arm: five motors for a three-coordinate task.
  The two spare directions are the robot's self-motion. See what they are, how the
  controller keeps them in check, and what happens when nobody does.
paper: "004"
steps:
  - title: "1. Five motors, three coordinates"
    text: |
      The end effector must follow the green helix, $x_d(t) \in \mathbb{R}^3$. The robot
      has $n = 5$ independent velocities $\dot q = [\dot\varphi_L, \dot\varphi_R, \dot q_1,
      \dot q_2, \dot q_3]$ (the wheels cannot slide sideways, so the platform pose is not
      free). With $\dot x = J\dot q$, $J \in \mathbb{R}^{3\times 5}$, two directions of
      $\dot q$ move the joints without moving the hand: the null space of $J$.
  - title: "2. Naming the self-motion"
    text: |
      Li, Liu & Yan pick an orthonormal basis $J_\aleph$ of that null space and define
      the self-motion velocities $\dot x_\aleph = J_\aleph^T \dot q$. Together with the
      hand, $x_E = [x; x_\aleph]$ has five coordinates, one per motor, and the controller
      works on all five: $r = \dot e + \Lambda e$ with $e = x_E - x_{Ed}$, $x_{\aleph d} = 0$
      (the least joint speed). Watch the plot **self-motion velocities**: they stay tiny.
  - title: "3. Leave the self-motion alone"
    text: |
      Switch **control the self-motion** off: the controller now drops the rows of
      $x_\aleph$ in $\tau = J_E^T[\hat h - K_P r - K_I\int r - K\,\mathrm{sat}(r/\varphi_b)]$.
      Nothing holds the spare directions: gravity and the platform's motion push the joints
      along them, $\dot x_\aleph$ grows hundreds of times larger and the hand error grows too,
      because $J$ changes as the joints wander.
  - title: "4. The damping of the self-motion"
    text: |
      Switch it back on and press **reset**. Change $\Lambda$: it sets how fast $x_\aleph$
      is pulled back to 0, like the hand error. A large $K_P$ makes the loop stiffer. The
      smallest task-space inertia here is only 0.012 kg: an explicit step would need
      50 microseconds, and would still fail beyond a few thousand. The lab's step treats
      this feedback implicitly, so even $K_P = 10000$ runs at 0.5 ms.
experiment:
  system: mobile_manipulator
  controllers:
    annc: {kind: annc, inputs: normalised, Gamma: 1.0}
  dt: 0.001
  substeps: 2
  duration: 10
  seed: 0
compare: [annc]
controls:
  - id: self_motion
    label: Control the self-motion
    path: controller.self_motion_control
    widget: toggle
  - id: lam
    label: Lambda
    path: controller.Lambda
    widget: slider
    min: 0.5
    max: 10
    step: 0.5
    unit: "1/s"
  - id: kp
    label: K_P
    path: controller.KP
    widget: number
    min: 0
    max: 10000
    step: 10
    help: "the paper uses 50"
  - id: nn
    label: Network on
    path: controller.nn
    widget: toggle
plots:
  - {id: self_motion, title: "Self-motion velocities", signals: [x_aleph_dot], unit: "1/s"}
  - {id: aleph, title: "Self-motion coordinates", signals: [x_aleph]}
  - {id: error, title: "End-effector error", signals: ["e[0]", "e[1]", "e[2]"], unit: m}
  - {id: torque, title: "Torques", signals: [tau], unit: "N m"}
