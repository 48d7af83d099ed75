"""Paper 004 (Li, Liu & Yan 2005): the mobile manipulator's dynamics against pinocchio,
and the ANNC's claims on the helix with a 1 N push at t = 2 s (SPEC.md section 5)."""

import numpy as np
import pinocchio as pin
import pytest

from sim.plants.mobile_manipulator import (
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
from sim.simulate import ParameterError, run
from sim.systems.mobile_manipulator import (
    ANNCConfig,
    EndEffectorForce,
    MobileManipulatorSimulation,
    initial_null_basis,
    null_basis_update,
    procrustes_null_basis,
)

P = MobileManipulatorParams()
NORMALISED = dict(inputs="normalised", Gamma=1.0)  # [A] the spec's "larger Gamma"


def _sim(force_on=True, **ctrl):
    return MobileManipulatorSimulation(
        controller=ANNCConfig(**ctrl), force=EndEffectorForce(on=force_on)
    )


@pytest.fixture(scope="module")
def runs():
    """10 s runs (the paper's duration): literal ANNC, normalised ANNC, network off;
    each with and without the push."""
    cases = {"literal": {}, "normalised": NORMALISED, "pid": dict(nn=False)}
    out = {}
    for name, ctrl in cases.items():
        for on in (True, False):
            out[name, on] = run(_sim(on, **ctrl), 10.0)
    return out


def _window_max(res, a, b, sig="e_norm"):
    m = (res.t >= a) & (res.t < b)
    return float(np.max(np.abs(res.signals[sig][m])))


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
    finite-difference ee velocity along zeta_dot = S_bar qdot (SPEC 5(f) checks)."""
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
    scheme at h = 50 us that SPEC 5 calls for: the end-effector error agrees to 0.2 mm
    over the 10 s helix, while the explicit scheme at the same 0.5 ms chatters."""
    ref = run(MobileManipulatorSimulation(substeps=20, implicit_feedback=False), 10.0)
    fast = run(MobileManipulatorSimulation(), 10.0)
    gap = np.abs(fast.signals["e_norm"] - ref.signals["e_norm"]).max()
    assert gap < 2e-4, f"implicit h = 0.5 ms departs from explicit 50 us by {gap * 1e3:.3f} mm"
    explicit = run(MobileManipulatorSimulation(substeps=2, implicit_feedback=False), 10.0)
    tau_ref = np.abs(ref.signals["tau"]).max()
    assert explicit.diverged is not None or np.abs(explicit.signals["tau"]).max() > 3 * tau_ref, (
        "the explicit step at 0.5 ms should chatter (this is what implicit feedback removes)"
    )


def test_passive_robot_conserves_energy():
    """tau = 0, no force, h = 1e-4 s: semi-implicit Euler keeps the energy within 0.5 %
    of the energy exchanged over 1 s (the arm falls under gravity)."""
    sim = MobileManipulatorSimulation(
        controller=ANNCConfig(KP=0, KI=0, K=0, nn=False),
        force=EndEffectorForce(on=False),
        dt=1e-3,
        substeps=10,
    )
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
    """Fig. 3c: the ee error converges. Its peak comes from the initial gravity sag; with
    the literal gains the integral term halves it by the last second; with normalised
    inputs and Gamma = 1 the network brings it below 0.3 of the peak."""
    for name, ratio in (("literal", 0.6), ("normalised", 0.3)):
        res = runs[name, True]
        assert res.diverged is None, f"{name}: {res.diverged}"
        peak, last = _window_max(res, 0, 10), _window_max(res, 9, 10)
        assert peak < 0.05, f"{name}: peak ee error {peak * 100:.2f} cm"
        assert last < ratio * peak, (
            f"{name}: last-second error {last * 1000:.1f} mm not below {ratio} x peak "
            f"{peak * 1000:.1f} mm"
        )


def test_self_motion_stays_bounded(runs):
    """Fig. 3b: the self-motion velocities stay bounded (the paper's 'no torque
    instability caused by self-motions'); left uncontrolled they are 5x larger."""
    for name in ("literal", "normalised", "pid"):
        res = runs[name, True]
        xad = np.abs(res.signals["x_aleph_dot"])
        assert xad.max() < 1.5, f"{name}: |x_aleph_dot| reached {xad.max():.2f} 1/s"
        assert np.abs(res.signals["x_aleph"]).max() < 0.2, f"{name}: x_aleph drifted"
        assert np.abs(res.signals["tau"]).max() < 100.0, f"{name}: torque peak too large"
    free = run(_sim(True, self_motion_control=False), 5.0)
    assert (
        np.abs(free.signals["x_aleph_dot"]).max()
        > 5 * np.abs(runs["literal", True].signals["x_aleph_dot"]).max()
    ), "without self-motion control the null-space motion should grow"


def test_push_is_small_and_the_error_returns_to_its_pre_push_level(runs):
    """Fig. 3c-d: the 1 N push at t = 2 s gives only a small bump. Its effect
    de = e(push) - e(no push) peaks within 50 % of F / (Lambda (K_P + K / phi_b)) = 1.7 mm
    (the static estimate that ignores the coupling of the task coordinates), and the
    ee error over [2, 4] s stays below its pre-push level (max over [1.5, 2] s)."""
    bound = 1.0 / (2.0 * (50.0 + 50.0 / 0.2))
    for name in ("literal", "normalised", "pid"):
        on, off = runs[name, True], runs[name, False]
        de = np.linalg.norm(on.signals["e"][:, :3] - off.signals["e"][:, :3], axis=1)
        assert np.all(de[on.t < 2.0] == 0.0), "nothing differs before the push"
        assert 0.5 * bound < de.max() < 1.5 * bound, (
            f"{name}: push response {de.max() * 1000:.2f} mm, expected about {bound * 1000:.2f} mm"
        )
        pre, post = _window_max(on, 1.5, 2.0), _window_max(on, 2.0, 4.0)
        assert post <= pre, f"{name}: error after the push {post:.4f} m > before {pre:.4f} m"


def test_network_rejects_the_push_and_pid_alone_is_slow(runs):
    """With the network (normalised inputs, Gamma = 1) the push response halves within
    8 s of the push; the integral term alone needs (K_P + K/phi_b)/K_I = 30 s."""
    t = runs["pid", True].t
    res = {}
    for name in ("normalised", "pid"):
        de = np.linalg.norm(
            runs[name, True].signals["e"][:, :3] - runs[name, False].signals["e"][:, :3], axis=1
        )
        res[name] = (de.max(), de[t >= 9.9].max())
    peak, end = res["normalised"]
    assert end < 0.5 * peak, f"network: push response {end * 1e3:.2f} of {peak * 1e3:.2f} mm"
    peak, end = res["pid"]
    assert end > 0.7 * peak, f"PID alone unexpectedly fast: {end * 1e3:.2f} of {peak * 1e3:.2f}"


def test_known_force_is_cancelled_exactly():
    a = run(_sim(True, knows_force=True), 3.0).signals["e"]
    b = run(_sim(False), 3.0).signals["e"]
    np.testing.assert_allclose(a, b, atol=1e-9, err_msg="-J^T F_ext should cancel the push")


def test_network_with_normalised_inputs_lowers_the_error(runs):
    """SPEC 5(d): with normalised inputs and a larger Gamma the network visibly helps
    against the same controller with the network off; with the literal inputs and
    Gamma = 0.01 it contributes almost nothing."""

    def rms(res, a, b):
        m = (res.t >= a) & (res.t < b)
        return float(np.sqrt(np.mean(res.signals["e_norm"][m] ** 2)))

    nn, pid, lit = runs["normalised", True], runs["pid", True], runs["literal", True]
    assert rms(nn, 5, 10) < 0.7 * rms(pid, 5, 10), (
        f"RMS error 5-10 s: network {rms(nn, 5, 10) * 1e3:.2f} mm, "
        f"off {rms(pid, 5, 10) * 1e3:.2f} mm"
    )
    assert _window_max(nn, 9, 10) < 0.5 * _window_max(pid, 9, 10)
    assert abs(rms(lit, 0, 10) - rms(pid, 0, 10)) < 0.05 * rms(pid, 0, 10), (
        "the literal network should change the error by less than 5 %"
    )


# -- the live loop --------------------------------------------------------------------


def test_same_seed_is_bit_identical_and_seeds_differ():
    def e_of(seed):
        s = MobileManipulatorSimulation(controller=ANNCConfig(**NORMALISED), seed=seed)
        return run(s, 0.5).signals["e"]

    a, b, c = e_of(3), e_of(3), e_of(4)
    assert np.array_equal(a, b), "the same seed must give the same run bit for bit"
    assert not np.array_equal(a, c), "different seeds must give different runs"


def test_live_stepping_equals_batch_and_reset_replays():
    batch = run(_sim(True, **NORMALISED), 0.6).signals["e"]
    sim = _sim(True, **NORMALISED)
    live = np.vstack([sim.step(n) for n in (1, 99, 300, 200)])
    np.testing.assert_array_equal(live[:, 1:6], batch)
    assert live[-1, 0] == pytest.approx(0.599)
    sim.reset()
    np.testing.assert_array_equal(sim.step(600)[:, 1:6], batch)


def test_parameter_changes_between_steps_take_effect():
    sim, ref = _sim(True, **NORMALISED), _sim(True, **NORMALISED)
    sim.step(300)
    ref.step(300)
    sim.set("controller.nn", False)
    sim.set("force.fz", -5.0)
    sim.set("force.t_on", 0.0)
    a, b = sim.step(100), ref.step(100)
    h = sim.signals["h_hat"].start
    assert np.all(a[:, h : h + 5] == 0.0), "network off: h_hat = 0"
    f = sim.signals["f_ext"].start
    assert np.all(a[:, f + 2] == -5.0), "the new force acts at once"
    assert not np.allclose(a[:, 1:6], b[:, 1:6])
    sim.set("controller.Gamma", 0.5)
    assert sim.get("controller.Gamma") == 0.5
    with pytest.raises(ParameterError, match="controller.Gamma"):
        sim.set("controller.Gamma", -1.0)
    with pytest.raises(ParameterError, match="force.magnitude"):
        sim.set("force.magnitude", [1.0, 2.0])


def test_divergence_is_detected_and_explained():
    # The explicit scheme (implicit_feedback off) at h = 50 us: K_P = 5000 is far beyond
    # its stability limit h < 2 lambda_min / (K_P + K/phi_b).
    sim = MobileManipulatorSimulation(
        controller=ANNCConfig(KP=5000.0), substeps=20, implicit_feedback=False
    )
    res = run(sim, 3.0)
    assert res.diverged is not None, "K_P = 5000 is beyond the explicit stability limit"
    assert "K_P" in res.diverged.advice
    for arr in res.signals.values():
        assert np.all(np.isfinite(arr))


def test_poses_are_rigid_wheels_turn_and_the_arrow_hides():
    sim = _sim(True)
    poses = sim.body_poses()
    names = [b.name for b in sim.bodies]
    assert poses.shape == (len(sim.bodies), 4, 4) and len(sim.bodies) <= 15
    arrow = names.index("force_arrow")
    assert poses[arrow, 2, 3] < 0, "no force at t = 0: the arrow is below the floor"
    sim.zeta[3] = 0.7  # left wheel angle
    spoke = sim.body_poses()[names.index("spoke_L")]
    assert np.isclose(np.arctan2(-spoke[2, 0], spoke[0, 0]), 0.7), "the spoke turns"
    sim.step(2100)
    poses = sim.body_poses()
    R = poses[:, :3, :3]
    np.testing.assert_allclose(
        R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-12
    )
    ee = poses[names.index("ee"), :3, 3]
    assert poses[arrow, 2, 3] > ee[2], "the push is on: the arrow points up from the ee"
    assert np.all(poses[[names.index(n) for n in ("wheel_L", "wheel_R")], 2, 3] == P.rf)
