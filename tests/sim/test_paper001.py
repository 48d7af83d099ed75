"""Paper 001 (Rossomando, Soria & Carelli 2013): the headline claims of Sec. 7 and the
behaviour of the live closed loop.  Runs use the spec's dt = 0.01 s and Ts = 0.1 s."""

import numpy as np
import pytest

from server.experiment import build_simulations
from server.lesson import load_lesson
from sim.plants.unicycle import (
    A_POI,
    ROBOTS,
    U_MAX,
    W_MAX,
    X0,
    drift_and_gain,
    output_rate,
    rk4_step,
    unicycle_derivative,
)
from sim.simulate import ParameterError, run
from sim.systems.unicycle import (
    FigureEight,
    UnicycleControllerConfig,
    UnicyclePlantConfig,
    UnicycleSimulation,
)

T_RUN = 150.0  # [s] Figs. 5-6 span 0-150 s
LAP = 2 * np.pi / 0.25  # [s] one figure eight


def _run(kind, slip=True, **ctrl):
    sim = UnicycleSimulation(
        kind,
        plant=UnicyclePlantConfig(slip=slip),
        controller=UnicycleControllerConfig(kind=kind, **ctrl),
    )
    res = run(sim, T_RUN)
    assert res.diverged is None, f"{kind} (slip {slip}) diverged: {res.diverged}"
    return res


@pytest.fixture(scope="module")
def runs():
    out = {}
    for slip in (True, False):
        for kind in ("flc", "martins", "ansmc"):
            out[kind, slip] = _run(kind, slip)
        out["ansmc_no_network", slip] = _run("ansmc", slip, network=False)
    return out


def _mean_error(res) -> float:
    return float(res.signals["e_norm"].mean())


@pytest.mark.parametrize("slip", [True, False], ids=["slip", "no_slip"])
def test_error_norm_ordering_flc_martins_ansmc(runs, slip):
    """Fig. 5: FLC highest, Martins lower, ANSMC lowest (SPEC 2(d)), with and without slip.

    Measured (mean ||e|| over 150 s): slip 39.3 / 38.7 / 7.0 mm, no slip 11.9 / 9.5 / 2.5 mm.
    With slip FLC and Martins are close: slip is kinematic, and Martins compensates only
    the dynamics, which is the paper's point.
    """
    flc, mar, ans = (_mean_error(runs[k, slip]) for k in ("flc", "martins", "ansmc"))
    assert flc >= mar, f"mean ||e||: FLC {flc * 1e3:.2f} mm < Martins {mar * 1e3:.2f} mm"
    assert mar > 2 * ans, f"mean ||e||: Martins {mar * 1e3:.2f} mm not >> ANSMC {ans * 1e3:.2f} mm"


@pytest.mark.parametrize("slip", [True, False], ids=["slip", "no_slip"])
def test_rbf_compensator_lowers_the_error(runs, slip):
    """The RBF network lowers ANSMC's error beyond what the surface and K_S S do
    (SPEC 2(d)); measured 7.0 vs 10.4 mm with slip, 2.5 vs 2.9 mm without."""
    on, off = _mean_error(runs["ansmc", slip]), _mean_error(runs["ansmc_no_network", slip])
    assert on < 0.95 * off, f"mean ||e||: network on {on * 1e3:.2f} mm, off {off * 1e3:.2f} mm"
    last = slice(-int(LAP / 0.01), None)  # the last lap, learning done
    on_l = runs["ansmc", slip].signals["e_norm"][last].mean()
    off_l = runs["ansmc_no_network", slip].signals["e_norm"][last].mean()
    assert on_l < 0.8 * off_l, f"last-lap ||e||: on {on_l * 1e3:.2f} mm, off {off_l * 1e3:.2f} mm"


def _total_variation_per_second(x: np.ndarray, dt: float) -> np.ndarray:
    return np.abs(np.diff(x, axis=0)).sum(axis=0) / (dt * (len(x) - 1))


def _path_commands_tv(t: np.ndarray) -> np.ndarray:
    """Total variation per second of the path's own speed and heading rate: what a
    unicycle tracking the figure eight exactly must vary anyway."""
    _, yd, ydd = FigureEight().evaluate(t)
    speed = np.hypot(yd[:, 0], yd[:, 1])
    turn = (yd[:, 0] * ydd[:, 1] - yd[:, 1] * ydd[:, 0]) / speed**2
    return _total_variation_per_second(np.stack([speed, turn], axis=1), t[1] - t[0])


def test_ansmc_commands_do_not_chatter(runs):
    """Fig. 6: smooth control actions.  After the first lap (the approach transient is
    not chattering) the commands, sampled at Ts = 0.1 s, vary less than twice as much
    per second as the path's own speed and heading rate do (measured 0.15 m/s^2 and
    0.33 rad/s^2 against 0.11 and 0.45).  A switching gain Gamma = 0.05 (50 times the
    paper's) breaks this bound, so the bound can tell chattering apart."""
    Ts = 0.1
    t = np.arange(LAP, T_RUN, Ts)
    bound = 2.0 * _path_commands_tv(t)
    for slip in (True, False):
        tau = runs["ansmc", slip].signals["tau"][int(LAP / 0.01) :: 10]
        tv = _total_variation_per_second(tau, Ts)
        assert np.all(tv < bound), (
            f"slip {slip}: command variation {tv} per s exceeds {bound} (u_ref, w_ref)"
        )
    loud = _run("ansmc", True, Gamma=np.array([0.05, 0.05])).signals["tau"][int(LAP / 0.01) :: 10]
    tv = _total_variation_per_second(loud, Ts)
    assert np.any(tv > bound), f"Gamma = 0.05 should chatter, variation only {tv}"


def test_network_output_follows_the_true_mismatch(runs):
    """v_N learns Delta, the mismatch S_dot sees: after 50 s the residual Delta - v_N is
    under half of Delta (RMS over both channels; measured 0.054 vs 0.148 m/s^2)."""
    res = runs["ansmc", True]
    m = res.t > 50.0
    d, v = res.signals["Delta"][m], res.signals["v_N"][m]
    resid, size = np.sqrt(np.mean((d - v) ** 2)), np.sqrt(np.mean(d**2))
    assert resid < 0.5 * size, f"RMS(Delta - v_N) = {resid:.3f} vs RMS(Delta) = {size:.3f} m/s^2"


def test_mismatch_vanishes_when_model_is_exact():
    sim = UnicycleSimulation("ansmc", plant=UnicyclePlantConfig(robot="pioneer_2dx", slip=False))
    res = run(sim, 60.0)
    tau = res.signals["tau"]
    unsat = (np.abs(tau[:, 0]) < U_MAX) & (np.abs(tau[:, 1]) < W_MAX)
    assert np.max(np.abs(res.signals["Delta"][unsat])) < 1e-12, "Delta must be 0: same model"


def test_commands_respect_the_actuator_limits(runs):
    for (kind, slip), res in runs.items():
        tau = res.signals["tau"]
        assert np.max(np.abs(tau[:, 0])) <= U_MAX, f"{kind}/{slip}: |u_ref| above 0.75 m/s"
        assert np.max(np.abs(tau[:, 1])) <= W_MAX, f"{kind}/{slip}: |w_ref| above 1.745 rad/s"


def test_commands_are_held_between_controller_samples(runs):
    tau = runs["ansmc", True].signals["tau"]
    blocks = tau[: (len(tau) // 10) * 10].reshape(-1, 10, 2)
    assert np.all(blocks == blocks[:, :1, :]), "the command must be constant over each Ts"


def test_drift_and_gain_are_the_second_derivative_of_the_output():
    """y_ddot = A + B v: compare with d/dt of L_f h along the slip-free dynamics."""
    rng = np.random.default_rng(0)
    th = ROBOTS["pioneer_2dx_4kg"]
    A, B, yd, f = np.empty(2), np.empty((2, 2)), np.empty(2), np.empty(5)
    for _ in range(20):
        x = np.concatenate(
            [rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi, 1), rng.normal(0, 0.5, 2)]
        )
        v = rng.normal(0, 0.5, 2)
        drift_and_gain(x, th, A_POI, A, B)
        unicycle_derivative(x, v, th, A_POI, 0.0, 0.0, False, f)
        h = 1e-6
        yp, ym = np.empty(2), np.empty(2)
        output_rate(x + h * f, A_POI, yp)
        output_rate(x - h * f, A_POI, ym)
        np.testing.assert_allclose(
            A + B @ v, (yp - ym) / (2 * h), atol=1e-7, err_msg="A + B v is not d/dt of y_dot"
        )
        output_rate(x, A_POI, yd)
        np.testing.assert_allclose(yd, f[:2], atol=1e-15, err_msg="L_f h is the kinematics")


def test_rk4_is_fourth_order():
    th = ROBOTS["pioneer_2dx_4kg"]
    v = np.array([0.4, 0.8])
    w = [np.empty(5) for _ in range(5)]

    def end(dt):
        x = X0.copy()
        for _ in range(int(round(2.0 / dt))):
            rk4_step(x, v, th, A_POI, 0.1, 0.05, False, dt, *w)
        return x

    fine = end(1e-4)
    e1, e2 = np.abs(end(0.02) - fine).max(), np.abs(end(0.01) - fine).max()
    assert 12 < e1 / e2 < 20, f"halving dt divided the error by {e1 / e2:.1f}, expected ~16"


def test_same_run_bit_for_bit_and_live_equals_batch():
    a = run(UnicycleSimulation("ansmc"), 20.0).signals["pose"]
    b = run(UnicycleSimulation("ansmc"), 20.0).signals["pose"]
    assert np.array_equal(a, b), "the same experiment must replay bit for bit"
    live = UnicycleSimulation("ansmc")
    rows = np.vstack([live.step(n) for n in (1, 7, 33, 459, 1500)])
    batch = run(UnicycleSimulation("ansmc"), 20.0)
    np.testing.assert_array_equal(rows, np.hstack(list(batch.signals.values())))
    live.reset()
    np.testing.assert_array_equal(live.step(2000), rows)


def test_parameter_changes_between_steps_take_effect():
    sim, ref = UnicycleSimulation("ansmc"), UnicycleSimulation("ansmc")
    sim.step(3000)
    ref.step(3000)
    sim.set("controller.network", False)
    a, b = sim.step(500), ref.step(500)
    vn = sim.signals["v_N"].start
    assert np.all(a[10:, vn : vn + 2] == 0.0), "network off: v_N must be 0 after the next sample"
    assert not np.allclose(a, b), "switching the network off must alter the run"
    sim.set("plant.robot", "pioneer_2dx")
    sim.set("slip.enabled", False)
    c = sim.step(500)
    d = sim.signals["Delta"].start
    assert np.max(np.abs(c[10:, d : d + 2])) < 0.5, "the mismatch must shrink with the load off"
    assert sim.get("plant.robot") == "pioneer_2dx" and sim.get("slip.enabled") is False
    sim.set("controller.K_S", 2.0)
    assert sim.get("controller.K_S").tolist() == [2.0, 2.0]


def test_centre_and_width_adaptation_switch():
    off = UnicycleSimulation("ansmc")
    on = UnicycleSimulation(
        "ansmc", controller=UnicycleControllerConfig(lambda_c=0.01, lambda_eta=0.01)
    )
    run(off, 30.0)
    res = run(on, 30.0)
    assert np.array_equal(off.C, UnicycleSimulation("ansmc").C), "centres stay put by default"
    assert not np.array_equal(on.C, off.C) and not np.array_equal(on.ETA, off.ETA)
    assert res.diverged is None and res.signals["e_norm"].mean() < 0.02


def test_bad_parameter_values_are_refused_with_the_path():
    sim = UnicycleSimulation("ansmc")
    with pytest.raises(ParameterError, match="plant.robot"):
        sim.set("plant.robot", "roomba")
    with pytest.raises(ParameterError, match="controller.lambda_w"):
        sim.set("controller.lambda_w", -1.0)
    with pytest.raises(ParameterError, match="no parameter"):
        sim.set("controller.k_xy", 1.0)  # a Martins gain, not on the ANSMC
    with pytest.raises(ParameterError, match="whole multiple"):
        UnicycleSimulation("ansmc", dt=0.03)


def test_divergence_is_detected_and_explained():
    ctrl = UnicycleControllerConfig(lambda_w=100.0, lambda_phi=10.0, freeze_when_saturated=False)
    res = run(UnicycleSimulation("ansmc", controller=ctrl), T_RUN)
    assert res.diverged is not None, "lambda_w = 100, lambda_phi = 10 should blow the weights up"
    assert "lambda_w" in res.diverged.advice
    for arr in res.signals.values():
        assert np.all(np.isfinite(arr)), "rows returned before the divergence are finite"


def test_lessons_build_and_poses_are_rigid_and_on_the_floor(lessons_dir):
    lesson = load_lesson(lessons_dir / "p001_race.yaml")
    for sim in build_simulations(lesson.experiment).values():
        sim.step(1234)
        poses = sim.body_poses()
        assert poses.shape == (len(sim.bodies), 4, 4)
        R = poses[:, :3, :3]
        np.testing.assert_allclose(
            R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-12
        )
        names = [b.name for b in sim.bodies]
        for wheel in ("wheel_left", "wheel_right"):
            b = sim.bodies[names.index(wheel)]
            assert poses[names.index(wheel), 2, 3] == pytest.approx(b.size[0]), "wheel on floor"
        path = sim.bodies[names.index("reference_path")]
        assert path.shape == "line" and all(p[2] == 0.005 for p in path.points)
        marker = poses[names.index("desired_point"), :2, 3]
        y_ref = FigureEight().evaluate(np.array([sim.t]))[0][0]
        np.testing.assert_allclose(marker, y_ref, err_msg="marker not at the desired point")
