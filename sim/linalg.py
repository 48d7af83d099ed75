"""Small linear algebra shared by the closed loops: compiled helpers for the kernels and
4x4 homogeneous transforms for the 3D poses.

Kernels call the ``@njit`` functions with preallocated outputs (no allocation per step);
the transforms are plain numpy, used once per frame.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def frobenius(A):
    """Frobenius norm sqrt(sum A_ij^2) of a 2-D array."""
    acc = 0.0
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            acc += A[i, j] * A[i, j]
    return np.sqrt(acc)


@njit(cache=True)
def cross(a, b, out):
    """out = a x b for 3-vectors; ``out`` may be ``a`` or ``b``."""
    x = a[1] * b[2] - a[2] * b[1]
    y = a[2] * b[0] - a[0] * b[2]
    z = a[0] * b[1] - a[1] * b[0]
    out[0], out[1], out[2] = x, y, z


def translation(x: float, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    """(4, 4) transform that moves by (x, y, z) [m]."""
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def rotation_x(angle: float) -> np.ndarray:
    """(4, 4) rotation by ``angle`` [rad] about x."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rotation_z(angle: float) -> np.ndarray:
    """(4, 4) rotation by ``angle`` [rad] about z."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])


#: +90 deg about x, exactly: (x, y, z) -> (x, -z, y); turns a y-up frame into z-up and
#: an axis along y into one along z.
Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
