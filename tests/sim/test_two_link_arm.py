"""Closed-form arm dynamics (7.1)-(7.2) against pinocchio, and the structural properties."""

import numpy as np
import pinocchio as pin
import pytest

from adaptlab.sim.plants.two_link_arm import TwoLinkArmParams, build_model, dynamics_terms

PARAMS = TwoLinkArmParams()
RNG = np.random.default_rng(1234)
STATES = [(RNG.uniform(-np.pi, np.pi, 2), RNG.uniform(-5, 5, 2)) for _ in range(50)]


@pytest.fixture(scope="module")
def model_data():
    model = build_model(PARAMS)
    return model, model.createData()


@pytest.mark.parametrize("q,qdot", STATES[:20])
def test_closed_form_matches_pinocchio(model_data, q, qdot):
    model, data = model_data
    M, Vm, G = dynamics_terms(PARAMS, q, qdot)
    M_pin = pin.crba(model, data, q)
    M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
    np.testing.assert_allclose(M, M_pin, atol=1e-10, err_msg="M(q) differs from pin.crba")
    nle = pin.nonLinearEffects(model, data, q, qdot)
    np.testing.assert_allclose(
        Vm @ qdot + G, nle, atol=1e-10, err_msg="Vm qdot + G differs from pin.nonLinearEffects"
    )
    np.testing.assert_allclose(
        G,
        pin.computeGeneralizedGravity(model, data, q),
        atol=1e-10,
        err_msg="G(q) differs from pin.computeGeneralizedGravity",
    )


@pytest.mark.parametrize("q,qdot", STATES[20:30])
def test_forward_then_inverse_dynamics_returns_tau(model_data, q, qdot):
    model, data = model_data
    tau = RNG.uniform(-100, 100, 2)
    M, Vm, G = dynamics_terms(PARAMS, q, qdot)
    qdd = np.linalg.solve(M, tau - Vm @ qdot - G)
    np.testing.assert_allclose(pin.aba(model, data, q, qdot, tau), qdd, atol=1e-9)
    np.testing.assert_allclose(pin.rnea(model, data, q, qdot, qdd), tau, atol=1e-9)


@pytest.mark.parametrize("q,qdot", STATES[30:])
def test_mass_matrix_spd_and_skew_property(q, qdot):
    M, Vm, _ = dynamics_terms(PARAMS, q, qdot)
    np.testing.assert_allclose(M, M.T, atol=0)
    assert np.all(np.linalg.eigvalsh(M) > 0), "M(q) must be positive definite"
    h = 1e-6
    M_next, _, _ = dynamics_terms(PARAMS, q + h * qdot, qdot)
    M_prev, _, _ = dynamics_terms(PARAMS, q - h * qdot, qdot)
    Mdot = (M_next - M_prev) / (2 * h)
    N = Mdot - 2 * Vm
    np.testing.assert_allclose(N, -N.T, atol=1e-6, err_msg="Mdot - 2 Vm is not skew-symmetric")
