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
  - title: "4. Make it harder"
    text: |
      Move the load to the **tip** (`r_load` = 0.40 m): the joint-3 gravity torque grows by
      about 18 N m and the forearm inertia eightfold. Or set the load **always on** and
      watch which controller copes during the fast moves. Press **reset** to start again.
      Switch off **NN clamp guard**: it is our addition, not the paper's (an output held at
      its clamp is not pushed further out). Without it the network can wind up against
      its clamps: on five of eight seeds the sliding-mode arm then loses the path by tens
      of centimetres. This lesson's seed 0 is one of the three where it does not.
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
