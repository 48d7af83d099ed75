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
  - title: "4. Take the stick away"
    text: |
      Set **Stribeck peak joint 1** and **Coulomb friction joint 1** to 0. Joint 1 no
      longer stops and jumps: it swings smoothly about the target, and its error over
      the last 10 s drops to about 0.03 rad. Friction, not the integral alone, made
      the hunting.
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
