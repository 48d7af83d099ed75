# Paper 004 (Li, Liu & Yan 2005), Fig. 3b: the self-motion of a redundant mobile
# manipulator stays bounded under the task-space ANNC. The robot and the helix are the
# lab's assumptions (docs/models/p004_mobile_manipulator.md (a), (c)); the paper gives neither.
# For the instructor (the page never shows this comment). Measured on seed 0 (the lesson's;
# no variants). As in the paper's Fig. 3 run, the 1 N up-push on the hand acts from 2 s
# (the experiment's default; lesson p004_push is about it):
#   |x_aleph_dot|: RMS 0.0013 (peak 0.023 in the first ms; after 0.1 s at most 0.0013 and
#     0.0021 per component) with the self-motion controlled, RMS 6.7 (peak 12) without;
#     |x - x_d| over 2-6 s: max 21.8 mm / 70.7 mm; max |x_aleph| 0.0026 / 34.
#   Self-motion off, max |x - x_d| over 2-6 s vs K_P: 50 70.7, 1000 21, 3000 10.1, 5000 7.0,
#     10000 4.25 mm; max |x_aleph_2| over 2-6 s stays 25-36 (on: 0.0026).
#   Self-motion on, K_P = 10000: max |x - x_d| 1.0 mm over the 10 s (K_P = 50: 29.6 mm).
#   Switching the self-motion control on in mid-run at K_P = 50 (x_aleph ~ 6, -32 at 6 s)
#     stops the run at once (a joint past 100 rad/s at 6.003 s); at 1 s (x_aleph ~ 2) it
#     does not; a reset always recovers.
#   Largest |x_aleph_2| over 0-3 s (the peak comes at 1.7-2.6 s) [1e-3] vs Lambda:
#     1 4.65, 2 2.57, 3 1.76, 4 1.33, 5 1.07, 10 0.54: Lambda x peak = 4.7-5.4, i.e. ~1/Lambda.
#   Continued past the 10 s, the helix (rising 2 cm/s) leaves the arm's reach, 1.15 m up:
#     the run stops with a singular pose at 31.75 s (30-33 s at any gain; 39 s with the
#     self-motion uncontrolled, its hand lagging).
title: "Self-motion of a redundant robot"
order: 10
summary: >
  A two-wheel platform carries a 3-joint arm: five motors for a three-coordinate task.
  The two spare directions are the robot's self-motion. See what they are, how the
  controller keeps them in check, and what happens when nobody does.
paper: "004"
steps:
  - title: "1. Five motors, three coordinates"
    text: |
      The end effector must follow the green helix, $x_d(t) \in \mathbb{R}^3$. The robot
      has $n = 5$ independent velocities
      $\dot q = [\dot\varphi_L, \dot\varphi_R, \dot q_1, \dot q_2, \dot q_3]$
      (the wheels cannot slide sideways, so the platform pose is not free). With
      $\dot x = J\dot q$, $J \in \mathbb{R}^{3\times 5}$, two directions of $\dot q$ move
      the joints without moving the hand: the null space of $J$.

      As in the paper's run, a 1 N force pushes the hand up from $t = 2$ s: the purple
      arrow (lesson *Rejecting a push* is about it). The run pauses at 10 s, one loop of
      the helix. If you continue, the helix keeps climbing 2 cm/s: after about 30 s it
      is above the arm's reach (1.15 m, the arm stretched straight up) and the run stops
      with a *singular pose* report.
    expect:
      - says: "the hand follows the helix: about 30 mm off at worst (the first seconds), 15 mm RMS"
        check: "max(e_norm) < 32 mm and max(e_norm) > 25 mm and rms(e_norm) < 17 mm and rms(e_norm) > 13 mm"
      - says: "a 1 N push up on the hand from t = 2 s"
        check: "max(abs(f_ext[2]), end=1.9 s) < 0.001 N and min(f_ext[2], start=2 s) > 0.999 N"
        until: 3
      - says: "continued, the run stops with a singular pose after about 30 s (the helix out of reach)"
        check: "now > 30 s and now < 33 s"
        until: 33
  - title: "2. Naming the self-motion"
    text: |
      Li, Liu & Yan pick an orthonormal basis $J_\aleph$ of that null space and define
      the self-motion velocities $\dot x_\aleph = J_\aleph^T \dot q$. Together with the
      hand, $x_E = [x; x_\aleph]$ has five coordinates, one per motor, and the controller
      works on all five: $r = \dot e + \Lambda e$ with $e = x_E - x_{Ed}$, $x_{\aleph d} = 0$
      (the least joint speed). Watch the plot **self-motion velocities**: after a jolt of
      0.02 in the first milliseconds they stay tiny, a few thousandths, and the
      self-motion coordinates stay within $\pm 0.003$ of 0.
    expect:
      - says: "self-motion velocities a few thousandths after the first 0.1 s (0.02 at the start)"
        check: >
          max(abs(x_aleph_dot[0]), start=0.1 s) < 0.004 and max(abs(x_aleph_dot[1]), start=0.1 s) < 0.004
          and max(abs(x_aleph_dot[1]), end=0.1 s) > 0.01
      - says: "the self-motion coordinates stay within 0.003 of 0; the hand within 25 mm over 2-6 s"
        check: >
          max(abs(x_aleph[0])) < 0.003 and max(abs(x_aleph[1])) < 0.003
          and max(e_norm, start=2 s, end=6 s) < 25 mm
  - title: "3. Leave the self-motion alone"
    text: |
      Switch **control the self-motion** off: the controller now drops the rows of
      $x_\aleph$ in $\tau = J_E^T[\hat h - K_P r - K_I\int r - K\,\mathrm{sat}(r/\varphi_b)]$.
      Nothing holds the spare directions: gravity and the platform's motion push the joints
      along them, $\dot x_\aleph$ grows thousands of times larger (RMS about 5 instead of
      0.001), $x_\aleph$ wanders to tens, and the hand error grows too (about 70 mm at
      its worst over 2-6 s instead of 22 mm), because $J$ changes as the joints wander.
    settings: {self_motion: false}
    expect:
      - says: "without control the self-motion velocities are thousands of times larger: RMS above 1"
        check: "rms(x_aleph_dot[0]) > 1 and rms(x_aleph_dot[1]) > 1 and max(abs(x_aleph[1])) > 10"
        until: 6
      - says: "the hand error grows: about 70 mm at its worst over 2-6 s"
        check: "max(e_norm, start=2 s, end=6 s) > 55 mm and max(e_norm, start=2 s, end=6 s) < 85 mm"
        until: 6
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
      Bring the self-motion control back: press **Apply** where the page offers this
      step's settings (control the self-motion on, $K_P = 50$, $\Lambda = 2$; the run starts
      again from 0), or pause the run, switch **control the self-motion** on, set $K_P$ to
      50 and press **reset**.
      Switched on in mid-run, the controller would meet self-motion coordinates that have
      wandered to tens, pull them back at once and spin a joint past 100 rad/s: the run
      stops until you reset.

      Change $\Lambda$: it sets how fast $x_\aleph$ is pulled back to 0, like the hand
      error. A large $K_P$ makes the loop stiffer: at $K_P = 10000$ the hand stays within
      about 1 mm of the helix. The smallest task-space inertia here is only 0.012 kg: an
      explicit step would need 50 microseconds, and would still fail beyond a few
      thousand. The lab's step treats this feedback implicitly, so even $K_P = 10000$
      runs at 0.5 ms.
    settings: {self_motion: true, kp: 50, lam: 2}
    expect:
      - says: "switched on in mid-run after wandering, a joint spins past 100 rad/s at once"
        check: "now > 6 s and now < 6.1 s"
        with: {self_motion: false}
        changes: [{at: 6, set: {self_motion: true}}]
        until: 7
      - says: "a larger Lambda pulls x_aleph back harder: peak |x_aleph_2| in 0-3 s about 2.6e-3 at Lambda 2, 1.1e-3 at 5"
        check: "max(abs(x_aleph[1]), end=3 s) > 0.0022 and max(abs(x_aleph[1]), end=3 s) < 0.003"
        until: 3
      - says: "at Lambda 5 the peak is less than half of Lambda 2's"
        check: "max(abs(x_aleph[1]), end=3 s) < 0.0013"
        with: {lam: 5}
        until: 3
      - says: "K_P = 10000 runs the 10 s at 0.5 ms, the hand within about 1 mm"
        check: "now > 9.99 s and max(e_norm) < 1.5 mm"
        with: {kp: 10000}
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
  - {id: error, title: "End-effector error e and its size |x - x_d|", signals: ["e[0]", "e[1]", "e[2]", e_norm],
     unit: m}
  - {id: torque, title: "Torques", signals: [tau], unit: "N m"}
numbers:
  - {label: "RMS self-motion velocity 1", signal: "x_aleph_dot[0]", reduce: rms}
  - {label: "RMS self-motion velocity 2", signal: "x_aleph_dot[1]", reduce: rms}
  - {label: "Largest |x_aleph 2|, whole run", signal: "x_aleph[1]", reduce: max_abs}
  - {label: "Largest |x - x_d|, whole run", signal: e_norm, reduce: max_abs, unit: mm}
  - {label: "RMS |x - x_d|, whole run", signal: e_norm, reduce: rms, unit: mm}
