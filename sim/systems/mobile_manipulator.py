"""Paper 004 closed loop: the redundant nonholonomic mobile modular manipulator under the
task-space ANNC (Li, Liu & Yan 2005; SPEC.md section 5).

Plant: sim/plants/mobile_manipulator.py, reduced dynamics (3) with the projection
S_bar of (1) and an external force F_ext on the end effector; controller: (7), (9)-(12),
(15) from sim/controllers/annc.py.

Time: the simulation reports rows every ``dt`` (1 ms by default) and integrates each row
in ``substeps`` steps of h = dt / substeps (2 by default, h = 0.5 ms). SPEC 0 and 5(b)
find h <= 2e-4 s necessary for an explicit step; on this robot the helix drives the arm
close to its stretched pose (q3 ~ 0) where the smallest task-space inertia (the roll of
the stretched arm about itself, a null-space direction) falls to 0.012 (from 0.072 at
t = 0), and the explicit feedback K_P + K/phi_b = 300 is stable only for
h < 2 lambda_min / 300 ~ 8e-5 s: h = 2e-4 s and 1e-4 s chatter at the Nyquist rate there.
So the step is *linearly implicit in the velocity feedback* of (12) [A]: with
d tau / d qdot = -J_E^T K_eff J_E (K_eff = K_P + K sat'/phi_b per task coordinate) the
reduced inertia solved for qddot is Mr + h J_E^T K_eff J_E (backward Euler for that stiff
term, everything else explicit). The control law is unchanged; only its discretisation
no longer limits h. At h = 0.5 ms the end-effector error stays within 0.1 mm of the
explicit h = 50 us run over the 10 s helix (tests/sim/test_paper004.py); with
``implicit_feedback=False`` the explicit scheme needs substeps = 20.  The plant, the PID
and the robust terms run at h; the network (9)-(10) and its adaptation (15) are sampled
at the row rate dt with a held output [A] (the network is a slow feed-forward).
Row k holds the signals at t_k = k dt; tau is the torque applied over [t_k, t_k + h).

One step of length h (semi-implicit Euler, SPEC 0):
  1. kinematics at zeta: x, J = (dx/dzeta) S_bar (3, 5); the null-space basis J_aleph
     (5, 2) aligned with the previous one (below);
  2. x_E = [x; x_aleph], xdot_E = [J qdot; J_aleph^T qdot], e, r (7); network (9)-(10);
     tau (12);
  3. qddot from (S_bar^T H S_bar + h J_E^T K_eff J_E) qddot = tau + J^T F_ext
     - S_bar^T (H S_bar_dot qdot + V zeta_dot + G)  (the h term: see above);
  4. weights and int r by forward Euler; qdot <- qdot + h qddot; zeta <- zeta + h S_bar
     qdot; x_aleph <- x_aleph + h J_aleph^T qdot (x_aleph integrated as a state, SPEC 5(a)).

Null-space continuity [A] (SPEC 5(b)): the spec aligns the SVD basis B of null(J) to the
previous basis N_prev by orthogonal Procrustes, N = B U V^T with U S V^T = svd(B^T N_prev).
That equals the polar factor of P N_prev with P = I - J^+ J the projector onto null(J):
N = (P N_prev) ((P N_prev)^T (P N_prev))^(-1/2); the kernel uses this closed form (a 2 x 2
inverse square root, no SVD), tests/sim/test_paper004.py checks it against the SVD route.

Assumptions [A]: the robot of SPEC 5(a); zeta(0) = [0, 0, 0, 0, 0, 0, -0.6, 1.2],
qdot(0) = 0; x_aleph(0) = 0 and x_aleph_d = 0 (min qdot^T qdot, SPEC 5(b)); the helix of
SPEC 5(c); F_ext = (0, 0, 1) N from t = 2 s on, unknown to the controller (SPEC 5(e).3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from sim.controllers.annc import (
    N_INPUTS,
    N_TASK,
    annc_inputs,
    annc_task_force,
    init_weights,
    nn_adapt,
    nn_forward,
)
from sim.plants.mobile_manipulator import (
    N_JOINTS,
    ZETA0,
    MobileManipulatorParams,
    dynamics_terms,
    ee_position_jacobian,
    forward_kinematics,
    matmul,
    reduced_dynamics,
    s_bar,
    spatial_inertias,
)
from sim.simulate import (
    Body,
    Divergence,
    Parameter,
    ParameterError,
    Simulation,
    array_flag,
    array_float,
    attribute_parameter,
)


@dataclass
class HelixReference:
    """Desired ee path of SPEC 5(c) [A] (the paper's Fig. 3a has no formula):
    p_d(t) = p_0 - e_0 + [a sin(w t), a (1 - cos(w t)), c t],
    a = radius 0.2 m, w = omega 0.2 pi rad/s (one loop in 10 s), c = rise 0.02 m/s;
    p_0 (3,) [m] the initial ee position, e_0 = initial_error (3,) [m] (so e(0) = e_0).
    ``evaluate(t)`` -> (p_d, p_d_dot, p_d_ddot), each (T, 3)."""

    p0: np.ndarray = field(default_factory=lambda: np.zeros(3))
    radius: float = 0.2
    omega: float = 0.2 * math.pi
    rise: float = 0.02
    initial_error: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def evaluate(self, t):
        t = np.asarray(t, dtype=np.float64)[:, None]
        a, w = self.radius, self.omega
        s, c = np.sin(w * t[:, 0]), np.cos(w * t[:, 0])
        base = np.asarray(self.p0) - np.asarray(self.initial_error)
        pos = base[None, :] + np.stack([a * s, a * (1.0 - c), self.rise * t[:, 0]], axis=1)
        vel = np.stack([a * w * c, a * w * s, np.full_like(s, self.rise)], axis=1)
        acc = np.stack([-a * w * w * s, a * w * w * c, np.zeros_like(s)], axis=1)
        return pos, vel, acc


@dataclass
class EndEffectorForce:
    """External force on the ee, world frame [N]: ``magnitude`` (3,) for t_on <= t < t_off
    when ``on``. Paper 004 [P]: 1 N along Z_m from t = 2 s; [A] a persistent step, +z."""

    magnitude: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    t_on: float = 2.0
    t_off: float = math.inf
    on: bool = True

    def evaluate(self, t):
        t = np.asarray(t, dtype=np.float64)
        active = (t >= self.t_on) & (t < self.t_off) & self.on
        return active[:, None] * np.asarray(self.magnitude, dtype=np.float64)[None, :]


@dataclass
class ANNCConfig:
    """The ANNC of paper 004 with the paper's gains [P] (times I_5) and the [A] additions
    of SPEC 5(b): hidden units N_h, K_P, K_I, K [N/(m/s), N/m, N], Lambda [1/s], Gamma,
    boundary layer phi_b [m/s]; inputs "raw" [P] or "normalised" [A]; nn (False = the
    same PID + robust controller with h_hat = 0); knows_force (adds -J^T F_ext);
    self_motion_control (False: the rows x_aleph of (12) are dropped, u[3:] = 0, to show
    what the self-motion does when nobody controls it; the paper controls it [P])."""

    hidden: int = 200
    KP: float = 50.0
    KI: float = 10.0
    K: float = 50.0
    Lambda: float = 2.0
    Gamma: float = 0.01
    phi_b: float = 0.2
    inputs: str = "raw"
    nn: bool = True
    knows_force: bool = False
    self_motion_control: bool = True
    w_ih_range: float = 0.2
    th_h_range: float = 1.0


# Kernel parameter vector layout.
_P_KP, _P_KI, _P_K, _P_LAM, _P_GAMMA, _P_PHI, _P_NN, _P_NORM, _P_KNOWS, _P_NULL, _P_IMPL = range(11)
_N_P = 11

# Divergence reasons.
OK, NONFINITE, TOO_FAST, LOST, WEIGHTS, SINGULAR = 0, 1, 2, 3, 4, 5
MAX_SPEED = 100.0  # [rad/s] wheel or joint: far beyond any motion of this robot
MAX_ERROR = 2.0  # [m] ee error: the robot has lost the path
MAX_WEIGHT = 1e6
_BLOCK = 2000  # rows per kernel call: bounds the per-call reference arrays

SIGNALS = [
    ("e", 5, "m", ("x", "y", "z", "x_aleph 1", "x_aleph 2"), "task error x_E - x_Ed (7)"),
    ("e_norm", 1, "m", ("|x - x_d|",), "end-effector position error norm"),
    ("x", 3, "m", ("x", "y", "z"), "end-effector position"),
    ("x_d", 3, "m", ("x_d", "y_d", "z_d"), "desired end-effector position"),
    ("x_aleph", 2, "", ("x_aleph 1", "x_aleph 2"), "self-motion coordinates (integrated)"),
    ("x_aleph_dot", 2, "1/s", ("1", "2"), "self-motion velocities J_aleph^T qdot"),
    ("r", 5, "m/s", ("x", "y", "z", "aleph 1", "aleph 2"), "filtered error e_dot + Lambda e"),
    ("tau", 5, "N m", ("wheel L", "wheel R", "q1", "q2", "q3"), "control torques (12)"),
    ("h_hat", 5, "N", ("x", "y", "z", "aleph 1", "aleph 2"), "network outputs (9)"),
    ("norm_h_hat", 1, "N", ("||h_hat||",), "norm of the network outputs"),
    ("norm_w_ho", 1, "", ("||w_ho||",), "Frobenius norm of the output weights"),
    ("f_ext", 3, "N", ("Fx", "Fy", "Fz"), "external force on the end effector"),
    (
        "zeta",
        8,
        "m, rad",
        ("x_m", "y_m", "phi_m", "phi_L", "phi_R", "q1", "q2", "q3"),
        "generalised coordinates",
    ),
    ("qdot", 5, "rad/s", ("wheel L", "wheel R", "q1", "q2", "q3"), "independent velocities"),
]


@njit(cache=True)
def _inv3(A, out):
    """out = A^-1 for a 3 x 3 matrix; returns det(A)."""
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
def null_basis_update(J, N):
    """Replace N (5, 2) by the orthonormal basis of null(J) closest to it (Procrustes):
    N <- P N ((P N)^T P N)^(-1/2), P = I - J^T (J J^T)^-1 J. Returns det(J J^T)."""
    JJt = np.empty((3, 3))
    for a in range(3):
        for c in range(3):
            acc = 0.0
            for k in range(5):
                acc += J[a, k] * J[c, k]
            JJt[a, c] = acc
    inv = np.empty((3, 3))
    det = _inv3(JJt, inv)
    JN = np.empty((3, 2))
    matmul(J, N, JN)
    y = np.empty((3, 2))
    matmul(inv, JN, y)
    PN = np.empty((5, 2))  # N - J^+ J N with J^+ = J^T (J J^T)^-1
    for k in range(5):
        for c in range(2):
            PN[k, c] = N[k, c] - (J[0, k] * y[0, c] + J[1, k] * y[1, c] + J[2, k] * y[2, c])
    a = b = d = 0.0
    for k in range(5):
        a += PN[k, 0] * PN[k, 0]
        b += PN[k, 0] * PN[k, 1]
        d += PN[k, 1] * PN[k, 1]
    # inverse square root of the 2 x 2 SPD matrix C = [[a, b], [b, d]]:
    # sqrt(C) = (C + s I) / t with s = sqrt(det C), t = sqrt(tr C + 2 s)
    s = math.sqrt(max(a * d - b * b, 0.0))
    t = math.sqrt(a + d + 2.0 * s)
    m00, m01, m11 = (a + s) / t, b / t, (d + s) / t
    dm = m00 * m11 - m01 * m01
    i00, i01, i11 = m11 / dm, -m01 / dm, m00 / dm
    for k in range(5):
        u, v = PN[k, 0], PN[k, 1]
        N[k, 0] = u * i00 + v * i01
        N[k, 1] = u * i01 + v * i11
    return det


@njit(cache=True)
def _solve_spd5(A, b, x):
    """x = A^-1 b for the 5 x 5 SPD reduced inertia (Cholesky, no allocation of note)."""
    n = 5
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


@njit(cache=True, error_model="numpy", nogil=True)
def _advance_kernel(
    n,
    m0,
    sub,
    h,
    model,
    p,
    p0,
    xd,
    xd_dot,
    xd_ddot,
    fext,
    zeta,
    qdot,
    x_al,
    N,
    int_r,
    W_ih,
    th_h,
    w_ho,
    th_o,
    out,
):
    """Advance n rows of ``sub`` steps h from global step m0; returns (rows, reason)."""
    placements = model[0]
    ee_off = model[4]
    geom = model[5]
    nh = W_ih.shape[2]
    Rl = np.empty((N_JOINTS, 3, 3))
    pl = np.empty((N_JOINTS, 3))
    oR = np.empty((N_JOINTS, 3, 3))
    op = np.empty((N_JOINTS, 3))
    x = np.empty(3)
    Jz = np.empty((3, N_JOINTS))
    S = np.empty((N_JOINTS, 5))
    J = np.empty((3, 5))
    xE = np.empty(N_TASK)
    xE_dot = np.empty(N_TASK)
    xEd = np.zeros(N_TASK)
    xEd_dot = np.zeros(N_TASK)
    xEd_ddot = np.zeros(N_TASK)
    e = np.empty(N_TASK)
    r = np.empty(N_TASK)
    h_hat = np.zeros(N_TASK)
    u = np.empty(N_TASK)
    tau = np.empty(5)
    rhs = np.empty(5)
    qdd = np.empty(5)
    Mr = np.empty((5, 5))
    b = np.empty(5)
    x_in = np.zeros(N_INPUTS)
    s_hid = np.zeros((N_TASK, nh))
    delta = np.empty(nh)
    F = np.empty(3)
    I6 = np.empty((N_JOINTS, 6, 6))
    spatial_inertias(model[1], model[2], model[3], I6)
    kp, ki, k_rob, lam = p[_P_KP], p[_P_KI], p[_P_K], p[_P_LAM]
    gamma, phi_b = p[_P_GAMMA], p[_P_PHI]
    use_nn = p[_P_NN] > 0.5
    normalised = p[_P_NORM] > 0.5
    knows_force = p[_P_KNOWS] > 0.5
    control_null = p[_P_NULL] > 0.5
    implicit = p[_P_IMPL] > 0.5
    JE = np.empty((N_TASK, 5))
    for i in range(n):
        for s in range(sub):
            m = i * sub + s
            for a in range(5):
                if not np.isfinite(qdot[a]):
                    return i, NONFINITE
                if abs(qdot[a]) > MAX_SPEED:
                    return i, TOO_FAST
            forward_kinematics(placements, zeta, Rl, pl, oR, op)
            ee_position_jacobian(ee_off, oR, op, x, Jz)
            s_bar(geom, zeta, S)
            matmul(Jz, S, J)
            det = null_basis_update(J, N)
            if not det > 1e-10:
                return i, SINGULAR
            for a in range(3):
                F[a] = fext[m, a]
                xE[a] = x[a]
                xEd[a] = xd[m, a]
                xEd_dot[a] = xd_dot[m, a]
                xEd_ddot[a] = xd_ddot[m, a]
                acc = 0.0
                for c in range(5):
                    acc += J[a, c] * qdot[c]
                xE_dot[a] = acc
            for a in range(2):
                xE[3 + a] = x_al[a]
                acc = 0.0
                for c in range(5):
                    acc += N[c, a] * qdot[c]
                xE_dot[3 + a] = acc
            for k in range(N_TASK):
                e[k] = xE[k] - xEd[k]
                r[k] = (xE_dot[k] - xEd_dot[k]) + lam * e[k]
            err = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
            if not np.isfinite(err):
                return i, NONFINITE
            if err > MAX_ERROR:
                return i, LOST
            if not use_nn:
                h_hat[:] = 0.0
            elif s == 0:  # the network is sampled at the row rate, its output held [A]
                annc_inputs(normalised, zeta, qdot, xEd, xEd_dot, xEd_ddot, p0, x_in)
                nn_forward(x_in, W_ih, th_h, w_ho, th_o, s_hid, h_hat)
            annc_task_force(h_hat, r, int_r, kp, ki, k_rob, phi_b, u)
            if not control_null:  # the self-motion is left free: no torque along J_aleph
                u[3] = u[4] = 0.0
            for c in range(5):
                acc = N[c, 0] * u[3] + N[c, 1] * u[4]
                for a in range(3):
                    acc += J[a, c] * u[a]
                    if knows_force:
                        acc -= J[a, c] * F[a]
                tau[c] = acc
            reduced_dynamics(model, I6, zeta, qdot, S, Mr, b, Rl, pl)
            if implicit:
                # Linearly implicit in the velocity feedback of (12): tau depends on qdot
                # through r = J_E qdot - xdot_r, d tau / d qdot = -J_E^T K_eff J_E with
                # K_eff = K_P + K sat'(r / phi_b) / phi_b. Solving (Mr + h J_E^T K_eff J_E)
                # qddot = rhs is the backward-Euler step of that stiff feedback; the rest
                # stays explicit. Removes the h < 2 lambda_min(H_bar) / (K_P + K/phi_b)
                # stability limit (module docstring) without changing the control law.
                for c in range(5):
                    for a in range(3):
                        JE[a, c] = J[a, c]
                    JE[3, c] = N[c, 0]
                    JE[4, c] = N[c, 1]
                for k in range(N_TASK):
                    if k >= 3 and not control_null:
                        continue
                    k_eff = kp
                    if phi_b > 0.0 and abs(r[k]) < phi_b:
                        k_eff += k_rob / phi_b
                    for c in range(5):
                        a_c = h * k_eff * JE[k, c]
                        for d in range(5):
                            Mr[c, d] += a_c * JE[k, d]
            for c in range(5):
                acc = tau[c] - b[c]
                for a in range(3):
                    acc += J[a, c] * F[a]
                rhs[c] = acc
            _solve_spd5(Mr, rhs, qdd)
            if s == 0:
                row = out[i]
                row[0] = (m0 + m) * h
                col = 1
                for k in range(N_TASK):
                    row[col + k] = e[k]
                col += N_TASK
                row[col] = err
                col += 1
                for a in range(3):
                    row[col + a] = x[a]
                    row[col + 3 + a] = xEd[a]
                col += 6
                for a in range(2):
                    row[col + a] = x_al[a]
                    row[col + 2 + a] = xE_dot[3 + a]
                col += 4
                for k in range(N_TASK):
                    row[col + k] = r[k]
                    row[col + 5 + k] = tau[k]
                    row[col + 10 + k] = h_hat[k]
                col += 15
                row[col] = math.sqrt(np.sum(h_hat * h_hat))
                row[col + 1] = math.sqrt(np.sum(w_ho * w_ho))
                col += 2
                for a in range(3):
                    row[col + a] = F[a]
                col += 3
                for a in range(N_JOINTS):
                    row[col + a] = zeta[a]
                col += N_JOINTS
                for c in range(5):
                    row[col + c] = qdot[c]
            for k in range(N_TASK):
                int_r[k] += h * r[k]
            if use_nn and gamma > 0.0 and s == 0:
                if not control_null:  # the unused self-motion networks do not learn
                    r[3] = r[4] = 0.0
                nn_adapt(x_in, r, gamma, h * sub, W_ih, th_h, w_ho, th_o, s_hid, delta)
                if not abs(th_o[0]) + abs(w_ho[0, 0]) < MAX_WEIGHT:
                    return i, WEIGHTS
            for c in range(5):
                qdot[c] += h * qdd[c]
            for a in range(N_JOINTS):
                acc = 0.0
                for c in range(5):
                    acc += S[a, c] * qdot[c]
                zeta[a] += h * acc
            for a in range(2):
                acc = 0.0
                for c in range(5):
                    acc += N[c, a] * qdot[c]
                x_al[a] += h * acc
    return n, OK


def initial_null_basis(J: np.ndarray) -> np.ndarray:
    """An orthonormal basis (5, 2) of null(J) from the SVD (the start of the alignment)."""
    _, _, Vt = np.linalg.svd(J)
    return np.ascontiguousarray(Vt[3:].T)


def procrustes_null_basis(J: np.ndarray, N_prev: np.ndarray) -> np.ndarray:
    """SPEC 5(b)'s route, for tests: SVD basis B of null(J) aligned to N_prev by
    orthogonal Procrustes, B U V^T with U S V^T = svd(B^T N_prev)."""
    B = initial_null_basis(J)
    U, _, Vt = np.linalg.svd(B.T @ N_prev)
    return B @ U @ Vt


class MobileManipulatorSimulation(Simulation):
    """Live/batch simulation of paper 004: mobile manipulator + ANNC.

    Parameters: controller.{KP, KI, K, Lambda, Gamma, phi_b, nn, normalised_inputs,
    knows_force, self_motion_control, hidden}; force.{enabled, magnitude, fz, t_on,
    t_off}; reference.{radius, omega, rise, initial_error}; plant.g.
    """

    def __init__(
        self,
        name: str = "annc",
        plant: MobileManipulatorParams | None = None,
        controller: ANNCConfig | None = None,
        reference: HelixReference | None = None,
        force: EndEffectorForce | None = None,
        dt: float = 1e-3,
        substeps: int = 2,
        seed: int = 0,
        zeta0: np.ndarray | None = None,
        implicit_feedback: bool = True,
    ) -> None:
        super().__init__(name, dt, seed)
        if int(substeps) < 1:
            raise ParameterError(f"substeps must be >= 1, got {substeps!r}")
        self.substeps = int(substeps)
        self.h = self.dt / self.substeps
        self.plant = plant or MobileManipulatorParams()
        self.controller = c = controller or ANNCConfig()
        if c.inputs not in ("raw", "normalised"):
            raise ParameterError(f"controller.inputs: expected raw or normalised, got {c.inputs!r}")
        self._model = tuple(
            np.ascontiguousarray(a, dtype=np.float64) for a in self.plant.as_arrays()
        )
        self._zeta0 = np.array(ZETA0 if zeta0 is None else zeta0, dtype=np.float64)
        _, _, self.p0, _ = dynamics_terms(self.plant, self._zeta0, np.zeros(8), np.zeros(8))
        self.reference = reference or HelixReference()
        self.reference.p0 = self.p0.copy()
        self.force = force or EndEffectorForce()
        self._p = np.zeros(_N_P)
        self._p[_P_IMPL] = float(implicit_feedback)
        self._p[_P_KP], self._p[_P_KI], self._p[_P_K] = c.KP, c.KI, c.K
        self._p[_P_LAM], self._p[_P_GAMMA], self._p[_P_PHI] = c.Lambda, c.Gamma, c.phi_b
        self._p[_P_NN] = float(c.nn)
        self._p[_P_NORM] = float(c.inputs == "normalised")
        self._p[_P_KNOWS] = float(c.knows_force)
        self._p[_P_NULL] = float(c.self_motion_control)
        self._hidden = int(c.hidden)
        self._define_signals(SIGNALS)
        self._register_parameters()
        self._line_error = np.asarray(self.reference.initial_error, dtype=float).copy()
        self.bodies = _bodies(self.plant, self.reference)
        self._restart()

    # -- state ----------------------------------------------------------------------
    def _restart(self) -> None:
        self.zeta = self._zeta0.copy()
        self.qdot = np.zeros(5)
        self.x_aleph = np.zeros(2)
        self.int_r = np.zeros(N_TASK)
        _, _, _, Jz = dynamics_terms(self.plant, self.zeta, np.zeros(8), np.zeros(8))
        S = np.empty((8, 5))
        s_bar(self._model[5], self.zeta, S)
        self.N = initial_null_basis(Jz @ S)
        self._init_weights()

    def _init_weights(self) -> None:
        c = self.controller
        rng = np.random.default_rng(self.seed)
        self.W_ih, self.th_h, self.w_ho, self.th_o = init_weights(
            rng, self._hidden, c.w_ih_range, c.th_h_range
        )

    def _advance(self, n: int, out: np.ndarray) -> tuple[int, int]:
        done = 0
        while done < n:
            k = min(_BLOCK, n - done)
            m0 = (self.steps_done + done) * self.substeps
            t = (m0 + np.arange(k * self.substeps)) * self.h
            xd, xd_dot, xd_ddot = self.reference.evaluate(t)
            fext = self.force.evaluate(t)
            rows, reason = _advance_kernel(
                k,
                m0,
                self.substeps,
                self.h,
                self._model,
                self._p,
                self.p0,
                xd,
                xd_dot,
                xd_ddot,
                fext,
                self.zeta,
                self.qdot,
                self.x_aleph,
                self.N,
                self.int_r,
                self.W_ih,
                self.th_h,
                self.w_ho,
                self.th_o,
                out[done : done + k],
            )
            done += int(rows)
            if reason != OK:
                return done, int(reason)
        return n, OK

    def _explain(self, reason: int, t: float) -> Divergence:
        learn = "the gains K_P and K" + (" or Gamma" if self._p[_P_NN] > 0.5 else "")
        if reason == WEIGHTS:
            return Divergence(
                t,
                f"The network weights grew without bound at t = {t:.3f} s.",
                "Reset, then lower the learning rate Gamma (or use normalised inputs).",
            )
        if reason == TOO_FAST:
            return Divergence(
                t,
                f"A wheel or joint spun faster than {MAX_SPEED:g} rad/s at t = {t:.3f} s: "
                "the loop is unstable.",
                "Reset, then lower K_P or K, widen the boundary layer phi_b, or raise "
                "substeps; with the network on, also lower Gamma.",
            )
        if reason == LOST:
            return Divergence(
                t,
                f"The end effector is more than {MAX_ERROR:g} m off the path at t = {t:.3f} s.",
                f"Reset, then lower {learn}.",
            )
        if reason == SINGULAR:
            return Divergence(
                t,
                f"The arm reached a singular pose at t = {t:.3f} s (J J^T is not invertible).",
                "Reset, then lower the reference radius or the gains.",
            )
        return Divergence(
            t,
            f"The simulation produced a non-finite number at t = {t:.3f} s.",
            f"Reset, then lower {learn}.",
        )

    # -- parameters -----------------------------------------------------------------
    def _register_parameters(self) -> None:
        p = self._p
        add = self._add_parameter

        def slot(idx, path, lo, hi, unit, doc):
            add(array_float(p, idx, path, lo, hi, unit, doc))

        def flag(idx, path, doc):
            add(array_flag(p, idx, path, doc))

        slot(_P_KP, "controller.KP", 0.0, 1e4, "N s/m", "proportional gain K_P on r (12)")
        slot(_P_KI, "controller.KI", 0.0, 1e4, "N/m", "integral gain K_I on int r (12)")
        slot(_P_K, "controller.K", 0.0, 1e3, "N", "robust gain K of K sat(r/phi_b) (12)")
        slot(_P_LAM, "controller.Lambda", 0.0, 100.0, "1/s", "Lambda of r = e_dot + Lambda e (7)")
        slot(_P_GAMMA, "controller.Gamma", 0.0, 1e3, "", "learning rate Gamma of (15)")
        slot(_P_PHI, "controller.phi_b", 0.0, 10.0, "m/s", "boundary layer (0 = sgn)")
        flag(_P_NN, "controller.nn", "network on (off: PID + robust terms only)")
        flag(_P_NORM, "controller.normalised_inputs", "normalised network inputs [A]")
        flag(_P_KNOWS, "controller.knows_force", "controller cancels J^T F_ext (force sensor)")
        flag(_P_NULL, "controller.self_motion_control", "control x_aleph (off: u[3:] = 0)")
        add(
            Parameter(
                "controller.hidden", "int", lambda: self._hidden, self._set_hidden, 1, 400, "",
                "hidden units per network (re-initialises the weights)",
            )
        )  # fmt: skip
        f = self.force
        add(
            Parameter(
                "force.enabled", "bool", lambda: bool(f.on), lambda v: setattr(f, "on", bool(v)),
                doc="external force on the end effector",
            )
        )  # fmt: skip
        add(
            Parameter(
                "force.magnitude", "vector", lambda: np.array(f.magnitude, dtype=float),
                lambda v: setattr(f, "magnitude", v), -50.0, 50.0, "N",
                "external force (world x, y, z)", width=3,
            )
        )  # fmt: skip
        add(
            Parameter(
                "force.fz", "float", lambda: float(f.magnitude[2]), self._set_fz, -50.0, 50.0,
                "N", "vertical component of the external force",
            )
        )  # fmt: skip
        for name, doc in (("t_on", "force starts [s]"), ("t_off", "force ends [s]")):
            add(attribute_parameter(f, name, f"force.{name}", "float", 0.0, 1e4, "s", doc))
        ref = self.reference
        for name, lo, hi, unit in (
            ("radius", 0.0, 0.4, "m"),
            ("omega", 0.0, 3.0, "rad/s"),
            ("rise", -0.1, 0.1, "m/s"),
        ):
            add(attribute_parameter(ref, name, f"reference.{name}", "float", lo, hi, unit,
                                    f"helix {name}"))  # fmt: skip
        add(
            Parameter(
                "reference.initial_error", "vector",
                lambda: np.array(ref.initial_error, dtype=float),
                lambda v: setattr(ref, "initial_error", v), -0.2, 0.2, "m",
                "initial ee error e_0 (shifts the helix)", width=3,
            )
        )  # fmt: skip
        geom = self._model[5]
        add(
            Parameter(
                "plant.g", "float", lambda: float(geom[2]), lambda v: geom.__setitem__(2, v),
                0.0, 20.0, "m/s^2", "gravity (the controller is never told)",
            )
        )  # fmt: skip

    def _set_fz(self, v: float) -> None:
        m = np.array(self.force.magnitude, dtype=float)
        m[2] = v
        self.force.magnitude = m

    def _set_hidden(self, n: int) -> None:
        self._hidden = int(n)
        self._init_weights()

    # -- 3D -------------------------------------------------------------------------
    def body_poses(self) -> np.ndarray:
        Rl = np.empty((N_JOINTS, 3, 3))
        pl = np.empty((N_JOINTS, 3))
        oR = np.empty((N_JOINTS, 3, 3))
        op = np.empty((N_JOINTS, 3))
        forward_kinematics(self._model[0], self.zeta, Rl, pl, oR, op)
        x_d = self.reference.evaluate(np.array([self.t]))[0][0]
        F = self.force.evaluate(np.array([self.t]))[0]
        shift = self._line_error - np.asarray(self.reference.initial_error, dtype=float)
        return _poses(self.plant, oR, op, x_d, F, shift)


# -- 3D view --------------------------------------------------------------------------
_PLATFORM = (0.60, 0.30, 0.25)  # box [m]; top at the arm base (0.30 m above the axle)
_PLATFORM_CENTER = (0.10, 0.0, 0.175)
_CASTOR = (0.32, 0.0, -0.05)  # in the platform frame: touches the floor
_WHEEL_WIDTH = 0.04
_ARROW_LENGTH = 0.15  # [m per N] drawn length of the force arrow, capped
_HIDDEN_Z = -10.0  # below the floor: hidden


def _bodies(p: MobileManipulatorParams, ref: HelixReference) -> list[Body]:
    t = np.linspace(0.0, 10.0, 201)
    path = ref.evaluate(t)[0]
    return [
        Body("platform", "box", _PLATFORM, 0x64748B),
        Body("wheel_L", "cylinder", (p.rf, _WHEEL_WIDTH), 0x1F2937),
        Body("wheel_R", "cylinder", (p.rf, _WHEEL_WIDTH), 0x1F2937),
        Body("spoke_L", "box", (1.8 * p.rf, 0.01, 0.03), 0xF8FAFC),
        Body("spoke_R", "box", (1.8 * p.rf, 0.01, 0.03), 0xF8FAFC),
        Body("castor", "sphere", (0.05,), 0x374151),
        Body("module1", "cylinder", (0.05, p.h1), 0x3B82F6),
        Body("link2", "box", (p.l2, 0.06, 0.06), 0xF59E0B),
        Body("link3", "box", (p.l3, 0.05, 0.05), 0x10B981),
        Body("ee", "sphere", (0.025,), 0xEF4444, trail=True),
        Body("ee_desired", "sphere", (0.02,), 0x22C55E, opacity=0.5),
        Body("helix", "line", (), 0x22C55E, points=tuple(map(tuple, path.tolist()))),
        Body("force_arrow", "cylinder", (0.008, _ARROW_LENGTH), 0xA855F7),
    ]


def _pose(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


# meshcat cylinders lie along their local y axis; this turns y into z.
_Y_TO_Z = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])


def _poses(p, oR, op, x_d, F, shift) -> np.ndarray:
    poses = np.empty((13, 4, 4))
    Rp, pp = oR[2], op[2]
    poses[0] = _pose(Rp, pp + Rp @ np.array(_PLATFORM_CENTER))
    for k, j in enumerate((3, 4)):
        side = 1.0 if j == 3 else -1.0
        poses[1 + k] = _pose(oR[j], op[j])
        # the spoke sits on the outer face so that the wheel's rotation shows
        out = np.array([0.0, side * (_WHEEL_WIDTH / 2 + 0.006), 0.0])
        poses[3 + k] = _pose(oR[j], op[j] + oR[j] @ out)
    poses[5] = _pose(Rp, pp + Rp @ np.array(_CASTOR))
    poses[6] = _pose(oR[5] @ _Y_TO_Z, op[5] + oR[5] @ np.array([0.0, 0.0, p.h1 / 2]))
    poses[7] = _pose(oR[6], op[6] + oR[6] @ np.array([p.l2 / 2, 0.0, 0.0]))
    poses[8] = _pose(oR[7], op[7] + oR[7] @ np.array([p.l3 / 2, 0.0, 0.0]))
    ee = op[7] + oR[7] @ p.ee_offset()
    poses[9] = _pose(np.eye(3), ee)
    poses[10] = _pose(np.eye(3), x_d)
    poses[11] = _pose(np.eye(3), shift)
    f_norm = float(np.linalg.norm(F))
    if f_norm > 0.0:
        y = F / f_norm  # the arrow (the cylinder's y axis) points along the force
        helper = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
        xa = np.cross(y, helper)
        xa /= np.linalg.norm(xa)
        za = np.cross(xa, y)
        poses[12] = _pose(np.column_stack([xa, y, za]), ee + y * (_ARROW_LENGTH / 2))
    else:
        poses[12] = _pose(np.eye(3), np.array([0.0, 0.0, _HIDDEN_Z]))
    return poses
