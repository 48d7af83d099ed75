"""Adaptive neural-network control (ANNC) in task space, paper 004 (Li, Liu & Yan 2005),
eqs. (7)-(15); SPEC.md section 5(b).

Errors (7), actual minus desired:
  e = x_E - x_Ed,  xdot_r = xdot_Ed - Lambda e,  r = xdot_E - xdot_r = e_dot + Lambda e,
with x_E = [x; x_aleph] (5,), x the ee position (3,) [m], x_aleph the self-motion
coordinate (2,) (x_aleph_dot = J_aleph^T qdot), x_Ed = [x_d; 0] (min qdot^T qdot).

Control (12) [R]:
  tau = (S_bar^T B)^-1 J_E^T [h_hat - K_P r - K_I int_0^t r dt - K sat(r / phi_b)] - J^T F_ext
with S_bar^T B = I_5, J_E^T u = J^T u[:3] + J_aleph u[3:], sgn replaced by the boundary
layer sat(r / phi_b) [A] (SPEC 5(b): K sgn(r) chatters at any practical dt), and the
-J^T F_ext term only when the controller is told the force (``knows_force``; default off
[A], SPEC 5(e).3).

Networks (9)-(10) [P]: one MISO tanh MLP per task coordinate k = 0..4,
  h_hat_k = sum_j w_ho[k, j] tanh(sum_i x_in[i] W_ih[k, i, j] + th_h[k, j]) + th_o[k].
Adaptation (15) [P], gradient with the filtered error, integrated by forward Euler:
  d w/dt = -Gamma r_k d h_hat_k / d w  for every weight and threshold of net k.

Inputs x_in (28,) = [zeta (8), qdot (5), x_Ed (5), xdot_Ed (5), xddot_Ed (5)]:
  * raw (the paper's literal inputs) [P];
  * normalised [A] (SPEC 5(d)/(e).5): x_m, y_m, phi_L, phi_R set to 0 (they grow without
    bound and saturate tanh), velocities over INPUT_SCALES, positions relative to the
    start p_0 over 0.2 m (the helix radius).
Inputs that are exactly 0 are skipped in both loops: their products and gradients are 0.
"""

from __future__ import annotations

import numpy as np
from numba import njit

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


def init_weights(rng: np.random.Generator, hidden: int, w_ih_range=0.2, th_h_range=1.0):
    """[A] initial weights (SPEC 5(b)): W_ih ~ U(-0.2, 0.2), th_h ~ U(-1, 1), w_ho = 0,
    th_o = 0 (with all weights zero the gradients of (15) vanish).
    Returns (W_ih (5, 28, Nh), th_h (5, Nh), w_ho (5, Nh), th_o (5,))."""
    W_ih = rng.uniform(-w_ih_range, w_ih_range, size=(N_TASK, N_INPUTS, hidden))
    th_h = rng.uniform(-th_h_range, th_h_range, size=(N_TASK, hidden))
    return W_ih, th_h, np.zeros((N_TASK, hidden)), np.zeros(N_TASK)
