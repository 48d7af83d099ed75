"""Plain numpy twin of sim/systems/arm_friction.py, one Python iteration per step.

The same equations and the same stepping scheme, written for clarity instead of speed:
it is the baseline of bench/sim_speed.py and a cross-check of the compiled kernel
(tests/sim/test_baselines.py).  Also the smoothed right-hand side used with scipy's
solve_ivp (friction sgn -> tanh(v/eps)), which cannot integrate the set-valued law
(docs/models/p000_two_link_arm.md (e) A11).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from adaptlab.sim.approximators.jump_basis import BASIS_IDS, jump_layer_size, jump_slot
from adaptlab.sim.friction import (
    MODEL_IDS,
    FrictionWorkspace,
    friction_magnitude,
    set_valued_velocity_update,
)
from adaptlab.sim.systems.arm_friction import ArmFrictionSimulation


def _terms(p, q, v):
    a1, a2, m1, m2, g = p
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    M = np.array(
        [
            [
                (m1 + m2) * a1**2 + m2 * a2**2 + 2 * m2 * a1 * a2 * c2,
                m2 * a2**2 + m2 * a1 * a2 * c2,
            ],
            [m2 * a2**2 + m2 * a1 * a2 * c2, m2 * a2**2],
        ]
    )
    k = m2 * a1 * a2 * s2
    Vm = np.array([[-k * v[1], -k * (v[0] + v[1])], [k * v[0], 0.0]])
    c12 = np.cos(q[0] + q[1])
    G = np.array([(m1 + m2) * g * a1 * np.cos(q[0]) + m2 * g * a2 * c12, m2 * g * a2 * c12])
    return M, Vm, G


def _config(sim: ArmFrictionSimulation) -> SimpleNamespace:
    """The controller settings of ``sim`` as attributes (its current values)."""
    v = {p.split(".")[-1]: sim.get(p) for p in sim.parameters() if p.startswith("controller.")}
    return SimpleNamespace(kind=sim.kind, lam=v["Lambda"], kv=v["Kv"], **{
        k: v.get(k, sim.values[f"controller.{k}"]) for k in (
            "S", "T", "E", "k", "jump_nodes", "fast_bias", "jump_basis", "two_sided", "robust")})


def _phi(qdot, n_jump, bias):
    phi = np.zeros(jump_layer_size(2))
    phi[0] = 1.0 if bias else 0.0
    if n_jump == 0:
        return phi
    for j in range(2):
        for k in range(n_jump):
            phi[jump_slot(j, 0, k)] = 0.0 if qdot[j] < 0 else (1 - np.exp(-qdot[j])) ** k
    return phi


def _nn(c, x_bar, qdot, r, V1, W1, W2):
    z = V1.T @ x_bar
    s = 1.0 / (1.0 + np.exp(-z))
    s_bar = np.concatenate([[1.0], s])
    ds = s * (1 - s)
    phi = _phi(qdot, c.jump_nodes, c.fast_bias)
    f_hat = W1.T @ s_bar + W2.T @ phi
    rn = np.linalg.norm(r)
    sp_Vx = np.concatenate([[0.0], ds * z])  # sigma' V1^T x_bar
    dW1 = c.S * np.outer(s_bar - sp_Vx, r) - c.k * c.S * rn * W1
    dV1 = c.T * np.outer(x_bar, ds * (W1[1:] @ r)) - c.k * c.T * rn * V1
    dW2 = c.E * np.outer(phi, r) - c.k * c.E * rn * W2
    return f_hat, dW1, dV1, dW2


def run_numpy_loop(sim: ArmFrictionSimulation, duration: float) -> np.ndarray:
    """q (T, 2) of the same run as the compiled kernel, from a fresh ``sim`` (not advanced).

    Supports the default options (sigmoid_jump, one-sided, right-continuous, no robust term).
    """
    c, dt = _config(sim), sim.dt
    assert c.jump_basis == "sigmoid_jump" and not c.two_sided and not c.robust
    p = sim.plant.as_array()
    fric, model = sim._fric.copy(), MODEL_IDS[sim.get("friction.model")]
    q, v = sim.q.copy(), sim.qdot.copy()
    V1, W1, W2 = sim.V1.copy(), sim.W1.copy(), sim.W2.copy()
    status = np.zeros(2, dtype=np.int64)
    n = int(round(duration / dt))
    t = np.arange(n) * dt
    q_d, qd_dot, qd_ddot = sim.reference.evaluate(t)
    out = np.empty((n, 2))
    v_new, imp = np.empty(2), np.empty(2)
    ws = FrictionWorkspace(2)
    for i in range(n):
        out[i] = q
        e = q_d[i] - q
        r = (qd_dot[i] - v) + c.lam * e
        tau = c.kv * r
        if c.kind == "nn":
            x_bar = np.concatenate([[1.0], q, v, q_d[i], qd_dot[i], qd_ddot[i]])
            f_hat, dW1, dV1, dW2 = _nn(c, x_bar, v, r, V1, W1, W2)
            tau = tau + f_hat
        M, Vm, G = _terms(p, q, v)
        v_free = v + dt * np.linalg.solve(M, tau - Vm @ v - G)
        bound = dt * np.array([friction_magnitude(model, fric[j], abs(v[j])) for j in range(2)])
        set_valued_velocity_update(M, v_free, bound, status, v_new, imp, ws.floats, ws.ints)
        v = v_new.copy()
        q = q + dt * v
        if c.kind == "nn":
            W1, V1, W2 = W1 + dt * dW1, V1 + dt * dV1, W2 + dt * dW2
    return out


def smoothed_rhs(sim: ArmFrictionSimulation, eps: float):
    """f(t, y) for solve_ivp: y = [q, qdot, W1, V1, W2] flattened, friction tanh(v/eps)."""
    c = _config(sim)
    p = sim.plant.as_array()
    fric, model = sim._fric.copy(), MODEL_IDS[sim.get("friction.model")]
    L = sim.V1.shape[1]
    n1, nw1, nw2 = 11 * L, (L + 1) * 2, jump_layer_size(2) * 2
    assert BASIS_IDS[c.jump_basis] == BASIS_IDS["sigmoid_jump"]

    def f(t, y):
        q, v = y[0:2], y[2:4]
        W1 = y[4 : 4 + nw1].reshape(L + 1, 2)
        V1 = y[4 + nw1 : 4 + nw1 + n1].reshape(11, L)
        W2 = y[4 + nw1 + n1 :].reshape(-1, 2)
        q_d, qd_dot, qd_ddot = (a[0] for a in sim.reference.evaluate(np.array([t])))
        e = q_d - q
        r = (qd_dot - v) + c.lam * e
        tau = c.kv * r
        dy = np.zeros_like(y)
        if c.kind == "nn":
            x_bar = np.concatenate([[1.0], q, v, q_d, qd_dot, qd_ddot])
            f_hat, dW1, dV1, dW2 = _nn(c, x_bar, v, r, V1, W1, W2)
            tau = tau + f_hat
            dy[4 : 4 + nw1] = dW1.ravel()
            dy[4 + nw1 : 4 + nw1 + n1] = dV1.ravel()
            dy[4 + nw1 + n1 :] = dW2.ravel()
        M, Vm, G = _terms(p, q, v)
        F = np.array(
            [friction_magnitude(model, fric[j], abs(v[j])) * np.tanh(v[j] / eps) for j in range(2)]
        )
        dy[0:2] = v
        dy[2:4] = np.linalg.solve(M, tau - Vm @ v - G - F)
        return dy

    y0 = np.concatenate([sim.q, sim.qdot, sim.W1.ravel(), sim.V1.ravel(), sim.W2.ravel()])
    assert len(y0) == 4 + nw1 + n1 + nw2
    return f, y0
