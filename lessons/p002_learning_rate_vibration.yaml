# Paper 002 (Gutierrez, Lewis & Lowe 1998), Sec. III-C and IV-B.3: "using a bigger value
# for the learning rates F and G improved the tracking performance (faster learning and
# less tracking error), but produced a worse transient response (more oscillatory) and
# more excitation of the flexible modes"; on the hardware F = 2 was used for that reason.
title: "Learning rate against vibration"
summary: >
  The network's learning rates F and G set how fast it learns the link, and how hard it
  shakes the beam while doing so. Raise them and watch both.
paper: "002"
steps:
  - title: "1. Two networks, two learning rates"
    text: |
      The solid link runs the NN with learning rates you set (start: the paper's
      simulation values $F = G = 20$), the ghost the paper's **hardware** set $F = 2$,
      $G = 20$ (no robust term). Both track $q_d = 0.05\sin(\pi t)$.
  - title: "2. Slow and gentle"
    text: |
      With $F = 2$ the ghost learns slowly: after a minute its error is still 15-20 % of
      the reference. The paper chose it because "a bigger value produced a very
      oscillatory response" on the real beam.
  - title: "3. Raise F and G"
    text: |
      Set **F** and **G** to 100 and press **reset**. The error falls within a few
      seconds, but watch **flexible modes**: the second mode $q_{f2}$ rings several
      times harder than with $F = G = 20$, and the control signal gets spiky. At a few
      hundred the error is tiny but the beam is shaken at every learning burst.
  - title: "4. Change the plant under it"
    text: |
      Toggle **extra friction** while the networks run. Both re-learn without retuning;
      the fast learner recovers sooner, and shakes the beam more doing it.
experiment:
  system: flexible_link
  reference: {kind: sinusoid, amplitude: 0.05, omega: 3.141592653589793}
  controllers:
    nn_tuned: {kind: nn, gains: simulation}
    nn_hardware: {kind: nn, gains: hardware}
  dt: 0.001
  duration: 60
  seed: 0
compare: [nn_tuned, nn_hardware]
controls:
  - id: learning_rate_f
    label: Learning rate F (of W)
    path: controller.F
    target: nn_tuned
    widget: slider
    min: 0
    max: 500
    step: 1
  - id: learning_rate_g
    label: Learning rate G (of V)
    path: controller.G
    target: nn_tuned
    widget: slider
    min: 0
    max: 500
    step: 1
  - id: extra_friction
    label: Extra friction term
    path: friction.extra
    widget: toggle
  - id: exaggeration
    label: Drawn bending (times)
    path: view.exaggeration
    widget: slider
    min: 0
    max: 50
    step: 1
plots:
  - {id: error, title: "Tracking error", signals: [e], unit: rad}
  - {id: modes, title: "Flexible modes q_f1, q_f2", signals: [q_f], unit: rad}
  - {id: mode2, title: "Second mode q_f2", signals: ["q_f[1]"], unit: rad}
  - {id: control, title: "Controller output u", signals: [tau], unit: cmd}
  - {id: weights, title: "Weight norms", signals: [norm_W, norm_V]}
