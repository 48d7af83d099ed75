"""Paper 003's headline claims on the DD arm, and the behaviour of the live closed loop.

Claims (SPEC 4(d)): tip error (11) during motion and at standstill FLS < SM-NN < CT;
CT's error rises with the load and stays high until it is released; both adaptive
controllers bring the standstill error back down after each load change; torques stay
within the motor limits.  Dynamics: the numba RNEA equals pinocchio to 1e-9.
"""

import numpy as np
import pinocchio as pin
import pytest

from sim.approximators.fuzzy import RULES, RULES_PER_JOINT, rule_activations
from sim.plants.dd_arm import (
    TORQUE_LIMIT,
    DDArmParams,
    build_model,
    dynamics_terms,
    frames,
    tip_position,
)
from sim.simulate import ParameterError, run
from sim.systems.dd_arm import DDArmSimulation, DDControllerConfig, DDPlantConfig

SEEDS = (0, 1, 2)
LOAD_EVENTS = (3.0, 11.0, 19.0)
MOVE_STARTS = (1.0, 5.0, 9.0, 13.0, 17.0, 21.0)
# End of each dwell (the 0.3 s before a move or load event, and before the end).
DWELL_ENDS = (1.0, 3.0, 5.0, 9.0, 11.0, 13.0, 17.0, 19.0, 21.0, 24.0)
LOADED_DWELLS = (5.0, 9.0, 11.0, 21.0, 24.0)  # ends of dwells with the load on
UNLOADED_DWELLS = (1.0, 3.0, 13.0, 17.0, 19.0)


def _sim(kind, seed=0, **plant):
    return DDArmSimulation(kind, DDControllerConfig(kind=kind), DDPlantConfig(**plant), seed=seed)


@pytest.fixture(scope="module")
def runs():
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
    """Max gravity torques 40 / 2.9 N m unloaded and 66 / 10 N m loaded (SPEC 4(a))."""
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
def test_top_tracking_error_ordering_fls_smnn_ct(runs):
    ct = runs[("ct", 0)].signals["tip_error"].max()
    for seed in SEEDS:
        fls = runs[("fls", seed)].signals["tip_error"].max()
        sm = runs[("smnn", seed)].signals["tip_error"].max()
        assert fls < sm < ct, (
            f"seed {seed}: top tip error FLS {fls:.1f}, SM-NN {sm:.1f}, CT {ct:.1f} mm"
        )
    assert ct > 2 * sm, f"CT's top error {ct:.1f} mm should be far above SM-NN's {sm:.1f} mm"


def test_standstill_error_ordering_fls_smnn_ct(runs):
    ct = np.mean([_standstill(runs[("ct", 0)], t) for t in DWELL_ENDS])
    for seed in SEEDS:
        fls = np.mean([_standstill(runs[("fls", seed)], t) for t in DWELL_ENDS])
        sm = np.mean([_standstill(runs[("smnn", seed)], t) for t in DWELL_ENDS])
        assert fls < sm < ct, (
            f"seed {seed}: mean standstill tip error FLS {fls:.3f}, SM-NN {sm:.3f}, CT {ct:.3f} mm"
        )
        assert ct > 10 * sm, f"CT {ct:.2f} mm should be an order above SM-NN {sm:.2f} mm"


def test_ct_error_rises_with_the_load_and_stays_until_release(runs):
    res = runs[("ct", 0)]
    unloaded = max(_standstill(res, t) for t in UNLOADED_DWELLS)
    for t in LOADED_DWELLS:
        loaded = _standstill(res, t)
        assert loaded > 2 * unloaded, (
            f"CT standstill error {loaded:.1f} mm before t = {t} s (load on) should be far above "
            f"the worst unloaded one, {unloaded:.1f} mm"
        )
    # stays high through the whole loaded dwell after an attach (no adaptation)
    for ev in (3.0, 19.0):
        during = _window(res, ev + 0.2, ev + 2.0)
        assert during.min() > 2 * unloaded, (
            f"CT error fell to {during.min():.1f} mm with the load on"
        )
    # and falls back once the load is released at 11 s
    after = _standstill(res, 13.0)
    assert after < 0.5 * _standstill(res, 11.0), "CT error should fall when the load goes"


@pytest.mark.parametrize("kind", ["fls", "smnn"])
def test_adaptive_controllers_recover_after_each_load_change(runs, kind):
    ct = runs[("ct", 0)]
    for seed in SEEDS:
        res = runs[(kind, seed)]
        for ev in LOAD_EVENTS:
            # joints 2 and 3 carry the load's gravity; joint 1 only sees friction
            e23 = np.abs(_window(res, ev, ev + 2.0, "e")[:, 1:]).max(axis=1)
            late = np.abs(_window(res, ev + 1.7, ev + 2.0, "e")[:, 1:]).max()
            ct_late = np.abs(_window(ct, ev + 1.7, ev + 2.0, "e")[:, 1:]).max()
            assert late < 1e-3, (
                f"{kind} seed {seed}: joint 2/3 error {late * 1e3:.2f} mrad "
                f"2 s after the load change at {ev} s"
            )
            assert late < 0.05 * ct_late, f"{kind}: {late:.2e} rad vs CT {ct_late:.2e} rad"
            assert late <= e23.max(), "the error must not grow after the transient"
            tip_late = _window(res, ev + 1.7, ev + 2.0).max()
            assert tip_late < 5.0, f"{kind} seed {seed}: tip {tip_late:.2f} mm after {ev} s"


def test_torques_within_motor_limits_and_step_with_the_load(runs):
    for key, res in runs.items():
        tau = res.signals["tau"]
        assert np.all(np.abs(tau) <= TORQUE_LIMIT + 1e-12), f"{key}: torque beyond the limit"
        assert np.mean(np.abs(tau) >= TORQUE_LIMIT - 1e-9) < 0.01, f"{key}: saturated too often"
    # Fig. 7: joint-2 torque of the FLS steps by roughly the load's gravity torque
    res = runs[("fls", 0)]
    for ev in LOAD_EVENTS:
        before = _window(res, ev - 0.5, ev, "tau").mean(axis=0)
        after = _window(res, ev + 1.0, ev + 2.0, "tau").mean(axis=0)
        g_before = _window(res, ev - 0.5, ev, "tau_load").mean(axis=0)
        g_after = _window(res, ev + 1.0, ev + 2.0, "tau_load").mean(axis=0)
        step, expected = after[1] - before[1], g_after[1] - g_before[1]
        # At standstill the holding torque is only fixed to within the Coulomb band +-L_f.
        band = 2 * 3.30 + 0.5
        assert abs(expected) > 10.0 and abs(step - expected) < band, (
            f"joint-2 torque step {step:.1f} N m at {ev} s vs the load's gravity {expected:.1f} N m"
        )


def test_most_of_joint2_torque_comes_from_the_fls(runs):
    """Fig. 8: w_hat_2 carries most of the joint-2 torque."""
    res = runs[("fls", 0)]
    w = np.abs(res.signals["w_hat"][:, 1]).mean()
    nom = np.abs(res.signals["tau_nominal"][:, 1]).mean()
    assert w > 3 * nom, f"mean |w_hat_2| {w:.1f} N m vs nominal {nom:.1f} N m"


# -- the live loop -------------------------------------------------------------------
def test_same_seed_is_bit_identical_and_seeds_differ():
    a, b, c = (run(_sim("smnn", s), 1.5).signals["q"] for s in (4, 4, 5))
    assert np.array_equal(a, b), "the same seed must give the same run bit for bit"
    assert not np.array_equal(a, c), "different seeds must give different NN weights"


def test_live_stepping_equals_batch_and_reset_replays():
    batch = run(_sim("fls"), 1.2).signals["q"]
    sim = _sim("fls")
    live = np.vstack([sim.step(n) for n in (1, 250, 449, 500)])
    np.testing.assert_array_equal(live[:, 1:4], batch)
    sim.reset()
    np.testing.assert_array_equal(sim.step(1200)[:, 1:4], batch)


def test_parameter_changes_take_effect():
    sim, ref = _sim("fls"), _sim("fls")
    sim.step(3500)
    ref.step(3500)
    sim.set("controller.alpha", 0.0)
    sim.set("load.r_load", 0.4)
    a, b = sim.step(500), ref.step(500)
    assert not np.allclose(a[:, 1:4], b[:, 1:4]), "changes must alter the trajectory"
    p2 = sim.signals["P2"].start
    np.testing.assert_array_equal(a[0, p2 : p2 + 15], a[-1, p2 : p2 + 15])  # alpha = 0: frozen
    sim.set("controller.Kp", 500)
    assert sim.get("controller.Kp").tolist() == [500.0] * 3
    sim.set("load.mode", "off")
    rows = sim.step(10)
    assert np.all(rows[:, sim.signals["load"].start] == 0)
    with pytest.raises(ParameterError, match="load.r_load"):
        sim.set("load.r_load", 2.0)
    with pytest.raises(ParameterError, match="no parameter"):
        sim.set("controller.eta1", 1e-6)  # an SM-NN rate on the FLS run


def test_divergence_is_detected_and_explained():
    sim = _sim("fls")
    sim.set("controller.alpha", 100.0)
    sim.set("controller.a1", 5000.0)
    res = run(sim, 5.0)
    assert res.diverged is not None, "a1 = 5000 with alpha = 100 should blow up"
    assert "alpha" in res.diverged.advice
    for arr in res.signals.values():
        assert np.all(np.isfinite(arr)), "rows returned before the divergence are finite"


def test_poses_are_rigid_and_the_load_appears_and_disappears():
    sim = _sim("ct")
    names = [b.name for b in sim.bodies]
    i_load, i_tip = names.index("load"), names.index("tip")
    sim.step(2000)  # unloaded
    P = sim.body_poses()
    R = P[:, :3, :3]
    np.testing.assert_allclose(
        R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-12
    )
    assert P[i_load, 2, 3] < -5, "a released load is parked below the floor"
    sim.step(2000)  # t = 4 s: loaded, at standstill
    P = sim.body_poses()
    assert P[i_load, 2, 3] > 0.1, "an attached load is visible on the forearm"
    tip = np.empty(3)
    tip_position(0.5, 0.4, 0.4, sim.q, tip)
    np.testing.assert_allclose(P[i_tip, :3, 3], tip, atol=1e-12)
    assert np.all(P[:, 2, 3][[i for i in range(len(names)) if i != i_load]] >= -1e-9)
