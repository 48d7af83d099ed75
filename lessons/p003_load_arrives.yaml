# For the instructor (the page never shows this comment). Measured on seed 0 (the lesson's;
# no per-student variants: the lesson's own load-mass control is the thing to vary).
#   Tip error [mm], mean over 0.5-1 s (before any load):  fls 1.13, smnn 1.11, ct 11.3;
#     with the 16-bit quantisation on: fls 1.13 (max 1.78), smnn 86.6, ct 7.5. No other
#     control moves smnn off at 0.5-1 s (clamp guard off: 1.11; load always on: 1.09).
#   CT, mean over 4-5 s (loaded, standing at +0.75 rad):  load at the clamp (0.15 m) 35.4,
#     at the tip (0.40 m) 35.7; for 3.5 / 6 kg: 28.8 / 40.5 at the clamp, 29.2 / 39.8 at
#     the tip. Largest during the loaded move at 5 s: 78 (clamp) vs 156 (tip).
#     In the dwell poses theta_2 + theta_3 = +-1.5 rad: the forearm is 4 deg from vertical.
title: "The load arrives: computed torque vs fuzzy vs sliding mode + NN"
summary: >
  A direct-drive arm has no gearbox to hide behind: every kilogram in the hand shows up
  in the motors. A 4.7 kg load is clamped on the forearm at standstill and taken off
  again. Computed torque runs on a fixed (and slightly wrong) model; the adaptive fuzzy
  system and the sliding-mode controller with a neural network learn online.
paper: "003"
steps:
  - title: "1. Three controllers, one schedule"
    text: |
      All three arms make the same point-to-point moves (every joint 1.5 rad, at most
      2 rad/s) starting at 1, 5, 9, 13, 17 and 21 s. The red box is the **4.7 kg load**:
      it is attached at 3 s, released at 11 s and attached again at 19 s, always while
      the arm stands still. The plot **tip error** is equation (11),
      $e = \|p_r - p\|$ in millimetres, with $p = \mathrm{FK}(\theta)$.
  - title: "2. Computed torque trusts its model"
    text: |
      Computed torque (6)-(7) is $T = \hat M(\theta)\ddot\theta^C + \hat h + \hat G + \hat F$
      with $\ddot\theta^C = K_p e + K_v \dot e + \ddot\theta_r$. Its model is 15 % light on
      links 2 and 3 and knows nothing about the load, so even at standstill gravity is not
      fully compensated. Watch its tip error jump when the load is attached and **stay
      high until it is released**; compare **motor torque** with **gravity torque of the load**.
    tasks:
      - id: ct_why_stays
        kind: choice
        prompt: "Why does computed torque's error stay high for as long as the load is on, while the two adaptive controllers bring theirs back down?"
        options:
          - id: fixed
            text: "Nothing in CT changes with the error: its model is fixed and it has no integral action, so the load's torque can only come from the PD part $\\hat M K_p e$, which needs an error for as long as the load is there."
          - id: gains
            text: "Its gains are the lowest of the three; with gains as high as the fuzzy controller's the error would die out after the attach."
          - id: friction
            text: "Its friction model $\\hat F$ works against the load at standstill."
          - id: notfast
            text: "It does learn the load, but with a much lower rate than the fuzzy system."
        correct: [fixed]
        hints:
          - "Look at CT's **joint errors** while the loaded arm stands still (3.5-5 s and 7-9 s): does anything in them decay? What in CT's law could make them decay?"
        unlock: {seconds: 60}
  - title: "3. The adaptive controllers absorb the load"
    text: |
      The fuzzy controller (18) adds $\hat w_k = \hat P_k^T\xi_k$ to a nominal
      $\bar M_{kk}\ddot\theta^c_k$ and adapts $\hat P_k$ every millisecond with
      $\Delta\hat P_k = \alpha(a_1 e_k + a_2\dot e_k)\xi_k$. The sliding-mode controller (55)
      lets a small network estimate the dynamics it does not know. Both show a short
      peak at each load change and then **bring the error back down**; the torque of
      joints 2 and 3 steps by the load's gravity torque (Fig. 7 of the paper).
      The sliding-mode arm does not always get all the way back: after some load changes
      a joint stops a fraction of a milliradian off, held by static friction, still about
      fifty times closer than computed torque. Its largest tip error depends on the
      network's random initial weights: 1.7 to 3 times below computed torque's over
      twelve seeds, not always the factor of two or more that seed 0 shows.
      Both adaptive laws read only the resolver positions: velocities (and, for the
      sliding-mode network, $\dot\sigma$) are backward differences of them.
    tasks:
      - id: noise_breaks_smnn
        kind: goal
        prompt: |
          Make the **sliding-mode arm**, and only it, lose its precision before the load
          ever arrives: its mean tip error over **0.5-1 s** must exceed **20 mm**, while
          the fuzzy arm's stays below 3 mm. Set the controls, press reset and let it run
          to 1 s.
        check: >
          mean(run.smnn.tip_error, start=0.5 s, end=1 s) > 20
          and max(run.fls.tip_error, start=0.5 s, end=1 s) < 3
        at: 1
        solution: {quantization: true}
        hints:
          - "Before 1 s there is no load and no move: what is left that the two adaptive laws treat differently? Which of them differentiates the measured positions twice?"
          - "A 16-bit resolver moves in steps of 96 µrad; a step seen in a second difference at 1 ms looks like 96 rad/s². Switch on the resolver quantisation, reset and watch the first second."
  - title: "4. Make it harder"
    text: |
      Move the load to the **tip** (`r_load` = 0.40 m): the joint-3 gravity torque grows by
      about 18 N m and the forearm inertia eightfold. Or set the load **always on** and
      watch which controller copes during the fast moves. Press **reset** to start again.
      Switch off **NN clamp guard**: it is our addition, not the paper's (an output held at
      its clamp is not pushed further out). Without it the network can wind up against
      its clamps: on five of eight seeds the sliding-mode arm then loses the path by tens
      of centimetres. This lesson's seed 0 is one of the three where it does not.
    tasks:
      - id: ct_tip_standstill
        kind: predict
        prompt: |
          Before you try it: with the load at the **tip** ($r_{load}$ = 0.40 m instead of
          0.15 m), what will computed torque's tip error be while the loaded arm stands
          still at $+0.75$ rad (mean over 4-5 s)? Enter it in **mm**.
        answer: "mean(run.ct.tip_error, start=4 s, end=5 s)"
        settings: {r_load: 0.4}
        duration: 5
        tolerance: {relative: 0.25}
        hints:
          - "With the load at the clamp, read CT's tip error over 4-5 s in your own run. What changes about the load's gravity torque when it slides along the forearm, in *this* pose?"
          - "In the standstill poses $\\theta_2 + \\theta_3 = \\pm 1.5$ rad: the forearm points almost straight up or down."
        unlock: {seconds: 60}
      - id: tip_moves_vs_standstill
        kind: choice
        prompt: |
          Put the load at the tip and compare computed torque's tip error during the loaded
          moves and at standstill with what it was at the clamp. What explains the
          difference between the two?
        options:
          - id: vertical
            text: "In the standstill poses the forearm points almost straight up or down, so sliding the load along it hardly changes its lever arm about joints 2 and 3. During a move the forearm swings through horizontal, where the lever arm, and the load's inertia about joint 3, are far larger."
          - id: model
            text: "CT's model knows where the load sits, so it compensates its gravity at standstill but not its inertia during the moves."
          - id: gain
            text: "CT's joint-3 gain ($K_p = 900$) is high enough to hold any load at standstill; only the moves are limited by it."
          - id: independent
            text: "A load's gravity torque never depends on where it sits on the forearm; only its inertia does."
        correct: [vertical]
        hints:
          - "Look at **gravity torque of the load** for joint 3 at standstill and in the middle of a move, with the load at the clamp and at the tip."
        unlock: {seconds: 60}
experiment:
  system: dd_arm
  controllers:
    fls: {kind: fls}
    smnn: {kind: smnn}
    ct: {kind: ct}
  dt: 0.001
  duration: 24
  seed: 0
compare: [fls, smnn, ct]
controls:
  - id: load_mode
    label: Load
    path: load.mode
    widget: select
    options:
      - {value: schedule, label: "on the schedule (3 s on, 11 s off, 19 s on)"}
      - {value: "on", label: "always on"}
      - {value: "off", label: "never"}
  - id: r_load
    label: Load position on the forearm
    path: plant.r_load
    widget: slider
    min: 0.0
    max: 0.4
    step: 0.01
    unit: m
    help: "0.15 m is the forearm clamp; 0.40 m is the tip (a stress case)"
  - id: load_mass
    label: Load mass
    path: plant.load_mass
    widget: slider
    min: 0
    max: 10
    step: 0.1
    unit: kg
  - id: quantization
    label: Resolver quantisation (16 bit)
    path: plant.quantization
    widget: toggle
    help: "SM-NN learns from sigma_dot, a second difference of the positions: resolver steps become large noise there"
  - id: clamp_guard
    label: NN clamp guard (not in the paper)
    path: controller.clamp_guard
    target: smnn
    widget: toggle
    help: "skip an NN update that would push an output held at its clamp further out; off = the paper's plain rule"
plots:
  - {id: tip, title: "Tip position error (11)", signals: [tip_error], unit: mm}
  - {id: load, title: "Load attached", signals: [load]}
  - {id: torque, title: "Motor torques", signals: [tau], unit: "N m"}
  - {id: load_torque, title: "Gravity torque of the load", signals: [tau_load], unit: "N m"}
  - {id: joint_error, title: "Joint errors theta_r - theta", signals: [e], unit: rad}
