"""Paper 003 closed loop: the 3-DOF DD arm with a 4.7 kg load that comes and goes, under
computed torque ("ct"), the CT-like adaptive FLS ("fls") or sliding mode + NN ("smnn").

Plant: sim/plants/dd_arm.py, eq. (1) with friction (10); controllers:
sim/controllers/dd_arm_control.py, (6)-(9), (18)-(29), (30)-(57); moves and load
schedule: sim/references/dd_arm.py.  Model: docs/models/p003_dd_arm.md.

One kernel step is one controller sample Ts (1 ms [A]); inside it the plant takes
``substeps`` = 4 semi-implicit steps of dt = Ts/4 [A] with the torque held (ZOH),
as docs/models/p003_dd_arm.md (a) describes:
  1. measure: theta (optionally quantised to 2 pi / 2^16 [A]); theta_d by backward
     difference of the measured positions over Ts [P/A];
  2. controller torque, clipped to the motor limits (220, 160, 60) N m [P];
  3. per substep: v_free = v + dt M^-1 (T - h - G), then the exact set-valued friction
     update of sim/friction.py (model "coulomb_viscous": |F| = L_f + b |v|, the sign
     set-valued at the end of the step, so a joint holding less than L_f stays at rest
     instead of creeping, which a tanh(v/1e-2) smoothing would let it do:
     docs/models/p003_dd_arm.md (a)); q += dt v.
The load is attached or released at the start of a sample (a step in the link-3 inertia;
the paper attaches it at standstill [P], on the schedule [A] of
docs/models/p003_dd_arm.md (c)).
Row k holds the signals at t_k; tau is the torque acting over [t_k, t_k + Ts).
Tip error (11): |FK(theta_r) - FK(theta)| in mm.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import partial
from typing import Any

import numpy as np
from numba import njit

from adaptlab.sim.approximators.fuzzy import N_RULES, RULES, RULES_PER_JOINT
from adaptlab.sim.controllers.dd_arm_control import (
    N_HIDDEN,
    N_INPUT,
    computed_torque,
    fuzzy_ct_joint,
    max_abs_weight,
    smnn_joint,
)
from adaptlab.sim.friction import COULOMB_VISCOUS, friction_magnitude, set_valued_velocity_update
from adaptlab.sim.linalg import solve_spd3
from adaptlab.sim.parameters import VectorLayout
from adaptlab.sim.plants.dd_arm import (
    N_WORK,
    DDArmParams,
    arm_bodies,
    arm_poses,
    arm_visibility,
    mass_matrix,
    rnea,
    tip_line,
    tip_position,
)
from adaptlab.sim.references.dd_arm import LoadSchedule, PointToPoint
from adaptlab.sim.simulate import (
    NONFINITE,
    OK,
    TOO_FAST,
    WEIGHTS,
    Explanation,
    ParameterError,
    Simulation,
    signal_columns,
)
from adaptlab.sim.systems.dd_arm_parameters import KINDS, RESOLVER_STEP, TABLE, TABLES

# The kernel's parameter vector: these specs in this order, then three fixed parts.
LAYOUT = VectorLayout(TABLE, [
    "substeps", "plant.quantization", "controller.adapt", "controller.learn", "controller.nn",
    "controller.friction_comp", "controller.sigma_ratio", "controller.slope",
    "controller.clamp_guard", "controller.Kp", "controller.Kv", "controller.M_bar",
    "controller.M_hat", "controller.alpha", "controller.a1", "controller.a2", "controller.X",
    "controller.d", "controller.eta1", "controller.eta2", "controller.eta_h",
    "controller.N1_max", "controller.N2_max", "plant.torque_limit", "plant.friction_b",
    "plant.friction_Lf",
])  # fmt: skip
# The table is in its own file, which numba's cache of this kernel does not watch: the
# offsets the kernel compiles in are checked against it, so a changed table fails here
# instead of running a stale cached kernel on the wrong slots.
_OFFSETS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 12, 15, 18, 21, 24, 27, 30, 33, 36, 39, 42, 45, 48, 51,
            54, 57)  # fmt: skip
if tuple(LAYOUT.offset.values()) != _OFFSETS or LAYOUT.size != 60:
    raise RuntimeError("sim/systems/dd_arm_parameters.py changed the kernel's layout: "
                       f"update _OFFSETS in {__name__} to {tuple(LAYOUT.offset.values())}")
# Slot offsets, in the order of LAYOUT (numba compiles them in as literals).
(_SUB, _QUANT, _ADAPT, _LEARN, _NN, _FCOMP, _SIGR, _SLOPE, _GUARD, _KP, _KV, _MB, _MH, _ALPHA,
 _A1, _A2, _X, _D, _ETA1, _ETA2, _ETAH, _N1, _N2, _TLIM, _FB, _FL) = _OFFSETS
_KIND = LAYOUT.size  # the controller kind's id (KINDS)
_HB, _HL = _KIND + 1, _KIND + 4  # CT's friction model F_hat (10): b, L_f at the start
_N_P = _KIND + 7

MAX_SPEED = 50.0  # [rad/s] the motors reach 6 rad/s [P]; far beyond that the loop is lost
MAX_WEIGHT = 1e6

_JOINTS = ("joint 1", "joint 2", "joint 3")
_RULE_LABELS = tuple(f"R{i + 1}" for i in range(N_RULES))
SIGNALS = [
    ("q", 3, "rad", _JOINTS, "joint angles"),
    ("qdot", 3, "rad/s", _JOINTS, "joint velocities"),
    ("q_r", 3, "rad", _JOINTS, "reference angles"),
    ("e", 3, "rad", _JOINTS, "joint error theta_r - theta (5)"),
    ("tip_error", 1, "mm", ("|p_r - p|",), "tip position error (11)"),
    ("tau", 3, "N m", _JOINTS, "motor torque (after the limits)"),
    ("load", 1, "", ("load on",), "1 while the 4.7 kg load is attached"),
    ("tau_load", 3, "N m", _JOINTS, "gravity torque of the attached load (0 when off)"),
    ("w_hat", 3, "N m", _JOINTS, "FLS output w_hat (20)"),
    ("tau_nominal", 3, "N m", _JOINTS, "nominal torque M_bar th_dd_c (18)"),
    ("xi2", N_RULES, "", _RULE_LABELS, "joint-2 rule activations"),
    ("P2", N_RULES, "N m", _RULE_LABELS, "joint-2 consequents"),
    ("nn_out", 6, "", ("N1 joint 1", "N2 joint 1", "N1 joint 2", "N2 joint 2", "N1 joint 3",
                       "N2 joint 3"), "NN outputs N_k1 [rad/s], N_k2 [rad/s^2] (46)"),
    ("sigma", 3, "rad/s^2", _JOINTS, "switching function (56)"),
]  # fmt: skip
_C = signal_columns(SIGNALS)
C_Q, C_QDOT, C_QR, C_E, C_TIP, C_TAU = _C["q"], _C["qdot"], _C["q_r"], _C["e"], \
    _C["tip_error"], _C["tau"]  # fmt: skip
C_LOAD, C_TLOAD, C_WHAT, C_NOM = _C["load"], _C["tau_load"], _C["w_hat"], _C["tau_nominal"]
C_XI2, C_P2, C_NN, C_SIG = _C["xi2"], _C["P2"], _C["nn_out"], _C["sigma"]

STOPS = {
    WEIGHTS: Explanation("The adaptive parameters grew without bound at t = {t} s.",
                         culprits="alpha a1 a2 Kp Kv eta_h eta1 eta2 d clamp_guard "
                                  "plant.torque_limit"),
    TOO_FAST: Explanation(f"A joint spun faster than {MAX_SPEED:g} rad/s at t = {{t}} s (the "
                          "motors reach 6 rad/s): the loop is unstable.",
                          culprits="Kp Kv M_bar M_hat d m2_scale m3_scale I2_scale "
                                   "armature_scale alpha a1 plant.torque_limit"),
    NONFINITE: Explanation("The simulation produced a non-finite number at t = {t} s.",
                           culprits="Kp Kv alpha a1 a2 eta_h eta1 eta2 M_bar M_hat d"),
}  # fmt: skip
_TO_LOWER = ("the gains Kp and Kv", "the adaptation rate alpha (or a1, a2)",
             "the learning rates eta1, eta2, eta_h")  # fmt: skip


# nogil: the server steps sessions on worker threads, which then really run in parallel.
@njit(cache=True, error_model="numpy", nogil=True)
def _advance_kernel(n, k0, Ts, p, geo, links_true, arm_true, links_hat, arm_hat, rules, nrules,
                    qr_blk, vr_blk, ar_blk, load_blk, q, v, qm_prev, sig_prev, status, P, Wh,
                    Wo, out):  # fmt: skip
    """Advance n controller samples from sample k0; returns (samples done, reason).

    geo : (4,) d1, a2, a3, g; links_true : (2, 3, 10) unloaded / loaded; arm : (3,);
    links_hat, arm_hat: CT's model; rules (15, 3), nrules (3,); *_blk : (n, 3) reference,
    load_blk : (n,) 0/1; q, v : (3,) plant state; qm_prev : (3,) last measured position;
    sig_prev : (3,) last sigma; status : (3,) friction stick/slip; P : (3, 15);
    Wh : (3, 5, 3); Wo : (3, 2, 5); out : (n, ncol).  States are updated in place.
    """
    d1, a2, a3, g = geo[0], geo[1], geo[2], geo[3]
    kind = int(p[_KIND])
    nsub = int(p[_SUB])
    dt = Ts / nsub
    w, wf, wi = np.empty((N_WORK, 3)), np.empty((7, 3)), np.empty((2, 3), dtype=np.int64)
    M, zc, mu, fp = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.zeros(5)
    rhs, bias, v_free, v_new = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    bound, impulse = np.empty(3), np.empty(3)
    qm, vm, e, ed = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    acc_c, vin, G0, G1, pr, pt = np.empty(3), np.empty(3), np.empty(3), np.empty(3), \
        np.empty(3), np.empty(3)  # fmt: skip
    tau, w_hat, nominal, sig, zero3 = np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), \
        np.zeros(3)  # fmt: skip
    nn, xi, o, Nk = np.zeros(6), np.zeros((3, 15)), np.empty(N_HIDDEN), np.empty(2)
    X = p[_X : _X + 3]
    sig_w = np.empty(3)
    for j in range(3):
        sig_w[j] = p[_SIGR] * X[j]
    Kp, Kv = p[_KP : _KP + 3], p[_KV : _KV + 3]
    for i in range(n):
        qr, vr, ar = qr_blk[i], vr_blk[i], ar_blk[i]
        loaded = load_blk[i]
        # 1. measurement
        for j in range(3):
            if p[_QUANT] > 0.5:
                qm[j] = np.floor(q[j] / RESOLVER_STEP + 0.5) * RESOLVER_STEP
            else:
                qm[j] = q[j]
            vm[j] = (qm[j] - qm_prev[j]) / Ts
            e[j] = qr[j] - qm[j]
            ed[j] = vr[j] - vm[j]
        # 2. controller, then the motor limits
        if kind == 0:
            computed_torque(links_hat, arm_hat, d1, a2, g, p[_HB : _HB + 3], p[_HL : _HL + 3],
                            p[_FCOMP] > 0.5, qm, vm, qr, vr, ar, Kp, Kv, acc_c, tau,
                            w)  # fmt: skip
        elif kind == 1:
            for j in range(3):
                tau[j], w_hat[j], nominal[j] = fuzzy_ct_joint(
                    qm[j], vm[j], e[j], ed[j], ar[j], p[_MB + j], p[_KP + j], p[_KV + j], P[j],
                    nrules[j], rules, X, sig_w, p[_SLOPE], p[_ALPHA + j], p[_A1 + j],
                    p[_A2 + j], p[_ADAPT] > 0.5, mu, xi[j])  # fmt: skip
        else:
            for j in range(3):
                sig[j] = -(p[_KP + j] * e[j] + p[_KV + j] * ed[j])  # actual - desired (56)
                tau[j] = smnn_joint(
                    qm[j], vm[j], qr[j], vr[j], ar[j], sig[j], (sig[j] - sig_prev[j]) / Ts,
                    p[_MH + j], p[_KP + j], p[_KV + j], p[_D + j], Wh[j], Wo[j], p[_ETA1 + j],
                    p[_ETA2 + j], p[_ETAH + j], p[_N1 + j], p[_N2 + j], p[_LEARN] > 0.5,
                    p[_NN] > 0.5, p[_GUARD] > 0.5, vin, o, Nk)  # fmt: skip
                nn[2 * j], nn[2 * j + 1] = Nk[0], Nk[1]
                sig_prev[j] = sig[j]
        for j in range(3):
            lim = p[_TLIM + j]
            tau[j] = min(max(tau[j], -lim), lim)

        # 3. the row at t_k
        row = out[i]
        row[0] = (k0 + i) * Ts
        tip_position(d1, a2, a3, qr, pr)
        tip_position(d1, a2, a3, q, pt)
        rnea(links_true[0], arm_true, d1, a2, g, q, zero3, zero3, G0, w)
        rnea(links_true[1], arm_true, d1, a2, g, q, zero3, zero3, G1, w)
        for j in range(3):
            row[C_Q + j] = q[j]
            row[C_QDOT + j] = v[j]
            row[C_QR + j] = qr[j]
            row[C_E + j] = qr[j] - q[j]
            row[C_TAU + j] = tau[j]
            row[C_TLOAD + j] = (G1[j] - G0[j]) * loaded
            row[C_WHAT + j] = w_hat[j]
            row[C_NOM + j] = nominal[j]
            row[C_SIG + j] = sig[j]
        for c in range(6):
            row[C_NN + c] = nn[c]
        row[C_TIP] = 1e3 * np.sqrt((pr[0] - pt[0]) ** 2 + (pr[1] - pt[1]) ** 2 +
                                   (pr[2] - pt[2]) ** 2)  # fmt: skip
        row[C_LOAD] = float(loaded)
        for r in range(15):
            row[C_XI2 + r] = xi[1, r]
            row[C_P2 + r] = P[1, r]
        finite = True
        for c in range(out.shape[1]):
            if not np.isfinite(row[c]):
                finite = False
        if not finite:
            return i, NONFINITE
        if max_abs_weight(P, Wh, Wo) > MAX_WEIGHT:
            return i, WEIGHTS
        # 4. plant: substeps with the torque held
        links = links_true[loaded]
        for _ in range(nsub):
            mass_matrix(links, arm_true, d1, a2, q, M, w, zc)
            rnea(links, arm_true, d1, a2, g, q, v, zero3, bias, w)
            for j in range(3):
                rhs[j] = tau[j] - bias[j]
                fp[0] = p[_FL + j]
                fp[2] = p[_FB + j]
                bound[j] = dt * friction_magnitude(COULOMB_VISCOUS, fp, abs(v[j]))
            solve_spd3(M, rhs, v_free)
            for j in range(3):
                v_free[j] = v[j] + dt * v_free[j]
            set_valued_velocity_update(M, v_free, bound, status, v_new, impulse, wf, wi)
            for j in range(3):
                if not np.isfinite(v_new[j]):
                    return i, NONFINITE
                if abs(v_new[j]) > MAX_SPEED:
                    return i, TOO_FAST
                v[j] = v_new[j]
                q[j] += dt * v[j]
        for j in range(3):
            qm_prev[j] = qm[j]
    return n, OK


_SCALES = ("m2_scale", "c2_scale", "m3_scale", "I2_scale", "armature_scale")


class DDArmSimulation(Simulation):
    """Live/batch simulation of paper 003's DD arm under one controller.

    ``controller``: "ct", "fls" or "smnn"; ``values``: parameter path -> value for any
    path of ``TABLE`` (the rest keep the paper's defaults, the gains those of the kind:
    ``TABLES``).  ``sim.dt`` is the controller sample Ts (one row per sample); the plant
    integrates ``substeps`` steps of Ts/substeps inside it.  The live parameters are the
    table's live paths that apply to the kind.
    """

    TABLE = TABLE
    STOPS = STOPS

    def __init__(
        self,
        name: str = "fls",
        controller: str = "fls",
        values: Mapping[str, Any] | None = None,
        reference: PointToPoint | None = None,
        load: LoadSchedule | None = None,
        dt: float = 1e-3,
        seed: int = 0,
    ) -> None:
        super().__init__(name, dt, seed)
        if controller not in KINDS:
            raise ParameterError(f"controller.kind: expected one of {', '.join(KINDS)}, "
                                 f"got {controller!r}")  # fmt: skip
        self.kind = controller
        self.TABLE = TABLES[controller]
        self.values = v = self.TABLE.resolve(dict(values or {}))
        self.arm = DDArmParams()
        self.reference = reference or PointToPoint()
        self.load = load or LoadSchedule()
        self._load_mode = str(v["load.mode"])
        self._geo = np.array([self.arm.d1, self.arm.a2, self.arm.a3, self.arm.g])
        self._arm_true = self.arm.armature_array()
        self._links_true = np.empty((2, 3, 10))
        self._p = np.zeros(_N_P)
        self._p[: LAYOUT.size] = LAYOUT.pack(v)
        self._p[_KIND] = KINDS[controller]
        self._load_mass, self._r_load = float(v["plant.load_mass"]), float(v["plant.r_load"])
        self._update_links()
        self._scales = {k: float(v[f"controller.{k}"]) for k in _SCALES}
        self._update_hat()
        self._rules = RULES.copy()
        self._nrules = RULES_PER_JOINT.copy()
        self._define_signals(SIGNALS)
        self._register_parameters()
        ref = self.reference
        self.bodies = arm_bodies(self.arm, tip_line(self.arm, ref.q_c, ref.amplitude))
        self._restart()

    # -- models -----------------------------------------------------------------------
    def _update_links(self) -> None:
        self._links_true[0] = self.arm.links()
        self._links_true[1] = self.arm.links(self._load_mass, self._r_load)

    def _update_hat(self) -> None:
        hat = self.arm.perturbed(*(self._scales[k] for k in _SCALES))
        self._links_hat = hat.links()
        self._arm_hat = hat.armature_array()

    # -- state ------------------------------------------------------------------------
    def _restart(self) -> None:
        # CT's friction model F_hat is measured when a run starts: a reset measures the
        # plant's friction of now again, as a run built with it would.
        self._p[_HB : _HB + 3] = self._p[_FB : _FB + 3]
        self._p[_HL : _HL + 3] = self._p[_FL : _FL + 3]
        q_r, _, _ = self.reference.evaluate(np.zeros(1))
        self.q = q_r[0].copy()  # at rest on the reference [A]
        self.qdot = np.zeros(3)
        self._qm_prev = self.q.copy()
        self._sig_prev = np.zeros(3)
        self._status = np.zeros(3, dtype=np.int64)
        rng = np.random.default_rng(self.seed)
        p0 = float(self.values["controller.p0"])
        # [A] "very small random values" for the consequents; [P] U(-1, 1) NN weights.
        self.P = rng.uniform(-p0, p0, size=(3, N_RULES))
        for j in range(3):
            self.P[j, RULES_PER_JOINT[j] :] = 0.0
        self.Wh = rng.uniform(-1.0, 1.0, size=(3, N_HIDDEN, N_INPUT))
        self.Wo = rng.uniform(-1.0, 1.0, size=(3, 2, N_HIDDEN))

    def _advance(self, n: int, out: np.ndarray) -> tuple[int, int]:
        t = self._times(n)
        q_r, v_r, a_r = self.reference.evaluate(t)
        k, reason = _advance_kernel(
            n, self.steps_done, self.dt, self._p, self._geo, self._links_true, self._arm_true,
            self._links_hat, self._arm_hat, self._rules, self._nrules, np.ascontiguousarray(q_r),
            np.ascontiguousarray(v_r), np.ascontiguousarray(a_r),
            self.load.evaluate(t, self._load_mode), self.q, self.qdot, self._qm_prev,
            self._sig_prev, self._status, self.P, self.Wh, self.Wo, out,
        )  # fmt: skip
        return int(k), int(reason)

    def to_lower(self) -> str:
        return _TO_LOWER[KINDS[self.kind]]

    # -- parameters -------------------------------------------------------------------
    def _register_parameters(self) -> None:
        live = {s.path for s in self.TABLE if s.live and s.applies_to(self.kind)}
        self.bind_slots(LAYOUT, self._p, [p for p in LAYOUT.offset if p in live])
        if self.kind == "ct":
            for key in _SCALES:
                self.bind(f"controller.{key}", partial(self._scales.__getitem__, key),
                          partial(self._set_scale, key))  # fmt: skip
        self.bind("plant.load_mass", lambda: self._load_mass,
                  lambda x: self._set_load(x, self._r_load))  # fmt: skip
        self.bind("plant.r_load", lambda: self._r_load,
                  lambda x: self._set_load(self._load_mass, x))  # fmt: skip
        self.bind("load.mode", lambda: self._load_mode, lambda x: setattr(self, "_load_mode", x))

    def _set_scale(self, key: str, x: float) -> None:
        self._scales[key] = float(x)
        self._update_hat()

    def _set_load(self, mass: float, r: float) -> None:
        self._load_mass, self._r_load = float(mass), float(r)
        self._update_links()

    # -- 3D ---------------------------------------------------------------------------
    def body_poses(self) -> np.ndarray:
        t = np.array([self.t])
        loaded = bool(self.load.evaluate(t, self._load_mode)[0])
        q_r = self.reference.evaluate(t)[0][0]
        return arm_poses(self.arm, self.q, q_r, loaded, self._r_load)

    def body_visibility(self) -> np.ndarray:
        return arm_visibility(bool(self.load.evaluate(np.array([self.t]), self._load_mode)[0]))
