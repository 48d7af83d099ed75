# Paper 002 (Gutierrez, Lewis & Lowe 1998), Sec. IV-B/C, Figs. 5-8: PD, PID and PD + NN
# on the ARRI flexible link tracking q_d = 0.05 sin(pi t), with and without the extra
# friction term. Plant, actuator and friction data are SPEC.md 3(a) assumptions [A].
title: "PD, PID and the NN on a flexible link"
summary: >
  A 1.2 m aluminium beam on a motor hub must follow a 0.05 rad sine at 0.5 Hz. Three
  controllers with the same PD gains and the same fast loop for the bending modes race
  side by side: plain PD, PID, and PD plus a neural network that learns online.
paper: "002"
steps:
  - title: "1. Three copies of one flexible link"
    text: |
      The solid link runs **PD + NN**, the ghosts **PD** and **PID**. All three use
      $u = K_v r + u_F$ with $r = \dot e + \Lambda e$, $K_v = 36$, $\Lambda = 200/36$,
      and the fast loop of (17), $u_F = 8 q_{f1} - 10 q_{f2}$, on the measured bending
      modes. The hub torque is $K_a u$ and the velocities come from backward differences
      of positions sampled every 5 ms, as on the test bed. The beam's bending is drawn
      ten times larger than it is.
  - title: "2. PD: an error as big as the reference"
    text: |
      Watch the **tracking error** plot. The PD error is about as large as the
      reference itself (Fig. 5): at 0.5 Hz the hub inertia, the friction and the beam
      need torque that a PD loop only makes from an error.
  - title: "3. PID is worse on a moving target"
    text: |
      The integral $K_i\int e\,dt$ with $K_i = 100$ removes constant errors, but on a
      sine it adds a lagging torque: the PID error is a little *larger* than the PD's
      (Fig. 6).
  - title: "4. The network learns the link"
    text: |
      The network output $\hat h = \hat W^T\sigma(\hat V^T x)$ with
      $x = [e, \dot e, q_d, \dot q_d, \ddot q_d]$ starts at zero and is tuned online by
      $\dot{\hat W} = F(\hat\sigma - \hat\sigma'\hat V^T x)r^T - \kappa\|r\|F\hat W$
      (35). Within about 20 s its error falls to a few percent of the reference, far
      below PD's (Figs. 7, 8). Watch **network output** grow and the weight norms settle.
  - title: "5. Add the extra friction"
    text: |
      Switch **extra friction** on. PD and PID now barely move the hub: the extra
      Coulomb torque nearly equals what their error can command. The network re-learns
      without any retuning and takes the error back down.
experiment:
  system: flexible_link
  reference: {kind: sinusoid, amplitude: 0.05, omega: 3.141592653589793}
  controllers:
    nn: {kind: nn, gains: simulation}
    pd: {kind: pd}
    pid: {kind: pid}
  dt: 0.001
  duration: 60
  seed: 0
compare: [nn, pd, pid]
controls:
  - id: extra_friction
    label: Extra friction term
    path: friction.extra
    widget: toggle
    help: "F_e tanh(qdot/0.001) + 0.5 F_e qdot with F_e = 0.3 N m"
  - id: kv
    label: PD gain Kv (all runs)
    path: controller.Kv
    widget: slider
    min: 5
    max: 100
    step: 1
    help: "the paper uses 36; a higher gain shrinks the PD error but never removes it"
  - id: ki
    label: PID integral gain Ki
    path: controller.Ki
    target: pid
    widget: slider
    min: 0
    max: 400
    step: 10
  - id: learning_rate_f
    label: NN learning rate F
    path: controller.F
    target: nn
    widget: number
    min: 0
    max: 500
    step: 1
    help: "20 in the paper's simulation, 2 on the hardware"
  - id: exaggeration
    label: Drawn bending (times)
    path: view.exaggeration
    widget: slider
    min: 0
    max: 50
    step: 1
plots:
  - {id: error, title: "Tracking error e = q_d - q_r", signals: [e], unit: rad}
  - {id: angle, title: "Hub angle and reference", signals: [q, q_d], unit: rad}
  - {id: modes, title: "Measured flexible modes q_f1, q_f2", signals: [q_f], unit: rad}
  - {id: control, title: "Controller output u and network output", signals: [tau, h_hat], unit: cmd}
  - {id: weights, title: "Weight norms", signals: [norm_W, norm_V], runs: [nn]}
