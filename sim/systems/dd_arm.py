"""Paper 003 closed loop: the 3-DOF DD arm with a 4.7 kg load that comes and goes, under
computed torque ("ct"), the CT-like adaptive FLS ("fls") or sliding mode + NN ("smnn").

Plant: sim/plants/dd_arm.py, eq. (1) with friction (10); controllers:
sim/controllers/dd_arm_control.py, (6)-(9), (18)-(29), (30)-(57).  SPEC.md section 4.

One kernel step is one controller sample Ts (1 ms [A]); inside it the plant takes
``substeps`` = 4 semi-implicit steps of dt = Ts/4 [SPEC 0] with the torque held (ZOH):
  1. measure: theta (optionally quantised to 2 pi / 2^16 [A]); theta_d by backward
     difference of the measured positions over Ts [P/A];
  2. controller torque, clipped to the motor limits (220, 160, 60) N m [P];
  3. per substep: v_free = v + dt M^-1 (T - h - G), then the exact set-valued friction
     update of sim/friction.py (model "coulomb_viscous": |F| = L_f + b |v|, the sign
     set-valued at the end of the step, so a joint holding less than L_f stays at rest
     instead of creeping; SPEC 0 allows this instead of tanh(v/1e-2)); q += dt v.
The load is attached or released at the start of a sample (a step in the link-3 inertia;
the paper attaches it at standstill [P], on the schedule of SPEC 4(c) [A]).
Row k holds the signals at t_k; tau is the torque acting over [t_k, t_k + Ts).
Tip error (11): |FK(theta_r) - FK(theta)| in mm.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial

import numpy as np
from numba import njit

from sim.approximators.fuzzy import N_RULES, RULES, RULES_PER_JOINT
from sim.controllers.dd_arm_control import (
    N_HIDDEN,
    N_INPUT,
    computed_torque,
    fuzzy_ct_joint,
    smnn_joint,
)
from sim.friction import COULOMB_VISCOUS, friction_magnitude, set_valued_velocity_update
from sim.plants.dd_arm import (
    N_WORK,
    TORQUE_LIMIT,
    DDArmParams,
    DDFriction,
    frames,
    mass_matrix,
    rnea,
    tip_position,
)
from sim.plants.dd_arm import PEDESTAL as _PEDESTAL
from sim.simulate import (
    Body,
    Divergence,
    Parameter,
    ParameterError,
    Simulation,
    array_flag,
    array_vector,
)

KINDS = {"ct": 0, "fls": 1, "smnn": 2}
LOAD_MODES = ("schedule", "on", "off")
RESOLVER_STEP = 2.0 * np.pi / 2**16  # [rad] 16-bit resolver [A]

# -- reference and load schedule (SPEC 4(c)) -------------------------------------------


@dataclass
class PointToPoint:
    """Point-to-point moves, the same for all joints [P] (Fig. 2), trapezoidal velocity
    with a constant-velocity part [P]; numbers [A] (SPEC 4(c)).

    q_c : (3,) start position [rad]; amplitude : (3,) [rad]; a_max [rad/s^2];
    v_max [rad/s]; starts : move start times [s], alternating out (0 -> A) and back.
    With the defaults: 0.2 s acceleration, 0.55 s cruise, 0.2 s deceleration.
    """

    q_c: np.ndarray = field(default_factory=lambda: np.full(3, -0.75))
    amplitude: np.ndarray = field(default_factory=lambda: np.full(3, 1.5))
    a_max: float = 10.0
    v_max: float = 2.0
    starts: tuple[float, ...] = (1.0, 5.0, 9.0, 13.0, 17.0, 21.0)

    def move_time(self) -> float:
        A = float(np.max(np.abs(self.amplitude)))
        vp = min(self.v_max, np.sqrt(A * self.a_max))
        return vp / self.a_max * 2 + max(0.0, A / vp - vp / self.a_max)

    def _profile(self, tau: np.ndarray):
        """Normalised s(tau) in [0, 1] with rates, time-scaled so that every joint
        finishes together (the joint with the largest amplitude sets the timing)."""
        A = float(np.max(np.abs(self.amplitude)))
        if A == 0.0:
            z = np.zeros_like(tau)
            return z, z, z
        a, vp = self.a_max, min(self.v_max, np.sqrt(A * self.a_max))
        ta = vp / a
        tc = max(0.0, A / vp - ta)
        T = 2 * ta + tc
        tau = np.clip(tau, 0.0, T)
        s = np.where(
            tau < ta,
            0.5 * a * tau**2,
            np.where(
                tau < ta + tc, 0.5 * a * ta**2 + vp * (tau - ta), A - 0.5 * a * (T - tau) ** 2
            ),
        )
        sd = np.where(tau < ta, a * tau, np.where(tau < ta + tc, vp, a * (T - tau)))
        sdd = np.where(tau < ta, a, np.where(tau < ta + tc, 0.0, -a))
        sdd = np.where(tau >= T, 0.0, sdd)
        sd = np.where(tau >= T, 0.0, sd)
        return s / A, sd / A, sdd / A

    def evaluate(self, t: np.ndarray):
        """(q_r, qd_r, qdd_r), each (T, 3), at times t : (T,) [s]."""
        t = np.asarray(t, dtype=float)
        starts = np.asarray(self.starts, dtype=float)
        idx = np.searchsorted(starts, t, side="right") - 1
        started = idx >= 0
        tau = np.where(started, t - starts[np.maximum(idx, 0)], 0.0)
        s, sd, sdd = self._profile(tau)
        s, sd, sdd = (np.where(started, x, 0.0) for x in (s, sd, sdd))
        back = (idx % 2 == 1) & started
        sgn = np.where(back, -1.0, 1.0)
        base = np.where(back, 1.0, 0.0)
        A = np.asarray(self.amplitude, dtype=float)[None, :]
        q = np.asarray(self.q_c, dtype=float)[None, :] + A * (base + sgn * s)[:, None]
        return q, A * (sgn * sd)[:, None], A * (sgn * sdd)[:, None]


@dataclass
class LoadSchedule:
    """The 4.7 kg load [P]: attached/released at the ``events`` times (attach first) [A:
    3, 11, 19 s, in dwells]; mode "schedule" | "on" (always) | "off" (never)."""

    events: tuple[float, ...] = (3.0, 11.0, 19.0)
    mode: str = "schedule"

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """(T,) int64, 1 while the load is attached."""
        if self.mode == "on":
            return np.ones(len(t), dtype=np.int64)
        if self.mode == "off":
            return np.zeros(len(t), dtype=np.int64)
        n = np.searchsorted(np.asarray(self.events, dtype=float), t, side="right")
        return (n % 2).astype(np.int64)


# -- configuration ---------------------------------------------------------------------


@dataclass
class DDControllerConfig:
    """One of paper 003's controllers with the paper's parameters [P] by default.

    kind: "ct" | "fls" | "smnn".  Kp [1/s^2], Kv [1/s] : (3,) (the kind's defaults if
    None).  CT: model errors (SPEC 4(b).1 [A]) as scale factors; friction_comp = F_hat.
    FLS: M_bar (3,) [kg m^2]; alpha, a1, a2 (3,); X = (1.5 rad, 6 rad/s, 50 rad/s^2),
    sigma = X/2, b = 2 [A]; P(0) ~ U(-p0, p0) [A].  SM-NN: M_hat (3,), d (3,) [1/s];
    eta1, eta2 (3,), eta_h (3,) (the joint's rate [A]); clamps [A]; W(0) ~ U(-1, 1) [P].
    """

    kind: str = "fls"
    Kp: np.ndarray | None = None
    Kv: np.ndarray | None = None
    # CT
    m2_scale: float = 0.85
    c2_scale: float = 0.90
    m3_scale: float = 0.85
    I2_scale: float = 0.8
    armature_scale: float = 0.5
    friction_comp: bool = True
    # FLS
    M_bar: np.ndarray = field(default_factory=lambda: np.array([3.5, 2.5, 0.13]))
    alpha: np.ndarray = field(default_factory=lambda: np.ones(3))
    a1: np.ndarray = field(default_factory=lambda: np.array([44.0, 50.0, 7.0]))
    a2: np.ndarray = field(default_factory=lambda: np.array([0.7, 1.0, 0.2]))
    X: np.ndarray = field(default_factory=lambda: np.array([1.5, 6.0, 50.0]))
    sigma_ratio: float = 0.5
    slope: float = 2.0
    adapt: bool = True
    p0: float = 0.01
    # SM-NN
    d: np.ndarray = field(default_factory=lambda: np.array([15.0, 23.0, 20.0]))
    eta1: np.ndarray = field(default_factory=lambda: np.array([4e-7, 6e-6, 6e-6]))
    eta2: np.ndarray = field(default_factory=lambda: np.array([4e-7, 6e-6, 6e-6]))
    eta_h: np.ndarray = field(default_factory=lambda: np.array([4e-7, 6e-6, 6e-6]))
    N1_max: np.ndarray = field(default_factory=lambda: np.full(3, 6.0))
    N2_max: np.ndarray = field(default_factory=lambda: np.array([60.0, 60.0, 250.0]))
    learn: bool = True
    nn: bool = True


DEFAULT_GAINS = {  # [P]; CT's second "Kp" list is K_v (critical damping (9)) [R]
    "ct": (np.array([100.0, 300.0, 900.0]), np.array([20.0, 35.0, 60.0])),
    "fls": (np.array([1000.0, 2400.0, 1200.0]), np.array([64.0, 98.0, 70.0])),
    "smnn": (np.array([115.0, 150.0, 180.0]), np.array([25.0, 40.0, 20.0])),
}


@dataclass
class DDPlantConfig:
    """True plant: arm, friction (10), motor limits [N m], load mass [kg] and position
    r_load [m] on the forearm (0.15 default, 0.40 = the tip, a stress case) [A]."""

    arm: DDArmParams = field(default_factory=DDArmParams)
    friction: DDFriction = field(default_factory=DDFriction)
    torque_limit: np.ndarray = field(default_factory=lambda: TORQUE_LIMIT.copy())
    load_mass: float = 4.7
    r_load: float = 0.15
    quantization: bool = False


# -- kernel ----------------------------------------------------------------------------

# float parameter vector layout (three entries for the vector ones)
_KIND, _SUB, _QUANT, _QSTEP, _ADAPT, _LEARN, _NN, _FCOMP, _SIGR, _SLOPE = range(10)
_V = 10
(
    _KP,
    _KV,
    _MB,
    _ALPHA,
    _A1,
    _A2,
    _X,
    _D,
    _ETA1,
    _ETA2,
    _ETAH,
    _N1,
    _N2,
    _TLIM,
    _FB,
    _FL,
    _HB,
    _HL,
) = (_V + 3 * i for i in range(18))
_N_P = _V + 3 * 18

OK, NONFINITE, TOO_FAST, WEIGHTS = 0, 1, 2, 3
MAX_SPEED = 50.0  # [rad/s] the motors reach 6 rad/s [P]; far beyond that the loop is lost
MAX_WEIGHT = 1e6

SIGNALS = [
    ("q", 3, "rad", ("joint 1", "joint 2", "joint 3"), "joint angles"),
    ("qdot", 3, "rad/s", ("joint 1", "joint 2", "joint 3"), "joint velocities"),
    ("q_r", 3, "rad", ("joint 1", "joint 2", "joint 3"), "reference angles"),
    ("e", 3, "rad", ("joint 1", "joint 2", "joint 3"), "joint error theta_r - theta (5)"),
    ("tip_error", 1, "mm", ("|p_r - p|",), "tip position error (11)"),
    ("tau", 3, "N m", ("joint 1", "joint 2", "joint 3"), "motor torque (after the limits)"),
    ("load", 1, "", ("load on",), "1 while the 4.7 kg load is attached"),
    (
        "tau_load",
        3,
        "N m",
        ("joint 1", "joint 2", "joint 3"),
        "gravity torque of the attached load (0 when off)",
    ),
    ("w_hat", 3, "N m", ("joint 1", "joint 2", "joint 3"), "FLS output w_hat (20)"),
    (
        "tau_nominal",
        3,
        "N m",
        ("joint 1", "joint 2", "joint 3"),
        "nominal torque M_bar th_dd_c (18)",
    ),
    ("xi2", N_RULES, "", tuple(f"R{i + 1}" for i in range(N_RULES)), "joint-2 rule activations"),
    ("P2", N_RULES, "N m", tuple(f"R{i + 1}" for i in range(N_RULES)), "joint-2 consequents"),
    (
        "nn_out",
        6,
        "",
        ("N1 joint 1", "N2 joint 1", "N1 joint 2", "N2 joint 2", "N1 joint 3", "N2 joint 3"),
        "NN outputs N_k1 [rad/s], N_k2 [rad/s^2] (46)",
    ),
    ("sigma", 3, "rad/s^2", ("joint 1", "joint 2", "joint 3"), "switching function (56)"),
]
_COL = {}
_c = 1
for _name, _w, *_ in SIGNALS:
    _COL[_name] = _c
    _c += _w
_NCOL = _c


@njit(cache=True, error_model="numpy", nogil=True)
def _advance_kernel(
    n,
    k0,
    Ts,
    p,
    geo,
    links_true,
    arm_true,
    links_hat,
    arm_hat,
    rules,
    nrules,
    qr_blk,
    vr_blk,
    ar_blk,
    load_blk,
    q,
    v,
    qm_prev,
    sig_prev,
    status,
    P,
    Wh,
    Wo,
    out,
):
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
    w = np.empty((N_WORK, 3))
    zc = np.empty((3, 3))
    M = np.empty((3, 3))
    Minv_b = np.empty(3)
    bias = np.empty(3)
    tau = np.zeros(3)
    qm = np.empty(3)
    vm = np.empty(3)
    e = np.empty(3)
    ed = np.empty(3)
    acc_c = np.empty(3)
    w_hat = np.zeros(3)
    nominal = np.zeros(3)
    sig = np.zeros(3)
    nn = np.zeros(6)
    mu = np.empty((3, 3))
    xi = np.zeros((3, 15))
    vin = np.empty(3)
    o = np.empty(N_HIDDEN)
    Nk = np.empty(2)
    v_free = np.empty(3)
    v_new = np.empty(3)
    bound = np.empty(3)
    impulse = np.empty(3)
    wf = np.empty((7, 3))
    wi = np.empty((2, 3), dtype=np.int64)
    fp = np.zeros(5)
    zero3 = np.zeros(3)
    G0 = np.empty(3)
    G1 = np.empty(3)
    pr = np.empty(3)
    pt = np.empty(3)
    X = p[_X : _X + 3]
    sig_w = np.empty(3)
    for j in range(3):
        sig_w[j] = p[_SIGR] * X[j]
    for i in range(n):
        qr = qr_blk[i]
        vr = vr_blk[i]
        ar = ar_blk[i]
        loaded = load_blk[i]
        links = links_true[loaded]
        # 1. measurement
        for j in range(3):
            if p[_QUANT] > 0.5:
                qm[j] = np.floor(q[j] / p[_QSTEP] + 0.5) * p[_QSTEP]
            else:
                qm[j] = q[j]
            vm[j] = (qm[j] - qm_prev[j]) / Ts
            e[j] = qr[j] - qm[j]
            ed[j] = vr[j] - vm[j]
        # 2. controller
        if kind == 0:
            computed_torque(
                links_hat,
                arm_hat,
                d1,
                a2,
                g,
                p[_HB : _HB + 3],
                p[_HL : _HL + 3],
                qm,
                vm,
                qr,
                vr,
                ar,
                p[_KP : _KP + 3],
                p[_KV : _KV + 3],
                acc_c,
                tau,
                w,
            )
            if p[_FCOMP] < 0.5:
                for j in range(3):
                    tau[j] -= p[_HB + j] * vm[j] + p[_HL + j] * np.sign(vm[j])
        elif kind == 1:
            for j in range(3):
                tau[j], w_hat[j], nominal[j] = fuzzy_ct_joint(
                    qm[j],
                    vm[j],
                    e[j],
                    ed[j],
                    ar[j],
                    p[_MB + j],
                    p[_KP + j],
                    p[_KV + j],
                    P[j],
                    nrules[j],
                    rules,
                    X,
                    sig_w,
                    p[_SLOPE],
                    p[_ALPHA + j],
                    p[_A1 + j],
                    p[_A2 + j],
                    p[_ADAPT] > 0.5,
                    mu,
                    xi[j],
                )
        else:
            for j in range(3):
                sig[j] = -(p[_KP + j] * e[j] + p[_KV + j] * ed[j])  # actual - desired (56)
                sdot = (sig[j] - sig_prev[j]) / Ts
                tau[j] = smnn_joint(
                    qm[j],
                    vm[j],
                    qr[j],
                    vr[j],
                    ar[j],
                    sig[j],
                    sdot,
                    p[_MB + j],
                    p[_KP + j],
                    p[_KV + j],
                    p[_D + j],
                    Wh[j],
                    Wo[j],
                    p[_ETA1 + j],
                    p[_ETA2 + j],
                    p[_ETAH + j],
                    p[_N1 + j],
                    p[_N2 + j],
                    p[_LEARN] > 0.5,
                    p[_NN] > 0.5,
                    vin,
                    o,
                    Nk,
                )
                nn[2 * j] = Nk[0]
                nn[2 * j + 1] = Nk[1]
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
            row[1 + j] = q[j]
            row[4 + j] = v[j]
            row[7 + j] = qr[j]
            row[10 + j] = qr[j] - q[j]
            row[14 + j] = tau[j]
            row[18 + j] = (G1[j] - G0[j]) * loaded
            row[21 + j] = w_hat[j]
            row[24 + j] = nominal[j]
            row[57 + 2 * j] = nn[2 * j]
            row[58 + 2 * j] = nn[2 * j + 1]
            row[63 + j] = sig[j]
        row[13] = 1e3 * np.sqrt((pr[0] - pt[0]) ** 2 + (pr[1] - pt[1]) ** 2 + (pr[2] - pt[2]) ** 2)
        row[17] = float(loaded)
        for r in range(15):
            row[27 + r] = xi[1, r]
            row[42 + r] = P[1, r]
        finite = True
        for c in range(out.shape[1]):
            if not np.isfinite(row[c]):
                finite = False
        if not finite:
            return i, NONFINITE
        wmax = 0.0
        for j in range(3):
            for r in range(15):
                wmax = max(wmax, abs(P[j, r]))
            for a in range(N_HIDDEN):
                for b in range(N_INPUT):
                    wmax = max(wmax, abs(Wh[j, a, b]))
                wmax = max(wmax, abs(Wo[j, 0, a]), abs(Wo[j, 1, a]))
        if wmax > MAX_WEIGHT:
            return i, WEIGHTS

        # 4. plant: substeps with the torque held
        for _ in range(nsub):
            mass_matrix(links, arm_true, d1, a2, q, M, w, zc)
            rnea(links, arm_true, d1, a2, g, q, v, zero3, bias, w)
            for j in range(3):
                Minv_b[j] = tau[j] - bias[j]
                fp[0] = p[_FL + j]
                fp[2] = p[_FB + j]
                bound[j] = dt * friction_magnitude(COULOMB_VISCOUS, fp, abs(v[j]))
            _solve3(M, Minv_b, v_free)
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


@njit(cache=True, error_model="numpy")
def _solve3(M, b, x):
    """x = M^-1 b for the SPD (3, 3) M (Cholesky)."""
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


_EXPECTED = {"tip_error": 13, "load": 17, "xi2": 27, "P2": 42, "nn_out": 57, "sigma": 63}
assert all(_COL[k] == v for k, v in _EXPECTED.items()) and _NCOL == 66, "kernel row layout"


# -- the Simulation --------------------------------------------------------------------


class DDArmSimulation(Simulation):
    """Live/batch simulation of paper 003's DD arm under one controller.

    ``sim.dt`` is the controller sample Ts (one row per sample); the plant integrates
    ``substeps`` steps of Ts/substeps inside it.  Parameters: controller.* (gains and
    the kind's laws), load.mode / load.mass / load.r_load, plant.torque_limit,
    plant.friction_b / plant.friction_Lf, sensor.quantization.
    """

    def __init__(
        self,
        name: str = "fls",
        controller: DDControllerConfig | None = None,
        plant: DDPlantConfig | None = None,
        reference: PointToPoint | None = None,
        load: LoadSchedule | None = None,
        dt: float = 1e-3,
        substeps: int = 4,
        seed: int = 0,
    ) -> None:
        super().__init__(name, dt, seed)
        self.controller = c = controller or DDControllerConfig()
        self.plant = plant or DDPlantConfig()
        self.reference = reference or PointToPoint()
        self.load = load or LoadSchedule()
        if c.kind not in KINDS:
            raise ParameterError(f"controller.kind: expected one of {', '.join(KINDS)}")
        if self.load.mode not in LOAD_MODES:
            raise ParameterError(f"load.mode: expected one of {', '.join(LOAD_MODES)}")
        if not 1 <= int(substeps) <= 64:
            raise ParameterError(f"substeps: expected 1..64, got {substeps}")
        arm = self.plant.arm
        self._geo = np.array([arm.d1, arm.a2, arm.a3, arm.g])
        self._arm_true = arm.armature_array()
        self._links_true = np.empty((2, 3, 10))
        kp, kv = DEFAULT_GAINS[c.kind]
        p = self._p = np.zeros(_N_P)
        p[_KIND] = KINDS[c.kind]
        p[_SUB] = int(substeps)
        p[_QUANT] = float(self.plant.quantization)
        p[_QSTEP] = RESOLVER_STEP
        p[_ADAPT], p[_LEARN], p[_NN] = float(c.adapt), float(c.learn), float(c.nn)
        p[_FCOMP] = float(c.friction_comp)
        p[_SIGR], p[_SLOPE] = c.sigma_ratio, c.slope
        for idx, val in (
            (_KP, kp if c.Kp is None else c.Kp),
            (_KV, kv if c.Kv is None else c.Kv),
            (_MB, c.M_bar),
            (_ALPHA, c.alpha),
            (_A1, c.a1),
            (_A2, c.a2),
            (_X, c.X),
            (_D, c.d),
            (_ETA1, c.eta1),
            (_ETA2, c.eta2),
            (_ETAH, c.eta_h),
            (_N1, c.N1_max),
            (_N2, c.N2_max),
            (_TLIM, self.plant.torque_limit),
            (_FB, self.plant.friction.b),
            (_FL, self.plant.friction.Lf),
            (_HB, self.plant.friction.b),
            (_HL, self.plant.friction.Lf),
        ):
            p[idx : idx + 3] = np.asarray(val, dtype=float)
        self._load_mass = float(self.plant.load_mass)
        self._r_load = float(self.plant.r_load)
        self._update_links()
        self._model_scales = {
            "m2_scale": c.m2_scale,
            "c2_scale": c.c2_scale,
            "m3_scale": c.m3_scale,
            "I2_scale": c.I2_scale,
            "armature_scale": c.armature_scale,
        }
        self._update_hat()
        self._rules = RULES.copy()
        self._nrules = RULES_PER_JOINT.copy()
        self._define_signals([s for s in SIGNALS])
        self._register_parameters()
        self.bodies = _bodies(self.plant.arm, self.reference)
        self._restart()

    # -- models -----------------------------------------------------------------------
    def _update_links(self) -> None:
        arm = self.plant.arm
        self._links_true[0] = arm.links()
        self._links_true[1] = arm.links(self._load_mass, self._r_load)

    def _update_hat(self) -> None:
        s = self._model_scales
        hat = self.plant.arm.perturbed(
            s["m2_scale"], s["c2_scale"], s["m3_scale"], s["I2_scale"], s["armature_scale"]
        )
        self._links_hat = hat.links()
        self._arm_hat = hat.armature_array()

    # -- state ------------------------------------------------------------------------
    def _restart(self) -> None:
        q_r, _, _ = self.reference.evaluate(np.zeros(1))
        self.q = q_r[0].copy()  # at rest on the reference [A]
        self.qdot = np.zeros(3)
        self._qm_prev = self.q.copy()
        self._sig_prev = np.zeros(3)
        self._status = np.zeros(3, dtype=np.int64)
        rng = np.random.default_rng(self.seed)
        c = self.controller
        # [A] "very small random values" for the consequents; [P] U(-1, 1) NN weights.
        self.P = rng.uniform(-c.p0, c.p0, size=(3, N_RULES))
        for j in range(3):
            self.P[j, RULES_PER_JOINT[j] :] = 0.0
        self.Wh = rng.uniform(-1.0, 1.0, size=(3, N_HIDDEN, N_INPUT))
        self.Wo = rng.uniform(-1.0, 1.0, size=(3, 2, N_HIDDEN))

    def _advance(self, n: int, out: np.ndarray) -> tuple[int, int]:
        t = (self.steps_done + np.arange(n)) * self.dt
        q_r, v_r, a_r = self.reference.evaluate(t)
        load = self.load.evaluate(t)
        k, reason = _advance_kernel(
            n,
            self.steps_done,
            self.dt,
            self._p,
            self._geo,
            self._links_true,
            self._arm_true,
            self._links_hat,
            self._arm_hat,
            self._rules,
            self._nrules,
            np.ascontiguousarray(q_r),
            np.ascontiguousarray(v_r),
            np.ascontiguousarray(a_r),
            load,
            self.q,
            self.qdot,
            self._qm_prev,
            self._sig_prev,
            self._status,
            self.P,
            self.Wh,
            self.Wo,
            out,
        )
        return int(k), int(reason)

    def _explain(self, reason: int, t: float) -> Divergence:
        kind = int(self._p[_KIND])
        lower = {
            0: "the gains Kp and Kv",
            1: "the adaptation rate alpha (or a1, a2)",
            2: "the learning rates eta1, eta2, eta_h",
        }[kind]
        if reason == WEIGHTS:
            return Divergence(
                t,
                f"The adaptive parameters grew without bound at t = {t:.3f} s.",
                f"Reset, then lower {lower}.",
            )
        if reason == TOO_FAST:
            return Divergence(
                t,
                f"A joint spun faster than {MAX_SPEED:g} rad/s at t = {t:.3f} s "
                "(the motors reach 6 rad/s): the loop is unstable.",
                f"Reset, then lower {lower}.",
            )
        return Divergence(
            t,
            f"The simulation produced a non-finite number at t = {t:.3f} s.",
            f"Reset, then lower {lower}.",
        )

    # -- parameters -------------------------------------------------------------------
    def _register_parameters(self) -> None:
        p = self._p
        add = self._add_parameter
        kind = int(p[_KIND])
        joints = "per joint (3 values, or one for all)"

        def vec(idx, path, lo, hi, unit, doc):
            add(array_vector(p, idx, 3, path, lo, hi, unit, f"{doc}, {joints}"))

        def flag(idx, path, doc):
            add(array_flag(p, idx, path, doc))

        vec(_KP, "controller.Kp", 0.0, 1e5, "1/s^2", "position gain Kp")
        vec(_KV, "controller.Kv", 1e-3, 1e3, "1/s", "velocity gain Kv")
        if kind == 0:
            flag(_FCOMP, "controller.friction_comp", "friction model F_hat (10) in CT")
            for key, doc in (
                ("m2_scale", "link-2 mass"),
                ("c2_scale", "link-2 COM distance"),
                ("m3_scale", "link-3 mass"),
                ("I2_scale", "link-2 inertia"),
                ("armature_scale", "rotor inertias"),
            ):
                add(Parameter(f"controller.model.{key}", "float",
                              partial(self._model_scales.__getitem__, key),
                              partial(self._set_scale, key), 0.0, 3.0, "",
                              f"CT model {doc} / true (1 = exact)"))  # fmt: skip
        if kind == 1:
            vec(_MB, "controller.M_bar", 1e-3, 100.0, "kg m^2", "average inertia M_bar (18)")
            vec(_ALPHA, "controller.alpha", 0.0, 100.0, "", "adaptation rate alpha (26)")
            vec(_A1, "controller.a1", 0.0, 1e4, "N m/rad", "position weight a1 (27)")
            vec(_A2, "controller.a2", 0.0, 1e3, "N m s/rad", "velocity weight a2 (27)")
            flag(_ADAPT, "controller.adapt", "adaptation (26) on (off = frozen consequents)")
        if kind == 2:
            vec(_MB, "controller.M_hat", 1e-3, 100.0, "kg m^2", "average inertia M_hat (55)")
            vec(_D, "controller.d", 0.0, 1e3, "1/s", "sliding-surface decay d (33)")
            vec(_ETA1, "controller.eta1", 0.0, 1e-3, "", "learning rate of output N1 (57)")
            vec(_ETA2, "controller.eta2", 0.0, 1e-3, "", "learning rate of output N2 (57)")
            vec(_ETAH, "controller.eta_h", 0.0, 1e-3, "", "hidden-layer learning rate")
            flag(_LEARN, "controller.learn", "NN learning on")
            flag(_NN, "controller.nn", "NN on (off = plain continuous sliding mode)")
        vec(_TLIM, "plant.torque_limit", 0.0, 1e3, "N m", "motor torque limit")
        vec(_FB, "plant.friction_b", 0.0, 50.0, "N m s/rad", "true viscous friction b (10)")
        vec(_FL, "plant.friction_Lf", 0.0, 50.0, "N m", "true Coulomb friction L_f (10)")
        flag(_QUANT, "sensor.quantization", "16-bit resolver quantisation of the positions")
        add(
            Parameter(
                "load.mode",
                "choice",
                lambda: self.load.mode,
                lambda v: setattr(self.load, "mode", v),
                choices=LOAD_MODES,
                doc="load on the schedule, always on, or never",
            )
        )
        add(
            Parameter(
                "load.mass",
                "float",
                lambda: self._load_mass,
                lambda v: self._set_load(v, self._r_load),
                0.0,
                20.0,
                "kg",
                "load mass (4.7 kg in the paper)",
            )
        )
        add(
            Parameter(
                "load.r_load",
                "float",
                lambda: self._r_load,
                lambda v: self._set_load(self._load_mass, v),
                0.0,
                self.plant.arm.a3,
                "m",
                "load position on the forearm from joint 3 (0.40 = the tip)",
            )
        )

    def _set_scale(self, key: str, v: float) -> None:
        self._model_scales[key] = float(v)
        self._update_hat()

    def _set_load(self, mass: float, r: float) -> None:
        self._load_mass, self._r_load = float(mass), float(r)
        self._update_links()

    # -- 3D ---------------------------------------------------------------------------
    def body_poses(self) -> np.ndarray:
        t = np.array([self.t])
        loaded = bool(self.load.evaluate(t)[0])
        q_r = self.reference.evaluate(t)[0][0]
        return _poses(self.plant.arm, self.q, q_r, loaded, self._r_load)


# -- 3D --------------------------------------------------------------------------------
_HIDDEN_Z = -10.0  # [m] where the released load is parked, far below the floor


def _tip_path(arm: DDArmParams, ref: PointToPoint) -> tuple[tuple[float, float, float], ...]:
    s = np.linspace(0.0, 1.0, 40)
    qs = np.asarray(ref.q_c)[None, :] + s[:, None] * np.asarray(ref.amplitude)[None, :]
    tips = [frames(arm, q)[3][:3, 3] for q in qs]
    return tuple((float(p[0]), float(p[1]), float(p[2])) for p in tips)


def _bodies(arm: DDArmParams, ref: PointToPoint) -> list[Body]:
    return [
        Body("pedestal", "box", (0.35, 0.35, _PEDESTAL), 0x555B66),
        Body("motor1", "cylinder", (0.16, 0.12), 0x1F2937),
        Body("column", "cylinder", (0.07, arm.d1), 0x3B82F6),
        Body("motor2", "cylinder", (0.13, 0.16), 0x1F2937),
        Body("upper_arm", "box", (arm.a2, 0.08, 0.08), 0x3B82F6),
        Body("motor3", "cylinder", (0.09, 0.12), 0x1F2937),
        Body("forearm", "box", (arm.a3, 0.06, 0.06), 0xF59E0B),
        Body("load", "box", (0.12, 0.12, 0.12), 0xDC2626),
        Body("tip", "sphere", (0.03,), 0x10B981, trail=True),
        Body("tip_ref", "sphere", (0.025,), 0xA3A3A3, opacity=0.5),
        Body("tip_path", "line", (), 0x9CA3AF, points=_tip_path(arm, ref)),
    ]


def _translate(x: float, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


# meshcat cylinders lie along their local y axis; this turns y into z.
_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])


def _poses(arm, q, q_r, loaded, r_load) -> np.ndarray:
    """(11, 4, 4) world poses: the load box hangs under the forearm at r_load while
    attached and is parked at z = -10 m otherwise; tip_ref sits at FK(theta_r)."""
    T1, T2, T3, Tt = frames(arm, q)
    poses = np.empty((11, 4, 4))
    poses[0] = _translate(0.0, 0.0, _PEDESTAL / 2)
    poses[1] = T1 @ _translate(0, 0, 0.06) @ _Y_TO_Z
    poses[2] = T1 @ _translate(0, 0, arm.d1 / 2) @ _Y_TO_Z
    poses[3] = T2  # joint-2 axis is y: the cylinder's own axis
    poses[4] = T2 @ _translate(arm.a2 / 2)
    poses[5] = T3
    poses[6] = T3 @ _translate(arm.a3 / 2)
    poses[7] = T3 @ _translate(r_load, 0, -0.09) if loaded else _translate(0, 0, _HIDDEN_Z)
    poses[8] = Tt
    poses[9] = _translate(*frames(arm, q_r)[3][:3, 3])
    poses[10] = np.eye(4)
    return poses
