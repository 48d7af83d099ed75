"""Trajectory-tracking controllers of paper 001 for the unicycle's point of interest.

Errors (7) [P]: e = y - y_ref (actual minus desired), e_dot = y_dot - y_ref_dot, with
y_dot from the measured (psi, u, w) and the slip-free kinematics (L_f h).  All gains
are diagonal, given as (2,) vectors for the x and y channels.

1. Feedback linearisation (FLC), eq. (12): the equivalent control on the nominal model
       v_ref = B_hat^-1 (y_ref_ddot - A_hat - 2 sqrt(k) e_dot - k e)
   (the error obeys e_ddot + 2 sqrt(k) e_dot + k e = 0 when the model is exact).

2. Adaptive neural sliding-mode compensation (ANSMC), eqs. (8), (23)-(24) with the
   sliding surface reconstructed in SPEC 2(b) [R] (the literal (8) is undamped):
       S = e_dot + 2 sqrt(k) e + k int e
       v_ref = B_hat^-1 (y_ref_ddot - A_hat - 2 sqrt(k) e_dot - k e - K_S S - v_N
                         - Gamma sign(S))
   so that S_dot = -K_S S + Delta - v_N - Gamma sign(S) where Delta lumps the model
   and slip mismatch; v_N is the RBF compensator of sim/approximators/rbf.py.

3. Martins et al. (2008) adaptive dynamic controller, "only the dynamics is
   compensated" [P]; laws of the Martins toolbox (SPEC 2(b).2):
       nu = y_ref_dot + l tanh((k_xy / l)(y_ref - y))
       u_c = cos psi nu_x + sin psi nu_y,   w_c = (-sin psi nu_x + cos psi nu_y) / a
       sigma1 = u_c_dot + k_u (u_c - u),    sigma2 = w_c_dot + k_w (w_c - w)
       G = [[sigma1, 0, -w^2, u, 0, 0], [0, sigma2, 0, 0, u w, w]],  v_ref = G theta_hat
       theta_hat_dot = diag(gamma) G^T [u_c - u; w_c - w] - diag(sigma_mod) theta_hat
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy", nogil=True)
def linearising_command(yref_dd, e, edot, k, extra, A_hat, B_hat, v):
    """v = B_hat^-1 (y_ref_ddot - A_hat - 2 sqrt(k) e_dot - k e - extra) : (2,) [m/s, rad/s].

    extra : (2,) [m/s^2] the ANSMC terms K_S S + v_N + Gamma sign(S) (zero for the FLC).
    det B_hat = a / (th1 th2) > 0 always, so the inverse exists (Assumption 4).
    """
    r0 = yref_dd[0] - A_hat[0] - 2.0 * np.sqrt(k[0]) * edot[0] - k[0] * e[0] - extra[0]
    r1 = yref_dd[1] - A_hat[1] - 2.0 * np.sqrt(k[1]) * edot[1] - k[1] * e[1] - extra[1]
    det = B_hat[0, 0] * B_hat[1, 1] - B_hat[0, 1] * B_hat[1, 0]
    v[0] = (B_hat[1, 1] * r0 - B_hat[0, 1] * r1) / det
    v[1] = (-B_hat[1, 0] * r0 + B_hat[0, 0] * r1) / det


@njit(cache=True, error_model="numpy", nogil=True)
def sliding_surface(e, edot, int_e, k, S):
    """S = e_dot + 2 sqrt(k) e + k int e : (2,) [m/s] (SPEC 2(b) [R] of (8))."""
    for i in range(2):
        S[i] = edot[i] + 2.0 * np.sqrt(k[i]) * e[i] + k[i] * int_e[i]


@njit(cache=True, error_model="numpy", nogil=True)
def martins_kinematic(y, yref, yref_d, psi, a, kxy, lxy, vc):
    """Kinematic controller: vc = [u_c, w_c] : (2,) [m/s, rad/s], tanh-saturated at l_xy."""
    nux = yref_d[0] + lxy * np.tanh(kxy / lxy * (yref[0] - y[0]))
    nuy = yref_d[1] + lxy * np.tanh(kxy / lxy * (yref[1] - y[1]))
    c, s = np.cos(psi), np.sin(psi)
    vc[0] = c * nux + s * nuy
    vc[1] = (-s * nux + c * nuy) / a


@njit(cache=True, error_model="numpy", nogil=True)
def martins_dynamic(vc, dvc, u, w, ku, kw, theta_hat, G, v):
    """Dynamic compensation v_ref = G theta_hat : (2,); fills the regressor G (2, 6)."""
    G[:, :] = 0.0
    G[0, 0] = dvc[0] + ku * (vc[0] - u)
    G[0, 2] = -w * w
    G[0, 3] = u
    G[1, 1] = dvc[1] + kw * (vc[1] - w)
    G[1, 4] = u * w
    G[1, 5] = w
    for i in range(2):
        acc = 0.0
        for j in range(6):
            acc += G[i, j] * theta_hat[j]
        v[i] = acc


@njit(cache=True, error_model="numpy", nogil=True)
def martins_adapt(G, vtil, gamma, sigma_mod, theta_hat, h):
    """theta_hat += h (diag(gamma) G^T vtil - diag(sigma_mod) theta_hat), forward Euler
    at the controller sample time h [s]; vtil = [u_c - u, w_c - w] : (2,)."""
    for j in range(6):
        g = G[0, j] * vtil[0] + G[1, j] * vtil[1]
        theta_hat[j] += h * (gamma[j] * g - sigma_mod[j] * theta_hat[j])
