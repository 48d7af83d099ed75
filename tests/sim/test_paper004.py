"""Paper 004 (Li, Liu & Yan 2005): the mobile manipulator's dynamics against pinocchio,
and the ANNC's claims on the helix with a 1 N push at t = 2 s
(docs/models/p004_mobile_manipulator.md (g))."""

import numpy as np
import pinocchio as pin
import pytest

from adaptlab.sim.controllers.annc import (
    initial_null_basis,
    null_basis_update,
    procrustes_null_basis,
)
from adaptlab.sim.plants.mobile_manipulator import (
    ZETA0,
    MobileManipulatorParams,
    build_model,
    dynamics_terms,
    forward_kinematics,
    reduced_dynamics,
    s_bar,
    s_bar_dot_qdot,
    spatial_inertias,
)
from adaptlab.sim.simulate import run
from adaptlab.sim.systems.mobile_manipulator import MobileManipulatorSimulation

P = MobileManipulatorParams()
# [A] docs/models/p004_mobile_manipulator.md (b)
NORMALISED = {"controller.inputs": "normalised", "controller.Gamma": 1.0}
NN_OFF = {"controller.nn": False}
SEEDS = (0, 1, 2, 3, 4)  # the initial weights; the network-off runs do not depend on them
CASES = {"literal": {}, "normalised": NORMALISED}


def _sim(seed=0, force_on=True, **values):
    return MobileManipulatorSimulation(values={"force.enabled": force_on, **values}, seed=seed)


@pytest.fixture(scope="module")
def runs():
    """10 s runs (the paper's duration), with and without the push: the literal and the
    normalised ANNC for every seed of SEEDS, and the network off (seed-free) as "pid"."""
    out = {}
    for on in (True, False):
        out["pid", on] = run(_sim(0, on, **NN_OFF), 10.0)
        for name, values in CASES.items():
            for seed in SEEDS:
                out[name, seed, on] = run(_sim(seed, on, **values), 10.0)
    return out


def _each(runs, on=True, pid=True):
    """(label, result) of every network run of the fixture, and the network-off run."""
    items = [(f"{name} seed {seed}", runs[name, seed, on]) for name in CASES for seed in SEEDS]
    return items + ([("pid", runs["pid", on])] if pid else [])


def _window_max(res, a, b, sig="e_norm"):
    m = (res.t >= a) & (res.t < b)
    return float(np.max(np.abs(res.signals[sig][m])))


def _push_response(on, off):
    """|e(push) - e(no push)| of the end effector (T,) [m]."""
    return np.linalg.norm(on.signals["e"][:, :3] - off.signals["e"][:, :3], axis=1)


# -- dynamics ------------------------------------------------------------------------


def test_numba_dynamics_match_pinocchio_at_random_states():
    model, fid = build_model(P)
    data = model.createData()
    rng = np.random.default_rng(4)
    for _ in range(20):
        z, zd, zdd = (rng.uniform(-3, 3, 8) for _ in range(3))
        H, tau, x, Jz = dynamics_terms(P, z, zd, zdd)
        Hp = pin.crba(model, data, z)
        Hp = np.triu(Hp) + np.triu(Hp, 1).T
        np.testing.assert_allclose(H, Hp, atol=1e-9, err_msg="H(zeta) differs from crba")
        nle = pin.nonLinearEffects(model, data, z, zd).copy()
        np.testing.assert_allclose(
            tau, Hp @ zdd + nle, atol=1e-9, err_msg="RNEA != H zeta_ddot + V zeta_dot + G"
        )
        _, tau0, _, _ = dynamics_terms(P, z, zd, np.zeros(8))
        np.testing.assert_allclose(tau0, nle, atol=1e-9, err_msg="V zeta_dot + G != nle")
        pin.computeJointJacobians(model, data, z)
        pin.updateFramePlacements(model, data)
        Jp = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        np.testing.assert_allclose(Jz, Jp, atol=1e-9, err_msg="ee Jacobian differs")
        np.testing.assert_allclose(x, data.oMf[fid].translation, atol=1e-12)


def test_reduced_dynamics_and_task_jacobian():
    """S_bar^T H S_bar and S_bar^T (H S_bar_dot qdot + nle) from pinocchio; J qdot is the
    finite-difference ee velocity along zeta_dot = S_bar qdot (the checks of
    docs/models/p004_mobile_manipulator.md (a))."""
    model, _ = build_model(P)
    data = model.createData()
    arrays = tuple(np.ascontiguousarray(a, dtype=float) for a in P.as_arrays())
    I6 = np.empty((8, 6, 6))
    spatial_inertias(arrays[1], arrays[2], arrays[3], I6)
    rng = np.random.default_rng(5)
    for _ in range(10):
        z, qd = rng.uniform(-2, 2, 8), rng.uniform(-2, 2, 5)
        S = np.empty((8, 5))
        s_bar(arrays[5], z, S)
        Rl, pl = np.empty((8, 3, 3)), np.empty((8, 3))
        forward_kinematics(arrays[0], z, Rl, pl, np.empty((8, 3, 3)), np.empty((8, 3)))
        Mr, b = np.empty((5, 5)), np.empty(5)
        reduced_dynamics(arrays, I6, z, qd, S, Mr, b, Rl, pl)
        H = pin.crba(model, data, z)
        H = np.triu(H) + np.triu(H, 1).T
        sdq = np.empty(8)
        s_bar_dot_qdot(arrays[5], z, qd, sdq)
        nle = pin.nonLinearEffects(model, data, z, S @ qd)
        np.testing.assert_allclose(Mr, S.T @ H @ S, atol=1e-9)
        np.testing.assert_allclose(b, S.T @ (H @ sdq + nle), atol=1e-9)
        # S_bar_dot qdot against a finite difference of S_bar along the motion
        eps = 1e-6
        S2 = np.empty((8, 5))
        s_bar(arrays[5], z + eps * (S @ qd), S2)
        np.testing.assert_allclose(sdq, (S2 - S) @ qd / eps, atol=1e-5)
        # the rolling / no-slip constraints A(xi) S(xi) = 0 of (1)
        c, s, dm, rf = np.cos(z[2]), np.sin(z[2]), P.dm, P.rf
        A = np.array([[c, s, -dm / 2, -rf, 0.0], [c, s, dm / 2, 0.0, -rf], [-s, c, 0.0, 0.0, 0.0]])
        np.testing.assert_allclose(A @ S[:5, :2], 0.0, atol=1e-14)
        _, _, x0, Jz = dynamics_terms(P, z, np.zeros(8), np.zeros(8))
        _, _, x1, _ = dynamics_terms(P, z + eps * (S @ qd), np.zeros(8), np.zeros(8))
        np.testing.assert_allclose(Jz @ S @ qd, (x1 - x0) / eps, atol=1e-5)


def test_null_basis_update_equals_svd_procrustes():
    rng = np.random.default_rng(6)
    z = ZETA0.copy()
    arrays = P.as_arrays()
    S = np.empty((8, 5))

    def J_at(z):
        s_bar(arrays[5], z, S)
        return dynamics_terms(P, z, np.zeros(8), np.zeros(8))[3] @ S

    N = initial_null_basis(J_at(z))
    for _ in range(50):
        z = z + rng.normal(scale=0.02, size=8)
        J = J_at(z)
        expected = procrustes_null_basis(J, N)
        null_basis_update(np.ascontiguousarray(J), N)
        np.testing.assert_allclose(N, expected, atol=1e-10, err_msg="not the Procrustes basis")
        np.testing.assert_allclose(N.T @ N, np.eye(2), atol=1e-12)
        np.testing.assert_allclose(J @ N, 0.0, atol=1e-12, err_msg="J_aleph not in null(J)")


def test_implicit_feedback_step_matches_the_explicit_50_us_run():
    """The default step (h = 0.5 ms, velocity feedback implicit) against the explicit
    scheme at h = 50 us, inside its stability limit (seed 0, literal ANNC): the end-effector
    error agrees to 0.1 mm over the 10 s helix (measured 0.065 mm), while the explicit
    scheme at the same 0.5 ms chatters (torque peak 612 N m against 10 N m)."""
    ref = run(MobileManipulatorSimulation(substeps=20, implicit_feedback=False), 10.0)
    fast = run(MobileManipulatorSimulation(), 10.0)
    gap = np.abs(fast.signals["e_norm"] - ref.signals["e_norm"]).max()
    assert gap < 1e-4, f"implicit h = 0.5 ms departs from explicit 50 us by {gap * 1e3:.3f} mm"
    explicit = run(MobileManipulatorSimulation(substeps=2, implicit_feedback=False), 10.0)
    tau_ref = np.abs(ref.signals["tau"]).max()
    assert explicit.diverged is not None or np.abs(explicit.signals["tau"]).max() > 3 * tau_ref, (
        "the explicit step at 0.5 ms should chatter (this is what implicit feedback removes)"
    )


def test_passive_robot_conserves_energy():
    """tau = 0, no force, h = 1e-4 s: semi-implicit Euler keeps the energy within 0.5 %
    of the energy exchanged over 1 s (the arm falls under gravity)."""
    values = {"controller.KP": 0, "controller.KI": 0, "controller.K": 0, **NN_OFF,
              "force.enabled": False}  # fmt: skip
    sim = MobileManipulatorSimulation(values=values, dt=1e-3, substeps=10)
    sim.qdot[:] = (1.0, 2.0, 0.5, 0.0, 0.0)  # moving platform, turning arm
    res = run(sim, 1.0)
    model, _ = build_model(P)
    data = model.createData()
    arrays = P.as_arrays()
    S = np.empty((8, 5))
    energy, kinetic = [], []
    for z, qd in zip(res.signals["zeta"][::50], res.signals["qdot"][::50], strict=True):
        s_bar(arrays[5], z, S)
        k = pin.computeKineticEnergy(model, data, z, S @ qd)
        energy.append(k + pin.computePotentialEnergy(model, data, z))
        kinetic.append(k)
    drift = np.max(np.abs(np.array(energy) - energy[0]))
    swing = np.ptp(kinetic)
    assert swing > 1.0, f"the passive robot should exchange energy (swing {swing:.3f} J)"
    assert drift < 5e-3 * swing, f"energy drift {drift:.4f} J vs exchanged {swing:.2f} J"


# -- the paper's claims ---------------------------------------------------------------


def test_error_converges(runs):
    """Fig. 3c: the ee error converges, for each of the 5 seeds of SEEDS. Its peak comes
    from the initial gravity sag: below 4 cm (measured 2.9-3.4 cm). With the literal gains
    the last second's error is below 0.6 of the peak (measured 0.54 for every seed), with
    normalised inputs and Gamma = 1 below 0.3 (measured 0.25-0.27).

    Weaker than the paper: with its literal inputs and Gamma = 0.01 the convergence is
    the PID's doing (the network changes the error by under 2 %, see
    test_network_with_normalised_inputs_lowers_the_error)."""
    for name, ratio in (("literal", 0.6), ("normalised", 0.3)):
        for seed in SEEDS:
            res = runs[name, seed, True]
            assert res.diverged is None, f"{name} seed {seed}: {res.diverged}"
            peak, last = _window_max(res, 0, 10), _window_max(res, 9, 10)
            assert peak < 0.04, f"{name} seed {seed}: peak ee error {peak * 100:.2f} cm"
            assert last < ratio * peak, (
                f"{name} seed {seed}: last-second error {last * 1000:.1f} mm not below "
                f"{ratio} x peak {peak * 1000:.1f} mm"
            )


def test_self_motion_stays_bounded(runs):
    """Fig. 3b: the self-motion stays bounded, the paper's 'no torque instability caused
    by self-motions' (5 seeds and the network off): |x_aleph_dot| < 0.05 1/s (measured
    0.020), |x_aleph| < 0.01 (0.0033), |tau| < 20 N m (10.4). Left uncontrolled
    (self_motion_control off, 5 s, seeds 0-2) the self-motion velocities are more than
    200 times larger (measured 530 times)."""
    for label, res in _each(runs):
        xad = np.abs(res.signals["x_aleph_dot"]).max()
        assert xad < 0.05, f"{label}: |x_aleph_dot| reached {xad:.3f} 1/s"
        xal = np.abs(res.signals["x_aleph"]).max()
        assert xal < 0.01, f"{label}: x_aleph drifted to {xal:.4f}"
        tau = np.abs(res.signals["tau"]).max()
        assert tau < 20.0, f"{label}: torque peak {tau:.1f} N m"
    for seed in SEEDS[:3]:
        free = run(_sim(seed, True, **{"controller.self_motion_control": False}), 5.0)
        held = np.abs(runs["literal", seed, True].signals["x_aleph_dot"]).max()
        grown = np.abs(free.signals["x_aleph_dot"]).max()
        assert grown > 200 * held, f"seed {seed}: uncontrolled self-motion only {grown / held:.0f}x"


def test_push_is_small_and_the_error_returns_to_its_pre_push_level(runs):
    """Fig. 3c-d: the 1 N push at t = 2 s gives only a small bump (5 seeds and the
    network off). Its effect de = e(push) - e(no push) peaks within 50 % of
    F / (Lambda (K_P + K / phi_b)) = 1.7 mm, the static estimate that ignores the coupling
    of the task coordinates (measured 0.76-0.77 of it with the network, 1.34 without), and
    the ee error over [2, 4] s stays below 0.95 of its pre-push level, the max over
    [1.5, 2] s (measured 0.78-0.88)."""
    bound = 1.0 / (2.0 * (50.0 + 50.0 / 0.2))
    for (label, on), (_, off) in zip(_each(runs, True), _each(runs, False), strict=True):
        de = _push_response(on, off)
        assert np.all(de[on.t < 2.0] == 0.0), f"{label}: nothing differs before the push"
        assert 0.5 * bound < de.max() < 1.5 * bound, (
            f"{label}: push response {de.max() * 1e3:.2f} mm, expected about {bound * 1e3:.2f} mm"
        )
        pre, post = _window_max(on, 1.5, 2.0), _window_max(on, 2.0, 4.0)
        assert post < 0.95 * pre, f"{label}: error after the push {post:.4f} m, before {pre:.4f} m"


def test_network_rejects_the_push_and_pid_alone_is_slow(runs):
    """With the network (normalised inputs, Gamma = 1; 5 seeds) the push response stays
    below half its peak from t = 8.5 s on (measured from 7.85-8.0 s, i.e. about 6 s after
    the push) and is below 0.5 of its peak at the end (measured 0.40-0.43); the integral
    term alone needs (K_P + K/phi_b)/K_I = 30 s: still above 0.6 of its peak at the end
    (measured 0.71). The lesson says so: the response halves about 6 s after the push,
    not within a few seconds."""
    for seed in SEEDS:
        on = runs["normalised", seed, True]
        de = _push_response(on, runs["normalised", seed, False])
        peak = de.max()
        late = de[on.t >= 8.5].max()
        assert late < 0.5 * peak, f"seed {seed}: {late * 1e3:.2f} of {peak * 1e3:.2f} mm at 8.5 s"
        end = de[on.t >= 9.9].max()
        assert end < 0.5 * peak, f"seed {seed}: {end * 1e3:.2f} of {peak * 1e3:.2f} mm at the end"
    de = _push_response(runs["pid", True], runs["pid", False])
    end = de[runs["pid", True].t >= 9.9].max()
    assert end > 0.6 * de.max(), f"PID alone fast: {end * 1e3:.2f} of {de.max() * 1e3:.2f} mm"


def test_known_force_is_cancelled_exactly(runs):
    """The -J^T F_ext term of (12) (knows_force) cancels the push to rounding (seeds 0-2,
    3 s; measured 2e-16 m)."""
    for seed in SEEDS[:3]:
        a = run(_sim(seed, True, **{"controller.knows_force": True}), 3.0).signals["e"]
        b = runs["literal", seed, False].signals["e"][: len(a)]
        np.testing.assert_allclose(a, b, atol=1e-9, err_msg=f"seed {seed}: not cancelled")


def test_network_with_normalised_inputs_lowers_the_error(runs):
    """docs/models/p004_mobile_manipulator.md (g), 5 seeds: with normalised inputs and a
    larger Gamma the network visibly helps against the same controller with the network
    off: RMS error over 5-10 s below 0.6 of it (measured 0.49-0.51), last-second peak
    below 0.5 (0.39-0.44). With the paper's literal inputs and Gamma = 0.01 it changes the
    RMS error by less than 2 % (measured 0.6-0.7 %): weaker than the paper, whose network
    is what adapts."""

    def rms(res, a, b):
        m = (res.t >= a) & (res.t < b)
        return float(np.sqrt(np.mean(res.signals["e_norm"][m] ** 2)))

    pid = runs["pid", True]
    for seed in SEEDS:
        nn, lit = runs["normalised", seed, True], runs["literal", seed, True]
        assert rms(nn, 5, 10) < 0.6 * rms(pid, 5, 10), (
            f"seed {seed}: RMS error 5-10 s: network {rms(nn, 5, 10) * 1e3:.2f} mm, "
            f"off {rms(pid, 5, 10) * 1e3:.2f} mm"
        )
        assert _window_max(nn, 9, 10) < 0.5 * _window_max(pid, 9, 10), f"seed {seed}"
        assert abs(rms(lit, 0, 10) - rms(pid, 0, 10)) < 0.02 * rms(pid, 0, 10), (
            f"seed {seed}: the literal network should change the error by less than 2 %"
        )


# -- paper-literal switches and this system's own checks ------------------------------


def test_held_network_is_a_negligible_approximation():
    """controller.sampled_network [A]: the network sampled once per row with its output
    held over the substeps, against the paper's continuous law evaluated at every step h
    (normalised ANNC, seeds 0-2, 10 s): the ee errors differ, by less than 20 um
    (measured 3.5 um)."""
    for seed in SEEDS[:3]:
        held = run(_sim(seed, **NORMALISED), 10.0).signals["e_norm"]
        every = run(_sim(seed, **NORMALISED, **{"controller.sampled_network": False}), 10.0)
        gap = np.abs(every.signals["e_norm"] - held).max()
        assert 0.0 < gap < 2e-5, f"seed {seed}: held network off by {gap * 1e6:.1f} um"


def test_explicit_step_beyond_its_stability_limit_is_stopped_and_explained():
    # The explicit scheme (implicit_feedback off) at h = 50 us: K_P = 5000 is far beyond
    # its stability limit h < 2 lambda_min / (K_P + K/phi_b); the implicit default runs it.
    sim = MobileManipulatorSimulation(values={"controller.KP": 5000.0}, substeps=20,
                                      implicit_feedback=False)  # fmt: skip
    res = run(sim, 3.0)
    assert res.diverged is not None, "K_P = 5000 is beyond the explicit stability limit"
    assert "K_P" in res.diverged.advice
    for arr in res.signals.values():
        assert np.all(np.isfinite(arr))


def test_force_components_act_at_once():
    sim = _sim(0, True, **NORMALISED)
    sim.step(300)
    sim.set("force.fz", -5.0)
    sim.set("force.fx", 2.0)
    sim.set("force.t_on", 0.0)
    f = sim.signals["f_ext"].start
    np.testing.assert_array_equal(sim.step(100)[:, f : f + 3], [[2.0, 0.0, -5.0]] * 100)


def test_wheels_turn_and_the_force_arrow_hides():
    sim = _sim(0, True)
    names = [b.name for b in sim.bodies]
    arrow = names.index("force_arrow")
    assert len(sim.bodies) <= 15
    assert not sim.body_visibility()[arrow], "no force at t = 0: the arrow is hidden"
    sim.zeta[3] = 0.7  # left wheel angle
    spoke = sim.body_poses()[names.index("spoke_L")]
    assert np.isclose(np.arctan2(-spoke[2, 0], spoke[0, 0]), 0.7), "the spoke turns"
    sim.step(2100)
    poses = sim.body_poses()
    ee = poses[names.index("ee"), :3, 3]
    assert sim.body_visibility()[arrow], "the push is on: the arrow is shown"
    assert poses[arrow, 2, 3] > ee[2], "the arrow points up from the ee"
    np.testing.assert_allclose(poses[arrow, :3, 2], [0, 0, 1], atol=1e-12,
                               err_msg="its axis (z) along the upward push")  # fmt: skip
    assert np.all(poses[[names.index(n) for n in ("wheel_L", "wheel_R")], 2, 3] == P.rf)
