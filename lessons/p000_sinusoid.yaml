# Paper 000's controllers on a sinusoidal reference q_d = (sin t, cos t) [A: the paper
# has only the step; the sinusoid is the standard Lewis-book test,
# docs/models/p000_two_link_arm.md (c)]. The arm starts on the trajectory, so every error
# comes from friction, gravity and the unknown dynamics.
# For the instructor: measured on the lesson's seed 0 (no variants), omega = 1 rad/s.
#   whole-run RMS joint 1 / joint 2: PD 657 / 347, standard 123 / 127, augmented 94 / 77 mrad
#   augmented joint 1 RMS 10-20 s by jump nodes 0 / 1 / 2 / 3 / 4: 57 / 40 / 38 / 39 / 39 mrad
#   joint 2 RMS 15-20 s: standard 87; augmented with 0 nodes 85, with 3 nodes 55 mrad
#   augmented joint 2 sticks ~0.4 s after each reversal (t = k pi), then its error
#   peaks at 130-155 mrad; between reversals it stays below 65 mrad.
title: "Tracking a sinusoid through the friction jump"
order: 50
summary: >
  q_d = (sin t, cos t): the joints reverse direction every few seconds and each reversal
  crosses the friction discontinuity at zero velocity.
paper: "000"
steps:
  - title: Reversals are where friction bites
    text: |
      Each time $\dot q_i$ changes sign, the friction torque jumps by about
      $2 \alpha_0 \approx 70$ N m (plot **true friction**). A smooth network must round
      this jump off; the jump nodes $\varphi_k(\dot q)$ can represent it, since
      $\varphi_0$ is itself a step at $\dot q = 0$. The run starts by itself and pauses
      at 20 s.
    expect:
      - says: "the friction torque jumps by about 70 N m at the reversals (72 and 78 N m peak to peak)"
        check: >
          max(f_friction[0], start=10 s) - min(f_friction[0], start=10 s) > 65 Nm
          and max(f_friction[1], start=10 s) - min(f_friction[1], start=10 s) > 70 Nm
        run: augmented_nn
      - says: "the task quotes about 39 mrad on joint 1 over 10-20 s with 3 nodes (1 and 0 nodes: its self-test)"
        check: "rms(e[0], start=10 s, end=20 s) > 35 mrad and rms(e[0], start=10 s, end=20 s) < 43 mrad"
        run: augmented_nn
    tasks:
      - id: one_node
        kind: goal
        prompt: |
          Of the jump nodes $\varphi_k$, $k = 0, 1, 2, \dots$, only one is discontinuous at
          $\dot q = 0$. Find the **smallest number of jump nodes per joint** that still
          holds joint 1 of the augmented NN within **45 mrad RMS over 10-20 s** (with 3
          nodes it is about 39 mrad). Keep $\omega = 1$ rad/s, set the slider, press reset
          and let it run to 20 s.
        check: >
          rms(run.augmented_nn.e[0], start=10 s, end=20 s) < 45 mrad
          and control.jump_nodes <= 1
          and control.omega >= 0.95 rad/s and control.omega <= 1.05 rad/s
        at: 20
        solution: {jump_nodes: 1}
        hints:
          - '$\varphi_k(z) = (1 - e^{-z})^k$ for $z \ge 0$ and 0 below. Which $k$ jumps at $z = 0$, and which start from 0 smoothly?'
          - '0 nodes is too few. Try 1: the unit step $\varphi_0$ alone.'
  - title: Compare the errors
    settings: {jump_nodes: 3, omega: 1.0}
    text: |
      The whole-run RMS error orders PD > standard NN > augmented NN on both joints (the
      numbers table). Look at joint 2 of the augmented NN after each of its reversals
      ($t = \pi, 2\pi, \dots$, where $\dot q_{d,2} = -\sin t$ changes sign): the joint
      sticks for about half a second while its error grows, breaks away, and the error
      spikes to 130-150 mrad; between reversals it stays below about 65 mrad.
    expect:
      - says: "whole-run RMS: PD > standard NN > augmented NN on both joints"
        check: >
          rms(run.pd.e[0]) > rms(run.standard_nn.e[0]) and rms(run.standard_nn.e[0]) > rms(run.augmented_nn.e[0])
          and rms(run.pd.e[1]) > rms(run.standard_nn.e[1]) and rms(run.standard_nn.e[1]) > rms(run.augmented_nn.e[1])
      - says: "joint 2 sticks after a reversal, then its error spikes above 100 mrad after each reversal"
        check: >
          max(abs(qdot[1]), start=12.7 s, end=13 s) < 0.001 rad/s
          and max(abs(e[1]), start=12.57 s, end=13.5 s) > 100 mrad
          and max(abs(e[1]), start=15.71 s, end=16.6 s) > 100 mrad
          and max(abs(e[1]), start=18.85 s, end=19.7 s) > 100 mrad
        run: augmented_nn
      - says: "between reversals joint 2 stays below about 65-80 mrad"
        check: "max(abs(e[1]), start=13.6 s, end=15.7 s) < 80 mrad and max(abs(e[1]), start=16.8 s, end=18.8 s) < 80 mrad"
        run: augmented_nn
      - says: "the task: with 0 jump nodes joint 2 over 15-20 s falls back to the standard NN's (within 10 %)"
        check: >
          abs(rms(run.augmented_nn.e[1], start=15 s, end=20 s) - rms(run.standard_nn.e[1], start=15 s, end=20 s))
          < 0.1 * rms(run.standard_nn.e[1], start=15 s, end=20 s)
        with: {jump_nodes: 0}
      - says: "with 3 jump nodes joint 2 over 15-20 s is well below the standard NN's"
        check: "rms(run.augmented_nn.e[1], start=15 s, end=20 s) < 0.75 * rms(run.standard_nn.e[1], start=15 s, end=20 s)"
    tasks:
      - id: bias_is_not_enough
        kind: choice
        prompt: |
          On the **step**, the augmented NN did as well with 0 jump nodes as with 3: the
          bias row of $W_2$ held the end of the step. Slide **jump nodes** to 0 here (the
          bias row stays), reset and compare joint 2 with the standard NN over the last
          5 s. What happens, and why?
        options:
          - id: lead_gone
            text: 'The augmented NN falls back to about the standard NN on joint 2: a bias is one constant per joint, but the friction flips sign at every reversal, and only a node that switches with $\dot q$ can follow it.'
          - id: same_as_step
            text: "Nothing changes: the fast bias row does the work here too, as on the step."
          - id: unstable
            text: "The augmented NN becomes unstable: without jump nodes its fast rate E is too high."
          - id: better
            text: "It gets better: with fewer nodes the network learns faster."
        correct: [lead_gone]
        hints:
          - "Compare the ghosts' joint 2 errors after 15 s with 0 and with 3 jump nodes, each from a reset."
          - 'On the step, $\dot q$ ends at 0 from one side and stays; here it changes sign every $\pi$ s.'
        unlock: {seconds: 60}
experiment:
  system: two_link_arm
  reference: {kind: sinusoid, amplitude: [1.0, 1.0], omega: [1.0, 1.0], phase: [0.0, 1.5707963267948966]}
  controllers:
    pd: {kind: pd}
    standard_nn: {kind: nn, jump_nodes: 0, fast_bias: false}
    augmented_nn: {kind: nn, jump_nodes: 3}
  dt: 0.001
  duration: 20
  seed: 0
compare: [pd, standard_nn, augmented_nn]
controls:
  - id: omega
    label: Reference frequency
    path: reference.omega
    widget: slider
    min: 0.2
    max: 3.0
    step: 0.1
    unit: rad/s
  - id: jump_nodes
    label: Jump nodes per joint (augmented NN)
    path: controller.jump_nodes
    target: augmented_nn
    widget: slider
    min: 0
    max: 4
    step: 1
plots:
  - {id: error, title: "Position errors", signals: [e], unit: rad}
  - {id: friction, title: "True friction vs network's jump part", signals: [f_friction, f_hat_jump], unit: "N m"}
numbers:
  - {label: "RMS e1, whole run", signal: "e[0]", reduce: rms, unit: mrad}
  - {label: "RMS e2, whole run", signal: "e[1]", reduce: rms, unit: mrad}
  - {label: "RMS e1, last 10 s", signal: "e[0]", reduce: rms, last: 10, unit: mrad}
  - {label: "RMS e2, last 5 s", signal: "e[1]", reduce: rms, last: 5, unit: mrad}
