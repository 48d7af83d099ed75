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
one output; input x = [e, e_dot, q_d, q_d_dot, q_d_ddot] [R, SPEC 3(b): the printed
vector is garbled], x_bar = [1; x] (6,).  V : (6, 10), W : (11, 1), all zero at start [P]:
the distinct slopes k give distinct sigma'_k at V = 0, which breaks the symmetry.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from sim.approximators.two_layer_nn import output_layer, sigmoid

N_INPUTS = 5
N_HIDDEN = 10

# Paper gain sets (SPEC 3(b) table): simulation Sec. III-C, hardware Sec. IV-B.3.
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
    y = np.zeros(1)
    output_layer(W, s_bar, y)
    return y[0]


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


@njit(cache=True)
def frobenius(A):
    acc = 0.0
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            acc += A[i, j] * A[i, j]
    return np.sqrt(acc)
