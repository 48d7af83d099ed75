"""Paper 001 closed loop: a Pioneer 2DX unicycle tracking a figure eight.

Rossomando, Soria & Carelli (2013).  Model: docs/models/p001_unicycle.md.  Plant:
sim/plants/unicycle.py, (55)-(57) with Table 1 and the slip model [A]; controllers: FLC
(12), the Martins et al. (2008) adaptive dynamic controller and the ANSMC (8), (23)-(30)
with the RBF compensator (25)-(27) and its adaptation (51)-(54), from
sim/controllers/unicycle_control.py and sim/approximators/rbf.py; the path:
sim/references/unicycle.py.

Time: the plant is integrated with RK4 at dt (0.01 s); the controller runs every
n_sub = Ts / dt plant steps (Ts = 0.1 s, the Pioneer cycle [A]) and its command is held
in between (zero-order hold).  At a sample t_k the controller reads the true pose
(x_p, y_p, psi) and velocities (u, w) [A: no odometry, otherwise slip is invisible],
computes v_ref, saturates it, and steps its adaptive states with forward Euler over Ts.
Row k of the output holds the state at t_k and the command acting over [t_k, t_k + dt);
S, v_N, Delta are the values of the latest controller sample.  Sign (7): e = y - y_ref.

Assumptions (docs/models/p001_unicycle.md (e)) beyond those of ``TABLE``: the RBF
network of sim/controllers/unicycle_control.py starts at w(0) = phi(0) = 0 and the
Martins estimate at the nominal theta [A].  Nothing is random: the seed changes nothing
in this system.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import partial
from typing import Any

import numpy as np
from numba import njit

from adaptlab.sim.approximators.rbf import rbf_adapt
from adaptlab.sim.controllers.unicycle_control import (
    N_RBF,
    RBF_CENTRES,
    RBF_WIDTHS,
    ansmc_command,
    flc_command,
    lumped_mismatch,
    martins_adapt,
    martins_command,
    network_share,
    rbf_compensation,
    sliding_surface,
    tracking_error,
)
from adaptlab.sim.linalg import stacked_norm
from adaptlab.sim.parameters import Spec, Table, VectorLayout
from adaptlab.sim.plants.unicycle import (
    A_POI,
    KAPPA_LAT,
    KAPPA_S,
    ROBOTS,
    U_MAX,
    W_MAX,
    X0,
    drift_and_gain,
    rk4_step,
    slip_velocity,
    unicycle_bodies,
    unicycle_poses,
)
from adaptlab.sim.references.unicycle import FigureEight
from adaptlab.sim.simulate import (
    LOST,
    NONFINITE,
    OK,
    WEIGHTS,
    Explanation,
    ParameterError,
    Simulation,
    attribute_parameter,
    coerce,
    signal_columns,
)

KINDS = {"flc": 0, "martins": 1, "ansmc": 2}
DT = 0.01  # [s] the plant's RK4 step [A]: the paper gives none (docs/models/p001_unicycle.md (d))
_FLC_ANSMC, _ANSMC, _MARTINS = ("flc", "ansmc"), ("ansmc",), ("martins",)
_ROBOTS = tuple(ROBOTS)

#: Every parameter of paper 001's closed loop, declared once (sim/parameters.py).
TABLE = Table("unicycle", [
    Spec("plant.robot", "pioneer_2dx_4kg", kind="choice", choices=_ROBOTS,
         doc="the true robot, Table 1 (Sec. 7: the Pioneer 2DX carrying 4 kg); "
             "the controller never sees it"),
    Spec("plant.a", A_POI, lo=0.01, hi=1.0, unit="m", live=False,
         doc="point of interest ahead of the wheel axle (55) [A: Martins toolbox]"),
    Spec("plant.u_max", U_MAX, lo=0.05, hi=2.0, unit="m/s", doc="|u_ref| saturation [A]"),
    Spec("plant.w_max", W_MAX, lo=0.1, hi=5.0, unit="rad/s", doc="|w_ref| saturation [A]"),
    Spec("plant.accel_limits", False, kind="bool",
         doc="limit |u_dot| to 0.3 m/s^2 and |w_dot| to 1.745 rad/s^2 [A: toolbox; off]"),
    Spec("plant.x0", tuple(X0), kind="vector", width=5, lo=-10.0, hi=10.0, live=False,
         unit="m, m, rad, m/s, rad/s", doc="initial [x_p, y_p, psi, u, w] [A]"),
    Spec("slip.enabled", True, kind="bool",
         doc="slip model on (the kinematic uncertainty of (55) [A]); off: ideal rolling"),
    Spec("slip.kappa_s", KAPPA_S, lo=0.0, hi=0.5, doc="longitudinal slip fraction [A]"),
    Spec("slip.kappa_lat", KAPPA_LAT, lo=0.0, hi=0.5, unit="s", doc="lateral skid per u w [A]"),
    Spec("controller.nominal", "pioneer_2dx", kind="choice", choices=_ROBOTS,
         doc="the controller's model, Table 1 [A] (Martins: its initial estimate, at reset)"),
    Spec("controller.k", 4.0, kind="vector", width=2, lo=0.01, hi=100.0, unit="1/s^2",
         controllers=_FLC_ANSMC, doc="error gain k_x, k_y (12), Sec. 7 [P]; poles -sqrt(k)"),
    Spec("controller.K_S", 4.0, kind="vector", width=2, lo=0.0, hi=100.0, unit="1/s",
         controllers=_ANSMC, doc="reaching gain K_S (23) [A/R]"),
    Spec("controller.Gamma", 1e-3, kind="vector", width=2, lo=0.0, hi=10.0, unit="m/s^2",
         controllers=_ANSMC, doc="switching gain Gamma (23), Sec. 7 [P]"),
    Spec("controller.network", True, kind="bool", controllers=_ANSMC,
         doc="RBF compensator v_N (25) on (off: v_N = 0, the weights frozen)"),
    Spec("controller.lambda_w", 5.0, lo=0.0, hi=100.0, controllers=_ANSMC,
         doc="learning rate of w (51) [A: the top of the range 2 .. 5 considered]"),
    Spec("controller.lambda_phi", 0.1, lo=0.0, hi=10.0, controllers=_ANSMC,
         doc="learning rate of phi (52) [A: within the range 0 .. 0.5 considered]"),
    Spec("controller.lambda_c", 0.0, lo=0.0, hi=1.0, controllers=_ANSMC,
         doc="learning rate of the centres (54) [A: fixed]"),
    Spec("controller.lambda_eta", 0.0, lo=0.0, hi=1.0, controllers=_ANSMC,
         doc="learning rate of the widths (53) [A: fixed]"),
    Spec("controller.freeze_when_saturated", True, kind="bool", controllers=_ANSMC,
         doc="pause (51)-(54) at samples where a command saturates: not in the paper, "
             "which does not treat saturation [A]; off: the paper's laws at every sample"),
    Spec("controller.k_xy", 1.0, lo=0.01, hi=20.0, unit="1/s", controllers=_MARTINS,
         doc="kinematic gain k_xy [A]"),
    Spec("controller.l_xy", 1.0, lo=0.01, hi=10.0, unit="m/s", controllers=_MARTINS,
         doc="kinematic saturation l_xy [A]"),
    Spec("controller.k_u", 4.0, lo=0.0, hi=50.0, unit="1/s", controllers=_MARTINS,
         doc="linear-velocity gain k_u [toolbox]"),
    Spec("controller.k_w", 4.0, lo=0.0, hi=50.0, unit="1/s", controllers=_MARTINS,
         doc="angular-velocity gain k_w [toolbox]"),
    Spec("controller.gamma", (1.7, 1.1, 0.5, 0.3, 0.01, 0.5), kind="vector", width=6, lo=0.0,
         hi=100.0, controllers=_MARTINS, doc="estimator gains gamma [toolbox]"),
    Spec("controller.sigma", (5e-4, 1e-3, 1e-3, 6e-5, 1e-3, 1e-3), kind="vector", width=6,
         lo=0.0, hi=1.0, unit="1/s", controllers=_MARTINS, doc="sigma-modification [toolbox]"),
    Spec("controller.adapt", True, kind="bool", controllers=_MARTINS,
         doc="parameter estimator on (off: theta_hat stays)"),
    Spec("Ts", 0.1, lo=1e-3, hi=1.0, unit="s", live=False,
         doc="controller sample time, zero-order hold: the Pioneer's cycle [A]; a multiple of dt"),
])  # fmt: skip

# The kernel's parameter vector: these specs in this order, then kind and n_sub.
LAYOUT = VectorLayout(TABLE, [
    "plant.a", "plant.u_max", "plant.w_max", "plant.accel_limits", "slip.enabled",
    "slip.kappa_s", "slip.kappa_lat", "controller.k", "controller.K_S", "controller.Gamma",
    "controller.network", "controller.lambda_w", "controller.lambda_phi", "controller.lambda_c",
    "controller.lambda_eta", "controller.freeze_when_saturated", "controller.k_xy",
    "controller.l_xy", "controller.k_u", "controller.k_w", "controller.gamma",
    "controller.sigma", "controller.adapt", "Ts",
])  # fmt: skip
(_P_A, _P_UMAX, _P_WMAX, _P_ACCEL, _P_SLIP, _P_KAPPA_S, _P_KAPPA_LAT, _P_K, _P_KS, _P_GAMMA,
 _P_NET, _P_LW, _P_LPHI, _P_LC, _P_LETA, _P_FREEZE, _P_KXY, _P_LXY, _P_KU, _P_KW, _P_GAM6,
 _P_SIG6, _P_ADAPT, _P_TS) = LAYOUT.offset.values()  # in the order above  # fmt: skip
_P_KIND, _P_NSUB, _N_P = LAYOUT.size, LAYOUT.size + 1, LAYOUT.size + 2  # not parameters

# Controller state vector: int e (2), Martins vc of the last sample (2), S, v_N, Delta,
# the network's share of the command, the previous applied command (2 each), a flag.
_C_INT, _C_VC, _C_S, _C_VN, _C_DELTA, _C_VN_CMD, _C_VPREV, _C_HAS_PREV = range(0, 16, 2)
_N_C = 15

MAX_DISTANCE = 50.0  # [m] from the origin: the figure eight spans 2 m x 2 m
MAX_WEIGHT_NORM = 1e6

SIGNALS = [
    ("e", 2, "m", ("e_x", "e_y"), "tracking error y - y_ref (7), actual minus desired"),
    ("e_norm", 1, "m", ("||e||",), "error norm sqrt(e_x^2 + e_y^2) (Fig. 5)"),
    ("tau", 2, "m/s, rad/s", ("u_ref", "w_ref"), "velocity commands sent to the robot"),
    ("pose", 3, "m, m, rad", ("x_p", "y_p", "psi"), "point of interest and heading"),
    ("u", 1, "m/s", ("u",), "linear velocity"),
    ("w", 1, "rad/s", ("w",), "angular velocity"),
    ("y_ref", 2, "m", ("x_ref", "y_ref"), "figure-eight reference"),
    ("S", 2, "m/s", ("S_x", "S_y"), "sliding surface e_dot + 2 sqrt(k) e + k int e"),
    ("v_N", 2, "m/s^2", ("v_N,x", "v_N,y"), "RBF compensator output (25)"),
    ("Delta", 2, "m/s^2", ("Delta_x", "Delta_y"), "true lumped uncertainty in S_dot"),
    ("tau_N", 2, "m/s, rad/s", ("u_N", "w_N"), "network share of the commands"),
    ("slip", 2, "m/s", ("delta_x", "delta_y"), "slip velocity of the point of interest"),
    ("norm_W", 1, "", ("||w||+||phi||",), "Frobenius norm of the RBF weights"),
    ("theta_hat", 6, "", tuple(f"theta{i}" for i in range(1, 7)), "Martins estimate"),
]
_C = signal_columns(SIGNALS)
C_E, C_ENORM, C_TAU, C_POSE, C_U, C_W = _C["e"], _C["e_norm"], _C["tau"], _C["pose"], \
    _C["u"], _C["w"]  # fmt: skip
C_YREF, C_S, C_VN, C_DELTA, C_TAUN = _C["y_ref"], _C["S"], _C["v_N"], _C["Delta"], _C["tau_N"]
C_SLIP, C_NW, C_TH, N_COLUMNS = _C["slip"], _C["norm_W"], _C["theta_hat"], _C["_width"]

STOPS = {
    WEIGHTS: Explanation("The adaptive weights grew without bound at t = {t} s.", culprits=(
        "lambda_w lambda_phi gamma freeze_when_saturated sigma k plant.w_max lambda_c lambda_eta")),
    LOST: Explanation(
        f"The robot drove more than {MAX_DISTANCE:g} m away from the figure eight at "
        "t = {t} s: the loop is unstable.",
        culprits="k K_S k_xy k_u k_w lambda_w gamma slip.kappa_s slip.kappa_lat"),
    NONFINITE: Explanation("The simulation produced a non-finite number at t = {t} s.",
                           culprits="lambda_w lambda_phi gamma k K_S k_xy k_u k_w"),
}  # fmt: skip


def substeps(Ts: float, dt: float) -> int:
    """Plant steps per controller sample, n_sub = Ts / dt; refuses a Ts that is not a
    whole multiple of dt (the command is held over whole plant steps)."""
    n = Ts / dt
    if not (Ts >= dt and abs(n - round(n)) < 1e-9):
        raise ParameterError(f"Ts = {Ts} s must be a whole multiple of dt = {dt} s "
                             "(zero-order hold)")  # fmt: skip
    return round(n)


@njit(cache=True, error_model="numpy", nogil=True)
def _controller_sample(
    p, ks, kl, th_nom, th_true, x, yref, yref_d, yref_dd, cst, theta_hat, W, PHI, C, ETA, v_app,
    work,
):  # fmt: skip
    """One controller sample at t_k: writes the held command v_app (2,) and steps the
    adaptive states over Ts; ks, kl: the slip model's kappas (0 when off), for Delta.
    Returns False if a weight norm left its bound."""
    kind, a, Ts, k = int(p[_P_KIND]), p[_P_A], p[_P_TS], p[_P_K : _P_K + 2]
    e, edot, ydot, A_hat = work[0:2], work[2:4], work[4:6], work[6:8]
    extra, v_cmd, A_true, dlt = work[8:10], work[10:12], work[12:14], work[14:16]
    z, xi = work[16:18], work[18 : 18 + N_RBF]
    B_hat, B_true, G = np.empty((2, 2)), np.empty((2, 2)), np.empty((2, 6))
    vc, dvc = np.empty(2), np.empty(2)

    tracking_error(x, yref, yref_d, a, e, edot, ydot)
    S = cst[_C_S : _C_S + 2]
    sliding_surface(e, edot, cst[_C_INT : _C_INT + 2], k, S)
    drift_and_gain(x, th_nom, a, A_hat, B_hat)
    vN, v_prev = cst[_C_VN : _C_VN + 2], cst[_C_VPREV : _C_VPREV + 2]
    use_net = kind == 2 and p[_P_NET] > 0.5
    vN[:] = 0.0
    if kind == 1:
        martins_command(x, yref, yref_d, a, p[_P_KXY], p[_P_LXY], p[_P_KU], p[_P_KW], Ts,
                        cst[_C_HAS_PREV] > 0.5, theta_hat, cst[_C_VC : _C_VC + 2], vc, dvc, G,
                        v_cmd)  # fmt: skip
    elif kind == 2:
        if use_net:
            rbf_compensation(x, C, ETA, W, PHI, v_prev, z, xi, vN)
        ansmc_command(yref_dd, e, edot, S, k, p[_P_KS : _P_KS + 2], p[_P_GAMMA : _P_GAMMA + 2],
                      vN, A_hat, B_hat, extra, v_cmd)  # fmt: skip
    else:
        flc_command(yref_dd, e, edot, k, A_hat, B_hat, extra, v_cmd)

    v_app[0] = min(max(v_cmd[0], -p[_P_UMAX]), p[_P_UMAX])
    v_app[1] = min(max(v_cmd[1], -p[_P_WMAX]), p[_P_WMAX])
    lumped_mismatch(x, th_true, a, ks, kl, k, A_hat, B_hat, v_app, v_cmd, A_true, B_true, dlt,
                    cst[_C_DELTA : _C_DELTA + 2])  # fmt: skip
    network_share(B_hat, vN, cst[_C_VN_CMD : _C_VN_CMD + 2])

    # Adaptation over [t_k, t_k + Ts), forward Euler.
    if kind == 1 and p[_P_ADAPT] > 0.5:
        martins_adapt(G, vc, x[3], x[4], p[_P_GAM6 : _P_GAM6 + 6], p[_P_SIG6 : _P_SIG6 + 6],
                      theta_hat, Ts)  # fmt: skip
    ok = kind != 1 or np.all(np.abs(theta_hat) <= MAX_WEIGHT_NORM)  # (also false for nan)
    saturated = v_app[0] != v_cmd[0] or v_app[1] != v_cmd[1]
    if use_net and not (saturated and p[_P_FREEZE] > 0.5):
        rbf_adapt(S, xi, z, C, ETA, W, PHI, v_prev, p[_P_LW], p[_P_LPHI], p[_P_LC], p[_P_LETA],
                  Ts)  # fmt: skip
        if stacked_norm(W, PHI) > MAX_WEIGHT_NORM:
            ok = False
    for i in range(2):
        cst[_C_INT + i] += Ts * e[i]
        cst[_C_VPREV + i] = v_app[i]
    cst[_C_HAS_PREV] = 1.0
    return ok


# nogil: the server steps sessions on worker threads, which then really run in parallel.
@njit(cache=True, error_model="numpy", nogil=True)
def _advance_kernel(n, k0, dt, p, th_nom, th_true, yref_blk, yref_d_blk, yref_dd_blk, x, v_app,
                    cst, theta_hat, W, PHI, C, ETA, out):  # fmt: skip
    """Advance the loop n plant steps from step index k0; returns (steps done, reason)."""
    nsub = int(p[_P_NSUB])
    work = np.empty(18 + N_RBF)
    k1, k2, k3, k4, xs = np.empty(5), np.empty(5), np.empty(5), np.empty(5), np.empty(5)
    dlt = np.empty(2)
    slip_on = p[_P_SLIP] > 0.5
    ks = p[_P_KAPPA_S] if slip_on else 0.0
    kl = p[_P_KAPPA_LAT] if slip_on else 0.0
    for i in range(n):
        if (k0 + i) % nsub == 0 and not _controller_sample(
            p, ks, kl, th_nom, th_true, x, yref_blk[i], yref_d_blk[i], yref_dd_blk[i], cst,
            theta_hat, W, PHI, C, ETA, v_app, work,
        ):  # fmt: skip
            return i, WEIGHTS
        slip_velocity(x, ks, kl, dlt)

        row = out[i]
        row[0] = (k0 + i) * dt
        for j in range(3):
            row[C_POSE + j] = x[j]
        row[C_U] = x[3]
        row[C_W] = x[4]
        for j in range(2):
            row[C_E + j] = x[j] - yref_blk[i, j]
            row[C_TAU + j] = v_app[j]
            row[C_YREF + j] = yref_blk[i, j]
            row[C_S + j] = cst[_C_S + j]
            row[C_VN + j] = cst[_C_VN + j]
            row[C_DELTA + j] = cst[_C_DELTA + j]
            row[C_TAUN + j] = cst[_C_VN_CMD + j]
            row[C_SLIP + j] = dlt[j]
        row[C_ENORM] = np.sqrt(row[C_E] * row[C_E] + row[C_E + 1] * row[C_E + 1])
        row[C_NW] = stacked_norm(W, PHI)
        for j in range(6):
            row[C_TH + j] = theta_hat[j]

        for c in range(N_COLUMNS):
            if not np.isfinite(row[c]):
                return i, NONFINITE
        if abs(x[0]) > MAX_DISTANCE or abs(x[1]) > MAX_DISTANCE:
            return i, LOST

        rk4_step(x, v_app, th_true, p[_P_A], ks, kl, p[_P_ACCEL] > 0.5, dt, k1, k2, k3, k4, xs)
    return n, OK


class UnicycleSimulation(Simulation):
    """Live/batch simulation of paper 001: one controller on the Pioneer unicycle.

    ``controller``: "flc", "martins" or "ansmc"; ``values``: parameter path -> value for
    any path of ``TABLE`` (the rest keep the paper's defaults).  The live parameters are
    the live paths of ``TABLE`` that apply to that controller, plus reference.R and
    reference.w.  ``values["Ts"]``, the controller sample time, is a whole multiple of ``dt``.
    """

    TABLE = TABLE
    STOPS = STOPS

    def __init__(
        self,
        name: str = "ansmc",
        controller: str = "ansmc",
        values: Mapping[str, Any] | None = None,
        reference: FigureEight | None = None,
        dt: float = DT,
        seed: int = 0,
    ) -> None:
        super().__init__(name, dt, seed)
        if controller not in KINDS:
            raise ParameterError(f"controller.kind: expected one of {', '.join(KINDS)}, "
                                 f"got {controller!r}")  # fmt: skip
        self.kind = controller
        given = dict(values or {})
        self.values = v = TABLE.resolve(given)
        for path in given:
            v[path] = coerce(TABLE[path], given[path])
        self.reference = reference or FigureEight()
        self.Ts = float(v["Ts"])
        self._p = np.zeros(_N_P)
        self._p[: LAYOUT.size] = LAYOUT.pack(v)
        self._p[_P_KIND] = KINDS[controller]
        self._p[_P_NSUB] = substeps(self.Ts, self.dt)
        self._robots = {p: v[p] for p in ("plant.robot", "controller.nominal")}  # live names
        self._th_true = ROBOTS[v["plant.robot"]].copy()
        self._th_nom = ROBOTS[v["controller.nominal"]].copy()
        self._x0 = np.array(v["plant.x0"], dtype=np.float64)
        self._define_signals(SIGNALS)
        self._register_parameters()
        self.bodies = unicycle_bodies(self.reference.path())
        self._restart()

    # -- state ----------------------------------------------------------------------
    def _restart(self) -> None:
        self.x = self._x0.copy()
        self.v_app = np.zeros(2)
        self._cst = np.zeros(_N_C)
        self.theta_hat = self._th_nom.copy()  # [A] Martins estimate starts at the nominal
        self.W = np.zeros((2, N_RBF))  # [A] w(0) = 0
        self.PHI = np.zeros((2, 2, N_RBF))  # [A] phi(0) = 0
        self.C = RBF_CENTRES.copy()
        self.ETA = RBF_WIDTHS.copy()

    def _advance(self, n: int, out: np.ndarray) -> tuple[int, int]:
        y, yd, ydd = self.reference.evaluate(self._times(n))
        k, reason = _advance_kernel(n, self.steps_done, self.dt, self._p, self._th_nom,
                                    self._th_true, y, yd, ydd, self.x, self.v_app, self._cst,
                                    self.theta_hat, self.W, self.PHI, self.C, self.ETA,
                                    out)  # fmt: skip
        return int(k), int(reason)

    def to_lower(self) -> str:
        return {
            "flc": "the gain k",
            "martins": "the adaptation gains gamma",
            "ansmc": "the learning rates lambda_w and lambda_phi (or K_S)",
        }[self.kind]

    # -- parameters -----------------------------------------------------------------
    def _register_parameters(self) -> None:
        kernel = [p for p in LAYOUT.offset if TABLE[p].live and TABLE[p].applies_to(self.kind)]
        self.bind_slots(LAYOUT, self._p, kernel)
        for path, theta in (("plant.robot", self._th_true), ("controller.nominal", self._th_nom)):
            self.bind(path, partial(self._robots.get, path), partial(self._set_robot, path, theta))
        for fname, lo, hi, unit in (("R", 0.1, 5.0, "m"), ("w", 0.01, 1.0, "rad/s")):
            self._add_parameter(attribute_parameter(self.reference, fname, f"reference.{fname}",
                                "float", lo, hi, unit, f"figure-eight {fname}"))  # fmt: skip

    def _set_robot(self, path: str, theta: np.ndarray, name: str) -> None:
        """A robot of Table 1 for ``path``: its theta is copied into the kernel's array."""
        self._robots[path] = name
        theta[:] = ROBOTS[name]

    # -- 3D -------------------------------------------------------------------------
    def body_poses(self) -> np.ndarray:
        y_ref, _, _ = self.reference.evaluate(np.array([self.t]))
        return unicycle_poses(self.x, float(self._p[_P_A]), y_ref[0])
