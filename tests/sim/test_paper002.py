"""Paper 002 (Gutierrez, Lewis & Lowe 1998): the flexible-link model and the headline
claims of PD, PID and PD + NN (docs/models/p002_flexible_link.md (g)), each over the 6
seeds of SEEDS (the assumed test-bed data perturbed, see below) with the margin its
docstring states. The generic Simulation contract is tests/test_conformance.py's."""

import math

import numpy as np
import pytest

from adaptlab.server.lesson import load_lesson
from adaptlab.server.simulations import build_simulations
from adaptlab.sim.plants.flexible_link import (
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
from adaptlab.sim.references import Step
from adaptlab.sim.simulate import ParameterError, run
from adaptlab.sim.systems.flexible_link import TABLE, FlexibleLinkSimulation

REF_RMS = 0.05 / math.sqrt(2)  # RMS of q_d = 0.05 sin(pi t) [rad]
STEP = Step(np.array([0.05]), np.zeros(1), 0.5)

# The closed loop has no randomness (all weights start at zero [P]), so the seed changes
# nothing (test_the_seed_changes_nothing). What the claims can depend on is the test-bed
# data the paper does not give, the assumptions [A] listed in
# docs/models/p002_flexible_link.md (d): a claim test runs every seed of SEEDS, where seed
# 0 is the default values and seed s > 0 scales each assumed value below by its own factor
# U(0.8, 1.2) drawn from default_rng(s).
SEEDS = range(6)
ASSUMED = ("plant.J_h", "plant.K_a", "plant.damping_ratio", "friction.b_h", "friction.F_c",
           "friction.F_e")  # fmt: skip


def _assumed(seed):
    if seed == 0:
        return {}
    f = np.random.default_rng(seed).uniform(0.8, 1.2, len(ASSUMED))
    return {path: TABLE.default(path) * x for path, x in zip(ASSUMED, f, strict=True)}


def _sim(kind, extra=False, reference=None, seed=0, **ctrl):
    values = {**_assumed(seed), "friction.extra": extra}
    values.update({f"controller.{k}": v for k, v in ctrl.items()})
    return FlexibleLinkSimulation(kind, controller=kind, values=values, reference=reference,
                                  seed=seed)  # fmt: skip


def _rms(res, a, b):
    m = (res.t >= a) & (res.t < b)
    return float(np.sqrt(np.mean(res.signals["e"][m, 0] ** 2)))


def _mean_abs(res, a, b):
    m = (res.t >= a) & (res.t < b)
    return float(np.mean(np.abs(res.signals["e"][m, 0])))


def _per_seed(fn):
    """fn(seed) for every seed of SEEDS, and the values as text for a failure message."""
    values = [fn(seed) for seed in SEEDS]
    return np.array(values), "per seed " + ", ".join(f"{v:.4g}" for v in values)


@pytest.fixture(scope="module")
def sine_runs():
    """60 s of the 0.05 sin(pi t) test for every controller, with and without friction,
    for every seed: {(kind, extra, seed): Result}."""
    return {
        (kind, extra, seed): run(_sim(kind, extra, seed=seed), 60.0)
        for kind in ("pd", "pid", "nn")
        for extra in (False, True)
        for seed in SEEDS
    }


@pytest.fixture(scope="module")
def step_runs():
    """60 s of the Fig. 9 step (0.05 rad at t = 0.5 s [A]), as ``sine_runs``."""
    return {
        (kind, extra, seed): run(_sim(kind, extra, reference=STEP, seed=seed), 60.0)
        for kind in ("pd", "pid", "nn")
        for extra in (False, True)
        for seed in SEEDS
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
    """Fig. 5: the PD RMS error over 10-60 s lies within 0.6 .. 1.2 times the reference's
    RMS, for all 6 seeds (measured 0.82 .. 0.91 without, 0.99 .. 1.00 with extra
    friction)."""
    ratio, got = _per_seed(lambda s: _rms(sine_runs["pd", extra, s], 10, 60) / REF_RMS)
    assert np.all((ratio > 0.6) & (ratio < 1.2)), f"PD RMS / reference RMS {got}"


def test_higher_pd_gain_shrinks_but_does_not_remove_the_error(sine_runs):
    """Doubling Kv to 72 shrinks the PD RMS error to below 0.8 of Kv = 36's, but leaves
    more than 0.3 of the reference's RMS, for all 6 seeds (measured 0.59 .. 0.66 and
    0.49 .. 0.61)."""
    stiff = {s: _rms(run(_sim("pd", seed=s, Kv=72.0), 20.0), 10, 20) for s in SEEDS}
    shrink, got = _per_seed(lambda s: stiff[s] / _rms(sine_runs["pd", False, s], 10, 60))
    assert np.all(shrink < 0.8), f"Kv 36 -> 72: RMS ratio {got}"
    left, got = _per_seed(lambda s: stiff[s] / REF_RMS)
    assert np.all(left > 0.3), f"Kv = 72: RMS / reference RMS {got}"


def test_pid_is_worse_than_pd_on_the_sine(sine_runs):
    """Fig. 6: the PID RMS error over 10-60 s exceeds the PD's by more than 3 %, for all 6
    seeds (measured 5 .. 11 %: the paper's "a little larger"); with the extra friction
    both keep more than 0.8 of the reference's RMS (measured 0.99 .. 1.00)."""
    worse, got = _per_seed(
        lambda s: _rms(sine_runs["pid", False, s], 10, 60) / _rms(sine_runs["pd", False, s], 10, 60)
    )
    assert np.all(worse > 1.03), f"PID RMS / PD RMS {got}"
    for kind in ("pd", "pid"):
        ratio, got = _per_seed(lambda s, k=kind: _rms(sine_runs[k, True, s], 10, 60) / REF_RMS)
        assert np.all(ratio > 0.8), f"{kind} with extra friction: RMS / reference RMS {got}"


@pytest.mark.parametrize("extra", [False, True])
def test_nn_error_after_20_s_is_below_a_tenth_of_pd(sine_runs, extra):
    """Fig. 8: over 20-60 s the NN RMS error is below 0.1 of the PD's and below 0.1 of the
    reference's RMS, for all 6 seeds (measured 0.043 .. 0.074 and 0.043 .. 0.063)."""
    vs_pd, got = _per_seed(
        lambda s: _rms(sine_runs["nn", extra, s], 20, 60) / _rms(sine_runs["pd", extra, s], 20, 60)
    )
    assert np.all(vs_pd < 0.1), f"NN RMS / PD RMS over 20-60 s {got}"
    vs_ref, got = _per_seed(lambda s: _rms(sine_runs["nn", extra, s], 20, 60) / REF_RMS)
    assert np.all(vs_ref < 0.1), f"NN RMS / reference RMS over 20-60 s {got}"


@pytest.mark.parametrize("extra", [False, True])
def test_nn_learns_within_a_minute(sine_runs, extra):
    """Figs. 7, 8: the NN RMS error over 20-25 s is below 0.2 of that over 0-5 s, and over
    50-60 s below 0.05 of the reference's RMS, for all 6 seeds (measured 0.057 .. 0.16 and
    0.020 .. 0.035)."""
    drop, got = _per_seed(
        lambda s: _rms(sine_runs["nn", extra, s], 20, 25) / _rms(sine_runs["nn", extra, s], 0, 5)
    )
    assert np.all(drop < 0.2), f"RMS 20-25 s / RMS 0-5 s {got}"
    last, got = _per_seed(lambda s: _rms(sine_runs["nn", extra, s], 50, 60) / REF_RMS)
    assert np.all(last < 0.05), f"RMS 50-60 s / reference RMS {got}"


def test_flexible_modes_stay_bounded_on_the_sine(sine_runs):
    """Every controller, with and without extra friction, all 6 seeds: |q_f| stays below
    0.05 rad (measured at most 0.026 rad)."""
    for (kind, extra, seed), res in sine_runs.items():
        qf = np.abs(res.signals["q_f"])
        assert np.all(np.isfinite(qf))
        assert qf.max() < 0.05, f"{kind} (extra={extra}, seed {seed}): q_f peaks at {qf.max():.3f}"


# -- paper claims on the step (Fig. 9) ------------------------------------------------------
@pytest.mark.parametrize("extra", [False, True])
def test_step_nn_has_the_smallest_steady_state_error(step_runs, extra):
    """Fig. 9(e), (f): the NN's mean |e| over 50-60 s is below 0.7 of the PID's, below 0.3
    of the PD's and below 5 % of the step, for all 6 seeds (measured 0.14 .. 0.54,
    0.05 .. 0.15 and 0.4 .. 2.9 %). The paper shows it "almost zero"; against the PID,
    which also removes a constant error, the lead is a factor 2 to 7, not more."""

    def ss(kind, s):
        return _mean_abs(step_runs[kind, extra, s], 50, 60)

    vs_pid, got = _per_seed(lambda s: ss("nn", s) / ss("pid", s))
    assert np.all(vs_pid < 0.7), f"NN / PID steady-state error {got}"
    vs_pd, got = _per_seed(lambda s: ss("nn", s) / ss("pd", s))
    assert np.all(vs_pd < 0.3), f"NN / PD steady-state error {got}"
    of_step, got = _per_seed(lambda s: ss("nn", s) / 0.05)
    assert np.all(of_step < 0.05), f"NN steady-state error / step {got}"


def test_step_pd_error_gets_worse_with_extra_friction_and_pid_overshoots(step_runs):
    """Fig. 9(c), (d): the extra friction more than doubles the PD's mean |e| over 50-60 s
    (measured x3.8 .. x9.3), and the PID's peak angle exceeds the PD's by more than 5 %
    (measured 11 .. 26 %), for all 6 seeds."""
    worse, got = _per_seed(lambda s: _mean_abs(step_runs["pd", True, s], 50, 60)
                           / _mean_abs(step_runs["pd", False, s], 50, 60))  # fmt: skip
    assert np.all(worse > 2), f"PD steady-state error with / without extra friction {got}"
    peak, got = _per_seed(lambda s: step_runs["pid", False, s].signals["q"].max()
                          / step_runs["pd", False, s].signals["q"].max())  # fmt: skip
    assert np.all(peak > 1.05), f"PID peak / PD peak {got}"


def test_flexible_modes_decay_after_the_step(step_runs):
    """Every controller, with and without extra friction, all 6 seeds: the modes' peak over
    50-60 s is below 0.01 of their ringing over 0.5-2.5 s (measured at most 0.0012)."""
    for (kind, extra, seed), res in step_runs.items():
        d = np.abs(res.signals["delta"])
        ring = d[(res.t >= 0.5) & (res.t < 2.5)].max(axis=0)
        late = d[(res.t >= 50) & (res.t < 60)].max(axis=0)
        assert np.all(late < 0.01 * ring), f"{kind} (extra={extra}, seed {seed}): {ring} -> {late}"


# -- learning rate against vibration (Sec. III-C) ---------------------------------------------
def test_higher_learning_rates_learn_faster_and_excite_the_modes_more(sine_runs):
    """Sec. III-C: with F = G = 100 the RMS error over 0-10 s is below 0.5 of F = G = 20's,
    and the peak |q_f2| over 0-20 s more than 3 times larger, for all 6 seeds (measured
    0.35 .. 0.41 and x4.3 .. x6.8)."""
    fast = {s: run(_sim("nn", seed=s, F=100.0, G=100.0), 20.0) for s in SEEDS}
    faster, got = _per_seed(lambda s: _rms(fast[s], 0, 10) / _rms(sine_runs["nn", False, s], 0, 10))
    assert np.all(faster < 0.5), f"0-10 s RMS, F = G = 100 / F = G = 20 {got}"

    def qf2_peak(res):
        return np.abs(res.signals["q_f"][res.t < 20, 1]).max()

    shaken, got = _per_seed(lambda s: qf2_peak(fast[s]) / qf2_peak(sine_runs["nn", False, s]))
    assert np.all(shaken > 3), f"q_f2 peak, F = G = 100 / F = G = 20 {got}"


def test_hardware_learning_rate_is_slower(sine_runs, lessons_dir):
    """Sec. IV-B.3: the hardware set (F = 2, no robust term) leaves more than 5 times the
    simulation set's RMS error over 40-60 s, for all 6 seeds (measured x7.6 .. x12.6); the
    lesson's nn_hardware run gets that set from ``gains: hardware``."""
    sims = build_simulations(
        load_lesson(lessons_dir / "p002_learning_rate_vibration.yaml").experiment
    )
    hw = sims["nn_hardware"]
    assert (hw.get("controller.F"), hw.get("controller.G"), hw.get("controller.robust")) == (
        2.0, 20.0, False)  # fmt: skip
    slower, got = _per_seed(
        lambda s: _rms(run(_sim("nn", seed=s, gains="hardware"), 60.0), 40, 60)
        / _rms(sine_runs["nn", False, s], 40, 60)
    )
    assert np.all(slower > 5), f"RMS 40-60 s, hardware / simulation set {got}"


# -- paper-specific checks -----------------------------------------------------------------
def test_the_seed_changes_nothing():
    """All weights start at zero [P]: the closed loop has no randomness."""
    a = run(_sim("nn", seed=0), 2.0).signals["e"]
    b = run(FlexibleLinkSimulation("nn", seed=12345), 2.0).signals["e"]
    assert np.array_equal(a, b)


def test_network_off_is_the_pd_controller_exactly():
    """controller.network = false leaves the PD and fast loop of (6): the PD run, bit for bit."""
    pd = run(_sim("pd"), 3.0)
    off = run(_sim("nn", network=False), 3.0)
    for name in ("q", "tau", "q_f", "delta"):
        np.testing.assert_array_equal(off.signals[name], pd.signals[name])


def test_gain_set_fills_only_the_keys_not_given(lessons_dir):
    """``gains`` supplies F, G, kappa and robust; a key given in the lesson wins."""
    sim = FlexibleLinkSimulation(values={"controller.gains": "hardware", "controller.G": 7.0})
    assert [sim.get(f"controller.{k}") for k in ("F", "G", "kappa", "robust")] == [
        2.0, 7.0, 1e-6, False]  # fmt: skip
    lesson = load_lesson(lessons_dir / "p002_learning_rate_vibration.yaml")
    x = lesson.experiment.model_copy(deep=True)
    x.controllers["nn_hardware"] = type(x.controllers["nn_hardware"])(
        kind="nn", gains="hardware", F=5.0
    )
    hw = build_simulations(x)["nn_hardware"]
    assert (hw.get("controller.F"), hw.get("controller.G"), hw.get("controller.robust")) == (
        5.0, 20.0, False)  # fmt: skip
    assert build_simulations(x)["nn_tuned"].get("controller.F") == 20.0


# -- the live closed loop (generic contracts: tests/test_conformance.py) ------------------
def test_controller_runs_every_5_ms_and_holds_its_output():
    sim = _sim("nn")
    rows = sim.step(100)
    u = rows[:, sim.signals["tau"].start]
    for k in range(0, 100, 5):
        assert np.all(u[k : k + 5] == u[k]), "u is held (ZOH) between 5 ms samples"
    assert len(np.unique(u[::5])) > 10, "u changes at every sample"


def test_plant_changes_take_effect_live():
    """A heavier hub (the matrices rebuilt) and the extra friction change the run at once."""
    sim, ref = _sim("nn"), _sim("nn")
    sim.step(1000)
    ref.step(1000)
    sim.set("friction.extra", True)
    sim.set("plant.J_h", 1.0)
    a, b = sim.step(500), ref.step(500)
    col = sim.signals["q"].start
    assert not np.allclose(a[:, col], b[:, col]), "the changes must alter the trajectory"
    fr = sim.signals["friction"].start
    assert np.abs(a[:, fr]).max() > np.abs(b[:, fr]).max(), "extra friction adds torque"
    with pytest.raises(ParameterError, match="no parameter"):
        _sim("pd").set("controller.F", 3)  # PD has no network


def test_huge_learning_rates_shake_the_beam_apart():
    """F = G = 1e4 (500 times the paper's) is stopped and explained, not run to nan."""
    res = run(_sim("nn", F=1e4, G=1e4), 10.0)
    assert res.diverged is not None, "learning rates of 1e4 should shake the beam apart"
    assert "F and G" in res.diverged.advice
    for arr in res.signals.values():
        assert np.all(np.isfinite(arr)), "rows returned before the divergence are finite"


def test_body_poses_follow_the_bent_beam():
    sim = _sim("nn")
    sim.set("view.exaggeration", 1.0)
    poses = sim.body_poses()
    assert len(sim.bodies) <= 15
    tip = next(i for i, b in enumerate(sim.bodies) if b.name == "tip")
    np.testing.assert_allclose(poses[tip, :3, 3], [1.2192, 0.0, 0.3], atol=1e-12)
    sim.x[:] = [0.3, 0.02, -0.003, 0.001, 0, 0, 0, 0]
    poses = sim.body_poses()
    c, s, w = math.cos(0.3), math.sin(0.3), 0.02 - 0.003 + 0.001
    np.testing.assert_allclose(
        poses[tip, :3, 3], [1.2192 * c - w * s, 1.2192 * s + w * c, 0.3], atol=1e-12
    )
    assert np.all(poses[:, 2, 3] > 0), "everything above the floor"
