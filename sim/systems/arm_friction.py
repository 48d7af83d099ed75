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

Assumptions [A] (SPEC 1): q(0) = qdot(0) = 0 unless the reference starts elsewhere
(the sinusoid starts on its trajectory); tau_d = 0; V1(0) ~ U(-1, 1) from the seed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

from sim.approximators.jump_basis import BASIS_IDS, MAX_JUMP_NODES, jump_layer_size
from sim.controllers.filtered_error import filtered_error
from sim.controllers.nn_friction import nn_control, nn_input
from sim.friction import MODEL_IDS, PARAMETER_NAMES, friction_magnitude, set_valued_velocity_update
from sim.plants.two_link_arm import TwoLinkArmParams, coriolis_matrix, gravity, mass_matrix
from sim.references import Disturbance, NoDisturbance, Reference, Step
from sim.simulate import (
    Body,
    Divergence,
    Parameter,
    ParameterError,
    Simulation,
    array_flag,
    array_float,
    array_vector,
    attribute_parameter,
)

PAPER_FRICTION = np.array(
    [[35.0, 1.1, 0.9, 50.0, 65.0], [38.0, 1.0, 0.95, 55.0, 60.0]]
)  # (alpha0, alpha1, alpha2, beta1, beta2) per joint, paper 000 Sec. 7 [P]


@dataclass
class FrictionConfig:
    """Per-joint friction: model name (sim.friction.MODEL_IDS) and (2, 5) parameters."""

    model: str = "stribeck"
    params: np.ndarray = field(default_factory=lambda: PAPER_FRICTION.copy())


@dataclass
class ControllerConfig:
    """PD ("pd") or NN ("nn") controller of paper 000 with the paper's defaults [P].

    lam : (2,) [1/s], kv : (2,) [N m s/rad]; S, T, E, k scalars (times identity);
    hidden : L sigmoid units; jump_nodes : nodes k = 0..jump_nodes-1 per joint
    (0 = the standard NN); robust : the term (6.25) with Kz, Zb [A: 0.1, 10].
    """

    kind: str = "nn"
    lam: np.ndarray = field(default_factory=lambda: np.array([5.0, 5.0]))
    kv: np.ndarray = field(default_factory=lambda: np.array([20.0, 20.0]))
    hidden: int = 10
    S: float = 10.0
    T: float = 10.0
    E: float = 35.0
    k: float = 0.01
    jump_nodes: int = 3
    two_sided: bool = False
    jump_basis: str = "sigmoid_jump"
    left_continuous: bool = False
    robust: bool = False
    Kz: float = 0.1
    Zb: float = 10.0
    v1_scale: float = 1.0


# Kernel parameter vector layout (floats; integers and flags stored as 0/1).
_P_KIND, _P_NJUMP, _P_TWO, _P_BASIS, _P_LEFT = 0, 1, 2, 3, 4
_P_S, _P_T, _P_E, _P_K, _P_ROB, _P_KZ, _P_ZB = 5, 6, 7, 8, 9, 10, 11
_P_LAM, _P_KV = 12, 14  # two entries each
_P_FMODEL = 16
_N_P = 17

# Divergence reasons returned by the kernel.
OK, NONFINITE, TOO_FAST, WEIGHTS = 0, 1, 2, 3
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


@njit(cache=True)
def _frobenius(A):
    acc = 0.0
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            acc += A[i, j] * A[i, j]
    return np.sqrt(acc)


# nogil: the server steps sessions on worker threads, which then really run in parallel.
@njit(cache=True, error_model="numpy", nogil=True)
def _advance_kernel(
    n,
    k0,
    dt,
    plant,
    fric,
    p,
    qd_blk,
    qdd_blk,
    qddd_blk,
    taud_blk,
    q,
    v,
    status,
    V1,
    W1,
    W2,
    out,
):
    """Advance the loop n steps from step index k0; returns (steps done, reason)."""
    nq = 2
    L = V1.shape[1]
    rows2 = W2.shape[0]
    M = np.empty((2, 2))
    Minv = np.empty((2, 2))
    Vm = np.empty((2, 2))
    G = np.empty(2)
    e = np.empty(nq)
    edot = np.empty(nq)
    r = np.empty(nq)
    tau = np.empty(nq)
    f_hat = np.zeros(nq)
    f_jump = np.zeros(nq)
    v_rob = np.zeros(nq)
    x_bar = np.empty(V1.shape[0])
    z = np.empty(L)
    s = np.empty(L)
    s_bar = np.empty(L + 1)
    phi_bar = np.zeros(rows2)
    g = np.empty(L)
    norms = np.empty(3)
    norms[0], norms[1], norms[2] = _frobenius(W1), _frobenius(W2), _frobenius(V1)
    v_free = np.empty(nq)
    v_new = np.empty(nq)
    bound = np.empty(nq)
    impulse = np.empty(nq)
    wf = np.empty((4 + nq, nq))
    wi = np.empty((2, nq), dtype=np.int64)
    lam = p[_P_LAM : _P_LAM + 2]
    kv = p[_P_KV : _P_KV + 2]
    use_nn = p[_P_KIND] > 0.5
    n_jump = int(p[_P_NJUMP])
    fmodel = int(p[_P_FMODEL])
    for i in range(n):
        qd = qd_blk[i]
        qdd = qdd_blk[i]
        filtered_error(q, v, qd, qdd, lam, e, edot, r)
        if use_nn:
            nn_input(q, v, qd, qdd, qddd_blk[i], x_bar)
            nn_control(
                x_bar,
                v,
                r,
                V1,
                W1,
                W2,
                n_jump,
                p[_P_TWO] > 0.5,
                int(p[_P_BASIS]),
                p[_P_LEFT] > 0.5,
                p[_P_S],
                p[_P_T],
                p[_P_E],
                p[_P_K],
                p[_P_ROB] > 0.5,
                p[_P_KZ],
                p[_P_ZB],
                dt,
                f_hat,
                f_jump,
                v_rob,
                norms,
                z,
                s,
                s_bar,
                g,
                phi_bar,
            )
        for j in range(nq):
            tau[j] = f_hat[j] + kv[j] * r[j] - v_rob[j]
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
            row[1 + j] = q[j]
            row[3 + j] = v[j]
            row[5 + j] = qd[j]
            row[7 + j] = e[j]
            row[9 + j] = r[j]
            row[11 + j] = tau[j]
            row[13 + j] = impulse[j] / dt
            row[15 + j] = f_hat[j]
            row[17 + j] = f_jump[j]
        # f(x) of (2.8): M (qdd_d + Lambda e_dot) + Vm (qd_dot + Lambda e) + G + F.
        for j in range(nq):
            a_j = 0.0
            b_j = 0.0
            for m in range(nq):
                a_j += M[j, m] * (qddd_blk[i, m] + lam[m] * edot[m])
                b_j += Vm[j, m] * (qdd[m] + lam[m] * e[m])
            row[19 + j] = a_j + b_j + G[j] + impulse[j] / dt
        # Norms of the weights that acted at t_k (nn_control has already stepped them).
        nw1, nw2, nv1 = norms[0], norms[1], norms[2]
        row[21] = nw1
        row[22] = nw2
        row[23] = nv1

        finite = True
        for c in range(24):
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

    Parameters (``sim.parameters()``): plant.a1, plant.a2, plant.m1, plant.m2, plant.g;
    friction.model, friction.joint{1,2}.{alpha0,...}; controller.Kv, controller.Lambda,
    controller.S/T/E/k, controller.jump_nodes, controller.two_sided,
    controller.jump_basis, controller.left_continuous, controller.hidden,
    controller.robust, controller.Kz, controller.Zb; reference fields.
    """

    def __init__(
        self,
        name: str = "augmented_nn",
        plant: TwoLinkArmParams | None = None,
        friction: FrictionConfig | None = None,
        controller: ControllerConfig | None = None,
        reference: Reference | None = None,
        disturbance: Disturbance | None = None,
        dt: float = 1e-3,
        seed: int = 0,
        q0: np.ndarray | None = None,
        qdot0: np.ndarray | None = None,
    ) -> None:
        super().__init__(name, dt, seed)
        self.plant = plant or TwoLinkArmParams()
        self.friction = friction or FrictionConfig()
        self.controller = controller or ControllerConfig()
        self.reference = reference or Step()
        self.disturbance = disturbance or NoDisturbance()
        self._q0, self._qdot0 = q0, qdot0
        c = self.controller
        if c.kind not in ("pd", "nn"):
            raise ParameterError(f"controller.kind: expected pd or nn, got {c.kind!r}")
        self._plant_arr = self.plant.as_array()
        self._fric = np.ascontiguousarray(self.friction.params, dtype=np.float64).copy()
        self._p = np.zeros(_N_P)
        self._p[_P_KIND] = 1.0 if c.kind == "nn" else 0.0
        self._p[_P_NJUMP] = c.jump_nodes
        self._p[_P_TWO] = float(c.two_sided)
        self._p[_P_BASIS] = BASIS_IDS[c.jump_basis]
        self._p[_P_LEFT] = float(c.left_continuous)
        self._p[_P_S], self._p[_P_T], self._p[_P_E], self._p[_P_K] = c.S, c.T, c.E, c.k
        self._p[_P_ROB], self._p[_P_KZ], self._p[_P_ZB] = float(c.robust), c.Kz, c.Zb
        self._p[_P_LAM : _P_LAM + 2] = c.lam
        self._p[_P_KV : _P_KV + 2] = c.kv
        self._p[_P_FMODEL] = MODEL_IDS[self.friction.model]
        self._hidden = int(c.hidden)
        self._define_signals(SIGNALS)
        self._register_parameters()
        self._model: Any = None  # pinocchio model, built on first use (poses)
        self.bodies = _arm_bodies(self.plant)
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
        self._init_weights()

    def _init_weights(self) -> None:
        rng = np.random.default_rng(self.seed)
        n_in = 10
        self.V1 = rng.uniform(-1.0, 1.0, size=(n_in + 1, self._hidden)) * self.controller.v1_scale
        self.W1 = np.zeros((self._hidden + 1, 2))
        self.W2 = np.zeros((jump_layer_size(2), 2))

    def _advance(self, n: int, out: np.ndarray) -> tuple[int, int]:
        t = (self.steps_done + np.arange(n)) * self.dt
        q_d, qd_dot, qd_ddot = self.reference.evaluate(t)
        tau_d = self.disturbance.evaluate(t)
        k, reason = _advance_kernel(
            n,
            self.steps_done,
            self.dt,
            self._plant_arr,
            self._fric,
            self._p,
            np.ascontiguousarray(q_d, dtype=np.float64),
            np.ascontiguousarray(qd_dot, dtype=np.float64),
            np.ascontiguousarray(qd_ddot, dtype=np.float64),
            np.ascontiguousarray(tau_d, dtype=np.float64),
            self.q,
            self.qdot,
            self._status,
            self.V1,
            self.W1,
            self.W2,
            out,
        )
        return int(k), int(reason)

    def _explain(self, reason: int, t: float) -> Divergence:
        lower = "the learning rates S, T and E" if self._p[_P_KIND] > 0.5 else "the gain Kv"
        if reason == WEIGHTS:
            return Divergence(
                t,
                f"The network weights grew without bound at t = {t:.3f} s.",
                f"Reset, then lower {lower}.",
            )
        if reason == TOO_FAST:
            return Divergence(
                t,
                f"A joint spun faster than {MAX_SPEED:g} rad/s at t = {t:.3f} s: "
                "the loop is unstable.",
                f"Reset, then lower {lower} or Kv.",
            )
        return Divergence(
            t,
            f"The simulation produced a non-finite number at t = {t:.3f} s.",
            f"Reset, then lower {lower}.",
        )

    # -- parameters -----------------------------------------------------------------
    def _register_parameters(self) -> None:
        p = self._p
        add = self._add_parameter

        def slot(idx: int, path: str, lo: float, hi: float, unit: str = "", doc: str = ""):
            add(array_float(p, idx, path, lo, hi, unit, doc))

        def vec(idx: int, path: str, lo: float, hi: float, unit: str, doc: str):
            add(array_vector(p, idx, 2, path, lo, hi, unit, doc))

        vec(_P_KV, "controller.Kv", 0.0, 1e4, "N m s/rad", "PD gain Kv (2.10)")
        vec(_P_LAM, "controller.Lambda", 0.0, 1e3, "1/s", "filtered-error gain Lambda (2.6)")
        slot(_P_S, "controller.S", 0.0, 1e6, "", "learning rate S of W1 (6.27)")
        slot(_P_T, "controller.T", 0.0, 1e6, "", "learning rate T of V1 (6.28)")
        slot(_P_E, "controller.E", 0.0, 1e6, "", "learning rate E of W2 (6.29)")
        slot(_P_K, "controller.k", 0.0, 10.0, "", "e-modification gain k")
        slot(_P_KZ, "controller.Kz", 0.0, 100.0, "", "robust gain Kz (6.25)")
        slot(_P_ZB, "controller.Zb", 0.0, 1e4, "", "weight bound Zb (6.25)")
        add(array_flag(p, _P_ROB, "controller.robust", "robust term (6.25) on"))
        add(array_flag(p, _P_TWO, "controller.two_sided", "two-sided jump nodes"))
        add(
            array_flag(
                p, _P_LEFT, "controller.left_continuous", "left-continuous jump basis (Corollary 2)"
            )
        )
        add(
            Parameter(
                "controller.jump_nodes",
                "int",
                lambda: int(p[_P_NJUMP]),
                self._set_jump_nodes,
                0,
                MAX_JUMP_NODES,
                "",
                "jump nodes per joint (k = 0 .. n-1); 0 is the standard NN",
            )
        )
        add(
            Parameter(
                "controller.jump_basis",
                "choice",
                lambda: _name_of(BASIS_IDS, p[_P_BASIS]),
                lambda v: p.__setitem__(_P_BASIS, BASIS_IDS[v]),
                choices=tuple(BASIS_IDS),
                doc="jump basis (4.8), (4.22), (4.46), (4.47)",
            )
        )
        add(
            Parameter(
                "controller.hidden",
                "int",
                lambda: self._hidden,
                self._set_hidden,
                1,
                100,
                "",
                "sigmoid hidden units L (re-initialises V1, W1)",
            )
        )
        add(array_flag(p, _P_KIND, "controller.nn", "network on (off = PD only)"))
        add(
            Parameter(
                "friction.model",
                "choice",
                lambda: _name_of(MODEL_IDS, p[_P_FMODEL]),
                lambda v: p.__setitem__(_P_FMODEL, MODEL_IDS[v]),
                choices=tuple(MODEL_IDS),
                doc="friction model (3.1) or Fig. 3.1",
            )
        )
        units = {
            "alpha0": "N m",
            "alpha1": "N m",
            "alpha2": "N m",
            "beta1": "s/rad",
            "beta2": "s/rad",
        }
        flat_friction = self._fric.reshape(-1)  # a view: writes reach the kernel's array
        for j in range(2):
            for c, name in enumerate(PARAMETER_NAMES):
                add(array_float(flat_friction, j * len(PARAMETER_NAMES) + c,
                                f"friction.joint{j + 1}.{name}", 0.0, 1e3, units[name],
                                f"{name} of joint {j + 1} (3.1)"))  # fmt: skip
        for name, idx, lo, hi, unit in (
            ("m1", 2, 0.01, 100.0, "kg"),
            ("m2", 3, 0.01, 100.0, "kg"),
            ("g", 4, 0.0, 30.0, "m/s^2"),
        ):
            add(array_float(self._plant_arr, idx, f"plant.{name}", lo, hi, unit,
                            f"true plant {name} (the controller never sees it)"))  # fmt: skip
        for fname in ("amplitude", "omega", "phase", "offset", "initial"):
            if hasattr(self.reference, fname):
                add(attribute_parameter(self.reference, fname, f"reference.{fname}", "vector",
                                        -100.0, 100.0, "", f"reference {fname}", 2))  # fmt: skip

    def _set_jump_nodes(self, n: int) -> None:
        old = int(self._p[_P_NJUMP])
        self._p[_P_NJUMP] = n
        if n < old:  # drop the weights of removed nodes so they restart from 0 (W2(0) = 0)
            from sim.approximators.jump_basis import jump_slot

            for j in range(2):
                for side in range(2):
                    for k in range(n, old):
                        self.W2[jump_slot(j, side, k), :] = 0.0
            if n == 0:
                self.W2[:] = 0.0

    def _set_hidden(self, n: int) -> None:
        self._hidden = n
        self._init_weights_hidden_only()

    def _init_weights_hidden_only(self) -> None:
        w2 = self.W2.copy()
        self._init_weights()
        self.W2 = w2

    # -- 3D -------------------------------------------------------------------------
    def body_poses(self) -> np.ndarray:
        import pinocchio as pin

        if self._model is None:
            from sim.plants.two_link_arm import build_model

            self._model = build_model(self.plant)
            self._data = self._model.createData()
            self._offsets = _arm_offsets(self.plant)
        pin.forwardKinematics(self._model, self._data, self.q)
        o1 = self._data.oMi[1].homogeneous
        o2 = self._data.oMi[2].homogeneous
        poses = np.empty((len(self.bodies), 4, 4))
        poses[0] = _PEDESTAL
        # Bodies 1..6 alternate between the frames of joint 1 and joint 2.
        poses[1:] = _WORLD @ (np.stack((o1, o2, o1, o2, o1, o2)) @ self._offsets)
        return poses


def _name_of(table: dict[str, int], value: float) -> str:
    return next(k for k, v in table.items() if v == int(value))


# The arm moves in the x-y plane with y up (pinocchio model); the viewer is z-up, so the
# world frame of the 3D view is rotated +90 deg about x: (x, y, z) -> (x, -z, y).
_VIEW = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
_BASE_HEIGHT = 2.3  # [m] the shoulder sits above the floor so that the arm never hits it


def _arm_bodies(p: TwoLinkArmParams) -> list[Body]:
    return [
        Body("pedestal", "box", (0.3, 0.3, _BASE_HEIGHT), 0x555B66),
        Body("link1", "box", (p.a1, 0.08, 0.08), 0x3B82F6),
        Body("link2", "box", (p.a2, 0.07, 0.07), 0xF59E0B),
        Body("joint1", "cylinder", (0.09, 0.14), 0x1F2937),
        Body("joint2", "cylinder", (0.08, 0.13), 0x1F2937),
        Body("mass1", "sphere", (0.11,), 0x1E40AF),
        Body("mass2", "sphere", (0.10,), 0xB45309, trail=True),
    ]


def _translate(x: float, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


# meshcat cylinders lie along their local y axis; joint axes are the model's z axis.
_CYL_ALONG_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
_WORLD = _translate(0.0, 0.0, _BASE_HEIGHT) @ _VIEW
_PEDESTAL = _translate(0.0, 0.25, _BASE_HEIGHT / 2)


def _arm_offsets(p: TwoLinkArmParams) -> np.ndarray:
    """(6, 4, 4) placements of link1, link2, joint1, joint2, mass1, mass2 in the frame of
    their joint (the order body_poses stacks the joint frames in)."""
    return np.stack(
        (
            _translate(p.a1 / 2),
            _translate(p.a2 / 2),
            _CYL_ALONG_Z,
            _CYL_ALONG_Z,
            _translate(p.a1),
            _translate(p.a2),
        )
    )
