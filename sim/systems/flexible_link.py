"""Paper 002 closed loop: a single flexible link under PD, PID or PD + NN, each with the
fast flexible-mode loop (Gutierrez, Lewis & Lowe 1998; SPEC.md section 3).

Plant: sim/plants/flexible_link.py, eq. (1) with three assumed modes; controllers:
sim/controllers/flexible_link_control.py, (6), (17), (33)-(35) and the PD/PID laws of
Sec. IV-B.  One compiled kernel advances plant, controller and weights together.

Timing (SPEC 3(a), 3(f)) [P]: the plant is integrated with RK4 at h = dt / substeps
(5e-4 s by default); the controller samples every Ts = 5 ms and holds u (ZOH).  A row of
the output (one ``step``) is dt = 1 ms = two RK4 steps [A: a display/recording rate; it
changes nothing in the dynamics], so the controller runs every Ts/dt = 5 rows, i.e.
every 10 plant steps.  Row k holds the signals at t_k and the u acting over [t_k, t_k+dt).

At a controller sample t_j (test-bed practice, Sec. IV-A [P]):
  1. measure theta and q_f,i = delta_i / L (i = 1, 2) [A, SPEC 3(a)];
  2. velocities by backward difference over Ts: theta_dot ~ (theta_j - theta_{j-1}) / Ts,
     likewise q_f_dot [P]; at the first sample the previous sample is the current one;
  3. e = q_d - theta (19), e_dot = q_d_dot - theta_dot_est, r = e_dot + Lambda e (20);
  4. PID: I_j = I_{j-1} + Ts e_j (rectangle rule [A]);
     NN: the right-hand sides of (35) at t_j, then the trapezoidal rule [P]
     W_j = W_{j-1} + Ts/2 (W_dot_j + W_dot_{j-1}) (same for V); W_dot_j uses the weights
     W_{j-1}, the latest ones available, resolving the implicit rule with a one-sample
     lag [A]; the output h_hat_j then uses W_j, V_j;
  5. u = u_bar + u_F (6), held until the next sample; the hub torque is K_a u [A].

Assumptions [A] (SPEC 3): the link starts at rest, theta = delta = 0; no saturation of
u (the paper gives none); only modes 1 and 2 are measured and fed back [P] while the
plant has three [P]; all NN weights start at zero [P], so the run has no randomness.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from sim.controllers.flexible_link_control import (
    GAIN_SETS,
    N_HIDDEN,
    N_INPUTS,
    fast_loop,
    frobenius,
    nn_output,
    nn_weight_derivatives,
    slopes,
)
from sim.plants.flexible_link import FlexibleLinkParams, mode_shapes, rk4_step, system_matrices
from sim.references import Reference, Sinusoid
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

KINDS = {"pd": 0, "pid": 1, "nn": 2}


@dataclass
class FlexControllerConfig:
    """One controller of paper 002 with the paper's defaults [P] (SPEC 3(b)).

    kind : "pd" | "pid" | "nn"; Kv [u s/rad], Lambda [1/s], Ki [u/(rad s)] (PID);
    KpF, KdF : (2,) fast-loop gains K_pF/eps^2 [u/rad], K_dF/eps [u s/rad] of (17);
    F, G, kappa : NN learning rates and e-modification (35); robust, Kz, Zm : (34);
    alpha : slope factor of the sigmoids (sigma_k slope k alpha).
    """

    kind: str = "nn"
    Kv: float = 36.0
    Lambda: float = 200.0 / 36.0
    Ki: float = 100.0
    KpF: np.ndarray = field(default_factory=lambda: np.array([-8.0, 10.0]))
    KdF: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0]))
    fast_loop: bool = True
    F: float = GAIN_SETS["simulation"]["F"]
    G: float = GAIN_SETS["simulation"]["G"]
    kappa: float = GAIN_SETS["simulation"]["kappa"]
    robust: bool = bool(GAIN_SETS["simulation"]["robust"])
    Kz: float = 0.2
    Zm: float = 50.0
    alpha: float = 1.0


# Controller parameter vector layout.
_KIND, _NN_ON, _KV, _LAM, _KI, _F, _G, _KAPPA, _ROB, _KZ, _ZM = range(11)
_KPF1, _KPF2, _KDF1, _KDF2, _FAST = 11, 12, 13, 14, 15
_N_P = 16
# Plant parameter vector layout.
_BH, _FC, _FE, _EPS, _KA, _EXTRA, _L = range(7)
_N_PL = 7
# Controller state layout (the values held between samples).
_TH_PREV, _QF1_PREV, _QF2_PREV, _INT, _U, _R, _UF, _HHAT, _NW, _NV = range(10)
_N_CS = 10

OK, NONFINITE, SPIN, BENDING, WEIGHTS = 0, 1, 2, 3, 4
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


# nogil: the server steps sessions on worker threads, which then really run in parallel.
@njit(cache=True, error_model="numpy", nogil=True)
def _advance_kernel(
    n,
    k0,
    dt,
    substeps,
    every,
    pl,
    Minv,
    D,
    K,
    p,
    slope,
    qd_b,
    qdd_b,
    qddd_b,
    x,
    cs,
    W,
    V,
    dWp,
    dVp,
    out,
):
    """Advance n rows from row k0; returns (rows done, reason). x (8,), cs (_N_CS,),
    W (11, 1), V (6, 10), dWp/dVp the previous right-hand sides of (35); out (n, cols)."""
    h = dt / substeps
    Ts = dt * every
    L = pl[_L]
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
    kind = int(p[_KIND])
    extra = pl[_EXTRA] > 0.5
    for i in range(n):
        k = k0 + i
        qd, qd_dot, qd_ddot = qd_b[i, 0], qdd_b[i, 0], qddd_b[i, 0]
        if k % every == 0:
            theta = x[0]
            qf1 = x[1] / L
            qf2 = x[2] / L
            if k == 0:  # no earlier sample: the backward difference starts at zero
                cs[_TH_PREV], cs[_QF1_PREV], cs[_QF2_PREV] = theta, qf1, qf2
            theta_dot = (theta - cs[_TH_PREV]) / Ts
            qf1_dot = (qf1 - cs[_QF1_PREV]) / Ts
            qf2_dot = (qf2 - cs[_QF2_PREV]) / Ts
            cs[_TH_PREV], cs[_QF1_PREV], cs[_QF2_PREV] = theta, qf1, qf2
            e = qd - theta
            edot = qd_dot - theta_dot
            r = edot + p[_LAM] * e
            u_bar = p[_KV] * r
            if kind == 1:
                cs[_INT] += Ts * e
                u_bar += p[_KI] * cs[_INT]
            h_hat = 0.0
            if kind == 2 and p[_NN_ON] > 0.5:
                x_bar[0] = 1.0
                x_bar[1], x_bar[2], x_bar[3], x_bar[4], x_bar[5] = e, edot, qd, qd_dot, qd_ddot
                nn_output(W, V, x_bar, slope, z, s, ds, s_bar)
                nn_weight_derivatives(W, V, x_bar, z, s_bar, ds, r, p[_F], p[_G], p[_KAPPA], dW, dV)
                for a in range(W.shape[0]):
                    W[a, 0] += 0.5 * Ts * (dW[a, 0] + dWp[a, 0])
                    dWp[a, 0] = dW[a, 0]
                for a in range(V.shape[0]):
                    for b in range(n_hid):
                        V[a, b] += 0.5 * Ts * (dV[a, b] + dVp[a, b])
                        dVp[a, b] = dV[a, b]
                h_hat = nn_output(W, V, x_bar, slope, z, s, ds, s_bar)
                cs[_NW] = frobenius(W)
                cs[_NV] = frobenius(V)
                if cs[_NW] > MAX_WEIGHT_NORM or cs[_NV] > MAX_WEIGHT_NORM:
                    return i, WEIGHTS
                u_bar += h_hat
                if p[_ROB] > 0.5:  # u_bar = h_hat + Kv r - v, v = -Kz(||Z|| + Zm) r (34)
                    z_norm = math.sqrt(cs[_NW] * cs[_NW] + cs[_NV] * cs[_NV])
                    u_bar += p[_KZ] * (z_norm + p[_ZM]) * r
            u_F = 0.0
            if p[_FAST] > 0.5:
                u_F = fast_loop(qf1, qf2, qf1_dot, qf2_dot, p[_KPF1], p[_KPF2], p[_KDF1], p[_KDF2])
            cs[_U] = u_bar + u_F
            cs[_R], cs[_UF], cs[_HHAT] = r, u_F, h_hat
        torque = pl[_KA] * cs[_U]
        row = out[i]
        row[0] = k * dt
        row[1] = x[0]
        row[2] = qd
        row[3] = qd - x[0]
        row[4] = cs[_R]
        row[5] = cs[_U]
        row[6] = torque
        row[7] = cs[_UF]
        row[8] = cs[_HHAT]
        row[9] = x[1] / L
        row[10] = x[2] / L
        row[11] = x[1]
        row[12] = x[2]
        row[13] = x[3]
        row[14] = x[1] + x[2] + x[3]
        row[15] = x[4]
        sgn = math.tanh(x[4] / pl[_EPS])
        fr = pl[_BH] * x[4] + pl[_FC] * sgn
        if extra:
            fr += pl[_FE] * sgn + 0.5 * pl[_FE] * x[4]
        row[16] = fr
        row[17] = cs[_NW]
        row[18] = cs[_NV]
        for _ in range(substeps):
            rk4_step(
                x,
                torque,
                h,
                Minv,
                D,
                K,
                pl[_BH],
                pl[_FC],
                pl[_FE],
                pl[_EPS],
                extra,
                k1,
                k2,
                k3,
                k4,
                xt,
            )
        for j in range(8):
            if not np.isfinite(x[j]):
                return i + 1, NONFINITE
        if abs(x[0]) > MAX_ANGLE:
            return i + 1, SPIN
        if abs(x[1]) + abs(x[2]) + abs(x[3]) > MAX_DEFLECTION:
            return i + 1, BENDING
    return n, OK


class FlexibleLinkSimulation(Simulation):
    """Live/batch simulation of paper 002: one flexible link, one controller.

    Parameters (``sim.parameters()``): controller.Kv, controller.Lambda, controller.Ki
    (PID), controller.F/G/kappa/robust/Kz/Zm/alpha/nn (NN), controller.KpF, controller.KdF,
    controller.fast_loop; friction.extra, friction.F_e, friction.F_c, friction.b_h;
    plant.K_a, plant.J_h; reference fields; view.exaggeration.
    """

    def __init__(
        self,
        name: str = "nn",
        plant: FlexibleLinkParams | None = None,
        controller: FlexControllerConfig | None = None,
        reference: Reference | None = None,
        extra_friction: bool = False,
        dt: float = 1e-3,
        substeps: int = 2,
        Ts: float = 5e-3,
        exaggeration: float = 10.0,
        seed: int = 0,
    ) -> None:
        super().__init__(name, dt, seed)
        self.plant = plant or FlexibleLinkParams()
        self.controller = c = controller or FlexControllerConfig()
        self.reference = reference or Sinusoid(
            np.array([0.05]), np.array([math.pi]), np.array([0.0]), np.array([0.0])
        )
        if c.kind not in KINDS:
            raise ParameterError(f"controller.kind: expected pd, pid or nn, got {c.kind!r}")
        if int(substeps) < 1:
            raise ParameterError(f"substeps must be >= 1, got {substeps!r}")
        every = Ts / dt
        if abs(every - round(every)) > 1e-9 or round(every) < 1:
            raise ParameterError(f"Ts = {Ts} s must be a whole multiple of dt = {dt} s")
        self.substeps = int(substeps)
        self.every = int(round(every))
        self.Ts = self.every * self.dt
        self.exaggeration = float(exaggeration)
        pp = self.plant
        self._pl = np.array(
            [pp.b_h, pp.F_c, pp.F_e, pp.eps_v, pp.K_a, float(extra_friction), pp.length]
        )
        self._J_h = pp.J_h
        self._build_matrices()
        self._p = np.zeros(_N_P)
        self._p[_KIND] = KINDS[c.kind]
        self._p[_NN_ON] = 1.0
        self._p[_KV], self._p[_LAM], self._p[_KI] = c.Kv, c.Lambda, c.Ki
        self._p[_F], self._p[_G], self._p[_KAPPA] = c.F, c.G, c.kappa
        self._p[_ROB], self._p[_KZ], self._p[_ZM] = float(c.robust), c.Kz, c.Zm
        self._p[_KPF1], self._p[_KPF2] = np.asarray(c.KpF, dtype=float)
        self._p[_KDF1], self._p[_KDF2] = np.asarray(c.KdF, dtype=float)
        self._p[_FAST] = float(c.fast_loop)
        self._alpha = float(c.alpha)
        self._slope = slopes(self._alpha, N_HIDDEN)
        self._define_signals(SIGNALS)
        self._register_parameters()
        self._phi_nodes = mode_shapes(np.linspace(0.0, pp.length, _N_SEG + 1), pp.length)
        self.bodies = _link_bodies(pp)
        self._restart()

    def _build_matrices(self) -> None:
        p = self.plant
        if self._J_h != p.J_h:
            p = FlexibleLinkParams(**{**p.__dict__, "J_h": self._J_h})
        M, D, K = system_matrices(p)
        self._Minv = np.ascontiguousarray(np.linalg.inv(M))
        self._D, self._K = D, K

    # -- state ----------------------------------------------------------------------
    def _restart(self) -> None:
        self.x = np.zeros(8)
        self._cs = np.zeros(_N_CS)
        self.W = np.zeros((N_HIDDEN + 1, 1))
        self.V = np.zeros((N_INPUTS + 1, N_HIDDEN))
        self._dW_prev = np.zeros_like(self.W)
        self._dV_prev = np.zeros_like(self.V)

    def _advance(self, n: int, out: np.ndarray) -> tuple[int, int]:
        t = (self.steps_done + np.arange(n)) * self.dt
        q_d, qd_dot, qd_ddot = self.reference.evaluate(t)
        k, reason = _advance_kernel(
            n,
            self.steps_done,
            self.dt,
            self.substeps,
            self.every,
            self._pl,
            self._Minv,
            self._D,
            self._K,
            self._p,
            self._slope,
            np.ascontiguousarray(q_d, dtype=np.float64),
            np.ascontiguousarray(qd_dot, dtype=np.float64),
            np.ascontiguousarray(qd_ddot, dtype=np.float64),
            self.x,
            self._cs,
            self.W,
            self.V,
            self._dW_prev,
            self._dV_prev,
            out,
        )
        return int(k), int(reason)

    def _explain(self, reason: int, t: float) -> Divergence:
        nn = self._p[_KIND] == KINDS["nn"]
        lower = "the learning rates F and G" if nn else "the gains Kv and Ki"
        if reason == WEIGHTS:
            return Divergence(
                t,
                f"The network weights grew without bound at t = {t:.3f} s.",
                "Reset, then lower the learning rates F and G.",
            )
        if reason == SPIN:
            return Divergence(
                t,
                f"The hub turned more than {MAX_ANGLE:g} rad at t = {t:.3f} s: the loop is "
                "unstable.",
                f"Reset, then lower {lower}, or the fast-loop gains KpF.",
            )
        if reason == BENDING:
            return Divergence(
                t,
                f"The beam bent more than {MAX_DEFLECTION:g} m at the tip at t = {t:.3f} s: "
                "the flexible modes are unstable.",
                f"Reset, then lower {lower} or the fast-loop gains KpF and KdF.",
            )
        return Divergence(
            t,
            f"The simulation produced a non-finite number at t = {t:.3f} s.",
            f"Reset, then lower {lower}.",
        )

    # -- parameters -----------------------------------------------------------------
    def _register_parameters(self) -> None:
        p, pl = self._p, self._pl
        add = self._add_parameter
        kind = int(p[_KIND])

        def slot(arr, idx, path, lo, hi, unit="", doc=""):
            add(array_float(arr, idx, path, lo, hi, unit, doc))

        def flag(arr, idx, path, doc):
            add(array_flag(arr, idx, path, doc))

        def pair(idx, path, lo, hi, unit, doc):
            add(array_vector(p, idx, 2, path, lo, hi, unit, doc))

        slot(p, _KV, "controller.Kv", 0.0, 1e3, "cmd s/rad", "PD gain Kv (33)")
        slot(p, _LAM, "controller.Lambda", 0.0, 1e3, "1/s", "filtered-error gain Lambda (20)")
        pair(_KPF1, "controller.KpF", -1e3, 1e3, "cmd/rad", "fast-loop gains K_pF/eps^2 (17)")
        pair(_KDF1, "controller.KdF", -1e3, 1e3, "cmd s/rad", "fast-loop gains K_dF/eps (17)")
        flag(p, _FAST, "controller.fast_loop", "fast flexible-mode loop u_F (17) on")
        if kind == KINDS["pid"]:
            slot(p, _KI, "controller.Ki", 0.0, 1e4, "cmd/(rad s)", "integral gain Ki")
        if kind == KINDS["nn"]:
            slot(p, _F, "controller.F", 0.0, 1e4, "", "learning rate F of W (35)")
            slot(p, _G, "controller.G", 0.0, 1e4, "", "learning rate G of V (35)")
            slot(p, _KAPPA, "controller.kappa", 0.0, 10.0, "", "e-modification gain (35)")
            slot(p, _KZ, "controller.Kz", 0.0, 100.0, "", "robust gain Kz (34)")
            slot(p, _ZM, "controller.Zm", 0.0, 1e4, "", "weight bound Zm (34)")
            flag(p, _ROB, "controller.robust", "robustifying term v (34) on")
            flag(p, _NN_ON, "controller.nn", "network on (off = PD with the fast loop)")
            add(
                Parameter(
                    "controller.alpha",
                    "float",
                    lambda: self._alpha,
                    self._set_alpha,
                    0.01,
                    10.0,
                    "",
                    "sigmoid slope factor alpha (slopes k alpha, k = 1..10)",
                )
            )
        flag(pl, _EXTRA, "friction.extra", "the paper's extra friction term on")
        slot(pl, _FE, "friction.F_e", 0.0, 10.0, "N m", "extra friction level F_e")
        slot(pl, _FC, "friction.F_c", 0.0, 10.0, "N m", "hub Coulomb friction F_c")
        slot(pl, _BH, "friction.b_h", 0.0, 20.0, "N m s/rad", "hub viscous friction b_h")
        slot(pl, _KA, "plant.K_a", 0.001, 10.0, "N m/cmd", "actuator gain K_a (torque = K_a u)")
        add(
            Parameter(
                "plant.J_h",
                "float",
                lambda: self._J_h,
                self._set_J_h,
                0.01,
                20.0,
                "kg m^2",
                "hub inertia J_h (motor, gearbox, hub)",
            )
        )
        add(
            Parameter(
                "view.exaggeration",
                "float",
                lambda: self.exaggeration,
                lambda v: setattr(self, "exaggeration", v),
                0.0,
                200.0,
                "",
                "how many times the drawn beam deflection is enlarged",
            )
        )
        for fname in ("amplitude", "omega", "phase", "offset", "initial"):
            if hasattr(self.reference, fname):
                unit = "rad/s" if fname == "omega" else "rad"
                add(attribute_parameter(self.reference, fname, f"reference.{fname}", "vector",
                                        -100.0, 100.0, unit, f"reference {fname}", 1))  # fmt: skip

    def _set_alpha(self, v: float) -> None:
        self._alpha = v
        self._slope[:] = slopes(v, N_HIDDEN)

    def _set_J_h(self, v: float) -> None:
        self._J_h = v
        self._build_matrices()

    # -- 3D -------------------------------------------------------------------------
    def body_poses(self) -> np.ndarray:
        t = np.array([self.t])
        q_d = float(self.reference.evaluate(t)[0][0, 0])
        return _link_poses(
            self.x[0], self.x[1:4], q_d, self._phi_nodes, self.plant.length, self.exaggeration
        )


_N_SEG = 10
_HUB_HEIGHT = 0.3  # [m] the beam moves in a horizontal plane 0.3 m above the floor
_HUB_RADIUS = 0.06
# meshcat cylinders lie along their local y axis; the hub axis is the world z axis.
_CYL_ALONG_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])


def _link_bodies(p: FlexibleLinkParams) -> list[Body]:
    seg = p.length / _N_SEG
    beam = [
        # the 2 in side is vertical and the 1/8 in side horizontal: the beam bends in the
        # horizontal plane; the drawn thickness is doubled so it stays visible.
        Body(f"beam{i}", "box", (seg * 1.02, 2 * p.thickness, p.width), 0xC0C7D1)
        for i in range(_N_SEG)
    ]
    return [
        Body("pedestal", "cylinder", (0.035, _HUB_HEIGHT - 0.04), 0x555B66),
        Body("hub", "cylinder", (_HUB_RADIUS, 0.08), 0x1F2937),
        *beam,
        Body("tip", "sphere", (0.025,), 0xF59E0B, trail=True),
        Body("reference", "box", (p.length, 0.004, 0.004), 0x22C55E, opacity=0.5),
    ]


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _link_poses(theta, delta, q_d, phi_nodes, L, exaggeration) -> np.ndarray:
    """(14, 4, 4): pedestal, hub, 10 beam segments along w(x, t), tip, reference ray."""
    n_nodes = phi_nodes.shape[0]
    xs = np.linspace(0.0, L, n_nodes)
    w = exaggeration * phi_nodes @ np.asarray(delta)
    R_hub = _rot_z(theta)
    hub = np.array([0.0, 0.0, _HUB_HEIGHT])
    poses = np.tile(np.eye(4), (4 + _N_SEG, 1, 1))
    poses[0, :3, :] = _CYL_ALONG_Z[:3, :]
    poses[0, :3, 3] = (0.0, 0.0, (_HUB_HEIGHT - 0.04) / 2)
    poses[1, :3, :3] = R_hub @ _CYL_ALONG_Z[:3, :3]
    poses[1, :3, 3] = hub
    for i in range(_N_SEG):
        mid = np.array([0.5 * (xs[i] + xs[i + 1]), 0.5 * (w[i] + w[i + 1]), 0.0])
        slope = math.atan2(w[i + 1] - w[i], xs[i + 1] - xs[i])
        poses[2 + i, :3, :3] = R_hub @ _rot_z(slope)
        poses[2 + i, :3, 3] = hub + R_hub @ mid
    poses[2 + _N_SEG, :3, 3] = hub + R_hub @ np.array([L, w[-1], 0.0])
    R_ref = _rot_z(q_d)
    poses[3 + _N_SEG, :3, :3] = R_ref
    poses[3 + _N_SEG, :3, 3] = hub + R_ref @ np.array([L / 2, 0.0, 0.045])
    return poses
