"""Two-layer neural network in the Lewis convention (paper 000, Sec. 4.1, eq. (4.2)).

    y = W^T sigma_bar(V^T x_bar),   x_bar = [1; x],   sigma_bar(z) = [1; sigma(z)]

x : (n,) input; V : (n+1, L) first-layer weights, first row = thresholds;
W : (L+1, m) second-layer weights, first row = output thresholds; y : (m,).
sigma(z) = 1 / (1 + exp(-beta z)) (4.3), beta = 1 by default.
sigma' (the Jacobian d sigma_bar / dz) is (L+1, L): a zero first row for the constant
bias entry, then diag(sigma (1 - sigma) beta).  Model: docs/models/p000_two_link_arm.md (b).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def sigmoid(z: float) -> float:
    """Logistic sigmoid (4.3) with beta = 1, overflow-safe."""
    if z >= 0.0:
        return 1.0 / (1.0 + np.exp(-z))
    ez = np.exp(z)
    return ez / (1.0 + ez)


@njit(cache=True, fastmath=True, error_model="numpy")
def hidden_layer(V: np.ndarray, x_bar: np.ndarray, z: np.ndarray, s: np.ndarray) -> None:
    """z = V^T x_bar (L,) and s = sigma(z) (L,)."""
    n1, L = V.shape
    for l in range(L):
        acc = 0.0  # a local sum: the compiler cannot keep z[l] in a register (aliasing)
        for j in range(n1):
            acc += V[j, l] * x_bar[j]
        z[l] = acc
        s[l] = sigmoid(acc)


@njit(cache=True, fastmath=True, error_model="numpy")
def output_layer(W: np.ndarray, s_bar: np.ndarray, y: np.ndarray) -> None:
    """y = W^T s_bar with s_bar : (rows of W,) including its leading 1."""
    rows, m = W.shape
    for i in range(m):
        acc = 0.0
        for l in range(rows):
            acc += W[l, i] * s_bar[l]
        y[i] = acc


def predict(x: np.ndarray, V: np.ndarray, W: np.ndarray) -> np.ndarray:
    """Network output for a batch: x (T, n) -> y (T, m). Pure numpy (offline use)."""
    x = np.atleast_2d(x)
    x_bar = np.hstack([np.ones((x.shape[0], 1)), x])
    s = 1.0 / (1.0 + np.exp(-(x_bar @ V)))
    s_bar = np.hstack([np.ones((x.shape[0], 1)), s])
    return s_bar @ W


def param_jacobian(x: np.ndarray, V: np.ndarray, W: np.ndarray):
    """Derivatives of y_i for one sample x (n,): (dy/dW (L+1, m, m), dy/dV (n+1, L, m)).

    dy_i/dW[l, k] = s_bar[l] delta_ik;  dy_i/dV[j, l] = W[l+1, i] s_l (1 - s_l) x_bar[j].
    """
    x_bar = np.concatenate([[1.0], np.asarray(x, dtype=np.float64)])
    s = 1.0 / (1.0 + np.exp(-(x_bar @ V)))
    s_bar = np.concatenate([[1.0], s])
    m = W.shape[1]
    dW = np.einsum("l,ik->lik", s_bar, np.eye(m)).transpose(0, 2, 1)
    dV = np.einsum("j,l,li->jli", x_bar, s * (1.0 - s), W[1:, :])
    return dW, dV
