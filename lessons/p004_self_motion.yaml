# Paper 004 (Li, Liu & Yan 2005), Fig. 3b: the self-motion of a redundant mobile
# manipulator stays bounded under the task-space ANNC. The robot and the helix are the
# SPEC's assumptions (SPEC.md 5(a), 5(c)); the paper gives neither.
# For the instructor (the page never shows this comment). Measured on seed 0 (the lesson's;
# no variants):
#   |x_aleph_dot|: RMS 0.0013 (peak 0.023 in the first ms) with the self-motion controlled,
#     RMS 6.7 (peak 12) without; |x - x_d| over 2-6 s: max 21.8 mm / 70.7 mm.
#   Self-motion off, max |x - x_d| over 2-6 s vs K_P: 50 70.7, 1000 21, 3000 10.1, 5000 7.0,
#     10000 4.25 mm; max |x_aleph_2| over 2-6 s stays 25-36 (on: 0.0026).
#   Largest |x_aleph_2| over 0-3 s (the peak comes at 1.7-2.6 s) [1e-3] vs Lambda:
#     1 4.65, 2 2.57, 3 1.76, 4 1.33, 5 1.07, 10 0.54: Lambda x peak = 4.7-5.4, i.e. ~1/Lambda.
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
    tasks:
      - id: why_it_wanders
        kind: choice
        prompt: "With the rows of $x_\\aleph$ dropped, why does nothing stop the joints from moving along the null space?"
        options:
          - id: unopposed
            text: "The torques left are $J^T u$: they act only through the hand, and their component along any null-space direction $N$ is $(JN)^T u = 0$. Gravity and the coupling with the platform move the joints along $N$ and nothing pushes back."
          - id: network
            text: "The networks of the self-motion rows keep learning without feedback and drive the joints along the null space."
          - id: basis
            text: "The null-space basis $J_\\aleph$ is recomputed every step, and its numerical drift piles up in $x_\\aleph$."
          - id: wheels
            text: "The wheels cannot slide sideways, so the rolling constraint itself turns every platform motion into self-motion."
        correct: [unopposed]
        hints:
          - "What does $\\tau = J^T u$ do to a joint velocity $\\dot q = N v$ with $JN = 0$? Compute the power $\\tau^T \\dot q$."
        unlock: {seconds: 60}
      - id: hand_without_null_control
        kind: goal
        prompt: |
          Let the joints wander and still keep the hand on the helix: with **control the
          self-motion off**, the self-motion coordinate $x_{\aleph,2}$ must leave $\pm 1$
          during 2-6 s, while the hand error $|x - x_d|$ stays **below 10 mm** over 2-6 s.
          Set the controls, press reset and let it run to 6 s.
        check: >
          max(e_norm, start=2 s, end=6 s) < 10 mm
          and max(abs(x_aleph[1]), start=2 s, end=6 s) > 1
        at: 6
        solution: {self_motion: false, kp: 10000}
        hints:
          - "The wandering itself does not move the hand: that is what the null space means. What moves it is what the fast-wandering joints couple into it ($J$ and the dynamics change as they go), against a hand loop that is slow to correct."
          - "Make the hand loop much stiffer: $K_P$ in the thousands (the lab's implicit step allows up to 10000)."
  - title: "4. The damping of the self-motion"
    text: |
      Switch it back on and press **reset**. Change $\Lambda$: it sets how fast $x_\aleph$
      is pulled back to 0, like the hand error. A large $K_P$ makes the loop stiffer. The
      smallest task-space inertia here is only 0.012 kg: an explicit step would need
      50 microseconds, and would still fail beyond a few thousand. The lab's step treats
      this feedback implicitly, so even $K_P = 10000$ runs at 0.5 ms.
    tasks:
      - id: lambda_five
        kind: predict
        prompt: |
          With the self-motion controlled and $\Lambda = 5$ instead of 2, predict the
          largest $|x_{\aleph,2}|$ in the first 3 s, in thousandths (type 2 for
          $2\times 10^{-3}$). Read the value for $\Lambda = 2$ off **self-motion
          coordinates** first.
        answer: "1000 * max(abs(x_aleph[1]), end=3 s)"
        settings: {lam: 5}
        duration: 3
        tolerance: {relative: 0.25}
        hints:
          - "The controller drives $r_\\aleph = \\dot x_\\aleph + \\Lambda x_\\aleph$ towards 0; the disturbances decide how large $r_\\aleph$ stays. What does that leave for $x_\\aleph$?"
          - "$x_\\aleph \\approx r_\\aleph/\\Lambda$ with about the same $r_\\aleph$: scale the $\\Lambda = 2$ peak by $2/5$."
        unlock: {seconds: 60}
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
