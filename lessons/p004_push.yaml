# Paper 004 (Li, Liu & Yan 2005), Fig. 3c-d: a 1 N force along Z_m from t = 2 s gives
# only a small bump in the error. Robot and helix [A]:
# docs/models/p004_mobile_manipulator.md (a), (c).
# For the instructor (the page never shows this comment). Measured on seed 0 (the lesson's),
# robust gain K drawn per student in 30-100 N; self-test variants 1, 2, 3 = K 66, 48, 36.
#   The push and the arm's weight add up: the up-push of the paper LIFTS a hand that sags
#   ~20 mm under gravity (e_z(2 s) = -18.4 mm solid, -23.9 mm ghost at K = 50), so |x - x_d|
#   goes DOWN after 2 s (ghost 28.8 -> 22.5 mm from 2 to 3 s; 23.9 mm without the push).
#   The bumps of |x - x_d| at 5.5-7 s (ghost 20 -> 31 mm) are the helix's: there with the
#   push off too. Pure push effect (z error with push minus without), 1 N, K = 50: annc
#   peaks +1.28 mm at 3.2 s and halves by 7.5 s; the ghost holds +1.3-1.6 mm to 10 s.
#   The network mainly learns the arm's weight: RMS e_z over 8-10 s solid 0.43 mm, ghost
#   11.0 mm (variants 0.5-1.6 / 9.3-12.9 mm); RMS |x - x_d| whole run 15.0 / 22.9 mm.
#   Ghost z rise e_z(4 s) - e_z(2 s) with 10 N: K 30 / 50 / 100 -> 26.8 / 17.4 / 9.25 mm;
#     F / (Lambda (K_P + K / phi_b)) gives 25.0 / 16.7 / 9.09 (-7 % to -2 %).
#   An up-push of 5 N or more lifts the hand so far that the elbow folds over through the
#     stretched arm (q3 changes sign; ghost at 10 N: 4.1 s, K 36: 3.7 s); the folded arm
#     then hangs lower (ghost e_z at 8 s, 10 N: -18 mm; 1 N: -12.5 mm). The solid robot
#     at 5 N does not fold and its push effect stays linear.
#   Ghost mean e_z over 4-5 s with an up-push of 13.5 / 14 / 14.5 N: K 30: -0.5 / +0.5 / +1.6,
#     K 50: -0.9 / -0.1 / +0.7, K 100: -0.7 / -0.3 / +0.1 mm; with 1 N: -30 / -20 / -12 mm.
#     The force that cancels the sag does not depend on K: sag and lift scale alike.
#   Push -10 N, e_z(4 s) - e_z(2 s), K = 50: network on -5.5 mm, ghost -13.8 mm (variants
#     -4.5 to -5.7 / -11.3 to -17.0): learning runs on r, and a down-push adds to the sag.
#   Network off, push -10 N, e_z(4 s) - e_z(2 s): K 30 / 50 / 100 -> -18.9 / -13.8 / -8.1 mm;
#     with the controller knowing the force: +4.1 / +1.9 / +0.6 mm. Knowing the force, a
#     10 N run is the run without the push, to the last digit.
#   Raw vs normalised inputs (Gamma 1, 3, 10; K 30-100): |x - x_d| within 1.3 mm at every
#     instant, RMS over 2-10 s within 0.2 mm; the platform moves at most 0.14 m and the
#     wheels turn at most 1.7 rad in the 10 s, so no tanh saturates.
#   Continued past the 10 s, the helix (rising 2 cm/s) leaves the arm's reach, 1.15 m up:
#     the run stops with a singular pose at 31.75 s (ghost 32.76 s), whatever the gains.
title: "Rejecting a push"
order: 20
summary: >
  From t = 2 s a 1 N force pushes the end effector up, on a hand that hangs low under the
  arm's weight. See how small the push's effect is, who removes it, and what the network
  learns.
paper: "004"
steps:
  - title: "1. Two controllers"
    text: |
      Both runs use the paper's gains $K_P = 50$, $K_I = 10$, $K = 50$, $\Lambda = 2$ in
      $\tau = J_E^T[\hat h - K_P r - K_I\int r\,dt - K\,\mathrm{sat}(r/\varphi_b)]$. The solid
      robot adds the networks $\hat h$ (normalised inputs, $\Gamma = 1$); the ghost runs
      with the network off. The purple arrow appears when the force acts, from $t = 2$ s.
      Only the robust gain $K$ is your own: it is drawn per student (30-100 N) and shown
      with your variant. The numbers in the text below are for the paper's $K = 50$.

      The run pauses at 10 s, one loop of the helix. If you continue, the helix keeps
      climbing 2 cm/s: after about 30 s it is above the arm's reach (1.15 m, the arm
      stretched straight up) and the run stops with a *singular pose* report.
    expect:
      - says: "the force (the purple arrow) acts from t = 2 s, 1 N up"
        check: "max(abs(f_ext[2]), end=1.9 s) < 0.001 N and min(f_ext[2], start=2 s) > 0.999 N"
        until: 3
        "on": lesson_values
      - says: "continued, the run stops with a singular pose after about 30 s (the helix out of reach)"
        check: "now > 30 s and now < 33 s"
        until: 33
        "on": lesson_values
  - title: "2. How big is the bump?"
    text: |
      In the boundary layer the robust term acts like a gain $K/\varphi_b = 250$
      ($\varphi_b = 0.2$ m/s), so a force $F$ moves $r$ by about $F/(K_P + K/\varphi_b)$ and
      the hand by $F/(\Lambda(K_P + K/\varphi_b)) \approx 1.7$ mm for 1 N. The arm's own
      weight does far more: on the plot **vertical error $e_z$** (negative: the hand is
      low) both hands hang about 20 mm low at 2 s, the ghost lower. So the paper's up-push
      *lifts* a sagging hand, and the size $|x - x_d|$ of the error gets smaller after
      2 s, not larger: at 1 N there is no bump to see. The bumps of $|x - x_d|$ near 6 s
      come from the helix: they are there with the push off too.

      Set **push strength** to 10 N and press reset to see the push: the ghost's $e_z$
      climbs about 17 mm in the 2 s after the push starts. (Lifted that far, the arm
      then folds its elbow over through the stretched pose, watch the 3D view, and the
      folded arm hangs lower again: read the first 2 s after the push.) The tasks below
      read $e_z$, and each check tells you the value it measured.
    expect:
      - says: "at 2 s both hands hang low under the arm's weight, the ghost lower"
        check: "at(e[2], 2 s) < -10 mm and at(run.pid.e[2], 2 s) < at(e[2], 2 s) - 2 mm"
        until: 2.5
      - says: "about 20 mm low at 2 s (K = 50)"
        check: "at(e[2], 2 s) < -15 mm and at(run.pid.e[2], 2 s) > -28 mm"
        until: 2.5
        "on": lesson_values
      - says: "with the 1 N up-push |x - x_d| gets smaller after 2 s, not larger"
        check: "at(e_norm, 3 s) < at(e_norm, 2 s) - 3 mm and at(run.pid.e_norm, 3 s) < at(run.pid.e_norm, 2 s) - 3 mm"
        until: 3
      - says: "the bumps of |x - x_d| near 6 s are there with the push off too"
        check: >
          max(e_norm, start=5.5 s, end=7 s) > at(e_norm, 5 s) + 5 mm
          and max(run.pid.e_norm, start=5.5 s, end=7 s) > at(run.pid.e_norm, 5 s) + 5 mm
        with: {force_on: false}
        until: 7
      - says: "at 10 N the ghost's e_z climbs clearly in the 2 s after the push"
        check: "at(run.pid.e[2], 4 s) - at(run.pid.e[2], 2 s) > 12 mm"
        with: {fz: 10}
        until: 4
      - says: "about 17 mm at K = 50"
        check: "at(run.pid.e[2], 4 s) - at(run.pid.e[2], 2 s) > 15 mm and at(run.pid.e[2], 4 s) - at(run.pid.e[2], 2 s) < 20 mm"
        with: {fz: 10}
        until: 4
        "on": lesson_values
      - says: "at 10 N the ghost's elbow folds over (q3 < 0) and the hand hangs lower again by 8 s"
        check: "min(run.pid.zeta[7]) < -1 and at(run.pid.e[2], 8 s) < at(run.pid.e[2], 4 s) - 5 mm"
        with: {fz: 10}
        until: 8
        "on": lesson_values
    tasks:
      - id: bump_10n
        kind: predict
        prompt: |
          With the push at **10 N** (up), predict how far the **ghost's** hand rises in the
          2 s after the push starts: $e_z(4\ \mathrm{s}) - e_z(2\ \mathrm{s})$, in mm, with
          your own robust gain $K$.
        answer: "at(run.pid.e[2], 4 s) - at(run.pid.e[2], 2 s)"
        unit: mm
        settings: {fz: 10}
        duration: 4
        tolerance: {relative: 0.15}
        hints:
          - "Use the formula of this step with your own $K$, and $\\varphi_b = 0.2$ m/s."
          - "$10 / (2\\,(50 + K/0.2))$ m: with the paper's $K = 50$ that is 16.7 mm. The hand gets there with the time constant $1/\\Lambda = 0.5$ s, so by 4 s it is nearly all there."
        unlock: {seconds: 60}
      - id: counter_weight
        kind: goal
        prompt: |
          The ghost's hand hangs low under the arm's own weight. Find the **push** that
          holds it at the right height: the ghost's mean z error over **4-5 s** within
          **±2 mm**. Set the push, press reset and let it run to 5 s.
        check: "abs(mean(run.pid.e[2], start=4 s, end=5 s)) < 2 mm"
        at: 5
        solution: {fz: 14}
        hints:
          - "Which way does the hand sag, and which way does a positive push act?"
          - "A push lifts the hand by about 1.5 mm per newton at $K = 50$ (less for a stiffer robot); with the paper's 1 N push the ghost hangs about 20 mm low at 4-5 s (at $K = 50$). Try an up-push between 10 and 20 N, in steps of 0.5 N."
      - id: same_push_for_all
        kind: choice
        prompt: |
          Your classmates' robots have other robust gains $K$, so their ghosts sag more or
          less than yours. Which push holds *their* ghost at the right height over 4-5 s?
        options:
          - id: same
            text: "About the same push as yours: the sag and the lift of a push both scale with $1/(\\Lambda(K_P + K/\\varphi_b))$, so the push that cancels is the part of the arm's weight the controller does not carry yet, whatever $K$ is."
          - id: more_soft
            text: "A larger push for a smaller $K$: a softer robot sags more, so it needs more force to lift it back."
          - id: less_soft
            text: "A smaller push for a smaller $K$: a softer robot moves more per newton of push."
        correct: [same]
        hints:
          - "Write the sag as a force divided by a stiffness, and the lift of the push the same way."
        unlock: {seconds: 60}
  - title: "3. Who removes it?"
    text: |
      The integral term alone needs $\int r = F/K_I$, which it collects at the rate
      $r \approx F/300$: a time constant of 30 s, so the ghost keeps nearly all of the
      push's lift to the end of the run. The network learns faster: its weights follow
      $\dot{\hat w} = -\Gamma r_k\,\partial\hat h_k/\partial\hat w$, so it learns whatever
      keeps $r$ away from zero, the arm's weight first. On **vertical error $e_z$** the
      solid robot's hand comes to within a millimetre or two of the helix in the last
      2 s, while the ghost still hangs about 10 mm low at 10 s. The push's own share of
      the solid robot's error (measured against a run without the push: 1.3 mm at 3 s)
      halves about 5.5 s after the push starts.

      Because learning runs on $r$, a push **down** (push strength $-10$ N) that adds to
      the sag makes the network learn harder: in the 2 s after the push the solid hand
      sinks about 5 mm, the ghost's 14 mm. Switch the **network** off: the solid robot
      becomes the ghost, and the two curves lie on top of each other.
    settings: {force_on: true, fz: 1, nn: true}
    expect:
      - says: "the network removes the sag: solid e_z over the last 2 s far below the ghost's, which still hangs low at 10 s"
        check: >
          rms(e[2], last=2 s) < 0.25 * rms(run.pid.e[2], last=2 s) and rms(e[2], last=2 s) < 2 mm
          and final(run.pid.e[2]) < -7 mm
      - says: "the solid hand within a millimetre or two of the helix in the last 2 s, the ghost about 10 mm low (K = 50)"
        check: "rms(e[2], last=2 s) < 2 mm and final(run.pid.e[2]) < -8 mm and final(run.pid.e[2]) > -12 mm"
        "on": lesson_values
      - says: "pushing down 10 N, the solid hand sinks much less than the ghost's in 2-4 s"
        check: >
          at(e[2], 4 s) - at(e[2], 2 s) > 0.6 * (at(run.pid.e[2], 4 s) - at(run.pid.e[2], 2 s))
          and at(e[2], 4 s) - at(e[2], 2 s) < -3 mm
        with: {fz: -10}
        until: 4
      - says: "about 5 mm against 14 mm (K = 50)"
        check: >
          at(e[2], 4 s) - at(e[2], 2 s) > -7 mm and at(e[2], 4 s) - at(e[2], 2 s) < -4 mm
          and at(run.pid.e[2], 4 s) - at(run.pid.e[2], 2 s) < -12 mm
          and at(run.pid.e[2], 4 s) - at(run.pid.e[2], 2 s) > -16 mm
        with: {fz: -10}
        until: 4
        "on": lesson_values
      - says: "with the network off the solid robot is the ghost"
        check: >
          rms(e_norm) < 1.001 * rms(run.pid.e_norm) and rms(e_norm) > 0.999 * rms(run.pid.e_norm)
          and rms(e[2]) < 1.001 * rms(run.pid.e[2]) and rms(e[2]) > 0.999 * rms(run.pid.e[2])
        with: {nn: false}
        until: 3
        "on": lesson_values
    tasks:
      - id: sensor_only
        kind: goal
        prompt: |
          Switch the **network off** and push **down** with at least 10 N (push strength
          $\le -10$ N). Keep the hand from sinking: from 2 s, when the push starts, to 4 s
          its z error may fall by **at most 2 mm**. Set the controls, press reset and let
          it run to 4 s.
        check: >
          at(e[2], 4 s) - at(e[2], 2 s) > -2 mm
          and control.nn == false and control.fz <= -10 and control.force_on == true
        at: 4
        solution: {nn: false, fz: -10, knows: true}
        hints:
          - "With the network off, the integral term needs tens of seconds and the robust term only makes the robot stiffer. Which term of (12) can cancel a force the moment it appears?"
          - "The $-J^T F_{ext}$ term of (12) needs a force sensor: switch on **controller knows the force**."
  - title: "4. Inputs matter"
    text: |
      Set **network inputs** to raw: the network now sees the paper's raw inputs,
      including the wheel angles and the platform position, which grow without bound
      and, in a long enough run, saturate every tanh. The simulation specification
      expected learning to stall within this 10 s run; find out whether it does. Toggle
      **controller knows the force** to cancel $J^T F_{ext}$ exactly, as a force sensor
      would: with it on, the push has no effect at all (at 10 N the ghost's hand rises
      about 2 mm in the 2 s after the push, as it does with the push off, instead of 17).
    settings: {force_on: true, fz: 1, nn: true, knows: false}
    expect:
      - says: "with raw inputs the network still removes the sag (learning does not stall)"
        check: "rms(e[2], last=2 s) < 0.25 * rms(run.pid.e[2], last=2 s)"
        with: {inputs: raw}
      - says: "in the 10 s the platform moves about 14 cm and the wheels turn less than 2 rad"
        check: >
          max(abs(zeta[0])) < 0.16 and max(abs(zeta[0])) > 0.12 and max(abs(zeta[1])) < 0.05
          and max(abs(zeta[3])) < 2 and max(abs(zeta[4])) < 2
        with: {inputs: raw}
        "on": lesson_values
      - says: "knowing the force, a 10 N push no longer lifts the ghost's hand (about 2 mm in 2-4 s, 17 mm without)"
        check: "at(run.pid.e[2], 4 s) - at(run.pid.e[2], 2 s) < 5 mm"
        with: {fz: 10, knows: true}
        until: 4
    tasks:
      - id: raw_inputs
        kind: choice
        prompt: |
          Switch the network inputs to **raw**, press reset and compare with normalised
          inputs over the 10 s (same $\Gamma$). What happens, and why?
        options:
          - id: same
            text: "Almost nothing changes: in one loop of the helix the platform moves about 14 cm and the wheels turn less than 2 rad, so the raw inputs stay where tanh still has a slope."
          - id: stalls
            text: "Learning stalls: the wheel angles and the platform position saturate every tanh, so the gradients vanish."
          - id: diverges
            text: "The weights blow up: the raw inputs are large, so with the same $\\Gamma$ every update is too big."
          - id: better
            text: "The network learns much faster: 28 inputs give it more to work with than the normalised ones."
        correct: [same]
        hints:
          - "Compare |x − x_d| and the network output norm with raw and with normalised inputs; then look at how far the platform actually drives in 10 s."
        unlock: {seconds: 60}
experiment:
  system: mobile_manipulator
  force: {enabled: true, fz: 1.0, t_on: 2.0}
  controllers:
    annc: {kind: annc, inputs: normalised, Gamma: 1.0}
    pid: {kind: annc, nn: false}
  dt: 0.001
  substeps: 2
  duration: 10
  seed: 0
compare: [annc, pid]
variants:
  - {path: controller.K, min: 30, max: 100, round: 0, show: true,
     label: "Robust gain K of your robot", unit: N}
controls:
  - id: force_on
    label: Push on
    path: force.enabled
    widget: toggle
  - id: fz
    label: Push strength (up)
    path: force.fz
    widget: slider
    min: -20
    max: 20
    step: 0.5
    unit: N
  - id: nn
    label: Network on
    path: controller.nn
    target: annc
    widget: toggle
  - id: inputs
    label: Network inputs
    path: controller.inputs
    target: annc
    widget: select
    options:
      - {value: normalised, label: "normalised (the lab's assumption)"}
      - {value: raw, label: "raw (the paper's 28 inputs)"}
  - id: knows
    label: Controller knows the force
    path: controller.knows_force
    widget: toggle
  - id: gamma
    label: Learning rate Gamma
    path: controller.Gamma
    target: annc
    widget: number
    min: 0
    max: 10
    step: 0.1
    help: "the paper uses 0.01"
plots:
  - {id: error, title: "End-effector error |x - x_d|", signals: [e_norm], unit: m}
  - {id: ez, title: "Vertical error e_z (negative: the hand is low)", signals: ["e[2]"], unit: m}
  - {id: force, title: "External force", signals: [f_ext], unit: N}
  - {id: nn, title: "Network output norm", signals: [norm_h_hat], unit: N}
  - {id: torque, title: "Torques", signals: [tau], unit: "N m"}
numbers:
  - {label: "e_z now", signal: "e[2]", reduce: final, unit: mm}
  - {label: "Mean e_z, last 1 s", signal: "e[2]", reduce: mean, last: 1, unit: mm}
  - {label: "RMS e_z, last 2 s", signal: "e[2]", reduce: rms, last: 2, unit: mm}
  - {label: "RMS |x - x_d|, whole run", signal: e_norm, reduce: rms, unit: mm}
  - {label: "Largest |x - x_d|, whole run", signal: e_norm, reduce: max_abs, unit: mm}
