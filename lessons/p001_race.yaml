# Paper 001 (Rossomando, Soria & Carelli 2013), Sec. 7, Figs. 4-6: a Pioneer 2DX carrying
# 4 kg follows a figure eight under three controllers that all believe it is unloaded.
# dt: the plant is integrated with RK4 at 0.01 s (the paper gives no step: an assumption,
# docs/models/p001_unicycle.md (d)); the controllers sample at Ts = 0.1 s with a zero-order hold.
# For the instructor (tasks): nothing here is random and the lesson has no variants, so
# every number below is the one every student sees. Mean ||e|| over 50-100 s [mm]:
#                      ANSMC   Martins   FLC
#   paper (slip, 4 kg)   5.7     37.7    38.6
#   slip off, 4 kg       1.0      6.6    10.5    (predict flc_without_slip)
#   slip off, 2DX        0.8      3.5     6.3
# ANSMC Gamma = 0 gives the same 5.6 mm as Gamma = 0.001. RMS of w_ref over 28-42 s
# (find_the_buzz), rad/s: Gamma <= 0.036 -> 0.59-0.66; 0.037 -> 0.85; 0.045 -> 0.92;
# 0.1 -> 1.05 (w_ref then hits its 1.745 rad/s limit). With the real robot = the model
# (2DX) or the 3DX the same RMS stays 0.66-0.69 up to Gamma = 0.1 and passes 0.8 only
# near 0.25; with the controller's model set to the loaded robot it stays at 0.60-0.66
# up to 0.3: the buzz needs a robot that answers faster than the model believes.
# Mean ||e|| over 150 s [mm]: FLC 39.3, Martins 38.7, ANSMC 7.0 (slip off: 11.9, 9.5, 2.5).
# Lap means [mm], slip on: FLC 42.4 then 38.6 every lap; Martins 44.1 38.9 38.0 37.2 36.9
# 36.8; ANSMC 14.0 5.8 5.7 5.6 5.6 5.5. Slip off: Martins 25.6 11.7 8.1 4.9 3.6 2.8.
# Martins' theta_hat_2 ends at 0.199 s (model 0.277, loaded robot 0.137), theta_hat_1 at
# 0.240 (0.304, 0.199), with or without slip. After 50 s RMS v_N,x 0.176 against Delta_x
# 0.198 m/s^2. RMS w_ref 28-42 s: 0.58-0.59 for all three runs at Gamma = 0.001.
title: "Three controllers racing on the figure eight"
order: 10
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
      Pioneer 2DX; the real one carries **4 kg** and its wheels slip. The run starts by
      itself and pauses at 150 s (six laps).
    expect:
      - says: "the figure eight spans x in [-1, 1] m, y in [-2, 0] m and is back at its start after one lap (25.1 s)"
        check: >
          max(run.ansmc.y_ref[0]) > 0.99 m and min(run.ansmc.y_ref[0]) < -0.99 m
          and min(run.ansmc.y_ref[1]) < -1.99 m and max(run.ansmc.y_ref[1]) < 1 mm
          and abs(at(run.ansmc.y_ref[0], 25.13 s)) < 1 cm and abs(at(run.ansmc.y_ref[1], 25.13 s)) < 1 cm
        until: 30
      - says: "the real robot carries the 4 kg and its wheels slip"
        check: >
          control.robot == "pioneer_2dx_4kg" and control.slip == true
          and rms(run.ansmc.slip[0]) > 0.01 and rms(run.ansmc.slip[1]) > 0.005
        until: 30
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

      You can see the difference lap by lap: the FLC repeats the same error every lap
      after the first, Martins' error keeps drifting down slowly, the ANSMC's drops in
      the first lap and stays low.
    expect:
      - says: "Gamma is the paper's 0.001"
        check: "control.gamma == 0.001"
        until: 1
      - says: "the FLC learns nothing: its sixth lap's mean error is within 2 % of its second's"
        check: >
          abs(mean(run.flc.e_norm[0], start=125.6 s) - mean(run.flc.e_norm[0], start=25.1 s, end=50.3 s))
          < 0.02 * mean(run.flc.e_norm[0], start=25.1 s, end=50.3 s)
      - says: "Martins learns the load: its error keeps falling after the first lap, and theta_2 moves at least a third of the way from the model's 0.277 s to the loaded robot's 0.137 s"
        check: >
          mean(run.martins.e_norm[0], start=125.6 s) < 0.97 * mean(run.martins.e_norm[0], start=25.1 s, end=50.3 s)
          and final(run.martins.theta_hat[1]) < 0.23
      - says: "the ANSMC's network learns: after 50 s v_N's RMS is more than half of the true mismatch Delta's (x)"
        check: "rms(run.ansmc.v_N[0], start=50 s) > 0.5 * rms(run.ansmc.Delta[0], start=50 s)"
  - title: "3. Watch the error norm (Fig. 5)"
    text: |
      After the first lap the ANSMC is far below both others. Over the 150 s the mean
      $\|e\|$ is about 39.3 mm (FLC), 38.7 mm (Martins) and 7 mm (ANSMC). FLC and
      Martins are within a few per cent of each other, and that order is not robust:
      start the robot a little elsewhere and it can flip, and from a start heading just
      below zero Martins' estimate winds up while $\omega_{ref}$ saturates and it ends
      far worse than FLC. Only the ANSMC's lead holds in every case the lab tried.
      (Those other starts are not a control of this lesson: the lab's tests try them.)
    expect:
      - says: "mean ||e|| over 150 s: FLC about 39.3 mm, Martins about 38.7 mm, ANSMC about 7 mm"
        check: >
          mean(run.flc.e_norm[0]) > 37 mm and mean(run.flc.e_norm[0]) < 41.5 mm
          and mean(run.martins.e_norm[0]) > 36.5 mm and mean(run.martins.e_norm[0]) < 41 mm
          and mean(run.ansmc.e_norm[0]) > 6 mm and mean(run.ansmc.e_norm[0]) < 8 mm
      - says: "after the first lap the ANSMC is below 0.3 times both others"
        check: >
          mean(run.ansmc.e_norm[0], start=25.1 s) < 0.3 * mean(run.flc.e_norm[0], start=25.1 s)
          and mean(run.ansmc.e_norm[0], start=25.1 s) < 0.3 * mean(run.martins.e_norm[0], start=25.1 s)
      - says: "FLC and Martins are within 5 % of each other over 150 s"
        check: "abs(mean(run.flc.e_norm[0]) - mean(run.martins.e_norm[0])) < 0.05 * mean(run.flc.e_norm[0])"
    tasks:
      - id: why_martins_stalls
        kind: choice
        prompt: |
          Martins' controller adapts six parameters online, yet over six laps it ends
          level with the FLC, which learns nothing. Why does its learning buy so little here?
        options:
          - id: kinematic
            text: >
              Most of the error is the wheel slip, which moves the point of interest
              directly. Martins' six parameters describe only the velocity dynamics
              $\dot u, \dot\omega$, so no estimate $\hat\theta$ can cancel the slip; it can
              only fix the smaller part of the error that the 4 kg load causes.
          - id: too_slow
            text: >
              Its estimator gains $\gamma$ are small: given a few more laps it would
              catch up with the ANSMC.
          - id: switching
            text: >
              It has no switching term: the ANSMC's $\Gamma\,\mathrm{sign}(S)$ is what
              makes it robust to the load and the slip.
          - id: wrong_start
            text: >
              Its estimate starts at the unloaded robot's parameters and cannot move far
              enough to learn the 4 kg.
        correct: [kinematic]
        hints:
          - "Watch Martins' curve in the **error norm** plot from lap to lap: does it keep falling?"
          - "Step 4 lets you test it: switch the slip off and see which controller gains the most."
        unlock: {seconds: 60}
  - title: "4. Switch the slip off"
    text: |
      Toggle **wheel slip** off and press **reset**. Every controller improves, Martins
      most (it can now learn all that is wrong: its mean error over 150 s falls from
      about 39 to about 9.5 mm, and its last lap is a quarter of its second), yet the
      ordering stays: ANSMC about 2.5 mm, Martins about 9.5, FLC about 12. Slip is a
      *kinematic* uncertainty: only the ANSMC's surface and network see it.
    settings: {slip: false}
    expect:
      - says: "slip off, mean ||e|| over 150 s: ANSMC about 2.5 < Martins about 9.5 < FLC about 12 mm"
        check: >
          mean(run.ansmc.e_norm[0]) < 3.5 mm
          and mean(run.martins.e_norm[0]) > 8 mm and mean(run.martins.e_norm[0]) < 11 mm
          and mean(run.flc.e_norm[0]) > 10.5 mm and mean(run.flc.e_norm[0]) < 13.5 mm
          and mean(run.ansmc.e_norm[0]) < mean(run.martins.e_norm[0])
          and mean(run.martins.e_norm[0]) < mean(run.flc.e_norm[0])
      - says: "slip off, Martins keeps learning: its last lap is below 0.4 times its second"
        check: "mean(run.martins.e_norm[0], start=125.6 s) < 0.4 * mean(run.martins.e_norm[0], start=25.1 s, end=50.3 s)"
    tasks:
      - id: flc_without_slip
        kind: predict
        prompt: |
          Before you toggle: with the slip, the FLC's mean error norm over 50-100 s is
          about 38.6 mm. Predict it with **wheel slip off** (the robot still carries the
          4 kg the FLC does not know about).
        answer: "mean(run.flc.e_norm[0], start=50 s, end=100 s)"
        unit: mm
        settings: {slip: false}
        duration: 100
        tolerance: {relative: 0.4}
        hints:
          - >
            Of the two things the FLC's model gets wrong, the 4 kg only change how fast the
            robot's velocity loops answer a command; the slip moves the point of interest
            by 10 % of its speed, all the time, and the FLC has no integral to take it out.
          - "Most of the 38.6 mm is the slip: without it the FLC keeps between a fifth and a third of its error."
        unlock: {seconds: 60}
  - title: "5. Smooth commands (Fig. 6)"
    text: |
      The **commands** plot shows $u_{ref}, \omega_{ref}$ of every run: no chattering,
      because $\Gamma$ is tiny and the network, not the switching term, does the
      compensating. Raise **$\Gamma$** to 0.1 and watch $\omega_{ref}$ start to buzz.

      Between the paper's 0.001 and 0.1 there is a point where the buzz sets in. The
      switching term acts once per controller sample (every 0.1 s) and always with the
      full size $\Gamma$, however small $S$ is. The **numbers** table shows the RMS of
      each run's $\omega_{ref}$ over the last 10 s.
    settings: {gamma: 0.001, robot: pioneer_2dx_4kg, slip: true}
    expect:
      - says: "Gamma = 0.001: RMS of w_ref over 28-42 s below 0.7 rad/s for every run"
        check: >
          rms(run.ansmc.tau[1], start=28 s, end=42 s) < 0.7
          and rms(run.martins.tau[1], start=28 s, end=42 s) < 0.7
          and rms(run.flc.tau[1], start=28 s, end=42 s) < 0.7
        until: 42
      - says: "Gamma = 0.1 buzzes: RMS of the ANSMC's w_ref over 28-42 s above 0.9 rad/s"
        check: "rms(run.ansmc.tau[1], start=28 s, end=42 s) > 0.9"
        with: {gamma: 0.1}
        until: 42
      - says: "the onset lies between 0.03 (still smooth) and 0.045 (buzzing)"
        check: "rms(run.ansmc.tau[1], start=28 s, end=42 s) < 0.7"
        with: {gamma: 0.03}
        until: 42
      - says: "Gamma = 0.045 is above the task's 0.75 rad/s"
        check: "rms(run.ansmc.tau[1], start=28 s, end=42 s) > 0.8"
        with: {gamma: 0.045}
        until: 42
      - says: "the unloaded robot: Gamma = 0.1 still smooth (below 0.75 rad/s)"
        check: "rms(run.ansmc.tau[1], start=28 s, end=42 s) < 0.75"
        with: {gamma: 0.1, robot: pioneer_2dx}
        until: 42
    tasks:
      - id: find_the_buzz
        kind: goal
        prompt: |
          Find where the switching term starts to chatter. Raise **Γ** a little at a time,
          pressing **reset** after each change and letting the run reach t = 42 s, until
          $\omega_{ref}$ buzzes: RMS of the ANSMC's $\omega_{ref}$ over 28-42 s **above
          0.75 rad/s** (it is about 0.60 rad/s with Γ = 0.001), with **Γ below 0.05**
          and the paper's loaded robot (Pioneer 2DX + 4 kg).
        check: >
          rms(run.ansmc.tau[1], start=28 s, end=42 s) > 0.75
          and control.gamma < 0.05 and control.robot == "pioneer_2dx_4kg"
        at: 42
        solution: {gamma: 0.045}
        hints:
          - >
            Watch the **commands** plot during the second lap (t = 30-40 s). Γ = 0.001 is
            smooth and 0.1 buzzes: halve the interval between them each time.
          - "The onset is sharp and lies just below 0.04 on the loaded robot: try 0.045, reset and wait for t = 42 s."
      - id: buzz_without_load
        kind: choice
        prompt: |
          Now select **the real robot: Pioneer 2DX**, the controller's own model, and
          search again. Where does the buzz begin, and why?
        options:
          - id: same
            text: >
              At about the same Γ: the buzz comes from the switching term, and the
              controller is the same whatever robot it drives.
          - id: later
            text: >
              Only at a several times larger Γ: the loaded robot answers a velocity
              command about twice as fast as the controller's model assumes
              ($\theta_2$ = 0.137 s against 0.277 s), so every flip of the sign term
              kicks it twice as hard as designed.
          - id: earlier
            text: >
              Earlier: with no load left to compensate, the switching term is a larger
              part of the command and dominates it.
          - id: never
            text: >
              Never, up to Γ = 0.5: without the load there is nothing left for the
              switching term to react to.
        correct: [later]
        hints:
          - "Try Γ = 0.05, 0.1, 0.2 and 0.3 with the unloaded robot, resetting each time, and watch the second lap."
        unlock: {seconds: 60}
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
numbers:
  - {label: "mean ||e||, whole run", signal: "e_norm[0]", reduce: mean, unit: mm}
  - {label: "mean ||e||, last lap (25 s)", signal: "e_norm[0]", reduce: mean, last: 25.1, unit: mm}
  - {label: "RMS w_ref, last 10 s", signal: "tau[1]", reduce: rms, last: 10, unit: rad/s}
