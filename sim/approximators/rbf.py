"""Gaussian radial-basis-function network (paper 001, eqs. (25)-(27), (51)-(54)).

    xi_l(z) = exp(-eta_l^2 ||z - c_l||^2),  l = 1..s                             (27)
    v_N,i   = w_i^T xi(z) + sum_j (phi_ij^T xi(z)) v_j                           (25)-(26)

z : (n,) input; c : (s, n) centres; eta : (s,) widths [1/units of z]; w : (m, s)
output weights; phi : (m, p, s) input weights (one s-vector per output i and input j
[R], docs/models/p001_unicycle.md (b)); v : (p,) the control input multiplying phi;
v_N : (m,).
Weights are passed in, never held here.  All functions are numba-compiled so the
closed-loop kernel calls them directly.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy", nogil=True)
def rbf_activations(z, c, eta, xi):
    """xi : (s,) Gaussian activations (27) of z (n,) for centres c (s, n), widths eta (s,)."""
    for l in range(c.shape[0]):
        d2 = 0.0
        for k in range(c.shape[1]):
            d = z[k] - c[l, k]
            d2 += d * d
        xi[l] = np.exp(-eta[l] * eta[l] * d2)


@njit(cache=True, error_model="numpy", nogil=True)
def rbf_output(xi, w, phi, v, out):
    """v_N : (m,) of (25)-(26) for activations xi (s,), w (m, s), phi (m, p, s), v (p,)."""
    m, p, s = phi.shape
    for i in range(m):
        acc = 0.0
        for l in range(s):
            g = w[i, l]
            for j in range(p):
                g += phi[i, j, l] * v[j]
            acc += g * xi[l]
        out[i] = acc


@njit(cache=True, error_model="numpy", nogil=True)
def rbf_adapt(S, xi, z, c, eta, w, phi, v, lam_w, lam_phi, lam_c, lam_eta, h):
    """One forward-Euler step h [s] of the adaptation laws (51)-(54), in place.

    S : (m,) sliding surfaces; signs as reconstructed (docs/models/p001_unicycle.md (b)) so that
    V_dot <= -sum q_i S_i^2 - sum Gamma_i |S_i|:
      w_i     += h lam_w   S_i xi                                                 (51)
      phi_ij  += h lam_phi S_i xi v_j                                              (52)
      eta_l   += h lam_eta sum_i S_i g_il d xi_l/d eta_l,  d/d eta = -2 eta ||z-c||^2 xi (53)
      c_l     += h lam_c   sum_i S_i g_il d xi_l/d c_l,    d/d c = 2 eta^2 (z - c) xi   (54)
    with g_il = w_il + sum_j phi_ijl v_j, all evaluated before the update.
    """
    m, p, s = phi.shape
    n = z.shape[0]
    if lam_c != 0.0 or lam_eta != 0.0:
        for l in range(s):
            back = 0.0  # sum_i S_i g_il
            for i in range(m):
                g = w[i, l]
                for j in range(p):
                    g += phi[i, j, l] * v[j]
                back += S[i] * g
            d2 = 0.0
            for k in range(n):
                d = z[k] - c[l, k]
                d2 += d * d
            e2 = eta[l] * eta[l]
            for k in range(n):
                c[l, k] += h * lam_c * back * 2.0 * e2 * (z[k] - c[l, k]) * xi[l]
            eta[l] += h * lam_eta * back * (-2.0 * eta[l] * d2 * xi[l])
    for i in range(m):
        for l in range(s):
            w[i, l] += h * lam_w * S[i] * xi[l]
            for j in range(p):
                phi[i, j, l] += h * lam_phi * S[i] * xi[l] * v[j]
