"""Paper 004 closed loop: the redundant nonholonomic mobile modular manipulator under the
task-space ANNC (Li, Liu & Yan 2005; model: docs/models/p004_mobile_manipulator.md).

Plant: sim/plants/mobile_manipulator.py, reduced dynamics (3) with the projection
S_bar of (1) and an external force F_ext on the end effector; controller: (7), (9)-(12),
(15) from sim/controllers/annc.py; the helix and the push: sim/references/mobile_manipulator.py.
Every parameter, with the paper's value or the assumption [A], is in ``TABLE`` below.

Time: rows every ``dt`` (1 ms), each integrated in ``substeps`` steps of h = dt / substeps
(2: h = 0.5 ms); the reference and the force are sampled at every step, on the grid m h.
An explicit step needs h < 2 lambda_min / (K_P + K/phi_b) ~ 8e-5 s here: the helix drives
the arm close to its stretched pose (q3 ~ 0), where the smallest task-space inertia (the
roll of the stretched arm about itself) falls to 0.012 from 0.072 at t = 0, and an
explicit step of h = 2e-4 s chatters at the Nyquist rate. So the step is *linearly
implicit in the velocity feedback* of (12) (``add_velocity_feedback`` in
sim/controllers/annc.py): a numerical method, not a change of the law, switched by
``implicit_feedback``. At h = 0.5 ms the end-effector error stays within 0.1 mm of the
explicit h = 50 us run over the 10 s helix (tests/sim/test_paper004.py); explicit, the
scheme needs substeps = 20. The plant, the PID and the robust terms run at h; the network
(9)-(10) and its adaptation (15) at the row rate with a held output [A]
(``controller.sampled_network``). Row k holds the signals at t_k = k dt; tau is the
torque applied over [t_k, t_k + h).

One step of length h (semi-implicit Euler, docs/models/p004_mobile_manipulator.md (a)):
  1. kinematics at zeta: x, J = (dx/dzeta) S_bar (3, 5); the null-space basis J_aleph
     (5, 2) aligned with the previous one (sim/controllers/annc.py,
     docs/models/p004_mobile_manipulator.md (b));
  2. x_E = [x; x_aleph], xdot_E = [J qdot; J_aleph^T qdot], e, r (7); network (9)-(10);
     tau (12);
  3. qddot from (S_bar^T H S_bar + h J_E^T K_eff J_E) qddot = tau + J^T F_ext
     - S_bar^T (H S_bar_dot qdot + V zeta_dot + G)  (the h term: see above);
  4. weights and int r by forward Euler; qdot <- qdot + h qddot; zeta <- zeta + h S_bar
     qdot; x_aleph <- x_aleph + h J_aleph^T qdot (x_aleph integrated as a state).

Assumptions [A]: the robot of docs/models/p004_mobile_manipulator.md (a); zeta(0) = ZETA0 =
[0, 0, 0, 0, 0, 0, -0.6, 1.2], qdot(0) = 0; x_aleph(0) = 0 and x_aleph_d = 0 (min
qdot^T qdot, docs/models/p004_mobile_manipulator.md (b)); the helix, the push and the
controller's additions: ``TABLE`` and docs/models/p004_mobile_manipulator.md (e).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numba import njit

from adaptlab.sim.controllers import annc
from adaptlab.sim.controllers.annc import N_INPUTS, N_TASK
from adaptlab.sim.linalg import frobenius
from adaptlab.sim.parameters import Spec, Table, VectorLayout
from adaptlab.sim.plants.mobile_manipulator import (
    N_JOINTS,
    ZETA0,
    MobileManipulatorParams,
    accelerations,
    dynamics_terms,
    integrate,
    manipulator_bodies,
    manipulator_poses,
    manipulator_visibility,
    reduced_dynamics,
    s_bar,
    spatial_inertias,
    task_jacobian,
)
from adaptlab.sim.references.mobile_manipulator import EndEffectorForce, HelixReference
from adaptlab.sim.simulate import (
    LOST,
    NONFINITE,
    OK,
    SINGULAR,
    TOO_FAST,
    WEIGHTS,
    Explanation,
    ParameterError,
    Simulation,
    signal_columns,
)

_FORCE = "component of the external force on the end effector, world frame"

#: Every parameter of paper 004's closed loop, declared once (sim/parameters.py).
TABLE = Table("mobile_manipulator", [
    Spec("plant.g", 9.81, lo=0.0, hi=20.0, unit="m/s^2",
         doc="gravity along -z [A] (docs/models/p004_mobile_manipulator.md (a)); the "
             "controller is never told"),
    Spec("reference.radius", 0.2, lo=0.0, hi=0.4, unit="m",
         doc="helix radius a [A] (docs/models/p004_mobile_manipulator.md (c))"),
    Spec("reference.omega", 0.2 * math.pi, lo=0.0, hi=3.0, unit="rad/s",
         doc="helix rate w, one loop in 10 s [A] (docs/models/p004_mobile_manipulator.md (c))"),
    Spec("reference.rise", 0.02, lo=-0.1, hi=0.1, unit="m/s",
         doc="helix rise c [A] (docs/models/p004_mobile_manipulator.md (c))"),
    Spec("reference.initial_error", 0.0, kind="vector", width=3, lo=-0.2, hi=0.2, unit="m",
         doc="initial end-effector error e_0, shifts the helix; 0 by default [A] "
             "(docs/models/p004_mobile_manipulator.md (c))"),
    Spec("force.enabled", True, kind="bool",
         doc="the external force on the end effector acts (Fig. 3c-d) [P]"),
    Spec("force.fx", 0.0, lo=-50.0, hi=50.0, unit="N", doc=f"x {_FORCE}"),
    Spec("force.fy", 0.0, lo=-50.0, hi=50.0, unit="N", doc=f"y {_FORCE}"),
    Spec("force.fz", 1.0, lo=-50.0, hi=50.0, unit="N",
         doc=f"z (up) {_FORCE}: 1 N along Z_m (Sec. 4) [P]"),
    Spec("force.t_on", 2.0, lo=0.0, hi=1e4, unit="s", doc="the force starts (Sec. 4: 2 s) [P]"),
    Spec("force.t_off", 1e4, lo=0.0, hi=1e4, unit="s",
         doc="the force ends; 1e4 s, after any run: a persistent step [A]"),
    Spec("controller.hidden", 200, kind="int", lo=1, hi=400,
         doc="hidden tanh units per network N_h (9) [P]; a change re-draws the weights"),
    Spec("controller.KP", 50.0, lo=0.0, hi=1e4, unit="N s/m",
         doc="proportional gain K_P on r (12), times I_5 (Sec. 4) [P]"),
    Spec("controller.KI", 10.0, lo=0.0, hi=1e4, unit="N/m",
         doc="integral gain K_I on int r (12) (Sec. 4) [P]"),
    Spec("controller.K", 50.0, lo=0.0, hi=1e3, unit="N",
         doc="robust gain K of K sat(r / phi_b) (12) (Sec. 4) [P]"),
    Spec("controller.Lambda", 2.0, lo=0.0, hi=100.0, unit="1/s",
         doc="Lambda of r = e_dot + Lambda e (7) (Sec. 4) [P]"),
    Spec("controller.Gamma", 0.01, lo=0.0, hi=1e3, doc="learning rate Gamma of (15) (Sec. 4) [P]"),
    Spec("controller.phi_b", 0.2, lo=0.0, hi=10.0, unit="m/s",
         doc="boundary layer sat(r / phi_b) in place of the paper's sgn(r) in (12) [A] "
             "(sgn chatters at any practical step: docs/models/p004_mobile_manipulator.md (b)); 0: "
             "the paper's sgn"),
    Spec("controller.inputs", "raw", kind="choice", choices=("raw", "normalised"),
         doc="network inputs (9): raw, the paper's 28 [P]; normalised [A] "
             "(docs/models/p004_mobile_manipulator.md (b))"),
    Spec("controller.nn", True, kind="bool",
         doc="the networks (9)-(10) and (15) on [P]; off: the PID + robust terms alone"),
    Spec("controller.knows_force", False, kind="bool",
         doc="the -J^T F_ext term of (12) [P] (a force sensor); off: the force is unknown "
             "to the controller [A] (docs/models/p004_mobile_manipulator.md (e))"),
    Spec("controller.self_motion_control", True, kind="bool",
         doc="control the self-motion x_aleph [P]; off: its rows of (12) are dropped, "
             "u[3:] = 0, and its networks do not learn (a what-if)"),
    Spec("controller.sampled_network", True, kind="bool",
         doc="the networks (9)-(10) and their adaptation (15) run once per row dt with the "
             "output held over the substeps [A]; off: at every step h, as the paper's "
             "continuous law"),
    Spec("controller.w_ih_range", 0.2, lo=0.0, hi=10.0, live=False,
         doc="initial input weights W_ih(0) ~ U(-a, a) [A] "
             "(docs/models/p004_mobile_manipulator.md (b))"),
    Spec("controller.th_h_range", 1.0, lo=0.0, hi=10.0, live=False,
         doc="initial hidden thresholds th_h(0) ~ U(-a, a) [A] "
             "(docs/models/p004_mobile_manipulator.md (b))"),
])  # fmt: skip

# The kernel's parameter vector: these specs in this order.
LAYOUT = VectorLayout(TABLE, [
    "controller.KP", "controller.KI", "controller.K", "controller.Lambda", "controller.Gamma",
    "controller.phi_b", "controller.nn", "controller.inputs", "controller.knows_force",
    "controller.self_motion_control", "controller.sampled_network",
])  # fmt: skip
_O = LAYOUT.offset
_P_KP, _P_KI, _P_K = _O["controller.KP"], _O["controller.KI"], _O["controller.K"]
_P_LAM, _P_GAMMA, _P_PHI = _O["controller.Lambda"], _O["controller.Gamma"], _O["controller.phi_b"]
_P_NN, _P_NORM, _P_KNOWS = _O["controller.nn"], _O["controller.inputs"], \
    _O["controller.knows_force"]  # fmt: skip
_P_NULL, _P_SAMPLED = _O["controller.self_motion_control"], _O["controller.sampled_network"]
_P_IMPL = LAYOUT.size  # one more slot: 1.0 for the implicit feedback step (not a parameter)
_N_P = LAYOUT.size + 1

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
    ("zeta", 8, "m, rad", ("x_m", "y_m", "phi_m", "phi_L", "phi_R", "q1", "q2", "q3"),
     "generalised coordinates"),
    ("qdot", 5, "rad/s", ("wheel L", "wheel R", "q1", "q2", "q3"), "independent velocities"),
]  # fmt: skip
_C = signal_columns(SIGNALS)
C_E, C_ENORM, C_X, C_XD, C_XAL = _C["e"], _C["e_norm"], _C["x"], _C["x_d"], _C["x_aleph"]
C_XALD, C_R, C_TAU, C_HHAT = _C["x_aleph_dot"], _C["r"], _C["tau"], _C["h_hat"]
C_NHHAT, C_NWHO, C_F, C_ZETA = _C["norm_h_hat"], _C["norm_w_ho"], _C["f_ext"], _C["zeta"]
C_QDOT = _C["qdot"]

STOPS = {
    WEIGHTS: Explanation("The network weights grew without bound at t = {t} s.",
                         "Reset, then lower the learning rate Gamma (or use normalised inputs).",
                         culprits="Gamma inputs Lambda hidden sampled_network"),
    TOO_FAST: Explanation(
        f"A wheel or joint spun faster than {MAX_SPEED:g} rad/s at t = {{t}} s: the loop is "
        "unstable, or it met a large error at once (the self-motion control switched on in "
        "mid-run, after the self-motion coordinates x_aleph had wandered far from 0).",
        "Reset (after switching the self-motion control on, that is all it takes); if it "
        "stops again, lower K_P or K, widen the boundary layer phi_b, or raise substeps; "
        "with the network on, also lower Gamma.",
        culprits="K phi_b Gamma Lambda KI KP force.fz force.fx force.fy"),
    LOST: Explanation(
        f"The end effector is more than {MAX_ERROR:g} m off the path at t = {{t}} s.",
        culprits="reference.omega reference.radius reference.rise force.fz force.fx KP K KI"),
    SINGULAR: Explanation(
        "The arm reached a singular pose at t = {t} s (J J^T is not invertible): stretched "
        "straight, it cannot move its hand along its own length. The helix keeps climbing, "
        "and the hand reaches at most 0.6 m from the shoulder (1.15 m up): at the lessons' "
        "rise of 2 cm/s the helix leaves that reach after about 30 s, whatever the gains.",
        "Reset. To run longer, lower the rise of the helix (0 keeps it in reach) or its "
        "initial offset.",
        culprits="reference.rise reference.initial_error reference.radius reference.omega"),
    NONFINITE: Explanation("The simulation produced a non-finite number at t = {t} s.",
                           culprits="K phi_b Gamma Lambda KI KP"),
}  # fmt: skip
_NETWORK = {f"controller.{k}" for k in ("Gamma", "inputs", "hidden", "sampled_network")}


# nogil: the server steps sessions on worker threads, which then really run in parallel.
@njit(cache=True, error_model="numpy", nogil=True)
def _advance_kernel(n, m0, sub, h, model, p, p0, xd, xd_dot, xd_ddot, fext, zeta, qdot, x_al,
                    N, int_r, W_ih, th_h, w_ho, th_o, out):  # fmt: skip
    """Advance n rows of ``sub`` steps h from global step m0; returns (rows, reason)."""
    nh, nj = W_ih.shape[2], N_JOINTS
    Rl, oR = np.empty((nj, 3, 3)), np.empty((nj, 3, 3))  # joint poses: local, world
    pl, op, x, F = np.empty((nj, 3)), np.empty((nj, 3)), np.empty(3), np.empty(3)
    Jz, S, J = np.empty((3, nj)), np.empty((nj, 5)), np.empty((3, 5))
    JE, Mr, I6 = np.empty((N_TASK, 5)), np.empty((5, 5)), np.empty((nj, 6, 6))
    xE, xE_dot, e, r, u = np.empty(5), np.empty(5), np.empty(5), np.empty(5), np.empty(5)
    tau, rhs, qdd, b = np.empty(5), np.empty(5), np.empty(5), np.empty(5)
    xEd, xEd_dot, xEd_ddot, h_hat = np.zeros(5), np.zeros(5), np.zeros(5), np.zeros(5)
    x_in, s_hid, delta = np.zeros(N_INPUTS), np.zeros((N_TASK, nh)), np.empty(nh)
    spatial_inertias(model[1], model[2], model[3], I6)
    kp, ki, k_rob, lam = p[_P_KP], p[_P_KI], p[_P_K], p[_P_LAM]
    gamma, phi_b = p[_P_GAMMA], p[_P_PHI]
    use_nn, normalised, knows_force = p[_P_NN] > 0.5, p[_P_NORM] > 0.5, p[_P_KNOWS] > 0.5
    control_null, sampled, implicit = p[_P_NULL] > 0.5, p[_P_SAMPLED] > 0.5, p[_P_IMPL] > 0.5
    dt_nn = h * sub if sampled else h  # the network's step
    for i in range(n):
        for s in range(sub):
            m = i * sub + s
            for a in range(5):
                if not np.isfinite(qdot[a]):
                    return i, NONFINITE
                if abs(qdot[a]) > MAX_SPEED:
                    return i, TOO_FAST
            task_jacobian(model, zeta, Rl, pl, oR, op, Jz, S, x, J)
            det = annc.null_basis_update(J, N)
            if not det > 1e-10:
                return i, SINGULAR
            for a in range(3):
                F[a], xEd[a] = fext[m, a], xd[m, a]
                xEd_dot[a], xEd_ddot[a] = xd_dot[m, a], xd_ddot[m, a]
            annc.task_errors(x, x_al, J, N, qdot, xEd, xEd_dot, lam, xE, xE_dot, e, r)
            err = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
            if not np.isfinite(err):
                return i, NONFINITE
            if err > MAX_ERROR:
                return i, LOST
            learn = use_nn and (s == 0 or not sampled)
            if not use_nn:
                h_hat[:] = 0.0
            elif learn:  # sampled: the network runs at the row rate, its output held [A]
                annc.annc_inputs(normalised, zeta, qdot, xEd, xEd_dot, xEd_ddot, p0, x_in)
                annc.nn_forward(x_in, W_ih, th_h, w_ho, th_o, s_hid, h_hat)
            annc.annc_control(h_hat, r, int_r, kp, ki, k_rob, phi_b, control_null, knows_force,
                              J, N, F, u, tau)  # fmt: skip
            reduced_dynamics(model, I6, zeta, qdot, S, Mr, b, Rl, pl)
            if implicit:
                annc.add_velocity_feedback(Mr, h, J, N, r, kp, k_rob, phi_b, control_null, JE)
            accelerations(Mr, b, tau, J, F, rhs, qdd)
            if s == 0:
                row = out[i]
                row[0] = (m0 + m) * h
                row[C_E : C_E + N_TASK] = e
                row[C_ENORM] = err
                row[C_X : C_X + 3] = x
                row[C_XD : C_XD + 3] = xEd[:3]
                row[C_XAL : C_XAL + 2] = x_al
                row[C_XALD : C_XALD + 2] = xE_dot[3:]
                row[C_R : C_R + N_TASK] = r
                row[C_TAU : C_TAU + 5] = tau
                row[C_HHAT : C_HHAT + N_TASK] = h_hat
                row[C_NHHAT] = frobenius(h_hat.reshape((1, N_TASK)))
                row[C_NWHO] = frobenius(w_ho)
                row[C_F : C_F + 3] = F
                row[C_ZETA : C_ZETA + N_JOINTS] = zeta
                row[C_QDOT : C_QDOT + 5] = qdot
            for k in range(N_TASK):
                int_r[k] += h * r[k]
            if learn and gamma > 0.0:
                if not control_null:  # the unused self-motion networks do not learn
                    r[3] = r[4] = 0.0
                annc.nn_adapt(x_in, r, gamma, dt_nn, W_ih, th_h, w_ho, th_o, s_hid, delta)
                if not abs(th_o[0]) + abs(w_ho[0, 0]) < MAX_WEIGHT:
                    return i, WEIGHTS
            integrate(h, S, qdd, qdot, zeta)
            annc.integrate_self_motion(h, N, qdot, x_al)
    return n, OK


class MobileManipulatorSimulation(Simulation):
    """Live/batch simulation of paper 004: mobile manipulator + ANNC.

    ``controller``: "annc" (the one kind; the network switches off with
    ``controller.nn``); ``values``: parameter path -> value for any path of ``TABLE`` (the
    rest keep the paper's values). Numerical method, not parameters: ``dt`` (row step),
    ``substeps`` (steps h = dt / substeps per row), ``implicit_feedback`` (the linearly
    implicit step, module docstring), ``zeta0`` (initial state, default ZETA0 [A]).
    """

    TABLE = TABLE
    STOPS = STOPS

    def __init__(self, name: str = "annc", controller: str = "annc",
                 values: Mapping[str, Any] | None = None, dt: float = 1e-3, substeps: int = 2,
                 seed: int = 0, zeta0: np.ndarray | None = None,
                 implicit_feedback: bool = True) -> None:  # fmt: skip
        super().__init__(name, dt, seed)
        if controller != "annc":
            raise ParameterError(f"controller.kind: expected annc, got {controller!r}")
        if int(substeps) < 1:
            raise ParameterError(f"substeps must be >= 1, got {substeps!r}")
        self.kind = controller
        self.values = v = TABLE.resolve(dict(values or {}))
        self.substeps = int(substeps)
        self.h = self.dt / self.substeps
        self.plant = MobileManipulatorParams(g=v["plant.g"])
        self._model = tuple(np.ascontiguousarray(a, dtype=float) for a in self.plant.as_arrays())
        self._zeta0 = np.array(ZETA0 if zeta0 is None else zeta0, dtype=np.float64)
        _, _, self.p0, _ = dynamics_terms(self.plant, self._zeta0, np.zeros(8), np.zeros(8))
        self.reference = HelixReference(
            self.p0.copy(), v["reference.radius"], v["reference.omega"], v["reference.rise"],
            np.array(v["reference.initial_error"], dtype=float))  # fmt: skip
        self.force = EndEffectorForce(v["force.fx"], v["force.fy"], v["force.fz"],
                                      v["force.t_on"], v["force.t_off"], v["force.enabled"])
        self._p = np.zeros(_N_P)
        self._p[: LAYOUT.size] = LAYOUT.pack(v)
        self._p[_P_IMPL] = float(implicit_feedback)
        self._hidden = int(v["controller.hidden"])
        self._define_signals(SIGNALS)
        self._register_parameters()
        self._line_error = np.asarray(self.reference.initial_error, dtype=float).copy()
        path = self.reference.evaluate(np.linspace(0.0, 10.0, 201))[0]
        self.bodies = manipulator_bodies(self.plant, path)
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
        self.N = annc.initial_null_basis(Jz @ S)
        self._init_weights()

    def _init_weights(self) -> None:
        rng = np.random.default_rng(self.seed)
        self.W_ih, self.th_h, self.w_ho, self.th_o = annc.init_weights(
            rng, self._hidden, self.values["controller.w_ih_range"],
            self.values["controller.th_h_range"])  # fmt: skip

    def _advance(self, n: int, out: np.ndarray) -> tuple[int, int]:
        done = 0
        while done < n:
            k = min(_BLOCK, n - done)
            m0 = (self.steps_done + done) * self.substeps
            t = (m0 + np.arange(k * self.substeps)) * self.h  # every step h, not every row
            xd, xd_dot, xd_ddot = self.reference.evaluate(t)
            rows, reason = _advance_kernel(
                k, m0, self.substeps, self.h, self._model, self._p, self.p0, xd, xd_dot,
                xd_ddot, self.force.evaluate(t), self.zeta, self.qdot, self.x_aleph, self.N,
                self.int_r, self.W_ih, self.th_h, self.w_ho, self.th_o, out[done : done + k],
            )  # fmt: skip
            done += int(rows)
            if reason != OK:
                return done, int(reason)
        return n, OK

    def to_lower(self) -> str:
        return "the gains K_P and K" + (" or Gamma" if self._p[_P_NN] > 0.5 else "")

    def _culprits(self, reason: int) -> list[str]:  # network settings: only while it is on
        return [p for p in super()._culprits(reason) if self._p[_P_NN] > 0.5 or p not in _NETWORK]

    # -- parameters -----------------------------------------------------------------
    def _register_parameters(self) -> None:
        self.bind_slots(LAYOUT, self._p)
        self.bind("controller.hidden", lambda: self._hidden, self._set_hidden)
        self.bind_slot("plant.g", self._model[5], 2)
        for name in ("radius", "omega", "rise", "initial_error"):
            self.bind_attribute(f"reference.{name}", self.reference, name)
        self.bind_attribute("force.enabled", self.force, "on")
        for name in ("fx", "fy", "fz", "t_on", "t_off"):
            self.bind_attribute(f"force.{name}", self.force, name)

    def _set_hidden(self, n: int) -> None:
        self._hidden = int(n)
        self._init_weights()

    # -- 3D -------------------------------------------------------------------------
    def body_poses(self) -> np.ndarray:
        x_d = self.reference.evaluate(np.array([self.t]))[0][0]
        F = self.force.evaluate(np.array([self.t]))[0]
        shift = self._line_error - np.asarray(self.reference.initial_error, dtype=float)
        return manipulator_poses(self.plant, self._model[0], self.zeta, x_d, F, shift)

    def body_visibility(self) -> np.ndarray:
        return manipulator_visibility(self.force.evaluate(np.array([self.t]))[0])
