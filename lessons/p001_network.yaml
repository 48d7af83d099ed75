# Paper 001 (Rossomando, Soria & Carelli 2013): what the RBF compensator of the ANSMC learns.
# dt = 0.01 s as in the paper's simulation (see p001_race.yaml); the controllers sample at 0.1 s.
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
title: "What does the network compensate?"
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
      lesson's text are for the paper model's $\kappa_s = 0.10$.
  - title: "2. The network"
    text: |
      $v_{N,i} = \hat w_i^T \xi(z) + \sum_j \hat\varphi_{ij}^T \xi(z)\, v_{ref,j}$ with five
      Gaussians $\xi_l = e^{-\eta_l^2 \|z - c_l\|^2}$ on the robot's velocities $z = (u, \omega)$,
      learning by $\dot{\hat w}_i = \lambda_w S_i\,\xi$ (51) and
      $\dot{\hat\varphi}_{ij} = \lambda_\varphi S_i\,\xi\, v_{ref,j}$ (52).
      Watch the plot **network output vs true mismatch**: $v_N$ (solid) grows into $\Delta$.
      It never matches it exactly: five units on $(u, \omega)$ cannot know the heading
      on which the slip depends, and the surface and $K_S S$ mop up the rest.
  - title: "3. Network off"
    text: |
      Toggle the **RBF network** off in the solid run: $v_N = 0$ and the error norm rises
      towards the ghost's (the same controller, network off from the start). Toggle it on
      again: the weights were frozen, not forgotten.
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
      Select the **real robot** equal to the model (Pioneer 2DX) and switch **wheel slip**
      off: $\Delta$ nearly vanishes and so does $v_N$'s work. Put the 4 kg back, or the
      slip, and the network has something to learn again. Raising **slip** $\kappa_s$
      makes it harder; watch the error.
  - title: "5. Learning rate"
    text: |
      $\lambda_w$ sets how fast the network follows; the spec's range is 2 to 5 and the
      lesson starts at 5. Try 2 and reset: the error settles higher (about 7.4 mm per lap
      against 5.6 mm). Faster learning helps up to a point: 20 settles near 4.6 mm, but
      at 30 the first lap is worse again, as the network chases the approach transient.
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
      grow about three times larger and the first lap's error rises from about 14 to
      18 mm; the later laps are nearly the same.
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
