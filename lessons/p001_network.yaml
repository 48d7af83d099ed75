# Paper 001 (Rossomando, Soria & Carelli 2013): what the RBF compensator of the ANSMC learns.
# dt = 0.01 s as in the paper's simulation (see p001_race.yaml); the controllers sample at 0.1 s.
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
  - title: "6. Learning while a command saturates"
    text: |
      The lab pauses (51)-(54) at samples where a command hits its limit: an addition the
      paper does not have (it does not treat saturation). Switch **freeze while saturated**
      off and reset to run the paper's laws at every sample: on the approach the network
      also learns the gap between the command asked for and the one applied, its weights
      grow about three times larger and the first lap's error rises from about 14 to
      18 mm; the later laps are nearly the same.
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
