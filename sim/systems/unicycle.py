"""Paper 001 closed loop: a Pioneer 2DX unicycle tracking a figure eight.

Rossomando, Soria & Carelli (2013), SPEC.md section 2.  Plant: sim/plants/unicycle.py,
(55)-(57) with Table 1 and the slip model [A]; controllers: FLC (12), the Martins et al.
(2008) adaptive dynamic controller, and the ANSMC (8), (23)-(30) with the RBF
compensator (25)-(27) and its adaptation (51)-(54) from sim/controllers/unicycle_control.py
and sim/approximators/rbf.py.

Time: the plant is integrated with RK4 at dt (0.01 s); the controller runs every
n_sub = Ts / dt plant steps (Ts = 0.1 s, the Pioneer cycle [A]) and its command is held
in between (zero-order hold).  At a sample t_k the controller reads the true pose
(x_p, y_p, psi) and velocities (u, w) [A: no odometry, otherwise slip is invisible],
computes v_ref, saturates it, and steps its adaptive states with forward Euler over Ts.

Row k of the output holds the state at t_k and the command acting over
[t_k, t_k + dt); S, v_N, Delta are the values of the latest controller sample.

Sign (7): e = y - y_ref, actual minus desired.

Assumptions (SPEC 2): true robot "Pioneer 2DX + 4 kg" [P]; nominal model "Pioneer 2DX"
[A]; a = 0.2 m, saturation 0.75 m/s, 1.745 rad/s [A]; x(0) = [0.2, -0.2, 0, 0, 0] [A];
slip kappa_s = 0.1, kappa_lat = 0.05 s [A]; ANSMC k = 4, Gamma = 0.001 [P], K_S = 4 [A/R],
five RBFs on z = [u, w] with centres (0,0), (0.3, +-0.5), (0.6, +-1.0) and widths 1 [A],
w(0) = phi(0) = 0 [A]; the RBF adaptation (51)-(54) pauses at samples where a command
saturates [A: the paper does not treat saturation; the gap between the commanded and
the applied input is not a model uncertainty the network can cancel, and learning it
spoils the weights on the approach transient]; Martins gains of the toolbox with
k_xy = l_xy = 1 [A] and theta_hat(0) = nominal theta [A]; figure eight
x = R sin 2wt, y = R (cos wt - 1) [A].  The Martins desired-velocity derivative is a
backward difference over Ts [A].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from sim.approximators.rbf import rbf_activations, rbf_adapt, rbf_output
from sim.controllers.unicycle_control import (
    linearising_command,
    martins_adapt,
    martins_dynamic,
    martins_kinematic,
    sliding_surface,
)
from sim.plants.unicycle import (
    A_POI,
    KAPPA_LAT,
    KAPPA_S,
    ROBOTS,
    U_MAX,
    W_MAX,
    X0,
    drift_and_gain,
    output_rate,
    rk4_step,
    slip_velocity,
)
from sim.references import Reference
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

KINDS = {"flc": 0, "martins": 1, "ansmc": 2}
N_RBF = 5
RBF_CENTRES = np.array([[0.0, 0.0], [0.3, 0.5], [0.3, -0.5], [0.6, 1.0], [0.6, -1.0]])  # [A]
RBF_WIDTHS = np.ones(N_RBF)  # [A]
MARTINS_GAMMA = np.array([1.7, 1.1, 0.5, 0.3, 0.01, 0.5])  # toolbox
MARTINS_SIGMA = np.array([5e-4, 1e-3, 1e-3, 6e-5, 1e-3, 1e-3])  # toolbox


@dataclass
class FigureEight(Reference):
    """x_ref = R sin(2 w t), y_ref = R (cos(w t) - 1) [A: the toolbox "Eight" block].

    R [m] (1 m), w [rad/s] (0.25 rad/s, a lap of 2 pi / w = 25.1 s).  Starts at (0, 0).
    evaluate(t (T,)) -> (y_ref, y_ref_dot, y_ref_ddot), each (T, 2).
    """

    R: float = 1.0
    w: float = 0.25
    n: int = 2

    def evaluate(self, t):
        t = np.asarray(t, dtype=np.float64)
        R, w = float(self.R), float(self.w)
        s2, c2 = np.sin(2 * w * t), np.cos(2 * w * t)
        s1, c1 = np.sin(w * t), np.cos(w * t)
        y = np.stack([R * s2, R * (c1 - 1.0)], axis=1)
        yd = np.stack([2 * R * w * c2, -R * w * s1], axis=1)
        ydd = np.stack([-4 * R * w * w * s2, -R * w * w * c1], axis=1)
        return y, yd, ydd


@dataclass
class UnicycleControllerConfig:
    """One controller of paper 001 with the paper's/spec's defaults.

    kind : "flc" | "martins" | "ansmc"; nominal : robot of sim.plants.unicycle.ROBOTS used
    as the model (FLC, ANSMC) or as theta_hat(0) (Martins).
    k : (2,) [1/s^2] surface/FLC gain [P: 4]; K_S : (2,) [1/s] reaching gain [A/R: 4];
    Gamma : (2,) [m/s^2] switching gain [P: 0.001]; network : RBF compensator on;
    lambda_w [A: 5, range 2..5], lambda_phi [A: 0.1, range 0..0.5], lambda_c = lambda_eta
    [A: 0] learning rates of (51)-(54).  Martins: k_xy [1/s], l_xy [m], k_u, k_w [1/s],
    gamma (6,), sigma (6,) [1/s], adapt (estimator on).  freeze_when_saturated: the
    ANSMC pauses (51)-(54) at samples where a command saturates [A].
    """

    kind: str = "ansmc"
    nominal: str = "pioneer_2dx"
    k: np.ndarray = field(default_factory=lambda: np.array([4.0, 4.0]))
    K_S: np.ndarray = field(default_factory=lambda: np.array([4.0, 4.0]))
    Gamma: np.ndarray = field(default_factory=lambda: np.array([1e-3, 1e-3]))
    network: bool = True
    lambda_w: float = 5.0
    lambda_phi: float = 0.1
    lambda_c: float = 0.0
    lambda_eta: float = 0.0
    k_xy: float = 1.0
    l_xy: float = 1.0
    k_u: float = 4.0
    k_w: float = 4.0
    gamma: np.ndarray = field(default_factory=lambda: MARTINS_GAMMA.copy())
    sigma: np.ndarray = field(default_factory=lambda: MARTINS_SIGMA.copy())
    adapt: bool = True
    freeze_when_saturated: bool = True


@dataclass
class UnicyclePlantConfig:
    """The true robot: robot name (Table 1), a [m], actuator limits, slip model [A]."""

    robot: str = "pioneer_2dx_4kg"
    a: float = A_POI
    u_max: float = U_MAX
    w_max: float = W_MAX
    accel_limits: bool = False
    slip: bool = True
    kappa_s: float = KAPPA_S
    kappa_lat: float = KAPPA_LAT
    x0: np.ndarray = field(default_factory=lambda: X0.copy())


# Kernel parameter vector layout (floats; flags stored as 0/1).
_P_KIND, _P_A, _P_KAPPA_S, _P_KAPPA_LAT, _P_SLIP, _P_ACCEL, _P_UMAX, _P_WMAX = range(8)
_P_K, _P_KS, _P_GAMMA = 8, 10, 12  # two entries each
_P_NET, _P_LW, _P_LPHI, _P_LC, _P_LETA = 14, 15, 16, 17, 18
_P_KXY, _P_LXY, _P_KU, _P_KW, _P_ADAPT = 19, 20, 21, 22, 23
_P_GAM6, _P_SIG6 = 24, 30  # six entries each
_P_NSUB, _P_TS, _P_FREEZE = 36, 37, 38
_N_P = 39

# Controller work/state vector layout.
_C_INT, _C_VC, _C_S, _C_VN, _C_DELTA, _C_VN_CMD, _C_VPREV = 0, 2, 4, 6, 8, 10, 12
_C_HAS_PREV = 14
_N_C = 15

OK, NONFINITE, LOST, WEIGHTS = 0, 1, 2, 3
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
_N_COLS = 1 + sum(s[1] for s in SIGNALS)


@njit(cache=True, error_model="numpy", nogil=True)
def _controller_sample(
    p, th_nom, th_true, x, yref, yref_d, yref_dd, cst, theta_hat, W, PHI, C, ETA, v_app, work
):
    """One controller sample at t_k: writes the held command v_app (2,) and steps the
    adaptive states over Ts.  Returns False if a weight norm left its bound."""
    kind = int(p[_P_KIND])
    a = p[_P_A]
    Ts = p[_P_TS]
    k = p[_P_K : _P_K + 2]
    e = work[0:2]
    edot = work[2:4]
    ydot = work[4:6]
    A_hat = work[6:8]
    extra = work[8:10]
    v_cmd = work[10:12]
    A_true = work[12:14]
    dlt = work[14:16]
    z = work[16:18]
    xi = work[18 : 18 + N_RBF]
    B_hat = np.empty((2, 2))
    B_true = np.empty((2, 2))
    G = np.empty((2, 6))
    vc = np.empty(2)
    dvc = np.empty(2)
    vtil = np.empty(2)

    output_rate(x, a, ydot)
    for i in range(2):
        e[i] = x[i] - yref[i]
        edot[i] = ydot[i] - yref_d[i]
    S = cst[_C_S : _C_S + 2]
    sliding_surface(e, edot, cst[_C_INT : _C_INT + 2], k, S)
    drift_and_gain(x, th_nom, a, A_hat, B_hat)

    vN = cst[_C_VN : _C_VN + 2]
    vN[0] = 0.0
    vN[1] = 0.0
    use_net = kind == 2 and p[_P_NET] > 0.5
    if kind == 1:
        martins_kinematic(x, yref, yref_d, x[2], a, p[_P_KXY], p[_P_LXY], vc)
        if cst[_C_HAS_PREV] > 0.5:
            for i in range(2):
                dvc[i] = (vc[i] - cst[_C_VC + i]) / Ts
        else:
            dvc[0] = 0.0
            dvc[1] = 0.0
        martins_dynamic(vc, dvc, x[3], x[4], p[_P_KU], p[_P_KW], theta_hat, G, v_cmd)
        for i in range(2):
            cst[_C_VC + i] = vc[i]
        extra[0] = 0.0
        extra[1] = 0.0
    else:
        if use_net:
            z[0] = x[3]
            z[1] = x[4]
            rbf_activations(z, C, ETA, xi)
            rbf_output(xi, W, PHI, cst[_C_VPREV : _C_VPREV + 2], vN)
        for i in range(2):
            if kind == 2:
                extra[i] = p[_P_KS + i] * S[i] + vN[i] + p[_P_GAMMA + i] * np.sign(S[i])
            else:
                extra[i] = 0.0
        linearising_command(yref_dd, e, edot, k, extra, A_hat, B_hat, v_cmd)

    v_app[0] = min(max(v_cmd[0], -p[_P_UMAX]), p[_P_UMAX])
    v_app[1] = min(max(v_cmd[1], -p[_P_WMAX]), p[_P_WMAX])

    # Delta: what S_dot sees beyond the nominal prediction (a diagnostic; the
    # controller never reads it): (A - A_hat) + B v_app - B_hat v_cmd + 2 sqrt(k) delta.
    drift_and_gain(x, th_true, a, A_true, B_true)
    ks = p[_P_KAPPA_S] if p[_P_SLIP] > 0.5 else 0.0
    kl = p[_P_KAPPA_LAT] if p[_P_SLIP] > 0.5 else 0.0
    slip_velocity(x, ks, kl, dlt)
    for i in range(2):
        cst[_C_DELTA + i] = (
            A_true[i]
            - A_hat[i]
            + B_true[i, 0] * v_app[0]
            + B_true[i, 1] * v_app[1]
            - B_hat[i, 0] * v_cmd[0]
            - B_hat[i, 1] * v_cmd[1]
            + 2.0 * np.sqrt(k[i]) * dlt[i]
        )
    # The network's share of the command, -B_hat^-1 v_N (Fig. 6's NN components).
    det = B_hat[0, 0] * B_hat[1, 1] - B_hat[0, 1] * B_hat[1, 0]
    cst[_C_VN_CMD] = -(B_hat[1, 1] * vN[0] - B_hat[0, 1] * vN[1]) / det
    cst[_C_VN_CMD + 1] = -(-B_hat[1, 0] * vN[0] + B_hat[0, 0] * vN[1]) / det

    # Adaptation over [t_k, t_k + Ts), forward Euler.
    ok = True
    if kind == 1:
        if p[_P_ADAPT] > 0.5:
            vtil[0] = vc[0] - x[3]
            vtil[1] = vc[1] - x[4]
            martins_adapt(
                G, vtil, p[_P_GAM6 : _P_GAM6 + 6], p[_P_SIG6 : _P_SIG6 + 6], theta_hat, Ts
            )
        for j in range(6):
            if not np.isfinite(theta_hat[j]) or abs(theta_hat[j]) > MAX_WEIGHT_NORM:
                ok = False
    saturated = v_app[0] != v_cmd[0] or v_app[1] != v_cmd[1]
    if use_net and not (saturated and p[_P_FREEZE] > 0.5):
        rbf_adapt(
            S,
            xi,
            z,
            C,
            ETA,
            W,
            PHI,
            cst[_C_VPREV : _C_VPREV + 2],
            p[_P_LW],
            p[_P_LPHI],
            p[_P_LC],
            p[_P_LETA],
            Ts,
        )
        if _weight_norm(W, PHI) > MAX_WEIGHT_NORM:
            ok = False
    for i in range(2):
        cst[_C_INT + i] += Ts * e[i]
        cst[_C_VPREV + i] = v_app[i]
    cst[_C_HAS_PREV] = 1.0
    return ok


@njit(cache=True, error_model="numpy", nogil=True)
def _weight_norm(W, PHI):
    acc = 0.0
    for i in range(W.shape[0]):
        for l in range(W.shape[1]):
            acc += W[i, l] * W[i, l]
    for i in range(PHI.shape[0]):
        for j in range(PHI.shape[1]):
            for l in range(PHI.shape[2]):
                acc += PHI[i, j, l] * PHI[i, j, l]
    return np.sqrt(acc)


# nogil: the server steps sessions on worker threads, which then really run in parallel.
@njit(cache=True, error_model="numpy", nogil=True)
def _advance_kernel(
    n,
    k0,
    dt,
    p,
    th_nom,
    th_true,
    yref_blk,
    yref_d_blk,
    yref_dd_blk,
    x,
    v_app,
    cst,
    theta_hat,
    W,
    PHI,
    C,
    ETA,
    out,
):
    """Advance the loop n plant steps from step index k0; returns (steps done, reason)."""
    nsub = int(p[_P_NSUB])
    work = np.empty(18 + N_RBF)
    k1 = np.empty(5)
    k2 = np.empty(5)
    k3 = np.empty(5)
    k4 = np.empty(5)
    xs = np.empty(5)
    dlt = np.empty(2)
    for i in range(n):
        if (k0 + i) % nsub == 0:
            ok = _controller_sample(
                p,
                th_nom,
                th_true,
                x,
                yref_blk[i],
                yref_d_blk[i],
                yref_dd_blk[i],
                cst,
                theta_hat,
                W,
                PHI,
                C,
                ETA,
                v_app,
                work,
            )
            if not ok:
                return i, WEIGHTS
        slip_on = p[_P_SLIP] > 0.5
        ks = p[_P_KAPPA_S] if slip_on else 0.0
        kl = p[_P_KAPPA_LAT] if slip_on else 0.0
        slip_velocity(x, ks, kl, dlt)

        row = out[i]
        row[0] = (k0 + i) * dt
        ex = x[0] - yref_blk[i, 0]
        ey = x[1] - yref_blk[i, 1]
        row[1] = ex
        row[2] = ey
        row[3] = np.sqrt(ex * ex + ey * ey)
        row[4] = v_app[0]
        row[5] = v_app[1]
        row[6] = x[0]
        row[7] = x[1]
        row[8] = x[2]
        row[9] = x[3]
        row[10] = x[4]
        row[11] = yref_blk[i, 0]
        row[12] = yref_blk[i, 1]
        for j in range(2):
            row[13 + j] = cst[_C_S + j]
            row[15 + j] = cst[_C_VN + j]
            row[17 + j] = cst[_C_DELTA + j]
            row[19 + j] = cst[_C_VN_CMD + j]
            row[21 + j] = dlt[j]
        row[23] = _weight_norm(W, PHI)
        for j in range(6):
            row[24 + j] = theta_hat[j]

        for c in range(30):
            if not np.isfinite(row[c]):
                return i, NONFINITE
        if abs(x[0]) > MAX_DISTANCE or abs(x[1]) > MAX_DISTANCE:
            return i, LOST

        rk4_step(x, v_app, th_true, p[_P_A], ks, kl, p[_P_ACCEL] > 0.5, dt, k1, k2, k3, k4, xs)
    return n, OK


class UnicycleSimulation(Simulation):
    """Live/batch simulation of paper 001: one controller on the Pioneer unicycle.

    Parameters (``sim.parameters()``): plant.robot, plant.accel_limits, plant.u_max,
    plant.w_max; slip.enabled, slip.kappa_s, slip.kappa_lat; controller.nominal; FLC and
    ANSMC: controller.k; ANSMC: controller.K_S, controller.Gamma, controller.network,
    controller.lambda_w, controller.lambda_phi, controller.lambda_c,
    controller.lambda_eta, controller.freeze_when_saturated; Martins: controller.k_xy,
    controller.l_xy, controller.k_u, controller.k_w, controller.gamma, controller.sigma,
    controller.adapt;
    reference.R, reference.w.
    """

    def __init__(
        self,
        name: str = "ansmc",
        plant: UnicyclePlantConfig | None = None,
        controller: UnicycleControllerConfig | None = None,
        reference: FigureEight | None = None,
        dt: float = 0.01,
        Ts: float = 0.1,
        seed: int = 0,
    ) -> None:
        super().__init__(name, dt, seed)
        self.plant = plant or UnicyclePlantConfig()
        self.controller = controller or UnicycleControllerConfig()
        self.reference = reference or FigureEight()
        c, pl = self.controller, self.plant
        if c.kind not in KINDS:
            raise ParameterError(f"controller.kind: expected one of {', '.join(KINDS)}")
        for path, robot in (("plant.robot", pl.robot), ("controller.nominal", c.nominal)):
            if robot not in ROBOTS:
                raise ParameterError(f"{path}: expected one of {', '.join(ROBOTS)}, got {robot!r}")
        n_sub = Ts / dt
        if not (Ts >= dt and abs(n_sub - round(n_sub)) < 1e-9):
            raise ParameterError(
                f"Ts = {Ts} s must be a whole multiple of dt = {dt} s (zero-order hold)"
            )
        self.Ts = float(Ts)
        p = self._p = np.zeros(_N_P)
        p[_P_KIND] = KINDS[c.kind]
        p[_P_A] = pl.a
        p[_P_KAPPA_S], p[_P_KAPPA_LAT], p[_P_SLIP] = pl.kappa_s, pl.kappa_lat, float(pl.slip)
        p[_P_ACCEL], p[_P_UMAX], p[_P_WMAX] = float(pl.accel_limits), pl.u_max, pl.w_max
        p[_P_K : _P_K + 2] = c.k
        p[_P_KS : _P_KS + 2] = c.K_S
        p[_P_GAMMA : _P_GAMMA + 2] = c.Gamma
        p[_P_NET] = float(c.network)
        p[_P_LW], p[_P_LPHI], p[_P_LC], p[_P_LETA] = (
            c.lambda_w,
            c.lambda_phi,
            c.lambda_c,
            c.lambda_eta,
        )
        p[_P_KXY], p[_P_LXY], p[_P_KU], p[_P_KW] = c.k_xy, c.l_xy, c.k_u, c.k_w
        p[_P_ADAPT] = float(c.adapt)
        p[_P_GAM6 : _P_GAM6 + 6] = c.gamma
        p[_P_SIG6 : _P_SIG6 + 6] = c.sigma
        p[_P_NSUB] = round(n_sub)
        p[_P_TS] = self.Ts
        p[_P_FREEZE] = float(c.freeze_when_saturated)
        self._robot, self._nominal = pl.robot, c.nominal
        self._th_true = ROBOTS[pl.robot].copy()
        self._th_nom = ROBOTS[c.nominal].copy()
        self._x0 = np.array(pl.x0, dtype=np.float64)
        self._define_signals(SIGNALS)
        assert self.n_columns == _N_COLS == 30
        self._register_parameters()
        self.bodies = _robot_bodies(self.reference)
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
        t = (self.steps_done + np.arange(n)) * self.dt
        y, yd, ydd = self.reference.evaluate(t)
        k, reason = _advance_kernel(
            n,
            self.steps_done,
            self.dt,
            self._p,
            self._th_nom,
            self._th_true,
            y,
            yd,
            ydd,
            self.x,
            self.v_app,
            self._cst,
            self.theta_hat,
            self.W,
            self.PHI,
            self.C,
            self.ETA,
            out,
        )
        return int(k), int(reason)

    def _explain(self, reason: int, t: float) -> Divergence:
        kind = int(self._p[_P_KIND])
        lower = {
            0: "the gain k",
            1: "the adaptation gains gamma",
            2: "the learning rates lambda_w and lambda_phi (or K_S)",
        }[kind]
        if reason == WEIGHTS:
            return Divergence(
                t,
                f"The adaptive weights grew without bound at t = {t:.2f} s.",
                f"Reset, then lower {lower}.",
            )
        if reason == LOST:
            return Divergence(
                t,
                f"The robot drove more than {MAX_DISTANCE:g} m away from the figure eight "
                f"at t = {t:.2f} s: the loop is unstable.",
                f"Reset, then lower {lower}.",
            )
        return Divergence(
            t,
            f"The simulation produced a non-finite number at t = {t:.2f} s.",
            f"Reset, then lower {lower}.",
        )

    # -- parameters -----------------------------------------------------------------
    def _register_parameters(self) -> None:
        p = self._p
        add = self._add_parameter
        kind = int(p[_P_KIND])

        def slot(idx, path, lo, hi, unit="", doc=""):
            add(array_float(p, idx, path, lo, hi, unit, doc))

        def flag(idx, path, doc):
            add(array_flag(p, idx, path, doc))

        def vec(idx, width, path, lo, hi, unit, doc):
            add(array_vector(p, idx, width, path, lo, hi, unit, doc))

        add(
            Parameter(
                "plant.robot",
                "choice",
                lambda: self._robot,
                self._set_robot,
                choices=tuple(ROBOTS),
                doc="true robot (Table 1); the controller never sees it",
            )
        )
        flag(_P_ACCEL, "plant.accel_limits", "acceleration limits 0.3 m/s^2, 1.745 rad/s^2")
        slot(_P_UMAX, "plant.u_max", 0.05, 2.0, "m/s", "|u_ref| saturation")
        slot(_P_WMAX, "plant.w_max", 0.1, 5.0, "rad/s", "|w_ref| saturation")
        flag(_P_SLIP, "slip.enabled", "slip model (kinematic uncertainty) on")
        slot(_P_KAPPA_S, "slip.kappa_s", 0.0, 0.5, "", "longitudinal slip fraction")
        slot(_P_KAPPA_LAT, "slip.kappa_lat", 0.0, 0.5, "s", "lateral skid per u w")
        add(
            Parameter(
                "controller.nominal",
                "choice",
                lambda: self._nominal,
                self._set_nominal,
                choices=tuple(ROBOTS),
                doc="the controller's model (Martins: its initial estimate, at reset)",
            )
        )
        if kind in (0, 2):
            vec(_P_K, 2, "controller.k", 0.01, 100.0, "1/s^2", "error gain k (12); poles -sqrt(k)")
        if kind == 2:
            vec(_P_KS, 2, "controller.K_S", 0.0, 100.0, "1/s", "reaching gain K_S [A/R]")
            vec(_P_GAMMA, 2, "controller.Gamma", 0.0, 10.0, "m/s^2", "switching gain (23)")
            flag(_P_NET, "controller.network", "RBF compensator v_N on (off: weights frozen)")
            slot(_P_LW, "controller.lambda_w", 0.0, 100.0, "", "learning rate of w (51)")
            slot(_P_LPHI, "controller.lambda_phi", 0.0, 10.0, "", "learning rate of phi (52)")
            slot(_P_LC, "controller.lambda_c", 0.0, 1.0, "", "learning rate of centres (54)")
            slot(_P_LETA, "controller.lambda_eta", 0.0, 1.0, "", "learning rate of widths (53)")
            flag(_P_FREEZE, "controller.freeze_when_saturated", "pause (51)-(54) while saturated")
        if kind == 1:
            slot(_P_KXY, "controller.k_xy", 0.01, 20.0, "1/s", "kinematic gain k_xy")
            slot(_P_LXY, "controller.l_xy", 0.01, 10.0, "m/s", "kinematic saturation l_xy")
            slot(_P_KU, "controller.k_u", 0.0, 50.0, "1/s", "velocity gain k_u")
            slot(_P_KW, "controller.k_w", 0.0, 50.0, "1/s", "velocity gain k_w")
            vec(_P_GAM6, 6, "controller.gamma", 0.0, 100.0, "", "estimator gains gamma")
            vec(_P_SIG6, 6, "controller.sigma", 0.0, 1.0, "1/s", "sigma-modification")
            flag(_P_ADAPT, "controller.adapt", "parameter estimator on")
        for fname, lo, hi, unit in (("R", 0.1, 5.0, "m"), ("w", 0.01, 1.0, "rad/s")):
            add(attribute_parameter(self.reference, fname, f"reference.{fname}", "float", lo, hi,
                                    unit, f"figure-eight {fname}"))  # fmt: skip

    def _set_robot(self, name: str) -> None:
        self._robot = name
        self._th_true[:] = ROBOTS[name]

    def _set_nominal(self, name: str) -> None:
        self._nominal = name
        self._th_nom[:] = ROBOTS[name]

    # -- 3D -------------------------------------------------------------------------
    def body_poses(self) -> np.ndarray:
        y_ref, _, _ = self.reference.evaluate(np.array([self.t]))
        return _robot_poses(self.x, float(self._p[_P_A]), y_ref[0])


# Pioneer 2DX-like geometry [m] (drawing only): 44 x 33 cm red body, 19 cm wheels.
_WHEEL_R, _WHEEL_W, _TRACK = 0.095, 0.05, 0.38
_BODY = (0.44, 0.33, 0.16)
_BODY_Z = 0.07 + _BODY[2] / 2  # the body's underside clears the floor by 7 cm
_BODY_BACK = 0.06  # the body's centre sits behind the wheel axle
_CASTOR_R, _CASTOR_BACK = 0.035, 0.20


def _robot_bodies(ref: FigureEight) -> list[Body]:
    t = np.linspace(0.0, 2 * np.pi / ref.w, 400)
    y, _, _ = ref.evaluate(t)
    path = tuple((float(a), float(b), 0.005) for a, b in y)
    return [
        Body("chassis", "box", _BODY, 0xC62828),
        Body("deck", "box", (0.30, 0.26, 0.02), 0x212121),
        Body("wheel_left", "cylinder", (_WHEEL_R, _WHEEL_W), 0x1A1A1A),
        Body("wheel_right", "cylinder", (_WHEEL_R, _WHEEL_W), 0x1A1A1A),
        Body("castor", "sphere", (_CASTOR_R,), 0x9E9E9E),
        Body("point_of_interest", "sphere", (0.025,), 0xFDD835, trail=True),
        Body("desired_point", "sphere", (0.04,), 0x2E7D32, opacity=0.8),
        Body("reference_path", "line", (), 0x1565C0, points=path),
    ]


def _frame(x: float, y: float, z: float, psi: float) -> np.ndarray:
    c, s = np.cos(psi), np.sin(psi)
    T = np.eye(4)
    T[:2, :2] = ((c, -s), (s, c))
    T[:3, 3] = (x, y, z)
    return T


def _robot_poses(x: np.ndarray, a: float, y_ref: np.ndarray) -> np.ndarray:
    """World transforms of _robot_bodies for state x (5,): the axle midpoint lies a
    behind the point of interest; meshcat cylinders lie along their local y axis,
    which is the robot's axle direction, so the wheels need only the heading."""
    psi = float(x[2])
    c, s = np.cos(psi), np.sin(psi)
    ax, ay = x[0] - a * c, x[1] - a * s

    def along(d_fwd: float, d_left: float, z: float) -> np.ndarray:
        return _frame(ax + d_fwd * c - d_left * s, ay + d_fwd * s + d_left * c, z, psi)

    poses = np.empty((8, 4, 4))
    poses[0] = along(-_BODY_BACK, 0.0, _BODY_Z)
    poses[1] = along(-_BODY_BACK, 0.0, _BODY_Z + _BODY[2] / 2 + 0.01)
    poses[2] = along(0.0, _TRACK / 2, _WHEEL_R)
    poses[3] = along(0.0, -_TRACK / 2, _WHEEL_R)
    poses[4] = along(-_CASTOR_BACK, 0.0, _CASTOR_R)
    poses[5] = _frame(float(x[0]), float(x[1]), 0.05, psi)
    poses[6] = _frame(float(y_ref[0]), float(y_ref[1]), 0.04, 0.0)
    poses[7] = np.eye(4)
    return poses
