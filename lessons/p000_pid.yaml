# For the instructor (the page never shows this comment). PID has no random weights, so
# every seed gives the same PID run; measured on seed 0 (NN also on seeds 1-2). PID joint 1:
#   Ki = 50 (default)  stick-slip: stuck at -0.401, +0.243, -0.143, +0.098 rad in 30 s
#                      (then -0.064, +0.045, -0.032 by 120 s: it decays, each stop longer)
#                      max |e1| over 20-25 s 143 mrad; RMS over 20-30 s 126 mrad
#   Ki = 5 / 10 / 15 / 20 / 30   max |e1| over 20-25 s: 87 / 0.2 / 9.3 / 37 / 59 mrad
#                      (Ki = 8 and 12: 2.2 and 1.1 mrad; Ki <= 12 creeps in from one side)
#   Kv = 25 / 30 / 40 / 60 at Ki = 50: 4.5 / 0.0 / 0.3 / 16.8 mrad (Kv 60 + Ki 150: 1.7)
#   Ki = 100           swings +-0.8 rad, RMS 20-30 s 0.60 rad; with joint-1 friction off 1.15
#   joint-1 friction off, Ki = 50 / 55 / 60 / 65: RMS 20-30 s 34 / 70 / 306 / 437 mrad;
#                      (by 50-60 s: 0 / 0 / 0.2 / 433 mrad): the loop loses stability between
#                      Ki = 60 and 65. Gravity's stiffness at q = (1, 1) (-69 N m/rad) leaves
#                      Kp_eff ~ 31; the one-joint estimate Kd Kp_eff / M11 ~ 20*31/11.4 ~ 55
#   one friction term off (Ki 50): a0 = 0 -> RMS 20-30 s 42 mrad, a1 = 0 -> 121, both 34;
#                      a0 = 5 / 10 with a1 = 1.1: 44 / 75 mrad
#   augmented NN       joint 1 RMS over 20-30 s 0.3-0.9 mrad (seeds 0-2)
title: "PID against friction: the integral hunts, the network holds"
summary: >
  The classic fix for PD's steady-state error is an integral term. On an arm that really
  sticks, watch PID wind up, break away, overshoot and stick again, while the augmented
  network holds the target.
paper: "000"
steps:
  - title: "1. Three controllers, one step"
    text: |
      All three arms get the same step of 1 rad per joint and the same PD part
      $K_v r = K_v(\dot e + \Lambda e)$. **PD** stops short (see *Why PD is not
      enough*). **PID** adds $K_i \int_0^t e\,dt'$: a torque that grows as long as an
      error is left. The **augmented NN** of paper 000 learns the friction and gravity
      torque instead. PID is not in paper 000: it is here as the textbook alternative.
  - title: "2. Watch joint 1 of the PID arm"
    text: |
      The error stays constant while the joint sticks: the integral grows slowly until
      the torque exceeds static friction $\alpha_0 + \alpha_1 = 36.1$ N m plus gravity.
      Then the joint slips, friction drops to the Coulomb level, the wound-up integral
      carries it past the target, and it sticks again on the other side. This
      stick-slip cycle is called **hunting**. Over 30 s the PID error is far smaller than
      PD's on average, but over the last 10 s joint 1 still misses by about 0.1 rad,
      against well under 1 mrad for the network.
  - title: "3. Try the integral gain"
    text: |
      Lower **Integral gain $K_i$** to 20: the joint sticks for longer between slips.
      Raise it to 100: it slips more often and overshoots further. No value removes the
      cycle, because an integrator can only react to an error that is already there,
      and static friction holds the joint until the integral has crossed the whole
      friction band.

      That is the textbook account. This simulated arm disagrees with parts of it: the
      two tasks below test two of its sentences.
    tasks:
      - id: no_hunting
        kind: goal
        prompt: |
          Keep the friction sliders and **$K_v = 20$** as they are, and choose **$K_i$** so
          that PID's joint 1 stays within **5 mrad** of the target from $t = 20$ s to
          25 s (at $K_i = 50$ it is stuck 143 mrad away then). Set $K_i$, press reset and
          let it run to 25 s.
        check: >
          max(abs(run.pid.e[0]), start=20 s, end=25 s) < 5 mrad
          and control.kv == 20 and control.alpha0_joint1 >= 35 and control.alpha1_joint1 >= 1
        at: 25
        solution: {ki: 10}
        hints:
          - "Raising $K_i$ makes the slips wilder. Which way is left?"
          - "Each slip overshoots because the integral wound up while the joint was stuck and keeps pushing after it breaks free. A slower integral lets the arm creep in from one side."
          - "Try $K_i = 10$, reset, and wait for $t = 25$ s."
      - id: ki_100
        kind: choice
        prompt: |
          At $K_i = 100$ joint 1 of the PID arm swings by about ±0.8 rad and never
          settles. What makes it swing?
        options:
          - id: stick_slip
            text: "Stick-slip: the faster integral breaks the joint loose sooner and throws it further past the target each time."
          - id: unstable
            text: "The PID loop itself: at this gain it is unstable even without friction, and friction only limits the swing."
          - id: saturation
            text: "The motor saturates: the wound-up integral asks for more torque than joint 1 can give."
        correct: [unstable]
        hints:
          - "Try it: $K_i = 100$, then Coulomb friction and Stribeck peak of joint 1 to 0, reset, and compare the swing."
          - 'Near $q_1 = 1$ rad gravity on joint 1 falls as the arm rises: it acts as a negative spring of about 69 N m/rad against the 100 N m/rad of $K_v \Lambda$.'
        unlock: {seconds: 60}
  - title: "4. Take the stick away"
    text: |
      Set **Stribeck peak joint 1** and **Coulomb friction joint 1** to 0. Joint 1 no
      longer stops and jumps: it swings smoothly about the target, and its error over
      the last 10 s drops to about 0.03 rad. Friction, not the integral alone, made
      the hunting.
    tasks:
      - id: one_friction_term
        kind: goal
        prompt: |
          Take away **only one** of the two friction terms of joint 1 (leave the other,
          $K_i = 50$ and $K_v = 20$ as they are) so that PID's joint 1 RMS error over
          20-30 s drops below **70 mrad** (it is 126 mrad with both). Which one is it? Set
          it, press reset and let it run to 30 s.
        check: >
          rms(run.pid.e[0], start=20 s, end=30 s) < 70 mrad
          and control.alpha1_joint1 >= 1 and control.ki == 50 and control.kv == 20
        at: 30
        solution: {alpha0_joint1: 0}
        hints:
          - "Try each one alone, each from a reset."
          - 'The Stribeck peak $\alpha_1 = 1.1$ N m is the small excess of static friction over the Coulomb level $\alpha_0 = 35$ N m. Which of the two sets the width of the band the joint sticks in?'
          - "Coulomb friction of joint 1 to 0, Stribeck peak left at 1.1, reset, run to 30 s."
experiment:
  system: two_link_arm
  reference: {kind: step, amplitude: [1.0, 1.0]}
  controllers:
    pd: {kind: pd}
    pid: {kind: pid}
    augmented_nn: {kind: nn, jump_nodes: 3}
  dt: 0.001
  duration: 30
  seed: 0
compare: [pd, pid, augmented_nn]
controls:
  - id: ki
    label: Integral gain Ki
    path: controller.Ki
    target: pid
    widget: slider
    min: 0
    max: 150
    step: 5
    unit: "N m/(rad s)"
  - id: kv
    label: PD gain Kv
    path: controller.Kv
    widget: slider
    min: 5
    max: 60
    step: 1
    unit: "N m s/rad"
  - id: alpha0_joint1
    label: Coulomb friction joint 1 (alpha0)
    path: friction.joint1.alpha0
    widget: slider
    min: 0
    max: 60
    step: 1
    unit: "N m"
  - id: alpha1_joint1
    label: Stribeck peak joint 1 (alpha1)
    path: friction.joint1.alpha1
    widget: slider
    min: 0
    max: 10
    step: 0.1
    unit: "N m"
plots:
  - {id: error, title: "Position error", signals: [e], unit: rad}
  - {id: torque, title: "Control torque", signals: [tau], unit: "N m"}
  - {id: friction, title: "Friction torque (true)", signals: ["f_friction[0]"], unit: "N m"}
