"""Adaptive neural-network control (ANNC) in task space, paper 004 (Li, Liu & Yan 2005),
eqs. (7)-(15); docs/models/p004_mobile_manipulator.md (b).

Errors (7), actual minus desired:
  e = x_E - x_Ed,  xdot_r = xdot_Ed - Lambda e,  r = xdot_E - xdot_r = e_dot + Lambda e,
with x_E = [x; x_aleph] (5,), x the ee position (3,) [m], x_aleph the self-motion
coordinate (2,) (x_aleph_dot = J_aleph^T qdot), x_Ed = [x_d; 0] (min qdot^T qdot).

Control (12) [R]:
  tau = (S_bar^T B)^-1 J_E^T [h_hat - K_P r - K_I int_0^t r dt - K sat(r / phi_b)] - J^T F_ext
with S_bar^T B = I_5, J_E^T u = J^T u[:3] + J_aleph u[3:], sgn replaced by the boundary
layer sat(r / phi_b) [A] (K sgn(r) chatters at any practical dt:
docs/models/p004_mobile_manipulator.md (b)), and the -J^T F_ext term only when the
controller is told the force (``knows_force``; default off [A],
docs/models/p004_mobile_manipulator.md (e)).

Networks (9)-(10) [P]: one MISO tanh MLP per task coordinate k = 0..4,
  h_hat_k = sum_j w_ho[k, j] tanh(sum_i x_in[i] W_ih[k, i, j] + th_h[k, j]) + th_o[k].
Adaptation (15) [P], gradient with the filtered error, integrated by forward Euler:
  d w/dt = -Gamma r_k d h_hat_k / d w  for every weight and threshold of net k.

Inputs x_in (28,) = [zeta (8), qdot (5), x_Ed (5), xdot_Ed (5), xddot_Ed (5)]:
  * raw (the paper's literal inputs) [P];
  * normalised [A] (docs/models/p004_mobile_manipulator.md (b)): x_m, y_m, phi_L, phi_R
    set to 0 (they grow without bound and saturate tanh), velocities over INPUT_SCALES,
    positions relative to the start p_0 over 0.2 m (the helix radius).
Inputs that are exactly 0 are skipped in both loops: their products and gradients are 0.

Null-space basis J_aleph (5, 2) of (7) [A] (docs/models/p004_mobile_manipulator.md (b)):
aligning the SVD basis B of null(J) to the previous basis N_prev by orthogonal
Procrustes, N = B U V^T with U S V^T = svd(B^T N_prev), equals the polar factor of
P N_prev with P = I - J^+ J the projector onto null(J):
N = (P N_prev) ((P N_prev)^T (P N_prev))^(-1/2); the kernel uses this closed form
(``null_basis_update``, a 2 x 2 inverse square root, no SVD), and
tests/sim/test_paper004.py checks it against the SVD route (``procrustes_null_basis``).

The closed loop's step is linearly implicit in the velocity feedback of (12)
(``add_velocity_feedback``, see sim/systems/mobile_manipulator.py): a numerical method,
not a change of the law.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from adaptlab.sim.linalg import inv3, matmul

N_TASK = 5  # m = 3 ee coordinates + n - m = 2 self-motion coordinates
N_INPUTS = 28
#: [A] scales of the normalised inputs: joint/wheel speeds [rad/s], task positions
#: relative to p_0 [m], task velocities [m/s], task accelerations [m/s^2] (the helix has
#: 0.2 m radius, 0.13 m/s and 0.08 m/s^2).
INPUT_SCALES = np.array([2.0, 0.2, 0.13, 0.08])


@njit(cache=True)
def annc_inputs(normalised, zeta, qdot, xEd, xEd_dot, xEd_ddot, p0, x_in):
    """Fill x_in (28,) with the raw or the normalised inputs (see the module docstring)."""
    if normalised:
        x_in[0] = x_in[1] = x_in[3] = x_in[4] = 0.0
        x_in[2] = zeta[2]
        for i in range(5, 8):
            x_in[i] = zeta[i]
        for i in range(5):
            x_in[8 + i] = qdot[i] / INPUT_SCALES[0]
            rel = xEd[i] - (p0[i] if i < 3 else 0.0)
            x_in[13 + i] = rel / INPUT_SCALES[1]
            x_in[18 + i] = xEd_dot[i] / INPUT_SCALES[2]
            x_in[23 + i] = xEd_ddot[i] / INPUT_SCALES[3]
    else:
        for i in range(8):
            x_in[i] = zeta[i]
        for i in range(5):
            x_in[8 + i] = qdot[i]
            x_in[13 + i] = xEd[i]
            x_in[18 + i] = xEd_dot[i]
            x_in[23 + i] = xEd_ddot[i]


@njit(cache=True, error_model="numpy")
def fast_tanh(x):
    """tanh(x) through one exp (to the last bit of np.tanh in tests, about twice as fast
    here: the 5 x N_h hidden units are the hot loop's largest cost)."""
    e = np.exp(-2.0 * abs(x))
    return np.copysign((1.0 - e) / (1.0 + e), x)


@njit(cache=True, error_model="numpy")
def nn_forward(x_in, W_ih, th_h, w_ho, th_o, s, h_hat):
    """Outputs h_hat (5,) of (9)-(10); s (5, Nh) receives the hidden tanh values.

    W_ih (5, 28, Nh), th_h (5, Nh), w_ho (5, Nh), th_o (5,).
    """
    nk, n_in, nh = W_ih.shape
    for k in range(nk):
        net = s[k]
        for j in range(nh):
            net[j] = th_h[k, j]
        for i in range(n_in):
            xi = x_in[i]
            if xi != 0.0:
                row = W_ih[k, i]
                for j in range(nh):
                    net[j] += xi * row[j]
        acc = th_o[k]
        for j in range(nh):
            sj = fast_tanh(net[j])
            net[j] = sj
            acc += w_ho[k, j] * sj
        h_hat[k] = acc


@njit(cache=True, error_model="numpy")
def nn_adapt(x_in, r, gamma, dt, W_ih, th_h, w_ho, th_o, s, delta):
    """One forward-Euler step of (15) at the state of ``nn_forward`` (s from it).

    delta (Nh,) is workspace for w_ho (1 - tanh^2), taken before w_ho changes.
    """
    nk, n_in, nh = W_ih.shape
    for k in range(nk):
        g = -gamma * dt * r[k]
        if g == 0.0:
            continue
        for j in range(nh):
            sj = s[k, j]
            delta[j] = g * w_ho[k, j] * (1.0 - sj * sj)
            w_ho[k, j] += g * sj
            th_h[k, j] += delta[j]
        th_o[k] += g
        for i in range(n_in):
            xi = x_in[i]
            if xi != 0.0:
                row = W_ih[k, i]
                for j in range(nh):
                    row[j] += xi * delta[j]


@njit(cache=True)
def sat(x):
    """Boundary-layer saturation sat(x) = clip(x, -1, 1) [A] in place of sgn."""
    return min(1.0, max(-1.0, x))


@njit(cache=True)
def annc_task_force(h_hat, r, int_r, kp, ki, k_rob, phi_b, u):
    """The bracket of (12): u = h_hat - K_P r - K_I int r - K sat(r / phi_b) (5,)."""
    for k in range(N_TASK):
        rob = sat(r[k] / phi_b) if phi_b > 0.0 else np.sign(r[k])
        u[k] = h_hat[k] - kp * r[k] - ki * int_r[k] - k_rob * rob


@njit(cache=True)
def task_errors(x, x_al, J, N, qdot, xEd, xEd_dot, lam, xE, xE_dot, e, r):
    """(7): x_E = [x; x_aleph], xdot_E = [J qdot; J_aleph^T qdot], e = x_E - x_Ed and
    r = (xdot_E - xdot_Ed) + Lambda e, all (5,). J (3, 5), N = J_aleph (5, 2)."""
    for a in range(3):
        xE[a] = x[a]
        acc = 0.0
        for c in range(5):
            acc += J[a, c] * qdot[c]
        xE_dot[a] = acc
    for a in range(2):
        xE[3 + a] = x_al[a]
        acc = 0.0
        for c in range(5):
            acc += N[c, a] * qdot[c]
        xE_dot[3 + a] = acc
    for k in range(N_TASK):
        e[k] = xE[k] - xEd[k]
        r[k] = (xE_dot[k] - xEd_dot[k]) + lam * e[k]


@njit(cache=True)
def annc_control(h_hat, r, int_r, kp, ki, k_rob, phi_b, control_null, knows_force, J, N, F,
                 u, tau):  # fmt: skip
    """tau (5,) of (12) with S_bar^T B = I_5: tau = J_E^T u (- J^T F_ext when
    ``knows_force``), u the bracket (``annc_task_force``). ``control_null`` false: the
    rows x_aleph are dropped, u[3:] = 0 (a what-if; the paper controls them [P])."""
    annc_task_force(h_hat, r, int_r, kp, ki, k_rob, phi_b, u)
    if not control_null:  # the self-motion is left free: no torque along J_aleph
        u[3] = u[4] = 0.0
    for c in range(5):
        acc = N[c, 0] * u[3] + N[c, 1] * u[4]
        for a in range(3):
            acc += J[a, c] * u[a]
            if knows_force:
                acc -= J[a, c] * F[a]
        tau[c] = acc


@njit(cache=True)
def add_velocity_feedback(Mr, h, J, N, r, kp, k_rob, phi_b, control_null, JE):
    """Mr += h J_E^T K_eff J_E: the backward-Euler term of (12)'s velocity feedback.

    tau depends on qdot through r = J_E qdot - xdot_r, so d tau / d qdot = -J_E^T K_eff
    J_E with K_eff = K_P + K sat'(r / phi_b) / phi_b per task coordinate (the rows
    x_aleph only when they are controlled). Solving (Mr + h J_E^T K_eff J_E) qddot = rhs
    is the linearly implicit step of that stiff feedback. JE (5, 5) is workspace."""
    for c in range(5):
        for a in range(3):
            JE[a, c] = J[a, c]
        JE[3, c] = N[c, 0]
        JE[4, c] = N[c, 1]
    for k in range(N_TASK):
        if k >= 3 and not control_null:
            continue
        k_eff = kp
        if phi_b > 0.0 and abs(r[k]) < phi_b:
            k_eff += k_rob / phi_b
        for c in range(5):
            a_c = h * k_eff * JE[k, c]
            for d in range(5):
                Mr[c, d] += a_c * JE[k, d]


@njit(cache=True)
def null_basis_update(J, N):
    """Replace N = J_aleph (5, 2) by the orthonormal basis of null(J) closest to it
    (Procrustes): N <- P N ((P N)^T P N)^(-1/2), P = I - J^T (J J^T)^-1 J.
    Returns det(J J^T) (near 0: a singular pose)."""
    JJt = np.empty((3, 3))
    for a in range(3):
        for c in range(3):
            acc = 0.0
            for k in range(5):
                acc += J[a, k] * J[c, k]
            JJt[a, c] = acc
    inv = np.empty((3, 3))
    det = inv3(JJt, inv)
    JN = np.empty((3, 2))
    matmul(J, N, JN)
    y = np.empty((3, 2))  # (J J^T)^-1 J N
    matmul(inv, JN, y)
    PN = np.empty((5, 2))  # N - J^+ J N with J^+ = J^T (J J^T)^-1
    for k in range(5):
        for c in range(2):
            PN[k, c] = N[k, c] - (J[0, k] * y[0, c] + J[1, k] * y[1, c] + J[2, k] * y[2, c])
    a = b = d = 0.0
    for k in range(5):
        a += PN[k, 0] * PN[k, 0]
        b += PN[k, 0] * PN[k, 1]
        d += PN[k, 1] * PN[k, 1]
    # inverse square root of the 2 x 2 SPD matrix C = [[a, b], [b, d]]:
    # sqrt(C) = (C + s I) / t with s = sqrt(det C), t = sqrt(tr C + 2 s)
    s = math.sqrt(max(a * d - b * b, 0.0))
    t = math.sqrt(a + d + 2.0 * s)
    m00, m01, m11 = (a + s) / t, b / t, (d + s) / t
    dm = m00 * m11 - m01 * m01
    i00, i01, i11 = m11 / dm, -m01 / dm, m00 / dm
    for k in range(5):
        u, v = PN[k, 0], PN[k, 1]
        N[k, 0] = u * i00 + v * i01
        N[k, 1] = u * i01 + v * i11
    return det


@njit(cache=True)
def integrate_self_motion(h, N, qdot, x_al):
    """x_aleph += h J_aleph^T qdot: the self-motion coordinate integrated as a state
    (docs/models/p004_mobile_manipulator.md (a)), with the new qdot of the step."""
    for a in range(2):
        acc = 0.0
        for c in range(5):
            acc += N[c, a] * qdot[c]
        x_al[a] += h * acc


def initial_null_basis(J: np.ndarray) -> np.ndarray:
    """An orthonormal basis (5, 2) of null(J) from the SVD (the start of the alignment)."""
    _, _, Vt = np.linalg.svd(J)
    return np.ascontiguousarray(Vt[3:].T)


def procrustes_null_basis(J: np.ndarray, N_prev: np.ndarray) -> np.ndarray:
    """The SVD route of docs/models/p004_mobile_manipulator.md (b), for tests: SVD basis
    B of null(J) aligned to N_prev by orthogonal Procrustes, B U V^T with
    U S V^T = svd(B^T N_prev)."""
    B = initial_null_basis(J)
    U, _, Vt = np.linalg.svd(B.T @ N_prev)
    return B @ U @ Vt


def init_weights(rng: np.random.Generator, hidden: int, w_ih_range: float, th_h_range: float):
    """[A] initial weights (docs/models/p004_mobile_manipulator.md (b)):
    W_ih ~ U(-w_ih_range, w_ih_range), th_h ~ U(-th_h_range, th_h_range), w_ho = 0,
    th_o = 0 (with all weights zero the gradients of (15) vanish).
    Returns (W_ih (5, 28, Nh), th_h (5, Nh), w_ho (5, Nh), th_o (5,))."""
    W_ih = rng.uniform(-w_ih_range, w_ih_range, size=(N_TASK, N_INPUTS, hidden))
    th_h = rng.uniform(-th_h_range, th_h_range, size=(N_TASK, hidden))
    return W_ih, th_h, np.zeros((N_TASK, hidden)), np.zeros(N_TASK)
