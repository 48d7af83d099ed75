"""Paper 002 closed loop: a single flexible link under PD, PID or PD + NN, each with the
fast flexible-mode loop (Gutierrez, Lewis & Lowe 1998).
Model: docs/models/p002_flexible_link.md.

Plant: sim/plants/flexible_link.py, eq. (1) with three assumed modes; controllers:
sim/controllers/flexible_link_control.py, (6), (17), (33)-(35) and the PD/PID laws of
Sec. IV-B (``control_sample``).  One compiled kernel advances plant, controller and
weights together.

Timing (docs/models/p002_flexible_link.md (d)): the plant is integrated with RK4 at
h = dt / substeps (5e-4 s by default [A]); the controller samples every Ts = 5 ms [P] and
holds u (ZOH).  A row of the output (one ``step``) is dt = 1 ms = two RK4 steps [A: a
display/recording rate; it changes nothing in the dynamics], so the controller runs every
Ts/dt = 5 rows, i.e. every 10 plant steps.  Row k holds the signals at t_k and the u
acting over [t_k, t_k+dt).

At a controller sample t_j (test-bed practice, Sec. IV-A [P]):
  1. measure theta and q_f,i = delta_i / L (i = 1, 2) [A]
     (docs/models/p002_flexible_link.md (a));
  2. velocities by backward difference over Ts: theta_dot ~ (theta_j - theta_{j-1}) / Ts,
     likewise q_f_dot [P]; at the first sample the previous sample is the current one;
  3. e = q_d - theta (19), e_dot = q_d_dot - theta_dot_est, r = e_dot + Lambda e (20);
  4. PID: I_j = I_{j-1} + Ts e_j (rectangle rule [A]);
     NN: the right-hand sides of (35) at t_j, then the trapezoidal rule [P]
     W_j = W_{j-1} + Ts/2 (W_dot_j + W_dot_{j-1}) (same for V); W_dot_j uses the weights
     W_{j-1}, the latest ones available, resolving the implicit rule with a one-sample
     lag [A]; the output h_hat_j then uses W_j, V_j;
  5. u = u_bar + u_F (6), held until the next sample; the hub torque is K_a u [A].

Assumptions [A] (docs/models/p002_flexible_link.md (e)): the link starts at rest,
theta = delta = 0; no saturation of u (the paper gives none); only modes 1 and 2 are
measured and fed back [P] while the plant has three [P]; all NN weights start at zero
[P], so the run has no randomness.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numba import njit

from adaptlab.sim.controllers.flexible_link_control import (
    CS_HHAT,
    CS_NV,
    CS_NW,
    CS_R,
    CS_U,
    CS_UF,
    GAIN_SETS,
    GAIN_SLOTS,
    GAINS,
    KINDS,
    N_CS,
    N_GAINS,
    N_HIDDEN,
    N_INPUTS,
    control_sample,
    slopes,
)
from adaptlab.sim.parameters import Spec, Table, VectorLayout
from adaptlab.sim.plants.flexible_link import (
    FlexibleLinkParams,
    LinkView,
    hub_friction,
    link_bodies,
    rk4_step,
    system_matrices,
)
from adaptlab.sim.references import Reference, Sinusoid
from adaptlab.sim.simulate import (
    BENDING,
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

_PLANT = FlexibleLinkParams()  # the test bed's data (sim/plants/flexible_link.py)
_SIM_GAINS = GAIN_SETS["simulation"]
_NN, _PID = ("nn",), ("pid",)

#: Every parameter of paper 002's closed loop, declared once (sim/parameters.py).
TABLE = Table("flexible_link", [
    Spec("plant.J_h", _PLANT.J_h, lo=0.01, hi=20.0, unit="kg m^2",
         doc="motor + gearbox + hub inertia J_h [A] (docs/models/p002_flexible_link.md (d))"),
    Spec("plant.K_a", _PLANT.K_a, lo=0.001, hi=10.0, unit="N m/cmd",
         doc="actuator gain: hub torque = K_a u [A] (docs/models/p002_flexible_link.md (d))"),
    Spec("plant.damping_ratio", _PLANT.damping_ratios[0], lo=0.0, hi=1.0, live=False,
         doc="structural damping ratio zeta_i of every mode [A] "
             "(docs/models/p002_flexible_link.md (d))"),
    Spec("friction.extra", False, kind="bool",
         doc="the paper's switchable extra friction term (Sec. IV-C), "
             "F_e tanh(qdot/eps) + 0.5 F_e qdot [A]"),
    Spec("friction.F_e", _PLANT.F_e, lo=0.0, hi=10.0, unit="N m",
         doc="extra friction level F_e [A] (docs/models/p002_flexible_link.md (e))"),
    Spec("friction.F_c", _PLANT.F_c, lo=0.0, hi=10.0, unit="N m",
         doc="hub Coulomb friction F_c [A] (docs/models/p002_flexible_link.md (d))"),
    Spec("friction.b_h", _PLANT.b_h, lo=0.0, hi=20.0, unit="N m s/rad",
         doc="hub viscous friction b_h [A] (docs/models/p002_flexible_link.md (d))"),
    Spec("controller.Kv", 36.0, lo=0.0, hi=1e3, unit="cmd s/rad",
         doc="PD gain Kv (33), 36 in Sec. IV-B"),
    Spec("controller.Lambda", 200.0 / 36.0, lo=0.0, hi=1e3, unit="1/s",
         doc="filtered-error gain Lambda (20), 200/36 in Sec. IV-B"),
    Spec("controller.KpF", [-8.0, 10.0], kind="vector", width=2, lo=-1e3, hi=1e3,
         unit="cmd/rad", doc="fast-loop gains K_pF/eps^2 of (17), [-8, 10] in Sec. IV-B"),
    Spec("controller.KdF", [0.0, 0.0], kind="vector", width=2, lo=-1e3, hi=1e3,
         unit="cmd s/rad", doc="fast-loop gains K_dF/eps of (17), [0, 0] in Sec. IV-B"),
    Spec("controller.fast_loop", True, kind="bool", doc="fast flexible-mode loop u_F (17) on"),
    Spec("controller.Ki", 100.0, lo=0.0, hi=1e4, unit="cmd/(rad s)", controllers=_PID,
         doc="PID integral gain Ki, 100 in Sec. IV-B"),
    Spec("controller.gains", "simulation", kind="choice", choices=tuple(GAIN_SETS),
         controllers=_NN, live=False,
         doc="the paper's gain set for F, G, kappa and robust when not given: simulation "
             "(Sec. III-C: F = G = 20, robust term on) or hardware (Sec. IV-B.3: F = 2, "
             "G = 20, no robust term)"),
    Spec("controller.F", _SIM_GAINS["F"], lo=0.0, hi=1e4, controllers=_NN,
         doc="learning rate F of W (35); default: the gains set's"),
    Spec("controller.G", _SIM_GAINS["G"], lo=0.0, hi=1e4, controllers=_NN,
         doc="learning rate G of V (35); default: the gains set's"),
    Spec("controller.kappa", _SIM_GAINS["kappa"], lo=0.0, hi=10.0, controllers=_NN,
         doc="e-modification gain kappa (35), 1e-6 in the paper; default: the gains set's"),
    Spec("controller.robust", bool(_SIM_GAINS["robust"]), kind="bool", controllers=_NN,
         doc="robustifying term v (34) on; default: the gains set's"),
    Spec("controller.Kz", 0.2, lo=0.0, hi=100.0, controllers=_NN,
         doc="robust gain Kz (34), 0.2 in Sec. III-C"),
    Spec("controller.Zm", 50.0, lo=0.0, hi=1e4, controllers=_NN,
         doc="weight bound Zm (34), 50 in Sec. III-C"),
    Spec("controller.alpha", 1.0, lo=0.01, hi=10.0, controllers=_NN,
         doc="sigmoid slope factor alpha: slopes k alpha, k = 1..10 (Sec. III-C)"),
    Spec("controller.network", True, kind="bool", controllers=_NN,
         doc="the network on: its output and tuning (off: the PD and fast loop of this run "
             "alone, the weights kept)"),
    Spec("Ts", 5e-3, lo=1e-5, hi=0.1, unit="s", live=False,
         doc="controller sample period, 5 ms on the test bed (Sec. IV-A); a multiple of dt"),
    Spec("substeps", 2, kind="int", lo=1, hi=20, live=False,
         doc="RK4 plant steps per output row: h = dt/2 = 5e-4 s [A] "
             "(docs/models/p002_flexible_link.md (d))"),
    # 25: the beam bends by 4-7 mm at the tip in the 0.05 sin(pi t) lessons; drawn 25
    # times it bows by ~10 px in the lesson page's view (10 times: ~4 px, unseen).
    Spec("view.exaggeration", 25.0, lo=0.0, hi=200.0,
         doc="how many times the drawn beam deflection is enlarged (display only)"),
])  # fmt: skip

# The kernel's parameter vector: the controller's gain vector (GAINS, in its order), the
# plant's live parameters, then three fixed slots.
LAYOUT = VectorLayout(TABLE, [
    *(f"controller.{k}" for k in GAINS),
    "friction.b_h", "friction.F_c", "friction.F_e", "friction.extra", "plant.K_a",
])  # fmt: skip
_O = LAYOUT.offset
_P_GAINS = _O["controller.network"]  # control_sample's g = p[_P_GAINS : _P_GAINS + N_GAINS]
assert {k: _O[f"controller.{k}"] - _P_GAINS for k in GAINS} == GAIN_SLOTS
_P_KA = _O["plant.K_a"]
_P_BH, _P_FC, _P_FE, _P_EXTRA = (_O[f"friction.{k}"] for k in ("b_h", "F_c", "F_e", "extra"))
_P_KIND = LAYOUT.size  # controller kind (KINDS), not a parameter
_P_EPS = LAYOUT.size + 1  # tanh smoothing velocity eps_v of the friction [rad/s]
_P_L = LAYOUT.size + 2  # beam length L [m]
_N_P = LAYOUT.size + 3

MAX_ANGLE = 10.0  # [rad]: the test bed's link never leaves a fraction of a turn
MAX_DEFLECTION = 0.3  # [m] = 0.25 L: far outside the small-deflection model
MAX_WEIGHT_NORM = 1e6

SIGNALS = [
    ("q", 1, "rad", ("hub angle",), "hub angle theta = q_r"),
    ("q_d", 1, "rad", ("reference",), "desired hub angle q_d"),
    ("e", 1, "rad", ("e",), "tracking error q_d - q_r (19)"),
    ("r", 1, "rad/s", ("r",), "filtered error e_dot + Lambda e (20), at the last sample"),
    ("tau", 1, "cmd", ("u",), "controller output u = u_bar + u_F (6), servo command units"),
    ("torque", 1, "N m", ("K_a u",), "hub torque applied by the actuator, K_a u"),
    ("u_F", 1, "cmd", ("u_F",), "fast flexible-mode loop (17)"),
    ("h_hat", 1, "cmd", ("h_hat",), "network output h_hat = W^T sigma(V^T x) (33)"),
    ("q_f", 2, "rad", ("q_f1", "q_f2"), "measured flexible modes delta_i / L"),
    ("delta", 3, "m", ("mode 1", "mode 2", "mode 3"), "modal amplitudes (tip deflections)"),
    ("tip_deflection", 1, "m", ("w(L)",), "tip deflection w(L, t) = sum delta_i"),
    ("qdot", 1, "rad/s", ("hub velocity",), "true hub angular velocity"),
    ("friction", 1, "N m", ("F_hub + F_extra",), "true hub friction torque"),
    ("norm_W", 1, "", ("||W||",), "Frobenius norm of W"),
    ("norm_V", 1, "", ("||V||",), "Frobenius norm of V"),
]
_C = signal_columns(SIGNALS)
C_Q, C_QD, C_E, C_R, C_TAU, C_TORQUE = _C["q"], _C["q_d"], _C["e"], _C["r"], _C["tau"], \
    _C["torque"]  # fmt: skip
C_UF, C_HHAT, C_QF, C_DELTA, C_TIP = _C["u_F"], _C["h_hat"], _C["q_f"], _C["delta"], \
    _C["tip_deflection"]  # fmt: skip
C_QDOT, C_FRIC, C_NW, C_NV = _C["qdot"], _C["friction"], _C["norm_W"], _C["norm_V"]

STOPS = {
    WEIGHTS: Explanation("The network weights grew without bound at t = {t} s.",
                         culprits="F G kappa Lambda alpha"),
    TOO_FAST: Explanation(
        f"The hub turned more than {MAX_ANGLE:g} rad at t = {{t}} s: the loop is unstable.",
        "Reset, then lower {lower}, or the fast-loop gains KpF.",
        culprits="Kv Ki Lambda F G plant.K_a Kz KpF KdF",
    ),
    BENDING: Explanation(
        f"The beam bent more than {MAX_DEFLECTION:g} m at the tip at t = {{t}} s: the "
        "flexible modes are unstable.",
        "Reset, then lower {lower} or the fast-loop gains KpF and KdF.",
        culprits="KpF KdF F G Kz Kv Lambda Ki plant.K_a Zm",
    ),
    NONFINITE: Explanation("The simulation produced a non-finite number at t = {t} s.",
                           culprits="F G KpF KdF Kv Ki Lambda Kz plant.K_a"),
}  # fmt: skip


# nogil: the server steps sessions on worker threads, which then really run in parallel.
@njit(cache=True, error_model="numpy", nogil=True)
def _advance_kernel(
    n, k0, dt, substeps, every, p, Minv, D, K, slope, qd_b, qdd_b, qddd_b, x, cs, W, V, dWp,
    dVp, out,
):  # fmt: skip
    """Advance n rows from row k0; returns (rows done, reason). x (8,), cs (N_CS,),
    W (11, 1), V (6, 10), dWp/dVp the previous right-hand sides of (35); out (n, cols)."""
    h = dt / substeps
    Ts = dt * every
    L = p[_P_L]
    n_hid = V.shape[1]
    x_bar = np.empty(N_INPUTS + 1)
    z = np.empty(n_hid)
    s = np.empty(n_hid)
    ds = np.empty(n_hid)
    s_bar = np.empty(n_hid + 1)
    dW = np.empty(W.shape)
    dV = np.empty(V.shape)
    k1 = np.empty(8)
    k2 = np.empty(8)
    k3 = np.empty(8)
    k4 = np.empty(8)
    xt = np.empty(8)
    kind = int(p[_P_KIND])
    extra = p[_P_EXTRA] > 0.5
    b_h, F_c, F_e, eps = p[_P_BH], p[_P_FC], p[_P_FE], p[_P_EPS]
    g = p[_P_GAINS : _P_GAINS + N_GAINS]
    for i in range(n):
        k = k0 + i
        qd, qd_dot, qd_ddot = qd_b[i, 0], qdd_b[i, 0], qddd_b[i, 0]
        if k % every == 0 and not control_sample(
            kind, k == 0, x[0], x[1] / L, x[2] / L, qd, qd_dot, qd_ddot, Ts, g, MAX_WEIGHT_NORM,
            cs, W, V, dWp, dVp, slope, x_bar, z, s, ds, s_bar, dW, dV,
        ):  # fmt: skip
            return i, WEIGHTS
        torque = p[_P_KA] * cs[CS_U]
        row = out[i]
        row[0] = k * dt
        row[C_Q] = x[0]
        row[C_QD] = qd
        row[C_E] = qd - x[0]
        row[C_R] = cs[CS_R]
        row[C_TAU] = cs[CS_U]
        row[C_TORQUE] = torque
        row[C_UF] = cs[CS_UF]
        row[C_HHAT] = cs[CS_HHAT]
        row[C_QF] = x[1] / L
        row[C_QF + 1] = x[2] / L
        for j in range(3):
            row[C_DELTA + j] = x[1 + j]
        row[C_TIP] = x[1] + x[2] + x[3]
        row[C_QDOT] = x[4]
        row[C_FRIC] = hub_friction(x[4], b_h, F_c, F_e, eps, extra)
        row[C_NW] = cs[CS_NW]
        row[C_NV] = cs[CS_NV]
        for _ in range(substeps):
            rk4_step(x, torque, h, Minv, D, K, b_h, F_c, F_e, eps, extra, k1, k2, k3, k4, xt)
        for j in range(8):
            if not np.isfinite(x[j]):
                return i + 1, NONFINITE
        if abs(x[0]) > MAX_ANGLE:
            return i + 1, TOO_FAST
        if abs(x[1]) + abs(x[2]) + abs(x[3]) > MAX_DEFLECTION:
            return i + 1, BENDING
    return n, OK


class FlexibleLinkSimulation(Simulation):
    """Live/batch simulation of paper 002: one flexible link, one controller.

    ``controller``: "pd", "pid" or "nn"; ``values``: parameter path -> value for any path
    of ``TABLE`` that applies to that controller (the rest keep the paper's defaults; for
    the NN, F, G, kappa and robust not given come from ``controller.gains``). The live
    parameters are the live paths of ``TABLE`` plus the reference's fields
    (``reference.amplitude``, ``reference.omega``, ...).
    """

    TABLE = TABLE
    STOPS = STOPS

    def __init__(
        self,
        name: str = "nn",
        controller: str = "nn",
        values: Mapping[str, Any] | None = None,
        reference: Reference | None = None,
        dt: float = 1e-3,
        seed: int = 0,
    ) -> None:
        super().__init__(name, dt, seed)
        if controller not in KINDS:
            raise ParameterError(f"controller.kind: expected pd, pid or nn, got {controller!r}")
        self.kind = controller
        given = dict(values or {})
        gains = given.get("controller.gains", TABLE.default("controller.gains"))
        if gains not in GAIN_SETS:
            raise ParameterError(f"controller.gains: expected one of {', '.join(GAIN_SETS)}")
        preset = {f"controller.{k}": v for k, v in GAIN_SETS[gains].items()}
        self.values = v = TABLE.resolve({**preset, **given})
        self.reference = reference or Sinusoid(
            np.array([0.05]), np.array([math.pi]), np.array([0.0]), np.array([0.0])
        )
        every = v["Ts"] / self.dt
        if abs(every - round(every)) > 1e-9 or round(every) < 1:
            raise ParameterError(f"Ts = {v['Ts']} s must be a whole multiple of dt = {dt} s")
        if int(v["substeps"]) < 1:
            raise ParameterError(f"substeps must be >= 1, got {v['substeps']!r}")
        self.substeps = int(v["substeps"])
        self.every = int(round(every))
        self.Ts = self.every * self.dt
        self.exaggeration = float(v["view.exaggeration"])
        self.plant = FlexibleLinkParams(
            J_h=v["plant.J_h"], K_a=v["plant.K_a"], damping_ratios=(v["plant.damping_ratio"],) * 3,
            b_h=v["friction.b_h"], F_c=v["friction.F_c"], F_e=v["friction.F_e"],
        )  # fmt: skip
        self._build_matrices()
        self._p = np.zeros(_N_P)
        self._p[: LAYOUT.size] = LAYOUT.pack(v)
        self._p[_P_KIND] = KINDS[controller]
        self._p[_P_EPS], self._p[_P_L] = self.plant.eps_v, self.plant.length
        self._alpha = float(v["controller.alpha"])
        self._slope = slopes(self._alpha, N_HIDDEN)
        self._define_signals(SIGNALS)
        self._register_parameters()
        self._view = LinkView(self.plant)
        self.bodies = link_bodies(self.plant)
        self._restart()

    def _build_matrices(self) -> None:
        M, D, K = system_matrices(self.plant)
        self._Minv = np.ascontiguousarray(np.linalg.inv(M))
        self._D, self._K = D, K

    # -- state ----------------------------------------------------------------------
    def _restart(self) -> None:
        self.x = np.zeros(8)
        self._cs = np.zeros(N_CS)
        self.W = np.zeros((N_HIDDEN + 1, 1))
        self.V = np.zeros((N_INPUTS + 1, N_HIDDEN))
        self._dW_prev = np.zeros_like(self.W)
        self._dV_prev = np.zeros_like(self.V)

    def _advance(self, n: int, out: np.ndarray) -> tuple[int, int]:
        q_d, qd_dot, qd_ddot = self.reference.evaluate(self._times(n))
        k, reason = _advance_kernel(
            n, self.steps_done, self.dt, self.substeps, self.every, self._p, self._Minv,
            self._D, self._K, self._slope,
            np.ascontiguousarray(q_d, dtype=np.float64),
            np.ascontiguousarray(qd_dot, dtype=np.float64),
            np.ascontiguousarray(qd_ddot, dtype=np.float64),
            self.x, self._cs, self.W, self.V, self._dW_prev, self._dV_prev, out,
        )  # fmt: skip
        return int(k), int(reason)

    def to_lower(self) -> str:
        return {"nn": "the learning rates F and G", "pid": "the gains Kv and Ki"}.get(
            self.kind, "the gain Kv"
        )

    # -- parameters -----------------------------------------------------------------
    def _register_parameters(self) -> None:
        kernel = [p for p in LAYOUT.offset if TABLE[p].applies_to(self.kind)]
        self.bind_slots(LAYOUT, self._p, kernel)
        self.bind("plant.J_h", lambda: self.plant.J_h, self._set_J_h)
        if self.kind == "nn":
            self.bind("controller.alpha", lambda: self._alpha, self._set_alpha)
        self.bind("view.exaggeration", lambda: self.exaggeration,
                  lambda x: setattr(self, "exaggeration", x))  # fmt: skip
        for fname in ("amplitude", "omega", "phase", "offset", "initial"):
            if hasattr(self.reference, fname):
                unit = "rad/s" if fname == "omega" else "rad"
                self._add_parameter(attribute_parameter(
                    self.reference, fname, f"reference.{fname}", "vector", -100.0, 100.0, unit,
                    f"reference {fname}", 1))  # fmt: skip

    def _set_alpha(self, v: float) -> None:
        self._alpha = v
        self._slope[:] = slopes(v, N_HIDDEN)

    def _set_J_h(self, v: float) -> None:
        self.plant = dataclasses.replace(self.plant, J_h=v)
        self._build_matrices()

    # -- 3D -------------------------------------------------------------------------
    def body_poses(self) -> np.ndarray:
        q_d = float(self.reference.evaluate(np.array([self.t]))[0][0, 0])
        return self._view.poses(self.x[0], self.x[1:4], q_d, self.exaggeration)
