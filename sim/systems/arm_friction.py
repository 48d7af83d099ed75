"""Paper 000 closed loop: two-link arm with joint friction under PD or an NN controller.

Plant: sim/plants/two_link_arm.py (7.1)-(7.2) with friction (3.1)-(3.2) from
sim/friction.py; controllers: PD (2.10 with f_hat = 0), the standard NN and the
augmented NN (6.18), (6.25), (6.27)-(6.29) from sim/controllers/nn_friction.py.

One step of length dt at t_k (semi-implicit, Moreau-type; see sim/friction.py):
  1. e, r from the measured q, qdot and the reference at t_k;
  2. tau from the controller, and its weights advanced by forward Euler from their
     derivatives at t_k (one pass, in nn_control);
  3. v_free = qdot + dt M^-1 (tau - tau_d - Vm qdot - G); friction set-valued;
  4. q <- q + dt qdot_new.
Row k of the output holds the signals at t_k; tau and the friction torque are the ones
acting over [t_k, t_k + dt).

Assumptions [A] (docs/models/p000_two_link_arm.md (e)): q(0) = qdot(0) = 0 unless the
reference starts elsewhere (the sinusoid starts on its trajectory); tau_d = 0;
V1(0) ~ U(-1, 1) from the seed.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numba import njit

from adaptlab.sim.approximators.jump_basis import (
    BASIS_IDS,
    MAX_JUMP_NODES,
    jump_layer_size,
    jump_slot,
)
from adaptlab.sim.controllers.filtered_error import add_integral_action, filtered_error
from adaptlab.sim.controllers.nn_friction import nn_control, nn_input
from adaptlab.sim.friction import (
    MODEL_IDS,
    PARAMETER_NAMES,
    friction_magnitude,
    set_valued_velocity_update,
)
from adaptlab.sim.linalg import frobenius
from adaptlab.sim.parameters import Spec, Table, VectorLayout
from adaptlab.sim.plants.two_link_arm import (
    ArmView,
    TwoLinkArmParams,
    arm_bodies,
    coriolis_matrix,
    gravity,
    mass_matrix,
)
from adaptlab.sim.references import Disturbance, NoDisturbance, Reference, Step
from adaptlab.sim.simulate import (
    NONFINITE,
    OK,
    TOO_FAST,
    WEIGHTS,
    Explanation,
    ParameterError,
    Simulation,
    attribute_parameter,
    signal_columns,
)

# Paper 000 Sec. 7 [P]: (alpha0, alpha1, alpha2, beta1, beta2) per joint.
_PAPER_FRICTION = ((35.0, 1.1, 0.9, 50.0, 65.0), (38.0, 1.0, 0.95, 55.0, 60.0))
_FRICTION_UNITS = {"alpha0": "N m", "alpha1": "N m", "alpha2": "N m", "beta1": "s/rad",
                   "beta2": "s/rad"}  # fmt: skip
_NN = ("nn",)  # specs of the network only (PD and PID have Lambda and Kv)
KINDS = {"pd": 0, "nn": 1, "pid": 2}  # controller kinds, as the kernel's kind slot holds them


def _choices(ids: dict[str, int]) -> tuple[str, ...]:
    """Names of a kernel's id table in id order (the slot stores the index)."""
    names = tuple(sorted(ids, key=ids.__getitem__))
    assert [ids[n] for n in names] == list(range(len(names))), ids
    return names


#: Every parameter of paper 000's closed loop, declared once (sim/parameters.py).
TABLE = Table("two_link_arm", [
    Spec("plant.a1", 1.1, lo=0.01, hi=10.0, unit="m", doc="length of link 1 (7.1)", live=False),
    Spec("plant.a2", 1.0, lo=0.01, hi=10.0, unit="m", doc="length of link 2 (7.1)", live=False),
    Spec("plant.m1", 3.0, lo=0.01, hi=100.0, unit="kg",
         doc="point mass at the tip of link 1 (7.1); the controller never sees it"),
    Spec("plant.m2", 2.3, lo=0.01, hi=100.0, unit="kg",
         doc="point mass at the tip of link 2 (7.1); the controller never sees it"),
    Spec("plant.g", 9.8, lo=0.0, hi=30.0, unit="m/s^2", doc="gravity (9.8 as in the Lewis book)"),
    Spec("friction.model", "stribeck", kind="choice", choices=_choices(MODEL_IDS),
         doc="friction model (3.1) or one of Fig. 3.1"),
    *(Spec(f"friction.joint{j + 1}.{name}", _PAPER_FRICTION[j][c], lo=0.0, hi=1e3,
           unit=_FRICTION_UNITS[name], doc=f"{name} of joint {j + 1} (3.1), Sec. 7")
      for j in range(2) for c, name in enumerate(PARAMETER_NAMES)),
    Spec("controller.Lambda", 5.0, kind="vector", width=2, lo=0.0, hi=1e3, unit="1/s",
         doc="filtered-error gain Lambda (2.6)"),
    Spec("controller.Kv", 20.0, kind="vector", width=2, lo=0.0, hi=1e4, unit="N m s/rad",
         doc="PD gain Kv (2.10)"),
    Spec("controller.Ki", 50.0, kind="vector", width=2, lo=0.0, hi=1e5, unit="N m/(rad s)",
         controllers=("pid",), doc="integral gain Ki of PID [A: not in paper 000]"),
    Spec("controller.hidden", 10, kind="int", lo=1, hi=100, controllers=_NN,
         doc="sigmoid hidden units L (a change re-draws V1 and zeroes W1)"),
    Spec("controller.S", 10.0, lo=0.0, hi=1e6, controllers=_NN, doc="learning rate S of W1 (6.27)"),
    Spec("controller.T", 10.0, lo=0.0, hi=1e6, controllers=_NN, doc="learning rate T of V1 (6.28)"),
    Spec("controller.E", 35.0, lo=0.0, hi=1e6, controllers=_NN, doc="learning rate E of W2 (6.29)"),
    Spec("controller.k", 0.01, lo=0.0, hi=10.0, controllers=_NN, doc="e-modification gain k"),
    Spec("controller.jump_nodes", 3, kind="int", lo=0, hi=MAX_JUMP_NODES, controllers=_NN,
         doc="jump nodes per joint (k = 0 .. n-1) (6.12); 0 and no fast bias: the standard NN"),
    Spec("controller.fast_bias", True, kind="bool", controllers=_NN,
         doc="the bias row of the fast (jump) layer W2 (6.12), switchable apart from the nodes"),
    Spec("controller.two_sided", False, kind="bool", controllers=_NN,
         doc="jump nodes of qdot and of -qdot"),
    Spec("controller.jump_basis", "sigmoid_jump", kind="choice", choices=_choices(BASIS_IDS),
         controllers=_NN, doc="jump basis (4.8), (4.22), (4.46), (4.47)"),
    Spec("controller.left_continuous", False, kind="bool", controllers=_NN,
         doc="left-continuous jump basis (Corollary 2)"),
    Spec("controller.robust", False, kind="bool", controllers=_NN,
         doc="robustifying term (6.25)"),
    Spec("controller.Kz", 0.1, lo=0.0, hi=100.0, controllers=_NN, doc="robust gain Kz (6.25) [A]"),
    Spec("controller.Zb", 10.0, lo=0.0, hi=1e4, controllers=_NN, doc="weight bound Zb (6.25) [A]"),
])  # fmt: skip

# The kernel's parameter vector: these specs in this order (controller.hidden is a shape).
LAYOUT = VectorLayout(TABLE, [
    "controller.jump_nodes", "controller.two_sided", "controller.jump_basis",
    "controller.left_continuous", "controller.S", "controller.T", "controller.E",
    "controller.k", "controller.robust", "controller.Kz", "controller.Zb",
    "controller.Lambda", "controller.Kv", "friction.model", "controller.fast_bias",
    "controller.Ki",
])  # fmt: skip
_O = LAYOUT.offset
_P_NJUMP, _P_TWO, _P_BASIS = _O["controller.jump_nodes"], _O["controller.two_sided"], \
    _O["controller.jump_basis"]  # fmt: skip
_P_LEFT, _P_S, _P_T, _P_E = _O["controller.left_continuous"], _O["controller.S"], \
    _O["controller.T"], _O["controller.E"]  # fmt: skip
_P_K, _P_ROB, _P_KZ, _P_ZB = _O["controller.k"], _O["controller.robust"], _O["controller.Kz"], \
    _O["controller.Zb"]  # fmt: skip
_P_LAM, _P_KV, _P_FMODEL = _O["controller.Lambda"], _O["controller.Kv"], _O["friction.model"]
_P_BIAS, _P_KI = _O["controller.fast_bias"], _O["controller.Ki"]
_P_KIND = LAYOUT.size  # one more slot: the controller kind of KINDS (not a parameter)
_N_P = LAYOUT.size + 1
KIND_NN, KIND_PID = float(KINDS["nn"]), float(KINDS["pid"])

MAX_SPEED = 200.0  # [rad/s] far beyond any physical motion of this arm
MAX_WEIGHT_NORM = 1e5

SIGNALS = [
    ("q", 2, "rad", ("joint 1", "joint 2"), "joint angles"),
    ("qdot", 2, "rad/s", ("joint 1", "joint 2"), "joint velocities"),
    ("q_d", 2, "rad", ("joint 1", "joint 2"), "desired joint angles"),
    ("e", 2, "rad", ("joint 1", "joint 2"), "tracking error q_d - q (2.5)"),
    ("r", 2, "rad/s", ("joint 1", "joint 2"), "filtered error e_dot + Lambda e (2.6)"),
    ("tau", 2, "N m", ("joint 1", "joint 2"), "control torque"),
    ("f_friction", 2, "N m", ("joint 1", "joint 2"), "true friction torque F(qdot)"),
    ("f_hat", 2, "N m", ("joint 1", "joint 2"), "network output f_hat (6.12)"),
    ("f_hat_jump", 2, "N m", ("joint 1", "joint 2"), "jump-node part W2^T phi"),
    ("f_true", 2, "N m", ("joint 1", "joint 2"), "true robot function f(x) (2.8)"),
    ("norm_W1", 1, "", ("||W1||",), "Frobenius norm of W1"),
    ("norm_W2", 1, "", ("||W2||",), "Frobenius norm of W2"),
    ("norm_V1", 1, "", ("||V1||",), "Frobenius norm of V1"),
]
_C = signal_columns(SIGNALS)
C_Q, C_QDOT, C_QD, C_E, C_R, C_TAU = _C["q"], _C["qdot"], _C["q_d"], _C["e"], _C["r"], _C["tau"]
C_FRIC, C_FHAT, C_FJUMP, C_FTRUE = _C["f_friction"], _C["f_hat"], _C["f_hat_jump"], _C["f_true"]
C_NW1, C_NW2, C_NV1, N_COLUMNS = _C["norm_W1"], _C["norm_W2"], _C["norm_V1"], _C["_width"]

STOPS = {
    WEIGHTS: Explanation("The network weights grew without bound at t = {t} s.",
                         culprits="E S T k Lambda"),
    TOO_FAST: Explanation(
        f"A joint spun faster than {MAX_SPEED:g} rad/s at t = {{t}} s: the loop is unstable.",
        "Reset, then lower {lower} or Kv.", culprits="Kv Ki Lambda E S T Kz Zb",
    ),
    NONFINITE: Explanation("The simulation produced a non-finite number at t = {t} s.",
                           culprits="E S Kv T Ki Lambda k Kz"),
}  # fmt: skip


# nogil: the server steps sessions on worker threads, which then really run in parallel.
@njit(cache=True, error_model="numpy", nogil=True)
def _advance_kernel(n, k0, dt, plant, fric, p, qd_blk, qdd_blk, qddd_blk, taud_blk, q, v,
                    status, e_int, V1, W1, W2, out):  # fmt: skip
    """Advance the loop n steps from step index k0; returns (steps done, reason)."""
    nq = 2
    L = V1.shape[1]
    # Scratch, allocated once per call: the loop itself allocates nothing.
    M, Minv, Vm, wf = np.empty((2, 2)), np.empty((2, 2)), np.empty((2, 2)), np.empty((6, 2))
    G, e, edot, r, tau = np.empty(2), np.empty(2), np.empty(2), np.empty(2), np.empty(2)
    f_hat, f_jump, v_rob = np.zeros(2), np.zeros(2), np.zeros(2)
    v_free, v_new, bound, impulse = np.empty(2), np.empty(2), np.empty(2), np.empty(2)
    wi = np.empty((2, 2), dtype=np.int64)
    x_bar, phi_bar = np.empty(V1.shape[0]), np.zeros(W2.shape[0])
    z, s, g, s_bar = np.empty(L), np.empty(L), np.empty(L), np.empty(L + 1)
    norms = np.empty(3)
    norms[0], norms[1], norms[2] = frobenius(W1), frobenius(W2), frobenius(V1)
    lam = p[_P_LAM : _P_LAM + 2]
    kv = p[_P_KV : _P_KV + 2]
    ki = p[_P_KI : _P_KI + 2]
    use_nn = p[_P_KIND] == KIND_NN
    use_pid = p[_P_KIND] == KIND_PID
    n_jump = int(p[_P_NJUMP])
    fmodel = int(p[_P_FMODEL])
    for i in range(n):
        qd = qd_blk[i]
        qdd = qdd_blk[i]
        filtered_error(q, v, qd, qdd, lam, e, edot, r)
        if use_nn:
            nn_input(q, v, qd, qdd, qddd_blk[i], x_bar)
            nn_control(x_bar, v, r, V1, W1, W2, n_jump, p[_P_BIAS] > 0.5, p[_P_TWO] > 0.5,
                       int(p[_P_BASIS]), p[_P_LEFT] > 0.5, p[_P_S], p[_P_T], p[_P_E], p[_P_K],
                       p[_P_ROB] > 0.5, p[_P_KZ], p[_P_ZB], dt, f_hat, f_jump, v_rob, norms,
                       z, s, s_bar, g, phi_bar)  # fmt: skip
        for j in range(nq):
            tau[j] = f_hat[j] + kv[j] * r[j] - v_rob[j]
        if use_pid:
            add_integral_action(ki, e, dt, e_int, tau)
        # Plant: free velocity, then the exact set-valued friction update.
        mass_matrix(plant, q, M)
        coriolis_matrix(plant, q, v, Vm)
        gravity(plant, q, G)
        det = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
        Minv[0, 0] = M[1, 1] / det
        Minv[1, 1] = M[0, 0] / det
        Minv[0, 1] = -M[0, 1] / det
        Minv[1, 0] = -M[1, 0] / det
        for j in range(nq):
            acc = tau[j] - taud_blk[i, j] - G[j] - Vm[j, 0] * v[0] - Vm[j, 1] * v[1]
            v_free[j] = acc  # generalised force for now
            bound[j] = dt * friction_magnitude(fmodel, fric[j], abs(v[j]))
        f0 = Minv[0, 0] * v_free[0] + Minv[0, 1] * v_free[1]
        f1 = Minv[1, 0] * v_free[0] + Minv[1, 1] * v_free[1]
        v_free[0] = v[0] + dt * f0
        v_free[1] = v[1] + dt * f1
        set_valued_velocity_update(M, v_free, bound, status, v_new, impulse, wf, wi)

        # Row i: the state at t_k and what acts over the step.
        row = out[i]
        row[0] = (k0 + i) * dt
        for j in range(nq):
            row[C_Q + j] = q[j]
            row[C_QDOT + j] = v[j]
            row[C_QD + j] = qd[j]
            row[C_E + j] = e[j]
            row[C_R + j] = r[j]
            row[C_TAU + j] = tau[j]
            row[C_FRIC + j] = impulse[j] / dt
            row[C_FHAT + j] = f_hat[j]
            row[C_FJUMP + j] = f_jump[j]
        # f(x) of (2.8): M (qdd_d + Lambda e_dot) + Vm (qd_dot + Lambda e) + G + F.
        for j in range(nq):
            a_j = 0.0
            b_j = 0.0
            for m in range(nq):
                a_j += M[j, m] * (qddd_blk[i, m] + lam[m] * edot[m])
                b_j += Vm[j, m] * (qdd[m] + lam[m] * e[m])
            row[C_FTRUE + j] = a_j + b_j + G[j] + impulse[j] / dt
        # Norms of the weights that acted at t_k (nn_control has already stepped them).
        nw1, nw2, nv1 = norms[0], norms[1], norms[2]
        row[C_NW1] = nw1
        row[C_NW2] = nw2
        row[C_NV1] = nv1

        finite = True
        for c in range(N_COLUMNS):
            if not np.isfinite(row[c]):
                finite = False
        if not finite or not (np.isfinite(v_new[0]) and np.isfinite(v_new[1])):
            return i, NONFINITE
        if nw1 > MAX_WEIGHT_NORM or nw2 > MAX_WEIGHT_NORM or nv1 > MAX_WEIGHT_NORM:
            return i, WEIGHTS
        if abs(v_new[0]) > MAX_SPEED or abs(v_new[1]) > MAX_SPEED:
            return i, TOO_FAST

        for j in range(nq):
            v[j] = v_new[j]
            q[j] += dt * v[j]
    return n, OK


class ArmFrictionSimulation(Simulation):
    """Live/batch simulation of paper 000's two-link arm with friction.

    ``controller``: "pd" (2.10 with f_hat = 0) or "nn" (the standard or augmented NN);
    ``values``: parameter path -> value for any path of ``TABLE`` that applies to that
    controller (the rest keep the paper's defaults). The live parameters are those paths
    plus the reference's fields (``reference.amplitude``, ...).
    """

    TABLE = TABLE
    STOPS = STOPS

    def __init__(
        self,
        name: str = "augmented_nn",
        controller: str = "nn",
        values: Mapping[str, Any] | None = None,
        reference: Reference | None = None,
        disturbance: Disturbance | None = None,
        dt: float = 1e-3,
        seed: int = 0,
        q0: np.ndarray | None = None,
        qdot0: np.ndarray | None = None,
    ) -> None:
        super().__init__(name, dt, seed)
        if controller not in KINDS:
            raise ParameterError(f"controller.kind: expected one of {', '.join(KINDS)}, "
                                 f"got {controller!r}")  # fmt: skip
        self.kind = controller
        self.values = TABLE.resolve(dict(values or {}))
        v = self.values
        self.plant = TwoLinkArmParams(v["plant.a1"], v["plant.a2"], v["plant.m1"], v["plant.m2"],
                                      v["plant.g"])  # fmt: skip
        self.reference = reference or Step()
        self.disturbance = disturbance or NoDisturbance()
        self._q0, self._qdot0 = q0, qdot0
        self._plant_arr = self.plant.as_array()
        self._fric = np.array([[v[f"friction.joint{j + 1}.{n}"] for n in PARAMETER_NAMES]
                               for j in range(2)])  # fmt: skip
        if controller != "nn":  # PD, PID: the network is off and has no nodes
            v = {**v, "controller.jump_nodes": 0, "controller.fast_bias": False}
        self._p = np.zeros(_N_P)
        self._p[: LAYOUT.size] = LAYOUT.pack(v)
        self._p[_P_KIND] = KINDS[controller]
        self._hidden = int(v["controller.hidden"])
        self._define_signals(SIGNALS)
        self._register_parameters()
        self._view: ArmView | None = None
        self.bodies = arm_bodies(self.plant)
        self._restart()

    # -- state ----------------------------------------------------------------------
    def _restart(self) -> None:
        q_d, qd_dot, _ = self.reference.evaluate(np.zeros(1))
        on_trajectory = not isinstance(self.reference, Step)
        q0 = q_d[0] if (self._q0 is None and on_trajectory) else self._q0
        qdot0 = qd_dot[0] if (self._qdot0 is None and on_trajectory) else self._qdot0
        self.q = np.zeros(2) if q0 is None else np.array(q0, dtype=np.float64)
        self.qdot = np.zeros(2) if qdot0 is None else np.array(qdot0, dtype=np.float64)
        self._status = np.zeros(2, dtype=np.int64)
        self._e_int = np.zeros(2)  # PID's integral of e [rad s]
        self._init_weights()

    def _init_weights(self) -> None:
        rng = np.random.default_rng(self.seed)
        n_in = 10
        self.V1 = rng.uniform(-1.0, 1.0, size=(n_in + 1, self._hidden))
        self.W1 = np.zeros((self._hidden + 1, 2))
        self.W2 = np.zeros((jump_layer_size(2), 2))

    def _advance(self, n: int, out: np.ndarray) -> tuple[int, int]:
        t = self._times(n)
        q_d, qd_dot, qd_ddot = self.reference.evaluate(t)
        tau_d = self.disturbance.evaluate(t)
        q_d, qd_dot, qd_ddot, tau_d = (np.ascontiguousarray(a, dtype=np.float64)
                                       for a in (q_d, qd_dot, qd_ddot, tau_d))  # fmt: skip
        k, reason = _advance_kernel(n, self.steps_done, self.dt, self._plant_arr, self._fric,
                                    self._p, q_d, qd_dot, qd_ddot, tau_d, self.q, self.qdot,
                                    self._status, self._e_int, self.V1, self.W1, self.W2,
                                    out)  # fmt: skip
        return int(k), int(reason)

    def to_lower(self) -> str:
        return {"nn": "the learning rates S, T and E", "pd": "the gain Kv",
                "pid": "the gains Kv and Ki"}[self.kind]  # fmt: skip

    # -- parameters -----------------------------------------------------------------
    def _register_parameters(self) -> None:
        kernel = [p for p in LAYOUT.offset if TABLE[p].applies_to(self.kind)]
        self.bind_slots(LAYOUT, self._p, kernel,
                        setters={"controller.jump_nodes": self._set_jump_nodes,
                                 "controller.fast_bias": self._set_fast_bias})  # fmt: skip
        if self.kind == "nn":
            self.bind("controller.hidden", lambda: self._hidden, self._set_hidden)
        flat = self._fric.reshape(-1)  # a view: writes reach the kernel's array
        for j in range(2):
            for c, name in enumerate(PARAMETER_NAMES):
                self.bind_slot(f"friction.joint{j + 1}.{name}", flat, j * len(PARAMETER_NAMES) + c)
        for name, idx in (("m1", 2), ("m2", 3), ("g", 4)):
            self.bind_slot(f"plant.{name}", self._plant_arr, idx)
        for fname in ("amplitude", "omega", "phase", "offset", "initial"):
            if hasattr(self.reference, fname):
                self._add_parameter(attribute_parameter(
                    self.reference, fname, f"reference.{fname}", "vector", -100.0, 100.0, "",
                    f"reference {fname}", 2))  # fmt: skip

    def _set_jump_nodes(self, n: int) -> None:
        old = int(self._p[_P_NJUMP])
        self._p[_P_NJUMP] = n
        if n < old:  # drop the weights of removed nodes so they restart from 0 (W2(0) = 0)
            for j in range(2):
                for side in range(2):
                    for k in range(n, old):
                        self.W2[jump_slot(j, side, k), :] = 0.0

    def _set_fast_bias(self, on: bool) -> None:
        self._p[_P_BIAS] = float(on)
        if not on:  # the bias weight restarts from 0 when switched back on
            self.W2[0, :] = 0.0

    def _set_hidden(self, n: int) -> None:
        self._hidden = n
        w2 = self.W2.copy()
        self._init_weights()
        self.W2 = w2

    # -- 3D -------------------------------------------------------------------------
    def body_poses(self) -> np.ndarray:
        if self._view is None:  # pinocchio model, built on first use
            self._view = ArmView(self.plant)
        return self._view.poses(self.q)
