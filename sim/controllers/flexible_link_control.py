"""Controllers of paper 002 (Gutierrez, Lewis & Lowe 1998): PD, PID and PD + NN, each
with the fast flexible-mode loop; the pieces the closed-loop kernel calls per sample.

Every controller is u = u_bar + u_F (6) [P], u in servo-amplifier command units
(the hub torque is K_a u, see sim/plants/flexible_link.py).  Sign convention of the
Lewis papers: e = q_d - q_r (19), r = e_dot + Lambda e (20).

    fast loop (17):  u_F = -(K_pF / eps^2) q_f - (K_dF / eps) q_f_dot
                     with K_pF / eps^2 = [-8, 10], K_dF / eps = [0, 0] [P], so
                     u_F = 8 q_f1 - 10 q_f2; the manifold term K_pF xi_bar is omitted [P].
    PD:              u_bar = K_v r                        (K_v = 36, Lambda = 200/36 [P])
    PID:             u_bar = K_v r + K_i int e dt         (K_i = 100 [P])
    PD + NN (33):    u_bar = h_hat + K_v r - v,   h_hat = W^T sigma_bar(V^T x_bar)
             (34):   v = -K_z (||Z|| + Z_m) r,    Z = diag(W, V)
             (35):   W_dot = F (sigma_bar - sigma_bar' V^T x_bar) r - kappa |r| F W
                     V_dot = G x_bar (sigma_bar'^T W r)^T - kappa |r| G V

NN [P]: ten hidden units sigma_k(z) = 1 / (1 + exp(-k alpha z)), k = 1..10, alpha = 1;
one output; input x = [e, e_dot, q_d, q_d_dot, q_d_ddot] [R: the printed vector is
garbled; docs/models/p002_flexible_link.md (b)], x_bar = [1; x] (6,).  V : (6, 10),
W : (11, 1), all zero at start [P]: the distinct slopes k give distinct sigma'_k at V = 0,
which breaks the symmetry.

``control_sample`` composes them into the controller of one sample; the closed-loop
kernel (sim/systems/flexible_link.py) calls it every Ts and holds its output.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from adaptlab.sim.approximators.two_layer_nn import sigmoid
from adaptlab.sim.linalg import frobenius

N_INPUTS = 5
N_HIDDEN = 10

# Paper gain sets (docs/models/p002_flexible_link.md (b)): simulation Sec. III-C,
# hardware Sec. IV-A and IV-B.3.
GAIN_SETS = {
    "simulation": {"F": 20.0, "G": 20.0, "kappa": 1e-6, "robust": True},
    "hardware": {"F": 2.0, "G": 20.0, "kappa": 1e-6, "robust": False},
}


def slopes(alpha: float = 1.0, hidden: int = N_HIDDEN) -> np.ndarray:
    """Per-neuron slopes k alpha, k = 1..hidden [P], (hidden,)."""
    return alpha * np.arange(1, hidden + 1, dtype=np.float64)


@njit(cache=True, error_model="numpy")
def slope_hidden_layer(V, x_bar, slope, z, s, ds):
    """z = V^T x_bar, s_k = sigma(slope_k z_k) and ds_k = d s_k / d z_k, each (L,).

    V : (n+1, L); x_bar : (n+1,); slope : (L,).  ds_k = slope_k s_k (1 - s_k) is the
    diagonal of sigma' (its zero bias row is implicit).
    """
    n1, L = V.shape
    for k in range(L):
        acc = 0.0
        for j in range(n1):
            acc += V[j, k] * x_bar[j]
        z[k] = acc
        sk = sigmoid(slope[k] * acc)
        s[k] = sk
        ds[k] = slope[k] * sk * (1.0 - sk)


@njit(cache=True, error_model="numpy")
def nn_output(W, V, x_bar, slope, z, s, ds, s_bar):
    """h_hat = W^T sigma_bar(V^T x_bar) (33) for one output; fills z, s, ds, s_bar."""
    slope_hidden_layer(V, x_bar, slope, z, s, ds)
    s_bar[0] = 1.0
    for k in range(s.shape[0]):
        s_bar[k + 1] = s[k]
    y = 0.0  # output_layer's sum for one output, without an array per call
    for k in range(s_bar.shape[0]):
        y += W[k, 0] * s_bar[k]
    return y


@njit(cache=True, error_model="numpy")
def nn_weight_derivatives(W, V, x_bar, z, s_bar, ds, r, F, G, kappa, dW, dV):
    """The tuning laws (35) for a single output: dW (L+1, 1), dV (n+1, L) in place.

    r : filtered error (scalar); F, G : learning rates (times identity); kappa : the
    e-modification gain.  (sigma' V^T x_bar)_k = ds_k z_k; (sigma'^T W r)_k = ds_k W_{k+1} r.
    """
    L = ds.shape[0]
    ar = abs(r)
    dW[0, 0] = F * s_bar[0] * r - kappa * ar * F * W[0, 0]
    for k in range(L):
        dW[k + 1, 0] = F * (s_bar[k + 1] - ds[k] * z[k]) * r - kappa * ar * F * W[k + 1, 0]
    for j in range(V.shape[0]):
        for k in range(L):
            dV[j, k] = G * x_bar[j] * ds[k] * W[k + 1, 0] * r - kappa * ar * G * V[j, k]


@njit(cache=True)
def fast_loop(qf1, qf2, qf1_dot, qf2_dot, KpF1, KpF2, KdF1, KdF2):
    """u_F of (17) without the manifold term [P]: -(K_pF/eps^2) q_f - (K_dF/eps) q_f_dot.

    q_f [rad] (modal tip deflection over L), q_f_dot [rad/s]; gains in u per rad (per rad/s).
    """
    return -(KpF1 * qf1 + KpF2 * qf2) - (KdF1 * qf1_dot + KdF2 * qf2_dot)


# Controller kinds (the kernel's kind slot) and the controller state ``cs`` held between
# samples: previous measurements (backward differences), the PID integral, the held
# output u and what the signals show of the last sample.
KINDS = {"pd": 0, "pid": 1, "nn": 2}
PD, PID, NN = KINDS["pd"], KINDS["pid"], KINDS["nn"]
CS_TH_PREV, CS_QF1_PREV, CS_QF2_PREV, CS_INT, CS_U, CS_R, CS_UF, CS_HHAT, CS_NW, CS_NV = range(10)
N_CS = 10

#: The gain vector ``g`` of ``control_sample``: these ``controller.*`` parameters, in this
#: order, at these offsets (KpF and KdF take two slots each); the closed loop's parameter
#: vector holds them contiguously in the same order and passes that slice.
GAINS = ("network", "Kv", "Lambda", "Ki", "F", "G", "kappa", "robust", "Kz", "Zm", "KpF", "KdF",
         "fast_loop")  # fmt: skip
G_NET, G_KV, G_LAM, G_KI, G_F, G_G, G_KAPPA, G_ROB, G_KZ, G_ZM = range(10)
G_KPF, G_KDF, G_FAST = 10, 12, 14
N_GAINS = 15
GAIN_SLOTS = dict(zip(GAINS, (G_NET, G_KV, G_LAM, G_KI, G_F, G_G, G_KAPPA, G_ROB, G_KZ, G_ZM,
                              G_KPF, G_KDF, G_FAST), strict=True))  # fmt: skip


@njit(cache=True, error_model="numpy")
def control_sample(
    kind, first, theta, qf1, qf2, qd, qd_dot, qd_ddot, Ts, g, max_norm,
    cs, W, V, dWp, dVp, slope, x_bar, z, s, ds, s_bar, dW, dV,
):  # fmt: skip
    """One controller sample at t_j (test-bed practice, Sec. IV-A): u = u_bar + u_F (6).

    theta [rad] and qf1, qf2 [rad] are the measurements; q_d and its derivatives the
    reference; g (N_GAINS,) the gains (GAINS). The velocities are backward differences
    over Ts [P] (zero at the ``first`` sample). kind PD: u_bar = Kv r; PID: + Ki I_j,
    I_j = I_{j-1} + Ts e_j [A]; NN (if ``network``): + h_hat (33) after the trapezoidal
    step of (35), and the robust term (34) if ``robust``; u_F (17) if ``fast_loop``.
    Writes the held output and the signals into ``cs`` (CS_*); W, V, dWp, dVp are
    stepped in place; the rest are work arrays. (At most 30 arguments: a longer call
    compiles to a star-args call, which numba makes several times slower.)

    Returns False (and leaves u unchanged) when a weight norm exceeds ``max_norm``.
    """
    n_hid = V.shape[1]
    if first:  # no earlier sample: the backward difference starts at zero
        cs[CS_TH_PREV], cs[CS_QF1_PREV], cs[CS_QF2_PREV] = theta, qf1, qf2
    theta_dot = (theta - cs[CS_TH_PREV]) / Ts
    qf1_dot = (qf1 - cs[CS_QF1_PREV]) / Ts
    qf2_dot = (qf2 - cs[CS_QF2_PREV]) / Ts
    cs[CS_TH_PREV], cs[CS_QF1_PREV], cs[CS_QF2_PREV] = theta, qf1, qf2
    e = qd - theta
    edot = qd_dot - theta_dot
    r = edot + g[G_LAM] * e
    u_bar = g[G_KV] * r
    if kind == PID:
        cs[CS_INT] += Ts * e
        u_bar += g[G_KI] * cs[CS_INT]
    h_hat = 0.0
    if kind == NN and g[G_NET] > 0.5:
        x_bar[0] = 1.0
        x_bar[1], x_bar[2], x_bar[3], x_bar[4], x_bar[5] = e, edot, qd, qd_dot, qd_ddot
        nn_output(W, V, x_bar, slope, z, s, ds, s_bar)
        nn_weight_derivatives(W, V, x_bar, z, s_bar, ds, r, g[G_F], g[G_G], g[G_KAPPA], dW,
                              dV)  # fmt: skip
        for a in range(W.shape[0]):
            W[a, 0] += 0.5 * Ts * (dW[a, 0] + dWp[a, 0])
            dWp[a, 0] = dW[a, 0]
        for a in range(V.shape[0]):
            for b in range(n_hid):
                V[a, b] += 0.5 * Ts * (dV[a, b] + dVp[a, b])
                dVp[a, b] = dV[a, b]
        h_hat = nn_output(W, V, x_bar, slope, z, s, ds, s_bar)
        cs[CS_NW] = frobenius(W)
        cs[CS_NV] = frobenius(V)
        if cs[CS_NW] > max_norm or cs[CS_NV] > max_norm:
            return False
        u_bar += h_hat
        if g[G_ROB] > 0.5:  # u_bar = h_hat + Kv r - v, v = -Kz(||Z|| + Zm) r (34)
            z_norm = math.sqrt(cs[CS_NW] * cs[CS_NW] + cs[CS_NV] * cs[CS_NV])
            u_bar += g[G_KZ] * (z_norm + g[G_ZM]) * r
    u_F = 0.0
    if g[G_FAST] > 0.5:
        u_F = fast_loop(qf1, qf2, qf1_dot, qf2_dot, g[G_KPF], g[G_KPF + 1], g[G_KDF],
                        g[G_KDF + 1])  # fmt: skip
    cs[CS_U] = u_bar + u_F
    cs[CS_R], cs[CS_UF], cs[CS_HHAT] = r, u_F, h_hat
    return True
