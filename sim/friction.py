"""Joint friction models and the set-valued (stick-slip exact) velocity update.

Models (paper 000, Sec. 3.1 and Fig. 3.1; docs/models/p000_two_link_arm.md (a)).  Each returns the
friction *magnitude* |F| as a function of the joint speed |qdot| >= 0; the force
opposes the motion, F = |F| sgn(qdot), and at qdot = 0 it is set-valued:
F in [-F_s, F_s] with F_s the breakaway (static) level, the magnitude at speed 0.

=================  =====================================================  ===========
model              |F|(s), s = |qdot| [rad/s]                             source
=================  =====================================================  ===========
coulomb            alpha0                                                 Fig. 3.1a
coulomb_viscous    alpha0 + alpha2 s                                      Fig. 3.1b
static_coulomb_..  alpha0 + alpha1 (s = 0);  alpha0 + alpha2 s  (s > 0)   Fig. 3.1c
stribeck           alpha0 + alpha1 e^{-beta1 s} + alpha2 (1 - e^{-beta2 s})  (3.1)
stribeck_viscous   alpha0 + alpha1 e^{-beta1 s} + alpha2 s                Canudas [5]
=================  =====================================================  ===========

Units: alpha0, alpha1 [N m]; alpha2 [N m] in (3.1) (a saturating term as printed, [P]) and
[N m s/rad] in the viscous variants; beta1, beta2 [s/rad].

Time stepping [A, in place of tanh smoothing; docs/models/p000_two_link_arm.md (e) A11]:
explicit schemes with sgn() or tanh(v/eps) chatter at standstill or let the arm creep.
We use a Moreau-type velocity update: with the magnitude evaluated at the velocity of
the start of the step (explicit) and the sign set-valued at the end of the step
(implicit), the new velocity is the unique minimiser of

    1/2 (v - v_free)^T M (v - v_free) + dt * sum_i Fmax_i |v_i|,

i.e. M (v - v_free) = -dt F with F_i = Fmax_i sgn(v_i) where v_i != 0 and
|F_i| <= Fmax_i where v_i = 0.  A joint whose applied torque is below the static
level therefore stays exactly at rest.  The scheme is first order in dt (tested in
tests/sim/test_friction.py by step halving).
"""

from __future__ import annotations

import numpy as np
from numba import njit

COULOMB = 0
COULOMB_VISCOUS = 1
STATIC_COULOMB_VISCOUS = 2
STRIBECK = 3
STRIBECK_VISCOUS = 4

MODEL_IDS: dict[str, int] = {
    "coulomb": COULOMB,
    "coulomb_viscous": COULOMB_VISCOUS,
    "static_coulomb_viscous": STATIC_COULOMB_VISCOUS,
    "stribeck": STRIBECK,
    "stribeck_viscous": STRIBECK_VISCOUS,
}
MODEL_NAMES: dict[int, str] = {v: k for k, v in MODEL_IDS.items()}

#: Column layout of a per-joint friction parameter row: (alpha0, alpha1, alpha2, beta1, beta2).
PARAMETER_NAMES = ("alpha0", "alpha1", "alpha2", "beta1", "beta2")


@njit(cache=True)
def friction_magnitude(model: int, p: np.ndarray, speed: float) -> float:
    """Friction magnitude |F| [N m] at joint speed ``speed`` = |qdot| >= 0 [rad/s].

    p : (5,) ndarray, (alpha0, alpha1, alpha2, beta1, beta2) of one joint.
    At speed 0 this is the static (breakaway) level.
    """
    a0, a1, a2, b1, b2 = p[0], p[1], p[2], p[3], p[4]
    if model == COULOMB:
        return a0
    if model == COULOMB_VISCOUS:
        return a0 + a2 * speed
    if model == STATIC_COULOMB_VISCOUS:
        if speed == 0.0:
            return a0 + a1
        return a0 + a2 * speed
    if model == STRIBECK:
        return a0 + a1 * np.exp(-b1 * speed) + a2 * (1.0 - np.exp(-b2 * speed))
    # STRIBECK_VISCOUS
    return a0 + a1 * np.exp(-b1 * speed) + a2 * speed


@njit(cache=True)
def friction_torque_smooth(model: int, p: np.ndarray, qdot: float, eps: float) -> float:
    """Smoothed friction torque |F|(|qdot|) tanh(qdot/eps) [N m] (sgn ~ tanh).

    Only for baselines (scipy solve_ivp cannot integrate the set-valued law).
    """
    return friction_magnitude(model, p, abs(qdot)) * np.tanh(qdot / eps)


@njit(cache=True, error_model="numpy")
def _solve_small(A, b, idx, m, x, a, y) -> None:
    """Solve A[idx, idx] x = b[idx] for the m selected rows (Gaussian elimination; a, y
    are (n, n) and (n,) scratch so that the hot loop does not allocate)."""
    for i in range(m):
        y[i] = b[idx[i]]
        for j in range(m):
            a[i, j] = A[idx[i], idx[j]]
    for k in range(m):
        piv = a[k, k]
        for i in range(k + 1, m):
            f = a[i, k] / piv
            for j in range(k, m):
                a[i, j] -= f * a[k, j]
            y[i] -= f * y[k]
    for i in range(m - 1, -1, -1):
        s = y[i]
        for j in range(i + 1, m):
            s -= a[i, j] * x[j]
        x[i] = s / a[i, i]


class FrictionWorkspace:
    """Scratch arrays for ``set_valued_velocity_update`` on n joints (allocate once)."""

    def __init__(self, n: int) -> None:
        self.floats = np.empty((4 + n, n))
        self.ints = np.empty((2, n), dtype=np.int64)


@njit(cache=True, error_model="numpy")
def set_valued_velocity_update(
    M: np.ndarray,
    v_free: np.ndarray,
    bound: np.ndarray,
    status: np.ndarray,
    v_out: np.ndarray,
    impulse_out: np.ndarray,
    wf: np.ndarray,
    wi: np.ndarray,
) -> None:
    """Exact solution of M (v - v_free) = -p, p_i in bound_i Sgn(v_i).

    M : (n, n) SPD mass matrix [kg m^2]; v_free : (n,) velocity without friction [rad/s];
    bound : (n,) maximal friction impulse dt*Fmax_i [N m s].
    status : (n,) int64, in/out: -1, 0, +1 = sliding backwards, stuck, sliding forwards;
    the previous step's status is tried first (warm start), then all 3^n active sets.
    v_out : (n,) new velocity; impulse_out : (n,) friction impulse p [N m s].
    wf : (4 + n, n) float and wi : (2, n) int64 scratch (FrictionWorkspace).
    Exact for small n (the problem is strictly convex, so exactly one active set fits).
    """
    n = v_free.shape[0]
    Mv, rhs, sol, y = wf[0], wf[1], wf[2], wf[3]
    a = wf[4:]
    slide, trial = wi[0], wi[1]
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += M[i, j] * v_free[j]
        Mv[i] = acc
        trial[i] = status[i]
    n_sets = 3**n
    for attempt in range(n_sets + 1):
        if attempt > 0:
            code = attempt - 1
            for i in range(n):
                trial[i] = code % 3 - 1
                code //= 3
        m = 0
        for i in range(n):
            if trial[i] != 0:
                slide[m] = i
                m += 1
        # Sliding joints: impulse known (+-bound), solve M_LL v_L = (M v_free)_L - p_L.
        for i in range(n):
            rhs[i] = Mv[i] - trial[i] * bound[i]
        if m > 0:
            _solve_small(M, rhs, slide, m, sol, a, y)
        ok = True
        for i in range(n):
            v_out[i] = 0.0
        for k in range(m):
            i = slide[k]
            v_out[i] = sol[k]
            impulse_out[i] = trial[i] * bound[i]
            if trial[i] * sol[k] <= 0.0:
                ok = False
        if ok:
            for i in range(n):
                if trial[i] == 0:
                    s = Mv[i]
                    for k in range(m):
                        s -= M[i, slide[k]] * sol[k]
                    impulse_out[i] = s
                    # Relative tolerance: at the exact stick/slip boundary both sets fit.
                    if abs(s) > bound[i] * (1.0 + 1e-9) + 1e-300:
                        ok = False
        if ok:
            for i in range(n):
                status[i] = trial[i]
            return
    # Unreachable for SPD M; NaN makes the failure visible as a divergence.
    for i in range(n):
        v_out[i] = np.nan
        impulse_out[i] = 0.0
