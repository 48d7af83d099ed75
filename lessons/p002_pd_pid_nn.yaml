# Paper 002 (Gutierrez, Lewis & Lowe 1998), Sec. IV-B/C, Figs. 5-8: PD, PID and PD + NN
# on the ARRI flexible link tracking q_d = 0.05 sin(pi t), with and without the extra
# friction term. Plant, actuator and friction data are SPEC.md 3(a) assumptions [A].
# For the instructor (tasks): each student's hub has its own Coulomb friction F_c in
# [0.25, 0.35] N m (variant; SPEC [A] 0.3). Measured at F_c = 0.25 / 0.30 / 0.35, RMS error:
#   PD, 15-20 s                      30.8 / 31.4 / 32.4 mrad (the reference: 35.4)
#   PID Ki = 100 / 200 / 300         33.6-34.0 / 35.6-37.5 / 37.8-44.0 (44.0, 40.7, 37.8)
#   NN 10-15 s, Kv = 36 (defaults)    5.9 / 6.4 / 6.3
#   NN 10-15 s, Kv = 12 / 8 / 5       1.4-2.7 / 1.0-1.6 / 0.7-1.2 (PD then does not move the hub)
#   NN 10-15 s, Kv = 100              11.5-12.0; with F = 100 at Kv = 36: 1.6-1.9
# The network learns from r (35): a stiff PD loop keeps r small and slows the learning.
# After a minute all settings of Kv end within 0.5-1.7 mrad. With Kv = 5 the second mode
# rings up to twice as hard (q_f2 RMS 10-20 s: 0.035-0.059 against 0.025-0.028 mrad).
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

      Your link's hub has its own Coulomb friction $F_c$ (shown above); the numbers in
      the tasks are measured over $F_c$ = 0.25-0.35 N m.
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
    tasks:
      - id: pid_more_integral
        kind: predict
        prompt: |
          Raise the PID's integral gain from 100 to **Ki = 300**. Predict the PID's RMS
          tracking error over **15-20 s** (the reference's own RMS is 35.4 mrad).
        answer: "rms(run.pid.e[0], start=15 s, end=20 s)"
        unit: mrad
        settings: {ki: 300}
        duration: 20
        tolerance: {relative: 0.15}
        hints:
          - "On a sine, which way does $K_i\\int e\\,dt$ point when $e$ is largest? It is a quarter period late."
          - >
            Over 15-20 s PD (Ki = 0) leaves about 31-32 mrad and Ki = 100 about 34 mrad;
            each further 100 of Ki adds more than the one before.
        unlock: {seconds: 60}
  - title: "4. The network learns the link"
    text: |
      The network output $\hat h = \hat W^T\sigma(\hat V^T x)$ with
      $x = [e, \dot e, q_d, \dot q_d, \ddot q_d]$ starts at zero and is tuned online by
      $\dot{\hat W} = F(\hat\sigma - \hat\sigma'\hat V^T x)r^T - \kappa\|r\|F\hat W$
      (35). Within about 20 s its error falls to a few percent of the reference, far
      below PD's (Figs. 7, 8). Watch **network output** grow and the weight norms settle.
    tasks:
      - id: soft_pd_fast_learning
        kind: goal
        prompt: |
          With the paper's gains the network's RMS error over 10-15 s is about 6 mrad.
          Bring it **below 3 mrad** *without* raising the learning rate (**F** at most
          20). Set your change, press **reset** and let it run to t = 15 s.
        check: >
          rms(run.nn.e[0], start=10 s, end=15 s) < 3 mrad
          and control.learning_rate_f <= 20
        at: 15
        solution: {kv: 8}
        hints:
          - >
            The tuning law (35) is driven by $r$, not by $K_v r$. What does a stiff PD
            loop do to $r$ while the network has not learnt anything yet?
          - >
            Lower **Kv** (it acts on all runs) to about 8, reset and wait for t = 15 s.
            The PD ghost then cannot even break the hub loose; the network does the work.
      - id: why_soft_pd
        kind: choice
        prompt: "Why does the network learn *faster* when the PD gain $K_v$ is *smaller*?"
        options:
          - id: starved
            text: >
              The weights learn from $r$. A stiff PD loop makes $r$ small before the
              network has learnt anything, so the weights grow slowly; with a soft PD
              loop $r$ stays large long enough for them to grow fast.
          - id: modes
            text: >
              A smaller $K_v$ shakes the beam less, so the network learns from a cleaner
              signal.
          - id: friction
            text: >
              With a small $K_v$ the PD part no longer fights the friction, so the network
              has less to learn.
          - id: rates
            text: "$K_v$ scales the learning rates F and G inside the tuning law (35)."
        correct: [starved]
        hints:
          - "Look at (35): which signals appear in $\\dot{\\hat W}$? Is $K_v$ one of them?"
          - "Compare the **modes** plot at Kv = 8 and Kv = 36: does the soft loop shake the beam less?"
        unlock: {seconds: 60}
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
variants:
  - {path: friction.F_c, min: 0.25, max: 0.35, round: 2, show: true,
     label: "Hub Coulomb friction F_c of your link", unit: N m}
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
