# For the instructor (the page never shows this comment). Measured on the lesson's seed 0
# (the NN numbers also on seeds 1-2), tip mass m2 = 2.3 / 2.45 / 2.6 kg, PD run unless named:
#   defaults (Kv = 20)                 joint 1 at 10 s 0.9995 / 1.0035 / 1.0039 rad (stuck)
#   Kv = 40                            joint 1 0.275 (m2 2.3) ... 0.294 rad (m2 2.6); Kv = 60: 0.103
#   joint-1 friction off (a0 = a1 = 0) joint 1 0.704 / 0.748 / 0.792 rad = G1(q)/(Kv Lambda)
#   g = 0 only                         |e1| over 9-10 s 26 / 18 / 11 mrad (stuck in the dead band)
#   g = 0 and joint-1 friction off     |e1| over 9-10 s 0.001-0.004 mrad
#   augmented NN, defaults             joint 1 RMS 8-10 s 0.2-0.4 mrad (seeds 0-4, m2 2.3),
#                                      0.3-0.45 mrad (seed 0, m2 2.3-2.6)
# Above m2 = 2.8 kg a g = 0-only run can land on the target by chance (0.1 mrad at 2.85),
# so the variant stops at 2.6.
title: "Why PD is not enough: friction and gravity"
summary: >
  A PD controller on a two-link arm with Stribeck friction: see the arm stick, find out
  why the error cannot vanish, and see what an adaptive network adds.
paper: "000"
steps:
  - title: "1. The arm sticks"
    text: |
      Press **play**. The PD torque is $\tau = K_v r = K_v(\dot e + \Lambda e)$, so at the
      start joint 1 gets $K_v \Lambda \cdot 1\,\mathrm{rad} = 100$ N m. Gravity on joint 1
      is about 80 N m and the static friction is $\alpha_0 + \alpha_1 = 36.1$ N m.
      Since $100 < 80 + 36.1$, **joint 1 never moves**. Joint 2 moves and then stops
      short of the target.

      These numbers are for the paper's tip mass $m_2 = 2.3$ kg. Your arm carries its own
      $m_2$ (shown with the lesson): each extra kg adds about 21 N m of gravity on joint 1
      at $q = 0$.
  - title: "2. Raise the gain"
    text: |
      Slide **PD gain $K_v$** up to 40. The torque on joint 1 is now 200 N m, enough to
      break away. Does the error go to zero? A PD loop needs an error to make torque, so
      it keeps a steady-state error $e_{ss} \approx (G + F)/(K_v\Lambda)$.
    tasks:
      - id: why_not_zero
        kind: choice
        prompt: |
          Doubling $K_v$ from 20 to 40 brings joint 1 from about 1 rad to about 0.3 rad of
          error, but not to zero. Why can no PD gain remove the error?
        options:
          - id: needs_error
            text: 'At rest the PD torque is $K_v \Lambda e$: it is zero without an error, so an error must stay to hold gravity and friction.'
          - id: gain_too_small
            text: "The gain is still too small: at the top of the slider the error reaches zero."
          - id: friction_grows
            text: "Friction grows with the applied torque, so a larger gain meets a larger friction."
        correct: [needs_error]
        hints:
          - "Try $K_v = 60$, reset, and read joint 1's error at the end."
          - 'Once the arm stands still, $\dot e = 0$: what torque does $K_v(\dot e + \Lambda e)$ give then?'
        unlock: {seconds: 60}
  - title: "3. Take friction away"
    text: |
      Set **Coulomb friction joint 1** to 0 and **Stribeck peak** to 0. The remaining
      error is gravity's alone. Friction adds a dead band around the target on top.
    tasks:
      - id: gravity_only
        kind: predict
        prompt: |
          Before you move the sliders: with **Coulomb friction** and **Stribeck peak** of
          joint 1 at 0 and $K_v = 20$, at what error will PD's joint 1 come to rest?
          Give $e_1$ at $t = 10$ s, in rad.
        answer: "final(e[0])"
        unit: rad
        settings: {alpha0_joint1: 0, alpha1_joint1: 0}
        tolerance: {relative: 0.2}
        hints:
          - 'At rest the PD torque $K_v \Lambda e_1 = 100\,e_1$ N m must equal gravity on joint 1 alone.'
          - 'Gravity on joint 1 is $(m_1 + m_2) g a_1 \cos q_1 + m_2 g a_2 \cos(q_1 + q_2)$ with $m_1 = 3$ kg, $a_1 = 1.1$ m, $a_2 = 1$ m, $g = 9.8$ m/s² and $q_1 = 1 - e_1$; joint 2 still sticks about 0.5 rad short. Guess $e_1$, compute, repeat.'
        unlock: {seconds: 60}
      - id: pd_exact
        kind: goal
        prompt: |
          Make the PD arm put **joint 1 on the target**: within **3 mrad** over the last
          second before $t = 10$ s, **without changing $K_v$** (keep 20). Set the sliders,
          press reset and let it run to 10 s.
        check: "max(abs(e[0]), start=9 s, end=10 s) < 3 mrad and control.kv == 20"
        at: 10
        solution: {gravity: 0, alpha0_joint1: 0, alpha1_joint1: 0}
        hints:
          - "Removing joint 1's friction leaves the gravity error you just predicted. What else makes PD need an error?"
          - "Removing gravity alone, or friction alone, is not enough: either one leaves the joint short (with friction, anywhere inside its dead band)."
          - "Set gravity $g$ to 0 **and** Coulomb friction and Stribeck peak of joint 1 to 0, then reset."
  - title: "4. What a network does"
    text: |
      The ghost arm runs the **augmented NN** controller with the same $K_v$: it learns
      $f(x) = M(\ddot q_d + \Lambda \dot e) + V_m(\dot q_d + \Lambda e) + G + F$ online and
      adds it to the PD torque. Compare the error plots and the torque plot: the
      network supplies the holding torque, so the error can shrink.
    tasks:
      - id: network_holds
        kind: choice
        prompt: |
          With the same $K_v = 20$, the network arm ends joint 1 within a fraction of a mrad
          of the target, while the PD arm stays about 1 rad away. Where does the network
          arm's holding torque come from?
        options:
          - id: learnt_f
            text: 'From the network''s output $\hat f$: it learns online the torque gravity and friction need, so the PD term no longer needs an error to make it.'
          - id: higher_gain
            text: "The network raises the effective gain: it acts like a much larger $K_v$."
          - id: knows_model
            text: "The controller is given the arm's masses and friction parameters and computes the torque."
        correct: [learnt_f]
        hints:
          - "Compare the torque plot of the two arms at the end, and the errors that go with them."
          - "In step 2 even three times the gain left 0.1 rad. Here the gain is the same and the error is almost gone: which torque is not made from the error?"
        unlock: {seconds: 60}
experiment:
  system: two_link_arm
  reference: {kind: step, amplitude: [1.0, 1.0]}
  controllers:
    pd: {kind: pd}
    augmented_nn: {kind: nn, jump_nodes: 3}
  dt: 0.001
  duration: 10
  seed: 0
compare: [pd, augmented_nn]
variants:
  - {path: plant.m2, min: 2.3, max: 2.6, round: 2, show: true,
     label: "Tip mass m2 of your arm", unit: kg}
controls:
  - id: kv
    label: PD gain Kv
    path: controller.Kv
    widget: slider
    min: 5
    max: 60
    step: 1
    unit: "N m s/rad"
    help: "Kp = Kv * Lambda"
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
  - id: friction_model
    label: Friction model
    path: friction.model
    widget: select
    options:
      - {value: stribeck, label: "Stribeck (3.1)"}
      - {value: coulomb, label: "Coulomb"}
      - {value: coulomb_viscous, label: "Coulomb + viscous"}
      - {value: static_coulomb_viscous, label: "Static + Coulomb + viscous"}
      - {value: stribeck_viscous, label: "Stribeck + linear viscous"}
  - id: gravity
    label: Gravity g
    path: plant.g
    widget: number
    min: 0
    max: 20
    step: 0.1
    unit: "m/s^2"
plots:
  - {id: error, title: "Position error", signals: [e], unit: rad}
  - {id: torque, title: "Control torque", signals: [tau], unit: "N m"}
  - {id: friction, title: "Friction torque (true)", signals: [f_friction], unit: "N m"}
