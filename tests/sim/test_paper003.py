"""Paper 003's headline claims on the DD arm, and its paper-specific checks.

Claims (docs/models/p003_dd_arm.md (g)): tip error (11) during motion and at standstill
FLS < SM-NN < CT; CT's error rises with the load and stays high until it is released;
both adaptive controllers hold the error small after each load change (the FLS also
brings it back down; SM-NN sometimes sticks a fraction of a mrad off); torques stay
within the motor limits.  Dynamics: the numba RNEA equals pinocchio to 1e-9.  Each claim
holds on every seed of SEEDS (the random initial consequents and NN weights); CT draws
nothing from the seed (checked), so one CT run serves all.  The generic contract (replay,
live == batch, ranges, poses rigid, ...) is tests/test_conformance.py.
"""

import numpy as np
import pinocchio as pin
import pytest

from adaptlab.sim.approximators.fuzzy import RULES, RULES_PER_JOINT, rule_activations
from adaptlab.sim.plants.dd_arm import (
    DDArmParams,
    build_model,
    dynamics_terms,
    frames,
    tip_position,
)
from adaptlab.sim.simulate import run
from adaptlab.sim.systems.dd_arm import TABLE, DDArmSimulation

SEEDS = tuple(range(8))
TORQUE_LIMIT = np.array(TABLE.default("plant.torque_limit"))
LOAD_EVENTS = (3.0, 11.0, 19.0)
MOVE_STARTS = (1.0, 5.0, 9.0, 13.0, 17.0, 21.0)
# End of each dwell (the 0.3 s before a move or load event, and before the end).
DWELL_ENDS = (1.0, 3.0, 5.0, 9.0, 11.0, 13.0, 17.0, 19.0, 21.0, 24.0)
LOADED_DWELLS = (5.0, 9.0, 11.0, 21.0, 24.0)  # ends of dwells with the load on
UNLOADED_DWELLS = (1.0, 3.0, 13.0, 17.0, 19.0)


def _sim(kind, seed=0, **values):
    return DDArmSimulation(kind, kind, values, seed=seed)


@pytest.fixture(scope="module")
def runs():
    """24 s of CT (seed 0) and of FLS and SM-NN on every seed of SEEDS."""
    out = {("ct", 0): run(_sim("ct"), 24.0)}
    for kind in ("fls", "smnn"):
        for seed in SEEDS:
            out[(kind, seed)] = run(_sim(kind, seed), 24.0)
    return out


def _window(res, a, b, name="tip_error"):
    m = (res.t >= a) & (res.t < b)
    return res.signals[name][m]


def _standstill(res, end):
    return float(_window(res, end - 0.3, end).max())


# -- dynamics ------------------------------------------------------------------------
@pytest.mark.parametrize("r_load", [None, 0.15, 0.40])
def test_numba_dynamics_equal_pinocchio(r_load):
    p = DDArmParams()
    model = build_model(p)
    if r_load is not None:  # the load added the pinocchio way, independently of links()
        model.inertias[3] = model.inertias[3] + pin.Inertia(
            4.7, np.array([r_load, 0.0, 0.0]), np.zeros((3, 3))
        )
    data = model.createData()
    rng = np.random.default_rng(1)
    for _ in range(20):
        q, v = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-6, 6, 3)
        M, nle, G = dynamics_terms(p, q, v, 0.0 if r_load is None else 4.7, r_load or 0.15)
        np.testing.assert_allclose(M, pin.crba(model, data, q), atol=1e-9, err_msg="M(q)")
        np.testing.assert_allclose(
            nle, pin.rnea(model, data, q, v, np.zeros(3)), atol=1e-9, err_msg="h + G"
        )
        np.testing.assert_allclose(
            G, pin.computeGeneralizedGravity(model, data, q), atol=1e-9, err_msg="G(q)"
        )
        pin.framesForwardKinematics(model, data, q)
        tip = np.empty(3)
        tip_position(p.d1, p.a2, p.a3, q, tip)
        np.testing.assert_allclose(tip, data.oMf[model.getFrameId("tip")].translation, atol=1e-12)
        np.testing.assert_allclose(frames(p, q)[2], data.oMi[3].homogeneous, atol=1e-12)


def test_substitute_matches_the_spec_calibration():
    """Max gravity torques 40 / 2.9 N m unloaded and 66 / 10 N m loaded
    (docs/models/p003_dd_arm.md (a))."""
    p = DDArmParams()
    q = np.array([0.0, 0.0, 0.0])  # arm horizontal: the largest gravity torques
    _, _, G0 = dynamics_terms(p, q, np.zeros(3))
    _, _, G1 = dynamics_terms(p, q, np.zeros(3), 4.7, 0.15)
    assert abs(G0[1]) == pytest.approx(40.2, abs=0.1) and abs(G0[2]) == pytest.approx(2.9, abs=0.1)
    assert abs(G1[1]) == pytest.approx(65.6, abs=0.5) and abs(G1[2]) == pytest.approx(9.9, abs=0.1)


def test_fuzzy_activations_are_normalised_and_joint1_has_12_rules():
    xi = np.empty(15)
    mu = np.empty((3, 3))
    X = np.array([1.5, 6.0, 50.0])
    rng = np.random.default_rng(0)
    for _ in range(50):
        x = rng.uniform(-1, 1, 3) * np.array([3.0, 10.0, 80.0])
        for j in range(3):
            rule_activations(x, RULES, RULES_PER_JOINT[j], X, X / 2, 2.0, mu, xi)
            assert xi.sum() == pytest.approx(1.0, abs=1e-12) and np.all(xi >= 0)
            assert np.all(xi[RULES_PER_JOINT[j] :] == 0.0)
    assert RULES_PER_JOINT.tolist() == [12, 15, 15]


# -- the paper's claims --------------------------------------------------------------
def test_ct_draws_nothing_from_the_seed(runs):
    """The claims below use one CT run for every seed: its motion is seed-independent
    (only the unused, recorded consequents P2 differ)."""
    other = run(_sim("ct", 7), 24.0)
    for name in ("q", "tau", "tip_error"):
        np.testing.assert_array_equal(other.signals[name], runs[("ct", 0)].signals[name])


def test_top_tracking_error_ordering_fls_smnn_ct(runs):
    """Top tip error FLS < SM-NN < CT on each of the 8 seeds, and CT's at least 1.5 times
    SM-NN's.  Measured: FLS 18.1 mm, SM-NN 26.4-45.5 mm, CT 78.3 mm, so CT / SM-NN is
    1.72 (seed 5) to 2.97.  Weaker than a factor two: the old one-seed test asserted
    CT > 2 SM-NN, which holds on seed 0 (2.31) but not on seeds 1, 5, 8, 10 (1.72-1.95);
    the lesson says so."""
    ct = runs[("ct", 0)].signals["tip_error"].max()
    for seed in SEEDS:
        fls = runs[("fls", seed)].signals["tip_error"].max()
        sm = runs[("smnn", seed)].signals["tip_error"].max()
        assert fls < sm < ct, (
            f"seed {seed}: top tip error FLS {fls:.1f}, SM-NN {sm:.1f}, CT {ct:.1f} mm"
        )
        assert ct > 1.5 * sm, f"seed {seed}: CT's top error {ct:.1f} mm vs SM-NN's {sm:.1f} mm"


def test_standstill_error_ordering_fls_smnn_ct(runs):
    """Mean standstill tip error (the last 0.3 s of each dwell) FLS < SM-NN < CT on each of
    the 8 seeds, and CT's an order of magnitude (10 times) above SM-NN's.  Measured: FLS
    0.35 mm, SM-NN 0.58-1.36 mm, CT 22.9 mm: CT / SM-NN 16.8 (seed 4) to 39."""
    ct = np.mean([_standstill(runs[("ct", 0)], t) for t in DWELL_ENDS])
    for seed in SEEDS:
        fls = np.mean([_standstill(runs[("fls", seed)], t) for t in DWELL_ENDS])
        sm = np.mean([_standstill(runs[("smnn", seed)], t) for t in DWELL_ENDS])
        assert fls < sm < ct, (
            f"seed {seed}: mean standstill tip error FLS {fls:.3f}, SM-NN {sm:.3f}, CT {ct:.3f} mm"
        )
        assert ct > 10 * sm, f"seed {seed}: CT {ct:.2f} mm, not an order above SM-NN {sm:.2f} mm"


def test_ct_error_rises_with_the_load_and_stays_until_release(runs):
    """CT (seed-independent): the standstill error with the load on is more than twice the
    worst unloaded one (measured 2.58x), stays above that through each loaded dwell after
    an attach (2.71x) and falls to less than half once the load goes (0.29x)."""
    res = runs[("ct", 0)]
    unloaded = max(_standstill(res, t) for t in UNLOADED_DWELLS)
    for t in LOADED_DWELLS:
        loaded = _standstill(res, t)
        assert loaded > 2 * unloaded, (
            f"CT standstill error {loaded:.1f} mm before t = {t} s (load on) should be far above "
            f"the worst unloaded one, {unloaded:.1f} mm"
        )
    for ev in (3.0, 19.0):  # stays high through the whole loaded dwell (no adaptation)
        during = _window(res, ev + 0.2, ev + 2.0)
        assert during.min() > 2 * unloaded, f"CT error fell to {during.min():.1f} mm, load on"
    after = _standstill(res, 13.0)  # and falls back once the load is released at 11 s
    assert after < 0.5 * _standstill(res, 11.0), "CT error should fall when the load goes"


def _after_change(res, ct, ev):
    """(peak, late) joint-2/3 error [rad] in the 2 s after the load change at ev and in
    its last 0.3 s, the late tip error [mm] and CT's late joint error [rad]."""
    peak = np.abs(_window(res, ev, ev + 2.0, "e")[:, 1:]).max()
    late = np.abs(_window(res, ev + 1.7, ev + 2.0, "e")[:, 1:]).max()
    ct_late = np.abs(_window(ct, ev + 1.7, ev + 2.0, "e")[:, 1:]).max()
    return peak, late, _window(res, ev + 1.7, ev + 2.0).max(), ct_late


def _load_changes(runs, kind):
    """(where, peak, late, tip, ct_late) of ``_after_change`` for every seed and change."""
    for seed in SEEDS:
        for ev in LOAD_EVENTS:
            where = f"{kind} seed {seed}, load change at {ev} s"
            yield (where, *_after_change(runs[(kind, seed)], runs[("ct", 0)], ev))


def test_fls_brings_the_error_back_down_after_each_load_change(runs):
    """FLS, each of the 8 seeds, each load change (3, 11, 19 s): 2 s later the joint-2/3
    error is below 0.5 mrad (measured 0.18), below 2 % of CT's (0.53 %), below 20 % of
    its peak after the change (10 %), and the tip error below 0.5 mm (0.13)."""
    for where, peak, late, tip, ct_late in _load_changes(runs, "fls"):
        assert late < 0.5e-3, f"{where}: joint error {late * 1e3:.2f} mrad 2 s later"
        assert late < 0.02 * ct_late, f"{where}: {late:.2e} rad vs CT {ct_late:.2e} rad"
        assert late < 0.2 * peak, f"{where}: {late:.2e} rad of a {peak:.2e} rad peak"
        assert tip < 0.5, f"{where}: tip {tip:.2f} mm"


def test_smnn_holds_the_error_small_after_each_load_change(runs):
    """SM-NN, each of the 8 seeds, each load change: in the 2 s after it the joint-2/3
    error stays below 1 mrad (measured at most 0.66 mrad), 2 s later it is below 2.5 % of
    CT's (at most 1.24 %) and the tip error below 2.5 mm (at most 1.33 mm).  Weaker than
    "brings it back down": after some changes (3 s and 11 s on seed 0) a joint sticks in
    static friction at a constant offset and the error does not decay within the 2 s (the
    lesson says so), so no decay is asserted."""
    for where, peak, late, tip, ct_late in _load_changes(runs, "smnn"):
        assert peak < 1e-3, f"{where}: joint error up to {peak * 1e3:.2f} mrad"
        assert late < 0.025 * ct_late, f"{where}: {late:.2e} rad vs CT {ct_late:.2e} rad"
        assert tip < 2.5, f"{where}: tip {tip:.2f} mm"


def test_torques_within_motor_limits_and_step_with_the_load(runs):
    """Every run: |tau| within the motor limits, at a limit on < 0.1 % of the samples
    (measured 0).  Fig. 7, FLS on each of the 8 seeds: the joint-2 torque steps by the
    load's gravity torque to within the Coulomb band 2 L_f + 0.5 = 7.1 N m (measured at
    most 6.3 N m off)."""
    for key, res in runs.items():
        tau = res.signals["tau"]
        assert np.all(np.abs(tau) <= TORQUE_LIMIT + 1e-12), f"{key}: torque beyond the limit"
        assert np.mean(np.abs(tau) >= TORQUE_LIMIT - 1e-9) < 1e-3, f"{key}: saturated too often"
    band = 2 * 3.30 + 0.5  # at standstill the holding torque is fixed only to within +-L_f
    for seed in SEEDS:
        res = runs[("fls", seed)]
        for ev in LOAD_EVENTS:
            before = _window(res, ev - 0.5, ev, "tau").mean(axis=0)
            after = _window(res, ev + 1.0, ev + 2.0, "tau").mean(axis=0)
            g_before = _window(res, ev - 0.5, ev, "tau_load").mean(axis=0)
            g_after = _window(res, ev + 1.0, ev + 2.0, "tau_load").mean(axis=0)
            step, expected = after[1] - before[1], g_after[1] - g_before[1]
            assert abs(expected) > 10.0 and abs(step - expected) < band, (
                f"seed {seed}: joint-2 torque step {step:.1f} N m at {ev} s vs the load's "
                f"gravity {expected:.1f} N m"
            )


def test_most_of_joint2_torque_comes_from_the_fls(runs):
    """Fig. 8, each of the 8 seeds: mean |w_hat_2| is more than 3 times the nominal
    M_bar th_dd_c part (measured 5.07)."""
    for seed in SEEDS:
        res = runs[("fls", seed)]
        w = np.abs(res.signals["w_hat"][:, 1]).mean()
        nom = np.abs(res.signals["tau_nominal"][:, 1]).mean()
        assert w > 3 * nom, f"seed {seed}: mean |w_hat_2| {w:.1f} N m vs nominal {nom:.1f} N m"


# -- paper-specific checks -------------------------------------------------------------
def test_the_clamp_guard_is_what_keeps_smnn_on_the_path(runs):
    """controller.clamp_guard is our addition, not the paper's (57).  With it no seed of 8
    exceeds a 60 mm top tip error (measured at most 45.5 mm); without it at least 4 of the
    8 seeds lose the path by more than 200 mm (measured 5: 280-578 mm; seeds 0, 2, 5 stay
    near 20 mm), as the lesson says."""
    lost = []
    for seed in SEEDS:
        assert runs[("smnn", seed)].signals["tip_error"].max() < 60.0, f"seed {seed}"
        top = run(_sim("smnn", seed, **{"controller.clamp_guard": False}), 24.0)
        lost += [seed] if top.signals["tip_error"].max() > 200.0 else []
    assert len(lost) >= 4, f"without the guard only seeds {lost} lose the path"


def test_the_load_follows_its_mode_live_and_in_the_view():
    """load.mode switches the attached load between two samples; the load box is hidden
    while released and hangs under the forearm while attached."""
    sim = _sim("ct")
    i_load, i_tip = (next(i for i, b in enumerate(sim.bodies) if b.name == n)
                     for n in ("load", "tip"))  # fmt: skip
    col = sim.signals["load"].start
    rows = sim.step(2000)  # unloaded until 3 s
    assert np.all(rows[:, col] == 0) and not sim.body_visibility()[i_load]
    rows = sim.step(2000)  # t = 4 s: loaded, at standstill
    P = sim.body_poses()
    assert rows[-1, col] == 1 and P[i_load, 2, 3] > 0.1 and sim.body_visibility()[i_load]
    tip = np.empty(3)
    tip_position(0.5, 0.4, 0.4, sim.q, tip)
    np.testing.assert_allclose(P[i_tip, :3, 3], tip, atol=1e-12)
    sim.set("load.mode", "off")
    assert np.all(sim.step(10)[:, col] == 0) and not sim.body_visibility()[i_load]
    sim.set("load.mode", "on")
    sim.set("plant.r_load", 0.4)
    assert np.all(sim.step(10)[:, col] == 1)
    assert sim.body_poses()[i_load, 2, 3] > 0.1 and sim.body_visibility()[i_load]
