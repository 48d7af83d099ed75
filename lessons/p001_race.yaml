# Paper 001 (Rossomando, Soria & Carelli 2013), Sec. 7, Figs. 4-6: a Pioneer 2DX carrying
# 4 kg follows a figure eight under three controllers that all believe it is unloaded.
# dt: the plant is integrated with RK4 at 0.01 s as in the paper's simulation (SPEC 0);
# the controllers sample at Ts = 0.1 s with a zero-order hold.
title: "Three controllers racing on the figure eight"
summary: >
  A loaded Pioneer 2DX, 10 % wheel slip and a skid in the turns: feedback linearisation
  on the wrong model, Martins' adaptive dynamic controller and the adaptive neural
  sliding-mode compensator (ANSMC) race side by side on the same figure eight.
paper: "001"
steps:
  - title: "1. The robot and the task"
    text: |
      The yellow dot is the **point of interest** $y = (x_p, y_p)$, $a = 0.2$ m ahead of
      the wheel axle; the green sphere is where it should be, on the figure eight
      $x_{ref} = \sin(0.5 t)$, $y_{ref} = \cos(0.25 t) - 1$ (a lap every 25 s).
      The robot takes velocity commands $u_{ref}, \omega_{ref}$ and answers with the
      first-order dynamics of De La Cruz and Carelli, identified for an **unloaded**
      Pioneer 2DX; the real one carries **4 kg** and its wheels slip.
  - title: "2. Three answers to the same error"
    text: |
      All three see $e = y - y_{ref}$ (actual minus desired).

      - **FLC** (12): $v_{ref} = \hat B^{-1}(\ddot y_{ref} - \hat A - 2\sqrt{k}\,\dot e - k e)$
        with the unloaded model, $k = 4$. No learning.
      - **Martins**: a kinematic law plus a dynamic compensator whose six parameters
        $\hat\theta$ adapt online. It learns the load, but not the slip.
      - **ANSMC**: the FLC plus a sliding surface $S = \dot e + 4e + 4\int e$, a reaching
        term $-K_S S$, a tiny switching term $\Gamma\,\mathrm{sign}(S)$ with $\Gamma = 0.001$,
        and a five-unit RBF network $v_N$ that learns what the model gets wrong.
  - title: "3. Watch the error norm (Fig. 5)"
    text: |
      After the first lap the ANSMC is far below both others. Over the 150 s the mean
      $\|e\|$ is about 39.3 mm (FLC), 38.7 mm (Martins) and 7 mm (ANSMC). FLC and
      Martins are within a few per cent of each other, and that order is not robust:
      start the robot a little elsewhere and it can flip, and from a start heading just
      below zero Martins' estimate winds up while $\omega_{ref}$ saturates and it ends
      far worse than FLC. Only the ANSMC's lead holds in every case the lab tried.
  - title: "4. Switch the slip off"
    text: |
      Toggle **wheel slip** off. Every controller improves, Martins most (it can now
      learn all that is wrong), yet the ordering stays. Slip is a *kinematic*
      uncertainty: only the ANSMC's surface and network see it.
  - title: "5. Smooth commands (Fig. 6)"
    text: |
      The **commands** plot shows $u_{ref}, \omega_{ref}$ of every run: no chattering,
      because $\Gamma$ is tiny and the network, not the switching term, does the
      compensating. Raise **$\Gamma$** to 0.1 and watch $\omega_{ref}$ start to buzz.
experiment:
  system: unicycle
  plant: {robot: pioneer_2dx_4kg}
  slip: {enabled: true, kappa_s: 0.1, kappa_lat: 0.05}
  reference: {kind: figure_eight, R: 1.0, w: 0.25}
  controllers:
    ansmc: {kind: ansmc, nominal: pioneer_2dx}
    martins: {kind: martins, nominal: pioneer_2dx}
    flc: {kind: flc, nominal: pioneer_2dx}
  dt: 0.01
  Ts: 0.1
  duration: 150
  seed: 0
compare: [ansmc, martins, flc]
controls:
  - id: slip
    label: Wheel slip
    path: slip.enabled
    widget: toggle
  - id: robot
    label: The real robot
    path: plant.robot
    widget: select
    options:
      - {value: pioneer_2dx_4kg, label: "Pioneer 2DX + 4 kg (the paper)"}
      - {value: pioneer_2dx, label: "Pioneer 2DX (= the controllers' model)"}
      - {value: pioneer_3dx, label: "Pioneer 3DX"}
  - id: gamma
    label: "Switching gain Gamma (ANSMC)"
    path: controller.Gamma
    target: ansmc
    widget: slider
    min: 0
    max: 0.5
    step: 0.001
    unit: "m/s^2"
    help: "the paper uses 0.001"
plots:
  - {id: error_norm, title: "Error norm ||e|| (Fig. 5)", signals: [e_norm], unit: m}
  - {id: error, title: "Error e = y - y_ref", signals: [e], unit: m}
  - {id: commands, title: "Velocity commands u_ref, w_ref (Fig. 6)", signals: [tau], unit: "m/s, rad/s"}
