"""NN friction-compensating controllers of paper 000 (Selmic & Lewis), Sec. 6.

Control (6.18), with e = q_d - q and r = e_dot + Lambda e:

    tau = W1^T sigma_bar(V1^T x_bar) + W2^T phi_bar(V2^T x_bar) + Kv r - v
    v   = -Kz (||Z||_F + Zb) r                                   (6.25), optional
    Z   = blockdiag(W1, W2, V1)                                  (6.13)

Tuning, with scalar gains S, T, E times identity [A: docs/models/p000_two_link_arm.md (e) A5]:

    dW1/dt = S sigma_bar r^T - S sigma' V1^T x_bar r^T - k S ||r|| W1    (6.27)
    dV1/dt = T x_bar (sigma'^T W1 r)^T - k T ||r|| V1                     (6.28)
    dW2/dt = E phi_bar r^T - k E ||r|| W2                                 (6.29)

The standard NN (Lewis, Yesildirek & Liu 1996) is the same law without W2 (zero jump
nodes).  NN input (2.9): x = [q, qdot, q_d, qdot_d, qddot_d] (10,) plus the bias 1.
V1(0) ~ U(-1, 1) from the run's seed [A], W1(0) = W2(0) = 0 [P].

``nn_control`` evaluates the control at one instant and advances the weights by one
forward-Euler step of the tuning laws (the closed loop, sim/systems/arm_friction.py,
steps the plant with the same dt); doing both in one pass over the weights is what
makes the loop fast.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from adaptlab.sim.approximators.jump_basis import jump_layer
from adaptlab.sim.approximators.two_layer_nn import hidden_layer, output_layer


@njit(cache=True)
def nn_input(q, qdot, q_d, qdot_d, qddot_d, x_bar) -> None:
    """x_bar = [1, q, qdot, q_d, qdot_d, qddot_d] (1 + 5n,), eq. (2.9)."""
    n = q.shape[0]
    x_bar[0] = 1.0
    for i in range(n):
        x_bar[1 + i] = q[i]
        x_bar[1 + n + i] = qdot[i]
        x_bar[1 + 2 * n + i] = q_d[i]
        x_bar[1 + 3 * n + i] = qdot_d[i]
        x_bar[1 + 4 * n + i] = qddot_d[i]


@njit(cache=True, fastmath=True, error_model="numpy")
def nn_control(
    x_bar: np.ndarray,
    qdot: np.ndarray,
    r: np.ndarray,
    V1: np.ndarray,
    W1: np.ndarray,
    W2: np.ndarray,
    n_jump: int,
    fast_bias: bool,
    two_sided: bool,
    basis: int,
    left_continuous: bool,
    S: float,
    T: float,
    E: float,
    k: float,
    robust: bool,
    Kz: float,
    Zb: float,
    dt: float,
    f_hat: np.ndarray,
    f_jump: np.ndarray,
    v_robust: np.ndarray,
    norms: np.ndarray,
    z: np.ndarray,
    s: np.ndarray,
    s_bar: np.ndarray,
    g: np.ndarray,
    phi_bar: np.ndarray,
) -> None:
    """NN part of (6.18) at one instant, then one Euler step dt [s] of (6.27)-(6.29).

    n_jump jump nodes per joint and, with ``fast_bias``, the bias row of W2 (6.12); the
    standard NN is n_jump = 0 without the fast bias.

    Shapes: x_bar (n_in+1,), qdot (n,), r (n,), V1 (n_in+1, L), W1 (L+1, n),
    W2 (rows, n), updated in place; outputs f_hat, f_jump, v_robust (n,) [N m] and
    norms (3,) = Frobenius norms of W1, W2, V1 *before* the step (the weights that made
    f_hat); z, s, g (L,), s_bar (L+1,), phi_bar (rows,) are scratch.
    f_hat is the whole network output, f_jump its jump-node part W2^T phi_bar.
    """
    n = r.shape[0]
    L = V1.shape[1]
    hidden_layer(V1, x_bar, z, s)
    s_bar[0] = 1.0
    for l in range(L):
        s_bar[1 + l] = s[l]
    output_layer(W1, s_bar, f_hat)
    jump_layer(qdot, n_jump, fast_bias, two_sided, basis, left_continuous, phi_bar)
    output_layer(W2, phi_bar, f_jump)
    for i in range(n):
        f_hat[i] += f_jump[i]

    r_norm = 0.0
    for i in range(n):
        r_norm += r[i] * r[i]
    r_norm = np.sqrt(r_norm)

    if robust:
        zf = 0.0
        for A in (W1, W2, V1):
            for a in range(A.shape[0]):
                for b in range(A.shape[1]):
                    zf += A[a, b] * A[a, b]
        zf = np.sqrt(zf)
        for i in range(n):
            v_robust[i] = -Kz * (zf + Zb) * r[i]
    else:
        for i in range(n):
            v_robust[i] = 0.0

    # sigma'^T W1 r (L,) for (6.28), with the W1 of this instant (before its own step).
    for l in range(L):
        w_r = 0.0
        for i in range(n):
            w_r += W1[1 + l, i] * r[i]
        g[l] = s[l] * (1.0 - s[l]) * w_r
    # (6.27), with sigma' V1^T x_bar = (0, sigma_l (1 - sigma_l) z_l). Each weight is read
    # once: its square goes into the norm, its new value is written back.
    decay = k * S * r_norm
    acc = 0.0
    for i in range(n):
        w = W1[0, i]
        acc += w * w
        W1[0, i] = w + dt * (S * r[i] - decay * w)
    for l in range(L):
        a = S * (s[l] - s[l] * (1.0 - s[l]) * z[l])
        for i in range(n):
            w = W1[1 + l, i]
            acc += w * w
            W1[1 + l, i] = w + dt * (a * r[i] - decay * w)
    norms[0] = np.sqrt(acc)
    # (6.28)
    decay = k * T * r_norm
    acc = 0.0
    for j in range(V1.shape[0]):
        tx = T * x_bar[j]
        for l in range(L):
            w = V1[j, l]
            acc += w * w
            V1[j, l] = w + dt * (tx * g[l] - decay * w)
    norms[2] = np.sqrt(acc)
    # (6.29). Slots beyond n_jump hold phi = 0 and W2 = 0 (zeroed when the node count
    # drops), so they stay 0 without a special case.
    decay = k * E * r_norm
    acc = 0.0
    for l in range(W2.shape[0]):
        ep = E * phi_bar[l]
        for i in range(n):
            w = W2[l, i]
            acc += w * w
            W2[l, i] = w + dt * (ep * r[i] - decay * w)
    norms[1] = np.sqrt(acc)
