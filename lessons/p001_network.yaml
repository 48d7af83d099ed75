# Paper 001 (Rossomando, Soria & Carelli 2013): what the RBF compensator of the ANSMC learns.
# dt = 0.01 s as in p001_race.yaml (docs/models/p001_unicycle.md (d)); controllers sample at 0.1 s.
# For the instructor (tasks): each student's robot slips by its own kappa_s in
# [0.07, 0.13] (variant; the paper model's [A] is 0.10). Measured at kappa_s = 0.07 / 0.13
# (variants 1-3 draw 0.10, 0.09, 0.08), mean ||e|| [mm]:
#                           ANSMC 0-25 s   50-75 s   ghost (no network) 30-50 s   50-75 s
#   defaults                  12.6 / 15.7  4.1 / 7.5                 6.6 / 12.6  6.3 / 12.2
#   slip off (4 kg kept)       9.9          1.1                        1.7          1.7
#   kappa_s = 0 (skid kept)   10.8          1.8                        2.2          2.2
#   lambda_w = 0              14.0 / 19.7  6.3 / 12.2  (the ghost's value: phi alone adds nothing)
#   freeze off                16.4 / 19.4  4.7 / 8.1
# Freeze off (kappa_s = 0.10): ||w|| + ||phi|| is 1.04 after 1 s (0.53 with the freeze) and
# 1.73 at 10 s, when 36 % of the samples of 5-10 s saturate again; both near 0.29 at 100 s.
# At kappa_s = 0.08-0.09 the peak is 1.34 (at 0.5 s, 1.3 again at 10 s; 16 % saturate).
# The first lap without the freeze is worse than the ghost's: 18.2 / 17.0 / 16.7 mm against
# 16.7 / 15.7 / 14.8 at kappa_s = 0.10 / 0.09 / 0.08 (with the freeze 14.0 / 13.5 / 13.0).
# Laps 3-6 over the ghost's (kappa_s 0.08-0.10): lambda_w = 2: 0.82-0.83, 5: 0.62-0.63,
# 20: 0.51-0.52, 30: 0.51-0.58; the first lap at 30 is 15.3 mm at 0.10 (12.4 at 20), but
# 11.8 / 11.5 at 0.09 / 0.08 (12.0 / 11.5 at 20).
# After 50 s, RMS [m/s^2] at kappa_s = 0.10: Delta_x 0.198, Delta_x - v_N,x 0.052; Delta_y
# 0.066, Delta_y - v_N,y 0.056 (the network catches little of the y channel).
# Network off at 60 s, on at 100 s: v_N = 0 and the weights frozen in between; from about
# 65 s the error is the ghost's to 1e-8 mm; after 105 s 5.8-6.1 mm against the ghost's
# 9.1-10.6 (5 s means). Robot = model and no slip: Delta = 0 after 30 s, v_N RMS
# 0.019 / 0.026 (x / y). kappa_s = 0.2 / 0.3: last lap 12.3 / 37.7 mm, ghost 20.2 / 54.4.
title: "What does the network compensate?"
order: 20
summary: >
  The ANSMC's five-unit RBF network learns the part of the robot's behaviour that the
  controller's model gets wrong: the load, the slip and the skid. Switch each of them
  on and off and watch the network's output follow the true mismatch.
paper: "001"
steps:
  - title: "1. The mismatch the surface sees"
    text: |
      On the sliding surface $S = \dot e + 2\sqrt{k}\,e + k\int e$ the ANSMC's closed loop is
      $$\dot S = -K_S S + \Delta - v_N - \Gamma\,\mathrm{sign}(S),$$
      where $\Delta = (A - \hat A) + (B - \hat B) v_{ref} + 2\sqrt{k}\,\delta$ lumps the error
      of the nominal model (the unloaded robot) and the slip velocity $\delta$. The lab
      computes $\Delta$ from the true robot, which the controller never sees.

      Your robot slips by its own $\kappa_s$ (shown above); the numbers in this
      lesson's text are for the paper model's $\kappa_s = 0.10$. The run starts by itself
      and pauses at 150 s (six laps); the **numbers** table shows each run's mean error
      norm over the whole run and over the last lap.
    expect:
      - says: "the true mismatch is there: RMS of Delta_x after 50 s above 0.1 m/s^2 (about 0.2)"
        check: "rms(run.ansmc.Delta[0], start=50 s) > 0.1 and rms(run.ansmc.Delta[0], start=50 s) < 0.3"
  - title: "2. The network"
    text: |
      $v_{N,i} = \hat w_i^T \xi(z) + \sum_j \hat\varphi_{ij}^T \xi(z)\, v_{ref,j}$ with five
      Gaussians $\xi_l = e^{-\eta_l^2 \|z - c_l\|^2}$ on the robot's velocities $z = (u, \omega)$,
      learning by $\dot{\hat w}_i = \lambda_w S_i\,\xi$ (51) and
      $\dot{\hat\varphi}_{ij} = \lambda_\varphi S_i\,\xi\, v_{ref,j}$ (52).
      Watch the plots **network output vs true mismatch**. In $x$, where $\Delta$ is
      largest, $v_N$ follows it closely: after the first two laps what is left,
      $\Delta - v_N$, is about a quarter of $\Delta$. In $y$, where $\Delta$ is about a
      third as large, the network catches only a small part of it. It never matches
      $\Delta$ exactly: five units on $(u, \omega)$ cannot know the heading on which the
      slip depends, and the surface and $K_S S$ mop up the rest.
    expect:
      - says: "x: the residual Delta - v_N after 50 s is below 0.35 of Delta (RMS), but not zero"
        check: >
          rms(run.ansmc.Delta[0] - run.ansmc.v_N[0], start=50 s) < 0.35 * rms(run.ansmc.Delta[0], start=50 s)
          and rms(run.ansmc.Delta[0] - run.ansmc.v_N[0], start=50 s) > 0.1 * rms(run.ansmc.Delta[0], start=50 s)
      - says: "y: Delta is below half of x's and the residual stays above 0.7 of it"
        check: >
          rms(run.ansmc.Delta[1], start=50 s) < 0.5 * rms(run.ansmc.Delta[0], start=50 s)
          and rms(run.ansmc.Delta[1] - run.ansmc.v_N[1], start=50 s) > 0.7 * rms(run.ansmc.Delta[1], start=50 s)
          and rms(run.ansmc.Delta[1] - run.ansmc.v_N[1], start=50 s) < rms(run.ansmc.Delta[1], start=50 s)
  - title: "3. Network off"
    text: |
      Toggle the **RBF network** off in the solid run (after the second lap, say at
      $t = 60$ s): $v_N = 0$, and within a few seconds the error norm rises to the
      ghost's (the same controller, network off from the start) and the two curves
      coincide. Toggle it on again (at about 100 s): the weights were frozen, not
      forgotten, and the error drops back at once.
    expect:
      - says: "network off at 60 s: v_N is 0, the weights stay put, and over 75-100 s the error is the ghost's within 5 %"
        check: >
          max(abs(run.ansmc.v_N[0]), start=61 s, end=99.9 s) == 0
          and max(run.ansmc.norm_W[0], start=61 s, end=99.9 s) - min(run.ansmc.norm_W[0], start=61 s, end=99.9 s) < 0.000001
          and abs(mean(run.ansmc.e_norm[0], start=75 s, end=100 s) - mean(run.ansmc_no_network.e_norm[0], start=75 s, end=100 s))
          < 0.05 * mean(run.ansmc_no_network.e_norm[0], start=75 s, end=100 s)
        changes: [{at: 60, set: {network: false}}, {at: 100, set: {network: true}}]
      - says: "on again at 100 s: over 105-150 s the error is below 0.75 of the ghost's"
        check: "mean(run.ansmc.e_norm[0], start=105 s) < 0.75 * mean(run.ansmc_no_network.e_norm[0], start=105 s)"
        changes: [{at: 60, set: {network: false}}, {at: 100, set: {network: true}}]
    tasks:
      - id: surface_alone
        kind: goal
        prompt: |
          The ghost has no network at all: only the surface, $-K_S S$ and the tiny
          $\Gamma$. Find out which part of $\Delta$ it can handle by itself: change the
          **plant** (not the controller) so that the **ghost's** mean error norm over
          30-50 s drops **below 3 mm**, while the real robot still carries its **4 kg**.
          Press reset after the change and let it run to t = 50 s.
        check: >
          mean(run.ansmc_no_network.e_norm[0], start=30 s, end=50 s) < 3 mm
          and control.robot == "pioneer_2dx_4kg"
        at: 50
        solution: {slip: false}
        hints:
          - "The real robot differs from the model in two ways: its load and its wheels. You may not remove the load."
          - "Switch **wheel slip** off (or bring κ_s to 0), keep the 4 kg robot, reset and wait for t = 50 s."
  - title: "4. Load and slip"
    text: |
      Select the **real robot** equal to the model (Pioneer 2DX), switch **wheel slip**
      off and press **reset**: $\Delta$ vanishes (it is exactly zero whenever no command
      is at its limit) and $v_N$ shrinks to a fraction of its size (about a
      tenth in $x$). Put the 4 kg back,
      or the slip, and the network has something to learn again. Raising **slip**
      $\kappa_s$ makes it harder; watch the error (at $\kappa_s = 0.2$ the last lap's
      mean is about 12 mm, at 0.3 about 37 mm; the ghost's is worse still).
    settings: {robot: pioneer_2dx, slip: false}
    expect:
      - says: "robot = model, no slip: Delta is zero after 30 s and v_N's RMS below 0.04 m/s^2"
        check: >
          max(abs(run.ansmc.Delta[0]), start=30 s) < 0.000001 and max(abs(run.ansmc.Delta[1]), start=30 s) < 0.000001
          and rms(run.ansmc.v_N[0], start=30 s) < 0.04 and rms(run.ansmc.v_N[1], start=30 s) < 0.04
      - says: "the 4 kg back (slip still off): Delta_x RMS above 0.04 m/s^2 again"
        check: "rms(run.ansmc.Delta[0], start=30 s) > 0.04"
        with: {robot: pioneer_2dx_4kg}
      - says: "the slip back on the model robot: Delta_x RMS above 0.04 m/s^2 again"
        check: "rms(run.ansmc.Delta[0], start=30 s) > 0.04"
        with: {slip: true}
      - says: "4 kg, slip, kappa_s = 0.2: last lap's mean error above 10 mm, the ghost's above 1.4 times that"
        check: >
          mean(run.ansmc.e_norm[0], start=125.6 s) > 10 mm
          and mean(run.ansmc_no_network.e_norm[0], start=125.6 s) > 1.4 * mean(run.ansmc.e_norm[0], start=125.6 s)
        with: {robot: pioneer_2dx_4kg, slip: true, kappa_s: 0.2}
      - says: "kappa_s = 0.3: last lap's mean error above 30 mm, the ghost's above 1.2 times that"
        check: >
          mean(run.ansmc.e_norm[0], start=125.6 s) > 30 mm
          and mean(run.ansmc_no_network.e_norm[0], start=125.6 s) > 1.2 * mean(run.ansmc.e_norm[0], start=125.6 s)
        with: {robot: pioneer_2dx_4kg, slip: true, kappa_s: 0.3}
  - title: "5. Learning rate"
    text: |
      $\lambda_w$ sets how fast the network follows; the range to try is 2 to 5 and the
      lesson starts at 5. Try 2 and reset: the error settles higher (about 7.4 mm per lap
      against 5.6 mm). Faster learning helps up to a point: 20 settles near 4.6 mm. Beyond
      that nothing more is gained: at 30 the later laps are no better than at 20, and on
      the paper model's $\kappa_s = 0.10$ the first lap is worse again (about 15 mm
      against 12), as the network chases the approach transient. With a little less
      slip than that, the first lap at 30 is about as good as at 20.

      On your own robot the mm differ; compare each run with the ghost, which does not
      depend on $\lambda_w$: over laps 3-6 the solid run keeps about 0.83 of the ghost's
      error at $\lambda_w = 2$, 0.62 at 5 and 0.51 at 20.
    settings: {lambda_w: 5, network: true, freeze: true, robot: pioneer_2dx_4kg, slip: true}
    expect:
      - says: "laps 3-6 against the ghost: lambda_w = 2 above 0.75"
        check: "mean(run.ansmc.e_norm[0], start=50.3 s) > 0.75 * mean(run.ansmc_no_network.e_norm[0], start=50.3 s)"
        with: {lambda_w: 2}
      - says: "laps 3-6 against the ghost: lambda_w = 5 between 0.56 and 0.7"
        check: >
          mean(run.ansmc.e_norm[0], start=50.3 s) > 0.56 * mean(run.ansmc_no_network.e_norm[0], start=50.3 s)
          and mean(run.ansmc.e_norm[0], start=50.3 s) < 0.7 * mean(run.ansmc_no_network.e_norm[0], start=50.3 s)
      - says: "laps 3-6 against the ghost: lambda_w = 20 below 0.56"
        check: "mean(run.ansmc.e_norm[0], start=50.3 s) < 0.56 * mean(run.ansmc_no_network.e_norm[0], start=50.3 s)"
        with: {lambda_w: 20}
      - says: "lambda_w = 30 gains nothing on 20: laps 3-6 still at least 0.5 of the ghost's"
        check: "mean(run.ansmc.e_norm[0], start=50.3 s) > 0.5 * mean(run.ansmc_no_network.e_norm[0], start=50.3 s)"
        with: {lambda_w: 30}
      - says: "kappa_s = 0.10, per lap: lambda_w = 2 about 7.4 mm, 5 about 5.6 mm (laps 3-6)"
        check: >
          mean(run.ansmc.e_norm[0], start=50.3 s) > 5 mm and mean(run.ansmc.e_norm[0], start=50.3 s) < 6.2 mm
        "on": lesson_values
      - says: "kappa_s = 0.10: lambda_w = 2 settles near 7.4 mm"
        check: "mean(run.ansmc.e_norm[0], start=50.3 s) > 6.8 mm and mean(run.ansmc.e_norm[0], start=50.3 s) < 8 mm"
        with: {lambda_w: 2}
        "on": lesson_values
      - says: "kappa_s = 0.10: lambda_w = 20 settles near 4.6 mm and its first lap is near 12.4 mm"
        check: >
          mean(run.ansmc.e_norm[0], start=50.3 s) > 4.1 mm and mean(run.ansmc.e_norm[0], start=50.3 s) < 5.1 mm
          and mean(run.ansmc.e_norm[0], end=25.1 s) < 13.5 mm
        with: {lambda_w: 20}
        "on": lesson_values
      - says: "kappa_s = 0.10: lambda_w = 30's first lap is above 14 mm"
        check: "mean(run.ansmc.e_norm[0], end=25.1 s) > 14 mm"
        with: {lambda_w: 30}
        "on": lesson_values
    tasks:
      - id: no_learning
        kind: predict
        prompt: |
          Set $\lambda_w = 0$: the network stays switched on, $\hat\varphi$ still learns
          at $\lambda_\varphi = 0.1$, but $\hat w$ no longer learns. Predict the solid
          run's mean error norm over the third lap, **50-75 s**, on your robot.
        answer: "mean(run.ansmc.e_norm[0], start=50 s, end=75 s)"
        unit: mm
        settings: {lambda_w: 0}
        duration: 75
        tolerance: {relative: 0.3}
        hints:
          - >
            The weights start at $\hat w(0) = \hat\varphi(0) = 0$. What is $v_N$ while
            $\hat w$ stays at zero, and how fast can $\hat\varphi$ alone grow?
          - "The solid run then behaves almost exactly like one of the runs already on your screen: read its error."
        unlock: {seconds: 60}
  - title: "6. Learning while a command saturates"
    text: |
      The lab pauses (51)-(54) at samples where a command hits its limit: an addition the
      paper does not have (it does not treat saturation). Switch **freeze while saturated**
      off and reset to run the paper's laws at every sample: on the approach the network
      also learns the gap between the command asked for and the one applied, its weights
      grow two and a half to three times larger and the first lap's error rises from
      about 14 to 18 mm, worse than the ghost's without any network; from the fourth lap
      on the two are nearly the same.
    settings: {freeze: false, lambda_w: 5, network: true, robot: pioneer_2dx_4kg, slip: true}
    expect:
      - says: "freeze off: the weights peak above 1.2 (0.53 with the freeze)"
        check: "max(run.ansmc.norm_W[0]) > 1.2"
        until: 30
      - says: "freeze on: the weights peak below 0.6"
        check: "max(run.ansmc.norm_W[0]) < 0.6"
        with: {freeze: true}
        until: 30
      - says: "freeze off: the first lap is worse than the ghost's; with the freeze below 0.92 of it"
        check: "mean(run.ansmc.e_norm[0], end=25.1 s) > mean(run.ansmc_no_network.e_norm[0], end=25.1 s)"
        until: 26
      - says: "freeze on: the first lap below 0.92 of the ghost's"
        check: "mean(run.ansmc.e_norm[0], end=25.1 s) < 0.92 * mean(run.ansmc_no_network.e_norm[0], end=25.1 s)"
        with: {freeze: true}
        until: 26
      - says: "freeze off: from the fourth lap on below 0.68 of the ghost's (as with the freeze)"
        check: "mean(run.ansmc.e_norm[0], start=75.4 s) < 0.68 * mean(run.ansmc_no_network.e_norm[0], start=75.4 s)"
      - says: "kappa_s = 0.10: the first lap about 18 mm without the freeze, about 14 with it"
        check: "mean(run.ansmc.e_norm[0], end=25.1 s) > 17 mm and mean(run.ansmc.e_norm[0], end=25.1 s) < 19.5 mm"
        until: 26
        "on": lesson_values
      - says: "kappa_s = 0.10 with the freeze: first lap about 14 mm"
        check: "mean(run.ansmc.e_norm[0], end=25.1 s) > 13 mm and mean(run.ansmc.e_norm[0], end=25.1 s) < 15 mm"
        with: {freeze: true}
        until: 26
        "on": lesson_values
    tasks:
      - id: why_freeze
        kind: choice
        prompt: |
          With **freeze while saturated** off, why is the first lap worse, although the
          network then learns at more samples, not fewer?
        options:
          - id: windup
            text: >
              While a command sits at its limit the robot cannot do what is asked, so $S$
              stays large whatever $v_N$ is. (51)-(52) keep integrating it: the weights
              wind up like an integrator's, the oversized $v_N$ pushes the commands into
              their limits again a few seconds later, and the weights need laps to unwind.
          - id: clipped
            text: >
              The saturation clips the network's share of the command, so the network
              learns nothing during the approach.
          - id: slower
            text: >
              The paper's laws learn more slowly than the lab's frozen ones, so the network
              is still far from $\Delta$ during the first lap.
          - id: switching
            text: >
              The freeze switch also turns off the switching term $\Gamma\,\mathrm{sign}(S)$,
              which is what the approach needs.
        correct: [windup]
        hints:
          - "Compare the **weight norm** plot over the first 15 s with freeze on and off (reset after each)."
          - >
            With freeze off the weights grow again around t = 5-10 s, long after the
            approach: the commands hit their limits once more, and the **sliding surface S**
            stays several times larger there than with the freeze.
        unlock: {seconds: 60}
experiment:
  system: unicycle
  plant: {robot: pioneer_2dx_4kg}
  slip: {enabled: true}
  controllers:
    ansmc: {kind: ansmc, network: true}
    ansmc_no_network: {kind: ansmc, network: false}
  dt: 0.01
  Ts: 0.1
  duration: 150
  seed: 0
compare: [ansmc, ansmc_no_network]
variants:
  - {path: slip.kappa_s, min: 0.07, max: 0.13, round: 2, show: true,
     label: "Longitudinal slip κ_s of your robot"}
controls:
  - id: network
    label: RBF network
    path: controller.network
    target: ansmc
    widget: toggle
  - id: slip
    label: Wheel slip
    path: slip.enabled
    widget: toggle
  - id: kappa_s
    label: "Longitudinal slip kappa_s"
    path: slip.kappa_s
    widget: slider
    min: 0
    max: 0.3
    step: 0.01
  - id: robot
    label: The real robot
    path: plant.robot
    widget: select
    options:
      - {value: pioneer_2dx_4kg, label: "Pioneer 2DX + 4 kg (the paper)"}
      - {value: pioneer_2dx, label: "Pioneer 2DX (= the controller's model)"}
      - {value: pioneer_3dx, label: "Pioneer 3DX"}
  - id: freeze
    label: Freeze while saturated
    path: controller.freeze_when_saturated
    target: ansmc
    widget: toggle
    help: "not in the paper: off runs (51)-(54) at every sample"
  - id: lambda_w
    label: "Learning rate lambda_w"
    path: controller.lambda_w
    target: ansmc
    widget: slider
    min: 0
    max: 30
    step: 0.5
plots:
  - {id: compensation_x, title: "Network output vs true mismatch, x", signals: ["v_N[0]", "Delta[0]"], unit: "m/s^2", runs: [ansmc]}
  - {id: compensation_y, title: "Network output vs true mismatch, y", signals: ["v_N[1]", "Delta[1]"], unit: "m/s^2", runs: [ansmc]}
  - {id: error_norm, title: "Error norm ||e||", signals: [e_norm], unit: m}
  - {id: surface, title: "Sliding surface S", signals: [S], unit: "m/s"}
  - {id: weights, title: "Weight norm ||w|| + ||phi||", signals: [norm_W], runs: [ansmc]}
numbers:
  - {label: "mean ||e||, whole run", signal: "e_norm[0]", reduce: mean, unit: mm}
  - {label: "mean ||e||, last lap (25 s)", signal: "e_norm[0]", reduce: mean, last: 25.1, unit: mm}
  - {label: "weight norm now", signal: "norm_W[0]", reduce: final, runs: [ansmc]}
