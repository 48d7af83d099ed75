title: "Inside the fuzzy system: rules that learn the load"
summary: >
  The CT-like adaptive fuzzy controller of joint 2 has 15 rules. Watch which rules fire
  as the arm moves, and how their learned consequents (singleton outputs) shift when a
  4.7 kg load is attached: the rule base learns gravity, friction and the load on its own.
paper: "003"
steps:
  - title: "1. The rule base"
    text: |
      Each joint $k$ sees $x_k = [\theta_k, \dot\theta_k, \ddot\theta_{r,k}]$. Every input has
      three bell membership functions $\mu(x) = 1/(1 + |(x - \bar x)/\sigma|^{2b})$,
      negative / zero / positive, the outer two open-sided. Table 1 has three rule sets:
      position + acceleration (R1-R3), position + velocity (R4-R6), and all inputs
      (R7-R15). The plot **rule activations** shows $\xi_2^l$ (they always sum to 1).
  - title: "2. What the rules learn"
    text: |
      The fuzzy output is $\hat w_2 = \hat P_2^T\xi_2$. After each sample the active rules
      move their consequents: $\Delta\hat P_2 = \alpha(a_1 e_2 + a_2\dot e_2)\xi_2$. At
      standstill at $-0.75$ rad R2, R5, R8 and R10 share the firing; at $+0.75$ rad R7 takes
      over from R8. Watch **learned consequents**: R7 and R8 come apart (gravity differs
      at the two ends of the move), and R2, R5, R7, R10 step at 3 s, when the load is
      attached, and back at 11 s.
  - title: "3. Most of the torque is fuzzy"
    text: |
      Compare $\hat w_2$ with the nominal $\bar M_{22}\ddot\theta^c_2$ in **fuzzy vs nominal
      torque**: almost all of the joint-2 torque comes from the fuzzy system (Fig. 8).
      The grey ghost runs the same controller with **adaptation off** (consequents frozen
      near zero): it is only a stiff PD with a constant inertia.
  - title: "4. Change the adaptation rate"
    text: |
      Lower **alpha** to 0.1: the load is learned ten times slower and the error after each
      load change lasts longer. Raise it to 5: faster, until the loop starts to ring.
      Move the load to the tip with **load position** and watch the consequents of the
      rules that fire there grow.
experiment:
  system: dd_arm
  controllers:
    fls: {kind: fls}
    fls_frozen: {kind: fls, adapt: false}
  dt: 0.001
  duration: 24
  seed: 0
compare: [fls, fls_frozen]
controls:
  - id: alpha
    label: Adaptation rate alpha (all joints)
    path: controller.alpha
    target: fls
    widget: slider
    min: 0
    max: 5
    step: 0.05
    help: "the paper uses 1 (an increment per 1 ms sample)"
  - id: adapt
    label: Adaptation on
    path: controller.adapt
    target: fls
    widget: toggle
  - id: r_load
    label: Load position on the forearm
    path: plant.r_load
    widget: slider
    min: 0.0
    max: 0.4
    step: 0.01
    unit: m
  - id: load_mode
    label: Load
    path: load.mode
    widget: select
    options:
      - {value: schedule, label: "on the schedule"}
      - {value: "on", label: "always on"}
      - {value: "off", label: "never"}
plots:
  - {id: xi, title: "Joint-2 rule activations xi_2", signals: [xi2], runs: [fls]}
  - {id: consequents, title: "Joint-2 learned consequents P_2", signals: [P2], unit: "N m", runs: [fls]}
  - {id: fuzzy_vs_nominal, title: "Fuzzy vs nominal torque, joint 2", signals: ["w_hat[1]", "tau_nominal[1]"], unit: "N m"}
  - {id: tip, title: "Tip position error (11)", signals: [tip_error], unit: mm}
