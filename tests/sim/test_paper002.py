"""Paper 002 (Gutierrez, Lewis & Lowe 1998): the flexible-link model and the headline
claims of PD, PID and PD + NN (SPEC.md section 3)."""

import math

import numpy as np
import pytest

from server.experiment import build_simulations
from server.lesson import load_lesson
from sim.plants.flexible_link import (
    FlexibleLinkParams,
    cantilever_roots,
    dynamics,
    energy,
    flexible_link_rhs,
    modal_matrices,
    mode_shapes,
    pinned_frequencies,
    rk4_step,
    system_matrices,
)
from sim.references import Step
from sim.simulate import ParameterError, run
from sim.systems.flexible_link import FlexControllerConfig, FlexibleLinkSimulation

REF_RMS = 0.05 / math.sqrt(2)  # RMS of q_d = 0.05 sin(pi t) [rad]
STEP = Step(np.array([0.05]), np.zeros(1), 0.5)


def _sim(kind, extra=False, reference=None, **ctrl):
    return FlexibleLinkSimulation(
        kind,
        controller=FlexControllerConfig(kind=kind, **ctrl),
        reference=reference,
        extra_friction=extra,
    )


def _rms(res, a, b):
    m = (res.t >= a) & (res.t < b)
    return float(np.sqrt(np.mean(res.signals["e"][m, 0] ** 2)))


def _mean_abs(res, a, b):
    m = (res.t >= a) & (res.t < b)
    return float(np.mean(np.abs(res.signals["e"][m, 0])))


@pytest.fixture(scope="module")
def sine_runs():
    """60 s of the 0.05 sin(pi t) test for every controller, with and without friction."""
    return {
        (kind, extra): run(_sim(kind, extra), 60.0)
        for kind in ("pd", "pid", "nn")
        for extra in (False, True)
    }


@pytest.fixture(scope="module")
def step_runs():
    """60 s of the Fig. 9 step (0.05 rad at t = 0.5 s [A])."""
    return {
        (kind, extra): run(_sim(kind, extra, reference=STEP), 60.0)
        for kind in ("pd", "pid", "nn")
        for extra in (False, True)
    }


# -- the plant ----------------------------------------------------------------------------
def test_modal_matrices_match_the_spec_numbers():
    p = FlexibleLinkParams()
    m = modal_matrices(p)
    np.testing.assert_allclose(
        m["h"], [0.1848, -0.0295, 0.0105], atol=1e-4, err_msg="h_i = int rho A x phi_i dx [kg m]"
    )
    np.testing.assert_allclose(np.diag(m["M_ff"]), 0.1332, atol=1e-4, err_msg="M_ff = m_b/4")
    off = m["M_ff"] - np.diag(np.diag(m["M_ff"]))
    assert np.max(np.abs(off)) < 1e-12, "the clamped-free modes must be M-orthogonal"
    np.testing.assert_allclose(
        np.diag(m["K_ff"]), [13.46, 525.96, 4153.0], rtol=5e-4, err_msg="K_ff [N/m]"
    )
    assert m["J_t"] == pytest.approx(0.764, abs=1e-3)
    clamped = np.sqrt(np.diag(m["K_ff"]) / np.diag(m["M_ff"])) / (2 * math.pi)
    np.testing.assert_allclose(clamped, [1.6, 10.0, 28.1], rtol=1e-12)
    np.testing.assert_allclose(
        pinned_frequencies(p), [1.96, 10.07, 28.12], atol=0.01, err_msg="free-hub frequencies"
    )
    assert p.EI_effective == pytest.approx(7.895, abs=1e-3)


def test_mode_shapes_are_clamped_free_and_tip_normalised():
    roots = cantilever_roots()
    np.testing.assert_allclose(roots, [1.8751, 4.6941, 7.8548], atol=1e-4)
    np.testing.assert_allclose(np.cos(roots) * np.cosh(roots), -1.0, atol=1e-10)
    L = 1.2192
    phi = mode_shapes(np.array([0.0, 1e-6, L]), L)
    np.testing.assert_allclose(phi[0], 0.0, atol=1e-14, err_msg="w(0) = 0 at the hub")
    assert np.all(np.abs(phi[1]) < 1e-9), "zero slope at the clamped hub"
    np.testing.assert_allclose(phi[2], 1.0, rtol=1e-12, err_msg="phi_i(L) = 1")


def test_compiled_right_hand_side_equals_numpy_model():
    p = FlexibleLinkParams()
    M, D, K = system_matrices(p)
    rng = np.random.default_rng(0)
    for extra in (False, True):
        for _ in range(5):
            x = rng.normal(size=8) * np.array([0.1, 0.01, 0.001, 1e-4, 0.5, 0.1, 0.01, 1e-3])
            dx = np.empty(8)
            flexible_link_rhs(
                x, 0.7, np.linalg.inv(M), D, K, p.b_h, p.F_c, p.F_e, p.eps_v, extra, dx
            )
            np.testing.assert_allclose(dx, dynamics(0.0, x, 0.7, p, extra), rtol=1e-12, atol=1e-12)


def test_rk4_conserves_energy_without_damping_and_is_fourth_order():
    p = FlexibleLinkParams(damping_ratios=(0.0, 0.0, 0.0), b_h=0.0, F_c=0.0)
    M, D, K = system_matrices(p)
    Minv = np.linalg.inv(M)
    x0 = np.array([0.0, 0.01, -0.002, 3e-4, 0.2, 0.0, 0.0, 0.0])

    def integrate(h, T=1.0):
        x = x0.copy()
        w = [np.empty(8) for _ in range(5)]
        for _ in range(int(round(T / h))):
            rk4_step(x, 0.0, h, Minv, D, K, 0.0, 0.0, 0.0, 1e-3, False, *w)
        return x

    x = integrate(5e-4)
    e0 = energy(x0, p)
    # RK4 loses (omega h)^6 / 72 of a mode's energy per step: 2000 steps of mode 3
    # (omega_3 h = 0.088) give at most 1.3e-5.
    assert abs(energy(x, p) - e0) / e0 < 2e-5, "free undamped motion must keep its energy"
    err_h = np.abs(integrate(2e-3) - x).max()
    err_h2 = np.abs(integrate(1e-3) - x).max()
    assert 10 < err_h / err_h2 < 20, f"RK4 error ratio {err_h / err_h2:.1f}, expected ~16"


# -- paper claims on the sinusoid -----------------------------------------------------------
@pytest.mark.parametrize("extra", [False, True])
def test_pd_error_is_comparable_to_the_reference(sine_runs, extra):
    ratio = _rms(sine_runs["pd", extra], 10, 60) / REF_RMS
    assert 0.3 < ratio < 1.5, f"PD RMS error is {ratio:.2f} x the reference RMS (Fig. 5)"


def test_higher_pd_gain_shrinks_but_does_not_remove_the_error(sine_runs):
    pd = _rms(sine_runs["pd", False], 10, 60)
    stiff = _rms(run(_sim("pd", Kv=72.0), 20.0), 10, 20)
    assert stiff < 0.8 * pd, f"Kv 36 -> 72: RMS {pd:.4f} -> {stiff:.4f} rad should shrink"
    assert stiff > 0.2 * REF_RMS, f"even Kv = 72 leaves {stiff / REF_RMS:.2f} x reference"


def test_pid_is_worse_than_pd_on_the_sine(sine_runs):
    pd, pid = _rms(sine_runs["pd", False], 10, 60), _rms(sine_runs["pid", False], 10, 60)
    assert pid > 1.03 * pd, f"PID RMS {pid:.4f} rad should exceed PD's {pd:.4f} rad (Fig. 6)"
    # Neither can compensate the extra friction: both keep an error of the reference's size.
    for kind in ("pd", "pid"):
        ratio = _rms(sine_runs[kind, True], 10, 60) / REF_RMS
        assert ratio > 0.5, f"{kind} with extra friction: RMS {ratio:.2f} x reference"


@pytest.mark.parametrize("extra", [False, True])
def test_nn_error_after_20_s_is_below_a_tenth_of_pd(sine_runs, extra):
    nn, pd = _rms(sine_runs["nn", extra], 20, 60), _rms(sine_runs["pd", extra], 20, 60)
    assert nn < 0.1 * pd, f"NN RMS {nn:.5f} rad vs PD {pd:.5f} rad over 20-60 s (Fig. 8)"
    assert nn < 0.1 * REF_RMS, f"NN error {nn / REF_RMS:.3f} x reference: not 'almost zero'"


@pytest.mark.parametrize("extra", [False, True])
def test_nn_learns_within_a_minute(sine_runs, extra):
    res = sine_runs["nn", extra]
    first, later, last = _rms(res, 0, 5), _rms(res, 20, 25), _rms(res, 50, 60)
    assert later < 0.2 * first, f"error 0-5 s {first:.4f} rad, 20-25 s {later:.4f} rad"
    assert last < 0.05 * REF_RMS, f"error after 50 s is {last / REF_RMS:.3f} x reference"


def test_flexible_modes_stay_bounded_on_the_sine(sine_runs):
    for (kind, extra), res in sine_runs.items():
        qf = np.abs(res.signals["q_f"])
        assert np.all(np.isfinite(qf))
        assert qf.max() < 0.05, f"{kind} (extra={extra}): q_f peaks at {qf.max():.3f} rad"


# -- paper claims on the step (Fig. 9) ------------------------------------------------------
@pytest.mark.parametrize("extra", [False, True])
def test_step_nn_has_the_smallest_steady_state_error(step_runs, extra):
    ss = {k: _mean_abs(step_runs[k, extra], 50, 60) for k in ("pd", "pid", "nn")}
    assert ss["nn"] < 0.5 * ss["pid"] and ss["nn"] < 0.5 * ss["pd"], f"mean |e| 50-60 s: {ss}"
    assert ss["nn"] < 0.05 * 0.05, f"NN steady-state error {ss['nn']:.2e} rad of a 0.05 step"


def test_step_pd_error_gets_worse_with_extra_friction_and_pid_overshoots(step_runs):
    without, with_ = (_mean_abs(step_runs["pd", x], 50, 60) for x in (False, True))
    assert with_ > 2 * without, f"PD steady-state error {without:.4f} -> {with_:.4f} rad"
    peak = {k: step_runs[k, False].signals["q"].max() for k in ("pd", "pid")}
    assert peak["pid"] > peak["pd"], f"PID should overshoot more than PD: {peak}"


def test_flexible_modes_decay_after_the_step(step_runs):
    for (kind, extra), res in step_runs.items():
        d = np.abs(res.signals["delta"])
        ring = d[(res.t >= 0.5) & (res.t < 2.5)].max(axis=0)
        late = d[(res.t >= 50) & (res.t < 60)].max(axis=0)
        assert np.all(late < 0.01 * ring), f"{kind} (extra={extra}): modes {ring} -> {late} m"


# -- learning rate against vibration (Sec. III-C) ---------------------------------------------
def test_higher_learning_rates_learn_faster_and_excite_the_modes_more(sine_runs):
    base = sine_runs["nn", False]
    fast = run(_sim("nn", F=100.0, G=100.0), 20.0)
    first = _rms(fast, 0, 10), _rms(base, 0, 10)
    assert first[0] < 0.5 * first[1], f"F = G = 100 should learn faster: 0-10 s RMS {first}"
    peak = [np.abs(r.signals["q_f"][r.t < 20, 1]).max() for r in (base, fast)]
    assert peak[1] > 2 * peak[0], f"q_f2 peak {peak[0]:.2e} -> {peak[1]:.2e} rad"


def test_hardware_learning_rate_is_slower(sine_runs, lessons_dir):
    sims = build_simulations(
        load_lesson(lessons_dir / "p002_learning_rate_vibration.yaml").experiment
    )
    hw = run(sims["nn_hardware"], 60.0)
    assert sims["nn_hardware"].get("controller.F") == 2.0
    assert _rms(hw, 40, 60) > 3 * _rms(sine_runs["nn", False], 40, 60)


# -- the live closed loop ------------------------------------------------------------------
def test_runs_are_deterministic_and_reset_replays():
    a = run(_sim("nn"), 3.0).signals["e"]
    b = run(_sim("nn"), 3.0).signals["e"]
    assert np.array_equal(a, b), "the same settings must give the same run bit for bit"
    sim = _sim("nn", extra=True)
    first = sim.step(2500)
    sim.reset()
    np.testing.assert_array_equal(sim.step(2500), first)


def test_live_stepping_equals_batch():
    batch = run(_sim("pid"), 1.0).signals["q"]
    live_sim = _sim("pid")
    live = np.vstack([live_sim.step(n) for n in (1, 3, 7, 289, 700)])
    np.testing.assert_array_equal(live[:, live_sim.signals["q"].start][:, None], batch)


def test_controller_runs_every_5_ms_and_holds_its_output():
    sim = _sim("nn")
    rows = sim.step(100)
    u = rows[:, sim.signals["tau"].start]
    for k in range(0, 100, 5):
        assert np.all(u[k : k + 5] == u[k]), "u is held (ZOH) between 5 ms samples"
    assert len(np.unique(u[::5])) > 10, "u changes at every sample"


def test_parameter_changes_between_steps_take_effect():
    sim, ref = _sim("nn"), _sim("nn")
    sim.step(1000)
    ref.step(1000)
    sim.set("friction.extra", True)
    sim.set("controller.F", 50)
    sim.set("plant.J_h", 1.0)
    a, b = sim.step(500), ref.step(500)
    assert a[0, 0] == pytest.approx(1.0)
    col = sim.signals["q"].start
    assert not np.allclose(a[:, col], b[:, col]), "the changes must alter the trajectory"
    assert sim.get("friction.extra") is True and sim.get("controller.F") == 50.0
    fr = sim.signals["friction"].start
    assert np.abs(a[:, fr]).max() > np.abs(b[:, fr]).max(), "extra friction adds torque"


def test_bad_parameter_values_are_refused_with_the_path():
    sim = _sim("pd")
    with pytest.raises(ParameterError, match="no parameter"):
        sim.set("controller.F", 3)  # PD has no network
    with pytest.raises(ParameterError, match="controller.Kv"):
        sim.set("controller.Kv", -1)
    with pytest.raises(ParameterError, match="finite"):
        sim.set("plant.K_a", float("nan"))
    sim.set("controller.KpF", 0)
    assert sim.get("controller.KpF").tolist() == [0.0, 0.0]


def test_divergence_is_detected_and_explained():
    res = run(_sim("nn", F=1e4, G=1e4), 10.0)
    assert res.diverged is not None, "learning rates of 1e4 should shake the beam apart"
    assert "F and G" in res.diverged.advice
    for arr in res.signals.values():
        assert np.all(np.isfinite(arr)), "rows returned before the divergence are finite"


def test_body_poses_follow_the_bent_beam():
    sim = _sim("nn")
    sim.set("view.exaggeration", 1.0)
    poses = sim.body_poses()
    assert poses.shape == (len(sim.bodies), 4, 4) and len(sim.bodies) <= 15
    R = poses[:, :3, :3]
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape))
    tip = next(i for i, b in enumerate(sim.bodies) if b.name == "tip")
    np.testing.assert_allclose(poses[tip, :3, 3], [1.2192, 0.0, 0.3], atol=1e-12)
    sim.x[:] = [0.3, 0.02, -0.003, 0.001, 0, 0, 0, 0]
    poses = sim.body_poses()
    c, s, w = math.cos(0.3), math.sin(0.3), 0.02 - 0.003 + 0.001
    np.testing.assert_allclose(
        poses[tip, :3, 3], [1.2192 * c - w * s, 1.2192 * s + w * c, 0.3], atol=1e-12
    )
    assert np.all(poses[:, 2, 3] > 0), "everything above the floor"
