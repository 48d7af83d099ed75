"""Fuzzy logic system (FLS) with singleton consequents, product inference and
centre-average defuzzification: paper 003, eqs. (19)-(22), rule base Table 1.

    w_hat(x) = P^T xi(x),   xi_l(x) = prod_i mu^{i,l}(x_i) / sum_l prod_i mu^{i,l}(x_i)   (22)
    mu(x) = 1 / (1 + |(x - c) / sigma|^{2 b})                                             (21)

Three membership functions per input, N / Z / P with centres (-X, 0, +X) [A]; the two
outer ones are open-sided [P] (mu = 1 beyond the outer centre).  A rule uses only some
inputs (Table 1: "-" = input not used); an unused input contributes a factor 1.

Table 1 [P] (inputs: position, velocity, reference acceleration), as set indices
0 = N(egative), 1 = Z(ero), 2 = P(ositive), -1 = not used.  R13-R15 are not applied on
joint 1, so joint 1 has 12 rules and joints 2, 3 have 15.

The consequents P (the "positions of the singleton output MFs") are passed in, not kept
here; the adaptation law (26)-(27) lives in sim/controllers/dd_arm_control.py.

Model: docs/models/p003_dd_arm.md (b).
"""

from __future__ import annotations

import numpy as np
from numba import njit

N_SET, Z_SET, P_SET, UNUSED = 0, 1, 2, -1

#: (15, 3) Table 1 of paper 003 [P]: set per input (position, velocity, acceleration).
RULES = np.array(
    [
        [0, -1, 0],  # R1  subsystem 1: position, acceleration
        [1, -1, 1],  # R2
        [2, -1, 2],  # R3
        [0, 0, -1],  # R4  subsystem 2: position, velocity
        [1, 1, -1],  # R5
        [2, 2, -1],  # R6
        [2, 1, 1],  # R7  subsystem 3: all inputs
        [0, 1, 1],  # R8
        [1, 0, 2],  # R9
        [1, 1, 1],  # R10
        [1, 1, 2],  # R11
        [1, 0, 0],  # R12
        [2, 1, 2],  # R13 not on joint 1
        [0, 0, 0],  # R14 not on joint 1
        [2, 2, 2],  # R15 not on joint 1
    ],
    dtype=np.int64,
)
N_RULES = 15
RULES_PER_JOINT = np.array([12, 15, 15], dtype=np.int64)  # [P] Table 1


@njit(cache=True, inline="always")
def bell(u: float, b: float) -> float:
    """Generalised bell (21) of the normalised distance u = (x - c) / sigma."""
    au = abs(u)
    if b == 2.0:  # the default slope [A]: |u|^4 without pow
        u2 = au * au
        return 1.0 / (1.0 + u2 * u2)
    return 1.0 / (1.0 + au ** (2.0 * b))


@njit(cache=True)
def membership(x: float, s: int, X: float, sigma: float, b: float) -> float:
    """Grade of x in set s (N, Z, P) with centres (-X, 0, X); the outer sets are
    open-sided: mu_N(x) = 1 for x <= -X and mu_P(x) = 1 for x >= X."""
    if s == N_SET:
        if x <= -X:
            return 1.0
        return bell((x + X) / sigma, b)
    if s == P_SET:
        if x >= X:
            return 1.0
        return bell((x - X) / sigma, b)
    return bell(x / sigma, b)


@njit(cache=True)
def rule_activations(x, rules, n_rules, X, sigma, b, mu, xi) -> None:
    """Normalised firing strengths (22) of the first ``n_rules`` rules into xi.

    x : (3,) inputs; rules : (R, 3) int64 set indices (-1 = unused); X, sigma : (3,)
    centre spacing and width per input; b : slope; mu : (3, 3) scratch (grades of
    input i in set s).  xi : (R,) out, sums to 1 over the
    first n_rules entries; entries beyond n_rules are set to 0.
    """
    for i in range(3):
        for s in range(3):
            mu[i, s] = membership(x[i], s, X[i], sigma[i], b)
    total = 0.0
    for r in range(rules.shape[0]):
        if r >= n_rules:
            xi[r] = 0.0
            continue
        f = 1.0
        for i in range(3):
            s = rules[r, i]
            if s >= 0:
                f *= mu[i, s]
        xi[r] = f
        total += f
    # The open-sided sets keep some rule firing everywhere, so total > 0; the guard
    # keeps a NaN input from turning into a silent zero.
    if total > 0.0:
        for r in range(n_rules):
            xi[r] /= total


@njit(cache=True)
def fls_output(P, xi, n_rules) -> float:
    """w_hat = P^T xi (20), P : (R,) consequents [N m], xi : (R,) activations."""
    acc = 0.0
    for r in range(n_rules):
        acc += P[r] * xi[r]
    return acc
