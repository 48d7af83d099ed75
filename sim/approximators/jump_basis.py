"""Jump-approximation basis functions and the augmented network's jump layer.

Paper 000, Sec. 4.3 and 5.1-5.2 (docs/models/p000_two_link_arm.md (b)).  For a jump at the
known point c the basis is evaluated at z = x - c:

====================  ==========================================  ==========
kind                  value for z >= 0 (0 for z < 0)               equation
====================  ==========================================  ==========
polynomial            z^k / k!                                     (4.8)
sigmoid_jump          (1 - e^{-z})^k                               (4.22), (4.40)
sigmoid_ratio         ((1 - e^{-z}) / (1 + e^{-z}))^k              (4.46)
tanh                  tanh(z)^k                                    (4.47)
====================  ==========================================  ==========

Right-continuous jumps (Theorem 1) use "0 for z < 0"; left-continuous jumps
(Corollary 2, eq. (4.16)) use "0 for z <= 0".  k = 0 gives the unit step, the only node
that can represent the jump itself, so it is always included.

Augmented network (Sec. 5.2): the jump nodes of joint j see only qdot_j (V2 fixed:
weight 1 from qdot_j, thresholds c = 0).  One-sided nodes are phi_k(qdot_j); two-sided
nodes add phi_k(-qdot_j) (a jump approximated from both sides).  The layer output
phi_bar = [1, nodes...] has a fixed slot per (joint, side, k) so that changing the node
count live keeps the weights of the nodes that remain.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

POLYNOMIAL = 0
SIGMOID_JUMP = 1
SIGMOID_RATIO = 2
TANH = 3

BASIS_IDS: dict[str, int] = {
    "polynomial": POLYNOMIAL,
    "sigmoid_jump": SIGMOID_JUMP,
    "sigmoid_ratio": SIGMOID_RATIO,
    "tanh": TANH,
}

#: Slots reserved per joint and side in phi_bar (the live maximum of nodes per joint).
MAX_JUMP_NODES = 6


@njit(cache=True)
def jump_activation(kind: int, k: int, z: float, left_continuous: bool) -> float:
    """phi_k(z) of the chosen basis; 0 below the jump (at it too if left-continuous)."""
    if z < 0.0 or (left_continuous and z == 0.0):
        return 0.0
    if k == 0:
        return 1.0
    if kind == POLYNOMIAL:
        return z**k / math.gamma(k + 1.0)
    if kind == SIGMOID_JUMP:
        return (1.0 - np.exp(-z)) ** k
    if kind == SIGMOID_RATIO:
        ez = np.exp(-z)
        return ((1.0 - ez) / (1.0 + ez)) ** k
    return np.tanh(z) ** k


def jump_activation_array(kind: str, k: int, z: np.ndarray, left_continuous: bool = False):
    """Vectorised phi_k(z) for offline use; z : (T,) -> (T,)."""
    kid = BASIS_IDS[kind]
    return np.array([jump_activation(kid, k, float(v), left_continuous) for v in np.ravel(z)])


def jump_layer_size(n_joints: int) -> int:
    """Rows of W2: the bias plus MAX_JUMP_NODES slots per joint and side."""
    return 1 + n_joints * 2 * MAX_JUMP_NODES


@njit(cache=True)
def jump_slot(joint: int, side: int, k: int) -> int:
    """Row of phi_bar / W2 for node k of ``joint`` on ``side`` (0: +qdot, 1: -qdot)."""
    return 1 + (joint * 2 + side) * MAX_JUMP_NODES + k


@njit(cache=True)
def _powers_into(kind: int, z: float, left_continuous: bool, n_nodes: int, phi_bar, first):
    """phi_0 .. phi_{n_nodes-1} of one input into phi_bar[first:], each power from the
    previous one (a multiplication instead of a pow per node)."""
    if z < 0.0 or (left_continuous and z == 0.0):
        return  # already 0
    if kind == POLYNOMIAL:
        base = z
    elif kind == SIGMOID_JUMP:
        base = 1.0 - np.exp(-z)
    elif kind == SIGMOID_RATIO:
        ez = np.exp(-z)
        base = (1.0 - ez) / (1.0 + ez)
    else:
        base = np.tanh(z)
    value = 1.0
    for k in range(n_nodes):
        phi_bar[first + k] = value
        value *= base / (k + 1.0) if kind == POLYNOMIAL else base


@njit(cache=True)
def jump_layer(
    qdot: np.ndarray,
    n_nodes: int,
    bias: bool,
    two_sided: bool,
    kind: int,
    left_continuous: bool,
    phi_bar: np.ndarray,
) -> None:
    """phi_bar = [b, phi_k(qdot_j) ..., phi_k(-qdot_j) ...] with inactive slots 0;
    b = 1 with the fast layer's ``bias``, else 0 (the standard NN: no nodes, no bias).

    qdot : (n_joints,) [rad/s]; n_nodes in 0..MAX_JUMP_NODES (k = 0..n_nodes-1).
    Equal to jump_activation slot by slot (tests/sim/test_approximators.py).
    """
    phi_bar[:] = 0.0
    if bias:
        phi_bar[0] = 1.0
    if n_nodes == 0:
        return
    for j in range(qdot.shape[0]):
        _powers_into(kind, qdot[j], left_continuous, n_nodes, phi_bar, jump_slot(j, 0, 0))
        if two_sided:
            _powers_into(kind, -qdot[j], left_continuous, n_nodes, phi_bar, jump_slot(j, 1, 0))
