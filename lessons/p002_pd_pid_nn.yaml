# Paper 002 (Gutierrez, Lewis & Lowe 1998), Sec. IV-B/C, Figs. 5-8: PD, PID and PD + NN
# on the ARRI flexible link tracking q_d = 0.05 sin(pi t), with and without the extra
# friction term. Plant, actuator and friction data are assumptions [A]:
# docs/models/p002_flexible_link.md (d).
# For the instructor (tasks): each student's hub has its own Coulomb friction F_c in
# [0.25, 0.35] N m (variant; the model's [A] 0.3). Measured at F_c = 0.25 / 0.30 / 0.35, RMS error:
#   PD, 15-20 s                      30.8 / 31.4 / 32.4 mrad (the reference: 35.4)
#   PID Ki = 100 / 200 / 300         33.6-34.0 / 35.6-37.5 / 37.8-44.0 (44.0, 40.7, 37.8)
#   NN 10-15 s, Kv = 36 (defaults)    5.9 / 6.4 / 6.3
#   NN 10-15 s, Kv = 12 / 8 / 5       1.4-2.7 / 1.0-1.6 / 0.7-1.2 (PD then does not move the hub)
#   NN 10-15 s, Kv = 100              11.5-12.0; with F = 100 at Kv = 36: 1.6-1.9
# The network learns from r (35): a stiff PD loop keeps r small and slows the learning.
# After a minute all settings of Kv end within 0.5-1.7 mrad. With Kv = 5 the second mode
# rings up to twice as hard (q_f2 RMS 10-20 s: 0.035-0.059 against 0.025-0.028 mrad).
# At Kv = 8 the NN hub swings to 150-162 mrad in the first 5 s (Kv = 12: 135-143), the PD
# hub moves at most 0.26-0.31 mrad. No Ki beats PD on the sine (Ki = 20 / 50: 31.9 / 32.5
# against 31.4 mrad), and none comes near the NN after 5 s (NN 5-10 s: 10.6-11.6).
# NN RMS e per 2 s at F_c = 0.30: 29.8 32.7 20.1 10.5 7.6 7.1 6.5 4.5 3.6 3.0 2.4 2.0 1.6
# 1.7 1.8 1.7 5.3 (32-34 s) 2.9 2.7 1.0 ... 0.7; the flare-up near 32 s is 3.5 / 2.2 mrad
# on variants 2 / 3. ||W|| 12.5 at 20-25 s, 13.05 at 55-60 s.
# Extra friction on at 30 s: the PD and PID hubs stop where they are (mean offset up to
# 12 mrad, creeping back) and swing by 0.7-2.5 mrad peak to peak per 2 s from 36 s on
# (F_c = 0.25-0.35); the NN's RMS e 30-32 s 6.1-6.7, 38-40 s 1.9-2.3, 55-60 s 1.0-1.2.
title: "PD, PID and the NN on a flexible link"
order: 10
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
      enlarged (the **Drawn bending** slider says how many times). The run starts by itself and pauses at 60 s.

      Your link's hub has its own Coulomb friction $F_c$ (shown above); the numbers in
      the tasks are measured over $F_c$ = 0.25-0.35 N m.
    expect:
      - says: "the paper's gains: Kv = 36, Ki = 100, F = 20; the bending drawn enlarged"
        check: >
          control.kv == 36 and control.ki == 100 and control.learning_rate_f == 20
          and control.exaggeration > 1
        until: 0.1
      - says: "the reference is 0.05 sin(pi t)"
        check: >
          max(run.nn.q_d[0]) > 49.9 mrad and max(run.nn.q_d[0]) < 50.1 mrad
          and min(run.nn.q_d[0]) < -49.9 mrad and abs(at(run.nn.q_d[0], 0.5 s) - 50 mrad) < 0.1 mrad
        until: 2
  - title: "2. PD: an error as big as the reference"
    text: |
      Watch the **tracking error** plot. The PD error is about as large as the
      reference itself (Fig. 5): at 0.5 Hz the hub inertia, the friction and the beam
      need torque that a PD loop only makes from an error. The **numbers** table gives
      the RMS over the last 5 s; the reference's own RMS is 35.4 mrad.
    expect:
      - says: "PD's RMS error is 0.6-1.2 times the reference's (measured 0.87-0.89)"
        check: >
          rms(run.pd.e[0], start=10 s) > 0.6 * rms(run.pd.q_d[0], start=10 s)
          and rms(run.pd.e[0], start=10 s) < 1.2 * rms(run.pd.q_d[0], start=10 s)
  - title: "3. PID is worse on a moving target"
    text: |
      The integral $K_i\int e\,dt$ with $K_i = 100$ removes constant errors, but on a
      sine it adds a lagging torque: the PID error is a little *larger* than the PD's
      (Fig. 6). A smaller $K_i$ brings it closer to PD's but never below it.
    expect:
      - says: "PID's RMS error over 10-60 s is 3-20 % above PD's (measured 7 %)"
        check: >
          rms(run.pid.e[0], start=10 s) > 1.03 * rms(run.pd.e[0], start=10 s)
          and rms(run.pid.e[0], start=10 s) < 1.2 * rms(run.pd.e[0], start=10 s)
      - says: "with Ki = 50 the PID is still above PD's"
        check: "rms(run.pid.e[0], start=10 s) > 1.01 * rms(run.pd.e[0], start=10 s)"
        with: {ki: 50}
        until: 20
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
      No choice of $K_i$ brings the PID anywhere near it after the first 5 s.

      The descent is not smooth: the error can flare up for a few seconds while the
      weights rearrange (for $F_c$ = 0.3 N m to about 5 mrad near
      $t = 32$ s) before it falls on to about 1 mrad by the end of the run.

      If you lower $K_v$ for the task below, watch the first seconds too: the soft loop
      lets the untrained network swing the hub to about three times the reference before
      it has learnt.
    expect:
      - says: "over 20-25 s the NN's RMS error is below a tenth of the reference's and of PD's"
        check: >
          rms(run.nn.e[0], start=20 s, end=25 s) < 0.1 * rms(run.nn.q_d[0], start=20 s, end=25 s)
          and rms(run.nn.e[0], start=20 s, end=25 s) < 0.1 * rms(run.pd.e[0], start=20 s, end=25 s)
      - says: "the network output grows and the weight norm settles (within 10 % over 25-60 s)"
        check: >
          rms(run.nn.h_hat[0], start=20 s, end=30 s) > 1.2 * rms(run.nn.h_hat[0], end=5 s)
          and mean(run.nn.norm_W[0], start=25 s, end=30 s) > 2 * mean(run.nn.norm_W[0], end=5 s)
          and mean(run.nn.norm_W[0], start=55 s) < 1.1 * mean(run.nn.norm_W[0], start=25 s, end=30 s)
          and mean(run.nn.norm_W[0], start=55 s) > 0.9 * mean(run.nn.norm_W[0], start=25 s, end=30 s)
      - says: "no Ki helps the PID: even Ki = 0 leaves it above twice the NN's error over 5-10 s"
        check: "rms(run.nn.e[0], start=5 s, end=10 s) < 0.5 * rms(run.pid.e[0], start=5 s, end=10 s)"
        with: {ki: 0}
        until: 10
      - says: "for F_c = 0.3: a flare-up near 32 s to about 5 mrad, then about 1 mrad at the end"
        check: >
          rms(run.nn.e[0], start=32 s, end=34 s) > 2 * rms(run.nn.e[0], start=26 s, end=30 s)
          and rms(run.nn.e[0], start=32 s, end=34 s) > 4 mrad
          and rms(run.nn.e[0], start=55 s) < 1.2 mrad
        "on": lesson_values
      - says: "the error at the end is below 5 % of the reference (every variant)"
        check: "rms(run.nn.e[0], start=50 s) < 0.05 * rms(run.nn.q_d[0], start=50 s)"
      - says: "at Kv = 8 the NN swings the hub past twice the reference in the first 5 s; PD barely moves it"
        check: >
          max(abs(run.nn.q[0]), end=5 s) > 100 mrad and max(abs(run.pd.q[0])) < 1 mrad
          and rms(run.nn.e[0], start=10 s, end=15 s) < 3 mrad
        with: {kv: 8}
        until: 15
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
            The PD ghost then barely moves the hub (a fraction of a mrad); the network
            does the work.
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
      With the paper's gains ($K_v = 36$, reset after any change) and the network
      learnt, switch **extra friction** on at about $t = 30$ s. PD and PID now barely
      move the hub (watch **hub angle**): however large the error, the most the PD law
      commands on this sine, about 0.57 N m, is not more than the $F_c$ + 0.3 N m of
      Coulomb friction now on the hub. The hub stops wherever it was when the friction
      came on, then creeps, swinging by 1-3 mrad where the reference swings by 100
      (the PID's integral adds a little). The network re-learns
      without any retuning: its error jumps to about 6 mrad and within 10 s is back
      near 2 mrad, about 1 mrad by 60 s.
    settings: {kv: 36, ki: 100, learning_rate_f: 20, extra_friction: false}
    expect:
      - says: "after the switch at 30 s the PD and PID hubs swing by less than 5 mrad peak to peak (40-44 s, 56-60 s)"
        check: >
          max(run.pd.q[0], start=40 s, end=44 s) - min(run.pd.q[0], start=40 s, end=44 s) < 5 mrad
          and max(run.pd.q[0], start=56 s) - min(run.pd.q[0], start=56 s) < 5 mrad
          and max(run.pid.q[0], start=40 s, end=44 s) - min(run.pid.q[0], start=40 s, end=44 s) < 5 mrad
          and max(run.pid.q[0], start=56 s) - min(run.pid.q[0], start=56 s) < 5 mrad
        changes: [{at: 30, set: {extra_friction: true}}]
      - says: "the NN's error jumps after the switch, is back below 3 mrad within 10 s and below 1.5 mrad by the end"
        check: >
          rms(run.nn.e[0], start=30 s, end=32 s) > 4 mrad
          and rms(run.nn.e[0], start=38 s, end=40 s) < 3 mrad
          and rms(run.nn.e[0], start=55 s) < 1.5 mrad
        changes: [{at: 30, set: {extra_friction: true}}]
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
numbers:
  - {label: "RMS e, last 5 s", signal: "e[0]", reduce: rms, last: 5, unit: mrad}
  - {label: "RMS e, whole run", signal: "e[0]", reduce: rms, unit: mrad}
  - {label: "RMS hub angle q, last 5 s", signal: "q[0]", reduce: rms, last: 5, unit: mrad}
  - {label: "RMS q_f2, last 5 s", signal: "q_f[1]", reduce: rms, last: 5, unit: urad}
