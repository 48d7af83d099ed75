# For the instructor (the page never shows this comment). Measured on seed 0 (the lesson's),
# load mass drawn per student in 3.5-7.5 kg; self-test variants 1, 2, 3 = 5.5, 4.5, 3.8 kg.
#   gravity on joint 2 at q = (+-0.75, +-0.75, +-0.75): 27.5 N m unloaded at BOTH ends, 41.5 N m
#     with 4.7 kg at r_load = 0.15 m (sim.plants.dd_arm.dynamics_terms); the load adds about
#     m g x 0.30 m.
#   R7 - R8 (load never on): 25.2 at 0.9 s, 15.6 at 4.9 s, 39 at 23.9 s [N m]; w_hat_2 at
#     standstill -30.7 (at +0.75) / -24.3 (at -0.75): static friction, 2 x L_f ~ 6 N m. With the
#     plant's friction set to 0 both ends need exactly -27.5 N m and R7, R8 still stay
#     15-26 N m apart over the run: only the activation-weighted sum of the rules that fire
#     together is learned, and R8 learned with R2, R5, R10 in the first second, R7 did not.
#     With the load on the schedule R7 - R8 goes from +25 (0.9 s) to -52 / -58 / -71 N m at
#     23.9 s for 3.5 / 4.7 / 7.5 kg.
#   ghost (adapt off) |e_2|, mean 4.0-4.9 s (load on, arm stuck by static friction from 3.1 s):
#     3.5 kg 5.73, 4.7 kg 6.32, 6.0 kg 6.96, 7.5 kg 7.71 mrad; (G - L_f) / (M_bar_22 Kp_2) gives
#     6.34 for 4.7 kg, G / 6000 alone 6.91 (+9 %), |w_hat_2(4.9 s)| / 6000 7.36 (+16 %).
#   max tip error 3.5-4.9 s [mm]:  alpha  1     2     3     4     5
#                         3.5 kg        0.91  0.55  0.33  0.18  0.10
#                         4.7 kg        1.45  0.64  0.20  0.08  0.05
#                         6.0 kg        1.79  0.65  0.20  0.08  0.05
#                         7.5 kg        1.89  0.71  0.50  0.27  0.05
#   No ringing anywhere, alpha 1 to 100 (beyond the slider): the RMS second difference of
#   tau_2 stays 1.16 N m (15-18 N m with the 16-bit quantisation at every alpha), of e_2
#   0.37-0.77 urad; no run diverges.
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
      over from R8. Watch **learned consequents**: R7 and R8 come apart, although gravity
      on joint 2 is the same at the two ends of the move (27.5 N m unloaded in both poses,
      from the model), and R2, R5, R7, R10 step at 3 s, when the load is attached, and
      back at 11 s. Your load's mass is drawn per student and shown with your variant;
      the paper's is 4.7 kg.
    tasks:
      - id: why_r7_r8
        kind: choice
        prompt: |
          Gravity on joint 2 is the same at $-0.75$ and $+0.75$ rad, yet the consequents of
          R8 (the rule of the $-0.75$ end) and R7 (the $+0.75$ end) drift tens of N m apart
          over the run. Why?
        options:
          - id: friction
            text: "Static friction: the arm needs about 6 N m more at one end than at the other, and R7 − R8 is that difference."
          - id: sum_only
            text: "The torque pins down only the weighted sum of the rules that fire together. In the first second R2, R5, R8 and R10 learned the holding torque together while R7 was idle; at $+0.75$ rad R2, R5 and R10 bring that along, so R7 only takes the rest."
          - id: initial
            text: "Their random initial consequents $\\hat P(0)$ differ, and the adaptation keeps that difference."
          - id: noise
            text: "Resolver noise drives the consequents of the rules that fire only part of the time on a random walk."
        correct: [sum_only]
        hints:
          - "Compare R7 − R8 in **learned consequents** with the difference of $\\hat w_2$ between the two ends in **fuzzy vs nominal torque**."
          - "Look at **rule activations** at standstill: how many rules fire, with about what weight each? How many numbers does one torque fix?"
        unlock: {seconds: 60}
  - title: "3. Most of the torque is fuzzy"
    text: |
      Compare $\hat w_2$ with the nominal $\bar M_{22}\ddot\theta^c_2$ in **fuzzy vs nominal
      torque**: almost all of the joint-2 torque comes from the fuzzy system (Fig. 8).
      The grey ghost runs the same controller with **adaptation off** (consequents frozen
      near zero): it is only a stiff PD with a constant inertia. Joint 2 uses the paper's
      $K_{p,2} = 2400\ \mathrm{s^{-2}}$, $K_{v,2} = 98\ \mathrm{s^{-1}}$ and
      $\bar M_{22} = 2.5$ kg m².
    tasks:
      - id: ghost_holds_load
        kind: predict
        prompt: |
          Your load is attached at 3 s, while the arm stands at $+0.75$ rad. Predict the
          size of the **ghost's** joint-2 error $|e_2|$ while it holds the load still
          (mean over 4.0-4.9 s), in mrad.
        answer: "abs(mean(run.fls_frozen.e[1], start=4 s, end=4.9 s))"
        unit: mrad
        duration: 5
        tolerance: {relative: 0.25}
        hints:
          - "With its consequents frozen near zero, the ghost's joint-2 torque at standstill is only $\\bar M_{22}K_{p,2}\\,e_2$, and it must hold the arm and the load against gravity."
          - "Gravity on joint 2 in that pose: 27.5 N m for the arm, plus about $m\\,g \\times 0.30$ m for your load. Static friction (up to $L_f = 3.3$ N m) helps a little. Divide by $\\bar M_{22}K_{p,2} = 6000$ N m/rad."
        unlock: {seconds: 60}
  - title: "4. Change the adaptation rate"
    text: |
      Lower **alpha** to 0.1: the load is learned ten times slower and the error after each
      load change lasts longer. Raise it to 5: faster still. (The paper stopped raising its
      gains where the real robot became unstable; this model does not ring anywhere on the
      slider: measured on seed 0 up to $\alpha = 100$, also with the 16-bit resolver
      quantisation.) Move the load to the tip with **load position** and watch the
      consequents of the rules that fire there grow.
    tasks:
      - id: learn_fast
        kind: goal
        prompt: |
          Make the rule base learn your load within half a second: from **3.5 s to 4.9 s**
          (the arm stands at $+0.75$ rad, the load arrived at 3 s) the tip error must stay
          **below 0.3 mm**. Set the controls, press reset and let it run to 5 s.
        check: "max(tip_error, start=3.5 s, end=4.9 s) < 0.3"
        at: 5
        solution: {alpha: 5}
        hints:
          - "Only one number sets how far the consequents move per sample: $\\Delta\\hat P_2 = \\alpha(a_1 e_2 + a_2\\dot e_2)\\xi_2$."
          - "With $\\alpha = 1$ about 1-2 mm are left after half a second. Raise alpha to 4 or 5, reset and wait for t = 5 s."
experiment:
  system: dd_arm
  controllers:
    fls: {kind: fls}
    fls_frozen: {kind: fls, adapt: false}
  dt: 0.001
  duration: 24
  seed: 0
compare: [fls, fls_frozen]
variants:
  - {path: plant.load_mass, min: 3.5, max: 7.5, round: 1, show: true,
     label: "Mass of your load", unit: kg}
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
