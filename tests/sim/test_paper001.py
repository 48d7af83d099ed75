"""Paper 001 (Rossomando, Soria & Carelli 2013): the claims of Sec. 7 and the checks
particular to this closed loop (the generic contract is tests/test_conformance.py).
Runs use the lab's dt = 0.01 s and Ts = 0.1 s over the 150 s of Figs. 5-6; the model,
its assumptions and what these tests measure: docs/models/p001_unicycle.md.

Nothing in this system is random (the seed changes nothing), so a claim is checked over
draws of what the paper leaves open instead: ``uncertain(seed)`` moves the start by up
to 0.1 m and 0.3 rad from the default x(0) and draws the slip kappa_s in [0.05, 0.15],
kappa_lat in [0.025, 0.075] s; seed 0 is the defaults.  SEEDS: ten draws.
"""

from typing import Any

import numpy as np
import pytest

from adaptlab.sim.plants.unicycle import (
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
from adaptlab.sim.references.unicycle import FigureEight
from adaptlab.sim.simulate import WEIGHTS, ParameterError, run
from adaptlab.sim.systems.unicycle import UnicycleSimulation

T_RUN = 150.0  # [s] Figs. 5-6 span 0-150 s
DT, TS = 0.01, 0.1
LAP = FigureEight().lap  # [s] one figure eight
N_LAP = int(LAP / DT)
SEEDS = range(10)
RUNS = {  # run name -> (controller kind, values)
    "flc": ("flc", {}),
    "martins": ("martins", {}),
    "ansmc": ("ansmc", {}),
    "ansmc_no_network": ("ansmc", {"controller.network": False}),
    "ansmc_no_freeze": ("ansmc", {"controller.freeze_when_saturated": False}),
}


def uncertain(seed: int) -> dict[str, Any]:
    """The start and the slip, drawn from ``seed`` (seed 0: the defaults)."""
    if seed == 0:
        return {}
    rng = np.random.default_rng(seed)
    x0 = X0.copy()
    x0[:2] += rng.uniform(-0.1, 0.1, 2)
    x0[2] += rng.uniform(-0.3, 0.3)
    return {"plant.x0": x0, "slip.kappa_s": rng.uniform(0.05, 0.15),
            "slip.kappa_lat": rng.uniform(0.025, 0.075)}  # fmt: skip


def _sim(kind: str, values: dict[str, Any] | None = None, **kw: Any) -> UnicycleSimulation:
    return UnicycleSimulation(kind, controller=kind, values=values, **kw)


def _run(kind: str, values: dict[str, Any], duration: float = T_RUN):
    res = run(_sim(kind, values), duration)
    assert res.diverged is None, f"{kind} {values} diverged: {res.diverged}"
    return res


KEEP = ("e_norm", "tau", "Delta", "v_N", "norm_W", "theta_hat")


@pytest.fixture(scope="module")
def runs() -> dict[tuple[str, int, bool], dict[str, np.ndarray]]:
    """(run name, seed, slip) -> the signals of KEEP over 150 s."""
    out = {}
    for slip in (True, False):
        for seed in SEEDS:
            for name, (kind, values) in RUNS.items():
                res = _run(kind, {**uncertain(seed), "slip.enabled": slip, **values})
                out[name, seed, slip] = {s: res.signals[s] for s in KEEP}
    return out


def _mean(runs, name, seed, slip, rows=slice(None)) -> float:
    return float(runs[name, seed, slip]["e_norm"][rows].mean())


def _wound_up(runs, seed, slip) -> bool:
    """Martins' theta_hat_2 left 5 times its start (the estimate wound up)."""
    th2 = runs["martins", seed, slip]["theta_hat"][:, 1]
    return bool(np.max(np.abs(th2)) > 5 * ROBOTS["pioneer_2dx"][1])


@pytest.mark.parametrize(("slip", "factor"), [(True, 0.3), (False, 0.5)], ids=["slip", "no_slip"])
def test_ansmc_error_is_far_below_flc_and_martins(runs, slip, factor):
    """Fig. 5, the robust part: the ANSMC's mean ||e|| over 150 s is below 0.3 (slip) or
    0.5 (no slip) times the better of FLC and Martins, in each of the 10 draws.
    Measured: at most 0.22 with slip (seed 0: 7.0 vs 38.7 mm), 0.37 without."""
    for seed in SEEDS:
        ans = _mean(runs, "ansmc", seed, slip)
        best = min(_mean(runs, "flc", seed, slip), _mean(runs, "martins", seed, slip))
        assert ans < factor * best, f"seed {seed}: ANSMC {ans * 1e3:.2f} mm, best {best * 1e3:.2f}"


def test_flc_and_martins_as_they_really_are(runs):
    """Fig. 5 orders FLC above Martins; here that order is not robust, so this asserts
    what is true.  With slip, where Martins' estimate stays bounded (8 of the 10 draws)
    the two mean errors are within 10 % of each other (FLC / Martins measured 0.97 to
    1.05; FLC is the higher in 7 of them, seed 0: 39.3 vs 38.7 mm): slip is kinematic
    and Martins compensates only the dynamics.  Without slip Martins is clearly the
    better, by more than 5 % (measured FLC / Martins >= 1.10).  In the other draws the
    estimate theta_hat_2 winds up while w_ref saturates on the approach and Martins ends
    worse than FLC, by more than 1.5 times (measured 1.9 to 6.1)."""
    bounded = [s for s in SEEDS if not _wound_up(runs, s, True)]
    assert len(bounded) >= 6, f"Martins wound up in draws {set(SEEDS) - set(bounded)}"
    for seed in SEEDS:
        for slip in (True, False):
            flc, mar = _mean(runs, "flc", seed, slip), _mean(runs, "martins", seed, slip)
            where = f"seed {seed}, slip {slip}: FLC {flc * 1e3:.2f} mm, Martins {mar * 1e3:.2f}"
            if _wound_up(runs, seed, slip):
                assert mar > 1.5 * flc, where
            elif slip:
                assert abs(flc / mar - 1.0) < 0.10, where
            else:
                assert flc > 1.05 * mar, where


def test_martins_estimate_winds_up_from_a_heading_below_zero():
    """The wind-up of the test above, from the default start turned by -0.1 rad: theta_hat_2
    grows past 10 times its start, w_ref saturates over 90 % of the run, and Martins'
    mean ||e|| ends above 1.5 times FLC's (measured 90 vs 39 mm)."""
    x0 = X0.copy()
    x0[2] = -0.1
    mar, flc = _run("martins", {"plant.x0": x0}), _run("flc", {"plant.x0": x0})
    assert np.max(mar.signals["theta_hat"][:, 1]) > 10 * ROBOTS["pioneer_2dx"][1]
    assert np.mean(np.abs(mar.signals["tau"][:, 1]) >= W_MAX) > 0.9
    assert mar.signals["e_norm"].mean() > 1.5 * flc.signals["e_norm"].mean()


@pytest.mark.parametrize(("slip", "whole", "last"), [(True, 0.85, 0.75), (False, 0.95, 0.6)],
                         ids=["slip", "no_slip"])  # fmt: skip
def test_rbf_compensator_lowers_the_error(runs, slip, whole, last):
    """The RBF network lowers the ANSMC's error beyond what the surface and K_S S do
    (docs/models/p001_unicycle.md (g)), in each of the 10 draws: network on / off below
    0.85 with slip and 0.95 without over 150 s (measured at most 0.78 and 0.90; seed 0:
    7.0 vs 10.4 mm, 2.5 vs 2.9 mm), and on the last lap, learning done, below 0.75 and
    0.6 (measured 0.65, 0.48)."""
    for seed in SEEDS:
        on, off = _mean(runs, "ansmc", seed, slip), _mean(runs, "ansmc_no_network", seed, slip)
        assert on < whole * off, f"seed {seed}: on {on * 1e3:.2f} mm, off {off * 1e3:.2f} mm"
        tail = slice(-N_LAP, None)
        on_l = _mean(runs, "ansmc", seed, slip, tail)
        off_l = _mean(runs, "ansmc_no_network", seed, slip, tail)
        assert on_l < last * off_l, f"seed {seed}: last lap {on_l * 1e3:.2f}, {off_l * 1e3:.2f} mm"


def _total_variation_per_second(x: np.ndarray, dt: float) -> np.ndarray:
    return np.abs(np.diff(x, axis=0)).sum(axis=0) / (dt * (len(x) - 1))


def _path_commands_tv(t: np.ndarray) -> np.ndarray:
    """Total variation per second of the path's own speed and heading rate: what a
    unicycle tracking the figure eight exactly must vary anyway."""
    _, yd, ydd = FigureEight().evaluate(t)
    speed = np.hypot(yd[:, 0], yd[:, 1])
    turn = (yd[:, 0] * ydd[:, 1] - yd[:, 1] * ydd[:, 0]) / speed**2
    return _total_variation_per_second(np.stack([speed, turn], axis=1), t[1] - t[0])


def _command_tv(tau: np.ndarray) -> np.ndarray:
    """Total variation per second of the commands after the first lap, at Ts."""
    return _total_variation_per_second(tau[N_LAP :: int(TS / DT)], TS)


def test_ansmc_commands_do_not_chatter(runs):
    """Fig. 6: smooth control actions.  After the first lap (the approach transient is
    not chattering) the commands, sampled at Ts, vary less than twice as much per second
    as the path's own speed and heading rate (0.11 m/s^2, 0.45 rad/s^2), in each of the
    10 draws with and without slip (measured at most 0.16 and 0.33).  A switching gain
    Gamma = 0.05 (50 times the paper's) breaks this bound, so it can tell chattering."""
    bound = 2.0 * _path_commands_tv(np.arange(LAP, T_RUN, TS))
    for (name, seed, slip), sig in runs.items():
        if name == "ansmc":
            tv = _command_tv(sig["tau"])
            assert np.all(tv < bound), f"seed {seed}, slip {slip}: variation {tv} > {bound}"
    loud = _run("ansmc", {"controller.Gamma": 0.05}).signals["tau"]
    assert np.any(_command_tv(loud) > bound), "Gamma = 0.05 should chatter"


def test_network_output_follows_the_true_mismatch(runs):
    """v_N learns Delta, the mismatch S_dot sees: with slip, after 50 s the residual
    Delta - v_N is under half of Delta (RMS over both channels) in each of the 10 draws
    (measured 0.31 to 0.47 of it; seed 0: 0.054 vs 0.148 m/s^2)."""
    m = slice(int(50.0 / DT), None)
    for seed in SEEDS:
        d, v = runs["ansmc", seed, True]["Delta"][m], runs["ansmc", seed, True]["v_N"][m]
        resid, size = np.sqrt(np.mean((d - v) ** 2)), np.sqrt(np.mean(d**2))
        assert resid < 0.5 * size, f"seed {seed}: RMS(Delta - v_N) {resid:.3f}, Delta {size:.3f}"


def test_without_the_freeze_the_weights_grow_and_the_ansmc_still_leads(runs):
    """controller.freeze_when_saturated (not in the paper) off runs (51)-(54) at every
    sample, also while the approach saturates a command: in each of the 10 draws the
    weights grow larger (peak ||w|| + ||phi|| above 1.3 times the frozen run's, measured
    1.35 to 4.4) and the ANSMC's mean ||e|| is still below 0.8 times the better of FLC and
    Martins (measured at most 0.31 with slip, 0.62 without, against 0.22 and 0.37 with
    the freeze)."""
    for seed in SEEDS:
        for slip in (True, False):
            free, frozen = runs["ansmc_no_freeze", seed, slip], runs["ansmc", seed, slip]
            assert free["norm_W"].max() > 1.3 * frozen["norm_W"].max(), (seed, slip)
            best = min(_mean(runs, "flc", seed, slip), _mean(runs, "martins", seed, slip))
            assert _mean(runs, "ansmc_no_freeze", seed, slip) < 0.8 * best, (seed, slip)


def test_mismatch_vanishes_when_model_is_exact():
    res = _run("ansmc", {"plant.robot": "pioneer_2dx", "slip.enabled": False}, 60.0)
    tau = res.signals["tau"]
    unsat = (np.abs(tau[:, 0]) < U_MAX) & (np.abs(tau[:, 1]) < W_MAX)
    assert np.max(np.abs(res.signals["Delta"][unsat])) < 1e-12, "Delta must be 0: same model"


def test_commands_respect_the_actuator_limits(runs):
    for (name, seed, slip), sig in runs.items():
        tau = sig["tau"]
        assert np.max(np.abs(tau[:, 0])) <= U_MAX, f"{name}/{seed}/{slip}: |u_ref| above limit"
        assert np.max(np.abs(tau[:, 1])) <= W_MAX, f"{name}/{seed}/{slip}: |w_ref| above limit"


def test_commands_are_held_between_controller_samples(runs):
    tau = runs["ansmc", 0, True]["tau"]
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


def test_switching_the_network_and_the_load_between_steps():
    """The network off zeroes v_N from the next controller sample; the true robot made
    equal to the model (and no slip) shrinks the mismatch Delta."""
    sim = _sim("ansmc")
    sim.step(3000)
    sim.set("controller.network", False)
    vn = sim.signals["v_N"].start
    assert np.all(sim.step(500)[10:, vn : vn + 2] == 0.0), "network off: v_N must be 0"
    sim.set("plant.robot", "pioneer_2dx")
    sim.set("slip.enabled", False)
    d = sim.signals["Delta"].start
    assert np.max(np.abs(sim.step(500)[10:, d : d + 2])) < 0.5, "the mismatch must shrink"


def test_centre_and_width_adaptation_switch():
    off = _sim("ansmc")
    on = _sim("ansmc", {"controller.lambda_c": 0.01, "controller.lambda_eta": 0.01})
    run(off, 30.0)
    res = run(on, 30.0)
    assert np.array_equal(off.C, _sim("ansmc").C), "centres stay put by default"
    assert not np.array_equal(on.C, off.C) and not np.array_equal(on.ETA, off.ETA)
    assert res.diverged is None and res.signals["e_norm"].mean() < 0.02


def test_a_sample_time_that_is_not_a_whole_number_of_steps_is_refused():
    with pytest.raises(ParameterError, match="whole multiple"):
        _sim("ansmc", dt=0.03)
    with pytest.raises(ParameterError, match="whole multiple"):
        _sim("flc", {"Ts": 0.105})


def test_paper_literal_learning_blows_up_at_high_rates():
    """With the freeze off, lambda_w = 100 and lambda_phi = 10 blow the weights up: the
    kernel stops with WEIGHTS, names lambda_w, and the rows before are finite."""
    res = run(_sim("ansmc", {"controller.lambda_w": 100.0, "controller.lambda_phi": 10.0,
                             "controller.freeze_when_saturated": False}), T_RUN)  # fmt: skip
    assert res.diverged is not None, "the weights should have blown up"
    assert "lambda_w" in res.diverged.advice and "grew without bound" in res.diverged.message
    assert WEIGHTS in UnicycleSimulation.STOPS
    for arr in res.signals.values():
        assert np.all(np.isfinite(arr)), "rows returned before the divergence are finite"


def test_the_robot_stands_on_the_floor_and_the_marker_on_the_path():
    sim = _sim("martins")
    sim.step(1234)
    poses = sim.body_poses()
    names = [b.name for b in sim.bodies]
    for wheel in ("wheel_left", "wheel_right"):
        b = sim.bodies[names.index(wheel)]
        assert poses[names.index(wheel), 2, 3] == pytest.approx(b.size[0]), "wheel on floor"
    path = sim.bodies[names.index("reference_path")]
    assert path.shape == "line" and all(p[2] == 0.005 for p in path.points)
    marker = poses[names.index("desired_point"), :2, 3]
    y_ref = FigureEight().evaluate(np.array([sim.t]))[0][0]
    np.testing.assert_allclose(marker, y_ref, err_msg="marker not at the desired point")
