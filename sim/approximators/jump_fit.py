"""Offline approximation of functions with a jump (paper 000, Sec. 5.3, Figs. 5.3-5.4).

Two networks with L = 20 sigmoid hidden units, one of them augmented with jump nodes
phi_0, phi_1 of (4.22) at the known jump c, trained by the same procedure for the same
number of iterations [P].  Procedure [A] (the paper gives none;
docs/models/p000_two_link_arm.md (e) A17): each iteration solves the output layer (W1 and,
for the augmented net, W2) by least squares and takes one Adam step on the hidden layer V.
Errors are measured on a grid 10x denser than the training grid, so a rounded-off jump
cannot hide between training points.
"""

from __future__ import annotations

import numpy as np

from adaptlab.sim.approximators.jump_basis import jump_activation_array


def jump_sine(x: np.ndarray) -> np.ndarray:
    """y = sin x for x < -1, else 1 + sin x (jump of +1 at c = -1)."""
    return np.sin(x) + (x >= -1.0)


def jump_line(x: np.ndarray) -> np.ndarray:
    """y = x for x < 0, else 0.5 x + 1 (jump of +1 at c = 0)."""
    return np.where(x < 0.0, x, 0.5 * x + 1.0)


def _features(x, V, c, n_jump):
    """[1, sigma(V^T [1; x]) (L), phi_0..phi_{n_jump-1}(x - c)] : (T, 1 + L + n_jump)."""
    x_bar = np.stack([np.ones_like(x), x], axis=1)
    z = x_bar @ V
    s = 1.0 / (1.0 + np.exp(-z))
    cols = [np.ones((len(x), 1)), s]
    cols += [jump_activation_array("sigmoid_jump", k, x - c)[:, None] for k in range(n_jump)]
    return np.hstack(cols), x_bar, s


def fit(f, lo, hi, c, n_jump, hidden=20, iterations=2000, lr=0.01, seed=0, n_train=301):
    """Train one network on f over [lo, hi]; returns (max error, RMS error) on a dense grid."""
    rng = np.random.default_rng(seed)
    x = np.linspace(lo, hi, n_train)
    y = f(x)
    V = np.vstack([rng.uniform(-3.0, 3.0, hidden), rng.uniform(-3.0, 3.0, hidden)])
    m = np.zeros_like(V)
    v = np.zeros_like(V)
    for it in range(1, iterations + 1):
        Phi, x_bar, s = _features(x, V, c, n_jump)
        W, *_ = np.linalg.lstsq(Phi, y, rcond=None)
        res = Phi @ W - y
        # d(0.5 mean res^2)/dV = x_bar^T (res * w_l * s (1 - s)) / T
        g = x_bar.T @ (res[:, None] * W[None, 1 : 1 + hidden] * s * (1.0 - s)) / len(x)
        m = 0.9 * m + 0.1 * g
        v = 0.999 * v + 0.001 * g * g
        V -= lr * (m / (1 - 0.9**it)) / (np.sqrt(v / (1 - 0.999**it)) + 1e-12)
    Phi, *_ = _features(x, V, c, n_jump)
    W, *_ = np.linalg.lstsq(Phi, y, rcond=None)
    xe = np.linspace(lo, hi, 10 * (n_train - 1) + 1)
    err = _features(xe, V, c, n_jump)[0] @ W - f(xe)
    return float(np.max(np.abs(err))), float(np.sqrt(np.mean(err**2)))


def paper_experiment(iterations: int = 2000, seed: int = 0) -> dict:
    """Both functions of Sec. 5.3, standard net (20 sigmoids) vs. + 2 jump nodes."""
    cases = {
        "sin_jump_at_-1": (jump_sine, -3.0, 3.0, -1.0),
        "line_jump_at_0": (jump_line, -2.0, 2.0, 0.0),
    }
    out: dict = {"hidden_units": 20, "jump_nodes": 2, "iterations": iterations, "seed": seed}
    for name, (f, lo, hi, c) in cases.items():
        std = fit(f, lo, hi, c, 0, iterations=iterations, seed=seed)
        aug = fit(f, lo, hi, c, 2, iterations=iterations, seed=seed)
        out[name] = {
            "standard": {"max_error": std[0], "rms_error": std[1]},
            "augmented": {"max_error": aug[0], "rms_error": aug[1]},
            "max_error_ratio": std[0] / aug[0],
        }
    return out
