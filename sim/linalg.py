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
#: -90 deg about x, the inverse: turns an axis along z (a Body cylinder's) into one along y.
Z_TO_Y = np.ascontiguousarray(Y_TO_Z.T)


@njit(cache=True)
def inv3(A, out):
    """out = A^-1 for a 3 x 3 matrix by cofactors; returns det(A) (out is inf/nan when 0)."""
    c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
    c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
    c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
    det = A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02
    inv = 1.0 / det
    out[0, 0] = c00 * inv
    out[1, 0] = c01 * inv
    out[2, 0] = c02 * inv
    out[0, 1] = (A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]) * inv
    out[1, 1] = (A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]) * inv
    out[2, 1] = (A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]) * inv
    out[0, 2] = (A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]) * inv
    out[1, 2] = (A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2]) * inv
    out[2, 2] = (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]) * inv
    return det


@njit(cache=True)
def solve_spd(A, b, x):
    """x = A^-1 b for a small symmetric positive-definite A (n, n) by Cholesky; x is nan
    where A is not positive definite. Reads only the lower triangle of A."""
    n = A.shape[0]
    L = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                L[i, i] = math.sqrt(s) if s > 0.0 else math.nan
            else:
                L[i, j] = s / L[j, j]
    y = np.empty(n)
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@njit(cache=True)
def stacked_norm(A, B):
    """sqrt(sum A^2 + sum B^2) over every entry of A, then of B (any shapes, C order):
    the Frobenius norm of two weight arrays taken as one."""
    acc = 0.0
    for a in A.flat:
        acc += a * a
    for b in B.flat:
        acc += b * b
    return np.sqrt(acc)


@njit(cache=True)
def matmul(A, B, C):
    """C = A @ B with plain loops (tiny matrices: no BLAS call, no allocation)."""
    n, k = A.shape
    m = B.shape[1]
    for i in range(n):
        for j in range(m):
            acc = 0.0
            for q in range(k):
                acc += A[i, q] * B[q, j]
            C[i, j] = acc


def rotation_y(angle: float) -> np.ndarray:
    """(4, 4) rotation by ``angle`` [rad] about y."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0, s, 0], [0, 1.0, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])


@njit(cache=True, error_model="numpy")
def solve_spd3(M, b, x):
    """x = M^-1 b for a symmetric positive definite (3, 3) M by Cholesky, unrolled: no
    allocation and no zero-division checks, for a kernel's inner loop (``solve_spd`` is
    the general n x n one, which allocates its factor per call)."""
    l00 = np.sqrt(M[0, 0])
    l10 = M[1, 0] / l00
    l20 = M[2, 0] / l00
    l11 = np.sqrt(M[1, 1] - l10 * l10)
    l21 = (M[2, 1] - l20 * l10) / l11
    l22 = np.sqrt(M[2, 2] - l20 * l20 - l21 * l21)
    y0 = b[0] / l00
    y1 = (b[1] - l10 * y0) / l11
    y2 = (b[2] - l20 * y0 - l21 * y1) / l22
    x[2] = y2 / l22
    x[1] = (y1 - l21 * x[2]) / l11
    x[0] = (y0 - l10 * x[1] - l20 * x[2]) / l00


@njit(cache=True)
def matmul_tn(A, B, C):
    """C = A.T @ B with plain loops (in paper 004's kernel measurably faster than
    ``matmul(A.T, B, C)`` on the strided view)."""
    k, n = A.shape
    m = B.shape[1]
    for i in range(n):
        for j in range(m):
            acc = 0.0
            for q in range(k):
                acc += A[q, i] * B[q, j]
            C[i, j] = acc
