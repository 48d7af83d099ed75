"""Filtered tracking error, PD and PID control (Lewis convention; paper 000 eqs. (2.5)-(2.6)).

    e = q_d - q   (desired minus actual),   r = e_dot + Lambda e,   tau_PD = Kv r
    tau_PID = Kv r + Ki integral_0^t e dt'   [A: not in paper 000; the classic remedy
    for PD's friction offset, as paper 002 uses it]

With Lambda = diag(5, 5) and Kv = diag(20, 20) [P] this is Kp = Kv Lambda = 100 N m/rad
and Kd = 20 N m s/rad per joint.  Gains are diagonal, given as (n,) vectors.
Model: docs/models/p000_two_link_arm.md (b).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def filtered_error(
    q: np.ndarray,
    qdot: np.ndarray,
    q_d: np.ndarray,
    qdot_d: np.ndarray,
    lam: np.ndarray,
    e: np.ndarray,
    edot: np.ndarray,
    r: np.ndarray,
) -> None:
    """e, e_dot, r : (n,) from measured q, qdot and the reference; lam : (n,) [1/s]."""
    for i in range(q.shape[0]):
        e[i] = q_d[i] - q[i]
        edot[i] = qdot_d[i] - qdot[i]
        r[i] = edot[i] + lam[i] * e[i]


@njit(cache=True)
def pd_torque(kv: np.ndarray, r: np.ndarray, tau: np.ndarray) -> None:
    """tau = Kv r [N m]; kv : (n,) [N m s/rad]."""
    for i in range(r.shape[0]):
        tau[i] = kv[i] * r[i]


@njit(cache=True)
def add_integral_action(ki: np.ndarray, e: np.ndarray, dt: float, e_int: np.ndarray,
                        tau: np.ndarray) -> None:
    """tau += Ki e_int, then e_int += dt e (forward Euler: the integral at t_k acts over
    the step). ki : (n,) [N m/(rad s)], e_int : (n,) [rad s], updated in place; no
    anti-windup (the arm's torques are not limited)."""
    for i in range(e.shape[0]):
        tau[i] += ki[i] * e_int[i]
        e_int[i] += dt * e[i]
