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
  - title: "2. Raise the gain"
    text: |
      Slide **PD gain $K_v$** up to 40. The torque on joint 1 is now 200 N m, enough to
      break away. Does the error go to zero? A PD loop needs an error to make torque, so
      it keeps a steady-state error $e_{ss} \approx (G + F)/(K_v\Lambda)$.
  - title: "3. Take friction away"
    text: |
      Set **Coulomb friction joint 1** to 0 and **Stribeck peak** to 0. The remaining
      error is gravity's alone. Friction adds a dead band around the target on top.
  - title: "4. What a network does"
    text: |
      The ghost arm runs the **augmented NN** controller with the same $K_v$: it learns
      $f(x) = M(\ddot q_d + \Lambda \dot e) + V_m(\dot q_d + \Lambda e) + G + F$ online and
      adds it to the PD torque. Compare the error plots and the torque plot: the
      network supplies the holding torque, so the error can shrink.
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
