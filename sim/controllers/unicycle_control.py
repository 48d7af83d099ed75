"""Trajectory-tracking controllers of paper 001 for the unicycle's point of interest.

Errors (7) [P]: e = y - y_ref (actual minus desired), e_dot = y_dot - y_ref_dot, with
y_dot from the measured (psi, u, w) and the slip-free kinematics (L_f h).  All gains
are diagonal, given as (2,) vectors for the x and y channels.

1. Feedback linearisation (FLC), eq. (12): the equivalent control on the nominal model
       v_ref = B_hat^-1 (y_ref_ddot - A_hat - 2 sqrt(k) e_dot - k e)
   (the error obeys e_ddot + 2 sqrt(k) e_dot + k e = 0 when the model is exact).

2. Adaptive neural sliding-mode compensation (ANSMC), eqs. (8), (23)-(24) with the
   sliding surface reconstructed [R] (the literal (8) is undamped; see
   docs/models/p001_unicycle.md (b)):
       S = e_dot + 2 sqrt(k) e + k int e
       v_ref = B_hat^-1 (y_ref_ddot - A_hat - 2 sqrt(k) e_dot - k e - K_S S - v_N
                         - Gamma sign(S))
   so that S_dot = -K_S S + Delta - v_N - Gamma sign(S) where Delta lumps the model
   and slip mismatch; v_N is the RBF compensator of sim/approximators/rbf.py.

3. Martins et al. (2008) adaptive dynamic controller, "only the dynamics is
   compensated" [P]; laws of the Martins toolbox (docs/models/p001_unicycle.md (b)):
       nu = y_ref_dot + l tanh((k_xy / l)(y_ref - y))
       u_c = cos psi nu_x + sin psi nu_y,   w_c = (-sin psi nu_x + cos psi nu_y) / a
       sigma1 = u_c_dot + k_u (u_c - u),    sigma2 = w_c_dot + k_w (w_c - w)
       G = [[sigma1, 0, -w^2, u, 0, 0], [0, sigma2, 0, 0, u w, w]],  v_ref = G theta_hat
       theta_hat_dot = diag(gamma) G^T [u_c - u; w_c - w] - diag(sigma_mod) theta_hat
   with u_c_dot, w_c_dot the backward difference of (u_c, w_c) over Ts [A].

The closed loop (sim/systems/unicycle.py) calls one command function per controller
sample (``flc_command``, ``ansmc_command`` after ``rbf_compensation``, ``martins_command``),
saturates the command, and steps the adaptive states: ``martins_adapt`` here, (51)-(54)
in sim/approximators/rbf.py.
``lumped_mismatch`` and ``network_share`` are diagnostics the controllers never read.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from adaptlab.sim.approximators.rbf import rbf_activations, rbf_output
from adaptlab.sim.plants.unicycle import drift_and_gain, output_rate, slip_velocity

#: The ANSMC's RBF network [A] (docs/models/p001_unicycle.md (b)): five Gaussians on
#: z = [u, w] with centres (0, 0), (0.3, +-0.5), (0.6, +-1.0) [m/s, rad/s] and widths 1.
N_RBF = 5
RBF_CENTRES = np.array([[0.0, 0.0], [0.3, 0.5], [0.3, -0.5], [0.6, 1.0], [0.6, -1.0]])
RBF_WIDTHS = np.ones(N_RBF)


@njit(cache=True, error_model="numpy", nogil=True)
def tracking_error(x, yref, yref_d, a, e, edot, ydot):
    """e = y - y_ref, e_dot = y_dot - y_ref_dot (7) : (2,) each, with y_dot (2,) from the
    measured (psi, u, w) by the slip-free kinematics (the slip is not measured)."""
    output_rate(x, a, ydot)
    for i in range(2):
        e[i] = x[i] - yref[i]
        edot[i] = ydot[i] - yref_d[i]


@njit(cache=True, error_model="numpy", nogil=True)
def flc_command(yref_dd, e, edot, k, A_hat, B_hat, extra, v):
    """FLC (12): v (2,) = the linearising command with no extra term (``extra`` := 0)."""
    extra[0] = 0.0
    extra[1] = 0.0
    linearising_command(yref_dd, e, edot, k, extra, A_hat, B_hat, v)


@njit(cache=True, error_model="numpy", nogil=True)
def rbf_compensation(x, C, ETA, W, PHI, v_prev, z, xi, vN):
    """v_N (2,) of the RBF network (25)-(27) on z = (u, w) and the previous applied
    command v_prev (2,); its activations in xi."""
    z[0] = x[3]
    z[1] = x[4]
    rbf_activations(z, C, ETA, xi)
    rbf_output(xi, W, PHI, v_prev, vN)


@njit(cache=True, error_model="numpy", nogil=True)
def ansmc_command(yref_dd, e, edot, S, k, K_S, Gamma, vN, A_hat, B_hat, extra, v):
    """ANSMC (23)-(24): v (2,) with extra = K_S S + v_N + Gamma sign(S) (written to
    ``extra``), v_N (2,) the network's output (0 with the network off)."""
    for i in range(2):
        extra[i] = K_S[i] * S[i] + vN[i] + Gamma[i] * np.sign(S[i])
    linearising_command(yref_dd, e, edot, k, extra, A_hat, B_hat, v)


@njit(cache=True, error_model="numpy", nogil=True)
def martins_command(x, yref, yref_d, a, kxy, lxy, ku, kw, Ts, has_prev, theta_hat, vc_prev,
                    vc, dvc, G, v):  # fmt: skip
    """Martins: the kinematic law, then v = G theta_hat (2,).  vc_dot is the backward
    difference (vc - vc_prev) / Ts [A] (0 at the first sample, has_prev False); vc_prev
    (2,) is overwritten with this sample's vc; G (2, 6) is left for ``martins_adapt``."""
    martins_kinematic(x, yref, yref_d, x[2], a, kxy, lxy, vc)
    if has_prev:
        for i in range(2):
            dvc[i] = (vc[i] - vc_prev[i]) / Ts
    else:
        dvc[0] = 0.0
        dvc[1] = 0.0
    martins_dynamic(vc, dvc, x[3], x[4], ku, kw, theta_hat, G, v)
    for i in range(2):
        vc_prev[i] = vc[i]


@njit(cache=True, error_model="numpy", nogil=True)
def lumped_mismatch(x, th_true, a, kappa_s, kappa_lat, k, A_hat, B_hat, v_app, v_cmd,
                    A_true, B_true, dlt, out):  # fmt: skip
    """Delta (2,) [m/s^2]: what S_dot sees beyond the nominal prediction (a diagnostic;
    the controller never reads it):
        (A - A_hat) + B v_app - B_hat v_cmd + 2 sqrt(k) delta
    with the true robot th_true (6,) and the slip velocity delta of the slip model."""
    drift_and_gain(x, th_true, a, A_true, B_true)
    slip_velocity(x, kappa_s, kappa_lat, dlt)
    for i in range(2):
        out[i] = (
            A_true[i]
            - A_hat[i]
            + B_true[i, 0] * v_app[0]
            + B_true[i, 1] * v_app[1]
            - B_hat[i, 0] * v_cmd[0]
            - B_hat[i, 1] * v_cmd[1]
            + 2.0 * np.sqrt(k[i]) * dlt[i]
        )


@njit(cache=True, error_model="numpy", nogil=True)
def network_share(B_hat, vN, out):
    """The network's share of the command, -B_hat^-1 v_N (2,) (Fig. 6's NN components)."""
    det = B_hat[0, 0] * B_hat[1, 1] - B_hat[0, 1] * B_hat[1, 0]
    out[0] = -(B_hat[1, 1] * vN[0] - B_hat[0, 1] * vN[1]) / det
    out[1] = -(-B_hat[1, 0] * vN[0] + B_hat[0, 0] * vN[1]) / det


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
    """S = e_dot + 2 sqrt(k) e + k int e : (2,) [m/s], the reconstruction [R] of (8)
    (docs/models/p001_unicycle.md (b))."""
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
def martins_adapt(G, vc, u, w, gamma, sigma_mod, theta_hat, h):
    """theta_hat += h (diag(gamma) G^T vtil - diag(sigma_mod) theta_hat), forward Euler
    at the controller sample time h [s]; vtil = [u_c - u, w_c - w] from vc = [u_c, w_c]."""
    du, dw = vc[0] - u, vc[1] - w
    for j in range(6):
        g = G[0, j] * du + G[1, j] * dw
        theta_hat[j] += h * (gamma[j] * g - sigma_mod[j] * theta_hat[j])
