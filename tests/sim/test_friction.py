"""Friction models and the exact stick-slip velocity update."""

import numpy as np
import pytest
from scipy.optimize import minimize

from adaptlab.sim.friction import (
    MODEL_IDS,
    PARAMETER_NAMES,
    FrictionWorkspace,
    friction_magnitude,
    set_valued_velocity_update,
)
from adaptlab.sim.simulate import run
from adaptlab.sim.systems.arm_friction import TABLE, ArmFrictionSimulation


def test_magnitudes_of_the_paper_model():
    p = np.array([TABLE.default(f"friction.joint1.{n}") for n in PARAMETER_NAMES])
    stribeck = MODEL_IDS["stribeck"]
    assert friction_magnitude(stribeck, p, 0.0) == pytest.approx(36.1), "static = alpha0+alpha1"
    assert friction_magnitude(stribeck, p, 10.0) == pytest.approx(35.9, abs=1e-6)
    assert friction_magnitude(MODEL_IDS["coulomb"], p, 3.0) == 35.0
    assert friction_magnitude(MODEL_IDS["coulomb_viscous"], p, 2.0) == pytest.approx(36.8)
    scv = MODEL_IDS["static_coulomb_viscous"]
    assert friction_magnitude(scv, p, 0.0) == pytest.approx(36.1)
    assert friction_magnitude(scv, p, 1e-9) == pytest.approx(35.0)
    assert friction_magnitude(MODEL_IDS["stribeck_viscous"], p, 2.0) == pytest.approx(
        35 + 1.1 * np.exp(-100) + 1.8
    )


@pytest.mark.parametrize("seed", range(25))
def test_set_valued_update_is_the_convex_minimiser(seed):
    """v = argmin 1/2 (v - v_free)^T M (v - v_free) + sum bound_i |v_i|, checked by scipy."""
    rng = np.random.default_rng(seed)
    n = 2 + seed % 2
    A = rng.normal(size=(n, n))
    M = A @ A.T + 0.5 * np.eye(n)
    v_free = rng.normal(scale=2.0, size=n)
    bound = rng.uniform(0, 3, n)
    status = np.zeros(n, dtype=np.int64)
    v, p = np.empty(n), np.empty(n)
    ws = FrictionWorkspace(n)
    set_valued_velocity_update(M, v_free, bound, status, v, p, ws.floats, ws.ints)

    def J(x):
        d = x - v_free
        return 0.5 * d @ M @ d + bound @ np.abs(x)

    best = minimize(
        J,
        np.zeros(n),
        method="Nelder-Mead",
        options={"xatol": 1e-10, "fatol": 1e-14, "maxiter": 20000},
    )
    assert J(v) <= best.fun + 1e-9, f"not the minimiser: J={J(v)} > {best.fun}"
    np.testing.assert_allclose(M @ (v - v_free), -p, atol=1e-12)
    for i in range(n):
        if v[i] == 0:
            assert abs(p[i]) <= bound[i] * (1 + 1e-9)
        else:
            assert p[i] == pytest.approx(np.sign(v[i]) * bound[i])


def test_pd_step_sticks_exactly():
    """Gravity (~80 N m) + 36.1 N m static friction exceed PD's 100 N m on joint 1."""
    sim = ArmFrictionSimulation("pd", controller="pd")
    res = run(sim, 10.0)
    q = res.signals["q"]
    assert np.max(np.abs(q[:, 0])) < 0.01, f"joint 1 moved {np.max(np.abs(q[:, 0])):.4f} rad"
    last5 = q[res.t >= 5.0, 1]
    drift = last5.max() - last5.min()
    assert drift < 1e-3, f"joint 2 crept {drift:.2e} rad over the last 5 s"
    assert np.all(res.signals["qdot"][res.t >= 5.0, 1] == 0.0), "joint 2 should be exactly stuck"


def test_first_order_convergence_in_dt():
    """Step halving: errors of the scheme shrink roughly linearly with dt."""
    finals = {}
    for dt in (2e-3, 1e-3, 5e-4, 2.5e-4):
        sim = ArmFrictionSimulation("nn", dt=dt)
        finals[dt] = run(sim, 1.0).signals["q"][-1]
    d1 = np.linalg.norm(finals[2e-3] - finals[1e-3])
    d2 = np.linalg.norm(finals[1e-3] - finals[5e-4])
    d3 = np.linalg.norm(finals[5e-4] - finals[2.5e-4])
    assert d2 < 0.75 * d1 and d3 < 0.75 * d2, f"differences {d1:.2e}, {d2:.2e}, {d3:.2e}"
    assert d3 < 1e-2, f"q(1 s) still changes by {d3:.2e} rad at dt = 2.5e-4 s"
