"""Single flexible link in the horizontal plane, assumed-modes model (paper 002, eq. (1)).

Gutierrez, Lewis & Lowe (1998), eq. (1): M(q) q_ddot + D(q, q_dot) q_dot + K q + F(q, q_dot)
+ G(q) = B(q) u with q = [q_r; q_f].  For one link moving in the horizontal plane the
model is linear except for the hub friction, and gravity is absent
(docs/models/p002_flexible_link.md (a)):

    [J_t  h^T ] [th_dd]   [F_hub + F_extra]   [0  0   ] [th_d]   [0  0   ] [th]   [K_a u]
    [h    M_ff] [de_dd] + [      0        ] + [0  D_ff] [de_d] + [0  K_ff] [de] = [  0  ]

    (th = theta the hub angle, de = delta the modal amplitudes, _d / _dd time derivatives)

    J_t     = J_h + rho A L^3 / 3                       [kg m^2]
    h_i     = int_0^L rho A x phi_i(x) dx                [kg m]
    M_ff,ij = int_0^L rho A phi_i phi_j dx = (m_b / 4) delta_ij   (tip-normalised modes) [kg]
    K_ff    = diag(M_ff,ii omega_i^2),  omega_i = 2 pi (1.6, 10.0, 28.1) rad/s [P]   [N/m]
    D_ff    = diag(2 zeta_i omega_i M_ff,ii)             [N s/m]

State x = (theta [rad], delta_1..3 [m], theta_dot [rad/s], delta_dot_1..3 [m/s]), (8,).
Deflection w(x, t) = sum_i phi_i(x) delta_i(t) [m], x in [0, L] along the beam.

Shape functions [A] (docs/models/p002_flexible_link.md (a); Book 1984; De Luca &
Siciliano 1991): clamped-free
    phi_i(x) = c_i [cosh b_i x - cos b_i x - s_i (sinh b_i x - sin b_i x)],
    s_i = (cosh b_i L + cos b_i L) / (sinh b_i L + sin b_i L),
with b_i L the roots of cos(bL) cosh(bL) = -1 (1.8751, 4.6941, 7.8548) and c_i such that
phi_i(L) = 1 [A], so delta_i is the modal tip deflection in metres.  The given frequencies
are the clamped ones (their ratios 1 : 6.25 : 17.56 are the cantilever's 1 : 6.27 : 17.55),
so K_ff is fixed by them, not by E I [A] (docs/models/p002_flexible_link.md (e)).

Not modelled: centrifugal stiffening, large deflections, tip payload (M_p = J_p = 0 [A]),
motor electrical dynamics (the servo amplifier is a pure gain K_a [A]).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from adaptlab.sim.linalg import rotation_z
from adaptlab.sim.simulate import Body

N_MODES = 3  # the simulation must contain three modes [P]; the controller sees two


def cantilever_roots(n: int = N_MODES) -> np.ndarray:
    """b_i L, i = 1..n: roots of cos(z) cosh(z) + 1 = 0 (clamped-free beam), (n,)."""
    roots = []
    for i in range(1, n + 1):
        z = (i - 0.5) * math.pi  # asymptotic root, then Newton
        for _ in range(50):
            f = math.cos(z) * math.cosh(z) + 1.0
            df = -math.sin(z) * math.cosh(z) + math.cos(z) * math.sinh(z)
            step = f / df
            z -= step
            if abs(step) < 1e-15:
                break
        roots.append(z)
    return np.array(roots)


@dataclass(frozen=True)
class FlexibleLinkParams:
    """Physical parameters of paper 002's test bed; SI units.

    Beam 48 in x 2 in x 1/8 in aluminium [P]; material 6061-T6 [A]; hub and actuator data
    [A] (docs/models/p002_flexible_link.md (d)): the servo amplifier maps the controller
    output u to the hub torque K_a u, which is what makes the paper's PD error comparable
    to the reference.
    """

    length: float = 1.2192  # L [m], 48 in [P]
    width: float = 0.0508  # b [m], 2 in [P]
    thickness: float = 3.175e-3  # [m], 1/8 in [P]
    density: float = 2710.0  # rho [kg/m^3], 6061-T6 [A]
    youngs_modulus: float = 68.9e9  # E [Pa], 6061-T6 [A] (informative: K_ff uses the freqs)
    frequencies: tuple[float, float, float] = (1.6, 10.0, 28.1)  # clamped modes [Hz] [P]
    damping_ratios: tuple[float, float, float] = (0.02, 0.02, 0.02)  # zeta_i [A]
    J_h: float = 0.5  # motor + gearbox + hub inertia [kg m^2] [A]
    b_h: float = 1.0  # hub viscous friction [N m s/rad] [A]
    F_c: float = 0.3  # hub Coulomb friction [N m] [A]
    eps_v: float = 1e-3  # tanh smoothing velocity of sgn in friction [rad/s] [A]
    K_a: float = 0.05  # actuator gain [N m per control unit] [A]
    F_e: float = 0.3  # level of the switchable "extra friction term" [N m] [A]

    @property
    def rho_A(self) -> float:
        """Mass per length rho A [kg/m]."""
        return self.density * self.width * self.thickness

    @property
    def beam_mass(self) -> float:
        return self.rho_A * self.length

    @property
    def omegas(self) -> np.ndarray:
        """Clamped modal angular frequencies omega_i = 2 pi f_i [rad/s], (3,)."""
        return 2.0 * math.pi * np.asarray(self.frequencies, dtype=np.float64)

    @property
    def EI_effective(self) -> float:
        """E I that reproduces f_1 for a uniform clamped beam [N m^2] (0.846 E I nominal)."""
        bL = cantilever_roots(1)[0]
        return self.omegas[0] ** 2 * self.rho_A * self.length**4 / bL**4


def mode_shapes(x: np.ndarray, L: float, n: int = N_MODES) -> np.ndarray:
    """phi_i(x) for x (T,) [m] -> (T, n), tip-normalised phi_i(L) = 1 [A]."""
    x = np.asarray(x, dtype=np.float64)
    out = np.empty((x.shape[0], n))
    for i, bL in enumerate(cantilever_roots(n)):
        b = bL / L
        s = (math.cosh(bL) + math.cos(bL)) / (math.sinh(bL) + math.sin(bL))

        def raw(xx, b=b, s=s):
            return np.cosh(b * xx) - np.cos(b * xx) - s * (np.sinh(b * xx) - np.sin(b * xx))

        out[:, i] = raw(x) / raw(np.array([L]))[0]
    return out


def modal_matrices(p: FlexibleLinkParams) -> dict[str, np.ndarray | float]:
    """J_t [kg m^2], h (3,) [kg m], M_ff, K_ff, D_ff (3, 3) by the formulas of
    docs/models/p002_flexible_link.md (a).

    The integrals use 64-point Gauss-Legendre quadrature: the integrands are entire
    functions, so this is exact to rounding.
    """
    L, rA = p.length, p.rho_A
    nodes, weights = np.polynomial.legendre.leggauss(64)
    x = 0.5 * L * (nodes + 1.0)
    wq = 0.5 * L * weights
    phi = mode_shapes(x, L)
    h = rA * (wq * x) @ phi
    M_ff = rA * (phi * wq[:, None]).T @ phi
    m_ii = np.diag(M_ff)
    w = p.omegas
    K_ff = np.diag(m_ii * w**2)
    D_ff = np.diag(2.0 * np.asarray(p.damping_ratios) * w * m_ii)
    J_t = p.J_h + rA * L**3 / 3.0
    return {"J_t": J_t, "h": h, "M_ff": M_ff, "K_ff": K_ff, "D_ff": D_ff}


def system_matrices(p: FlexibleLinkParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (4, 4) mass M, damping D (structural only) and stiffness K of eq. (1)."""
    m = modal_matrices(p)
    M = np.zeros((4, 4))
    M[0, 0] = m["J_t"]
    M[0, 1:] = m["h"]
    M[1:, 0] = m["h"]
    M[1:, 1:] = m["M_ff"]
    D = np.zeros((4, 4))
    D[1:, 1:] = m["D_ff"]
    K = np.zeros((4, 4))
    K[1:, 1:] = m["K_ff"]
    return M, D, K


def pinned_frequencies(p: FlexibleLinkParams) -> np.ndarray:
    """Unconstrained (free hub) modal frequencies [Hz] of the model, (3,)."""
    M, _, K = system_matrices(p)
    lam = np.linalg.eigvals(np.linalg.solve(M, K)).real
    lam = np.sort(lam[lam > 1e-9])
    return np.sqrt(lam) / (2.0 * math.pi)


@njit(cache=True)
def hub_friction(theta_dot: float, b_h: float, F_c: float, F_e: float, eps_v: float, extra: bool):
    """F_hub + F_extra [N m], opposing theta_dot [rad/s] [A]
    (docs/models/p002_flexible_link.md (a)).

    F_hub = b_h theta_dot + F_c tanh(theta_dot / eps_v);
    F_extra = F_e tanh(theta_dot / eps_v) + 0.5 F_e theta_dot when switched on.
    """
    sgn = math.tanh(theta_dot / eps_v)
    f = b_h * theta_dot + F_c * sgn
    if extra:
        f += F_e * sgn + 0.5 * F_e * theta_dot
    return f


@njit(cache=True, error_model="numpy")
def flexible_link_rhs(x, torque, Minv, D, K, b_h, F_c, F_e, eps_v, extra, dx):
    """dx = f(x, torque) of eq. (1): x (8,), torque [N m] at the hub, Minv, D, K (4, 4)."""
    rhs = np.empty(4)
    for i in range(4):
        acc = 0.0
        for j in range(4):
            acc -= D[i, j] * x[4 + j] + K[i, j] * x[j]
        rhs[i] = acc
    rhs[0] += torque - hub_friction(x[4], b_h, F_c, F_e, eps_v, extra)
    for i in range(4):
        dx[i] = x[4 + i]
        acc = 0.0
        for j in range(4):
            acc += Minv[i, j] * rhs[j]
        dx[4 + i] = acc


@njit(cache=True, error_model="numpy")
def rk4_step(x, torque, h, Minv, D, K, b_h, F_c, F_e, eps_v, extra, k1, k2, k3, k4, xt):
    """One classical RK4 step of length h [s] in place on x (8,), torque held (ZOH)."""
    flexible_link_rhs(x, torque, Minv, D, K, b_h, F_c, F_e, eps_v, extra, k1)
    for i in range(8):
        xt[i] = x[i] + 0.5 * h * k1[i]
    flexible_link_rhs(xt, torque, Minv, D, K, b_h, F_c, F_e, eps_v, extra, k2)
    for i in range(8):
        xt[i] = x[i] + 0.5 * h * k2[i]
    flexible_link_rhs(xt, torque, Minv, D, K, b_h, F_c, F_e, eps_v, extra, k3)
    for i in range(8):
        xt[i] = x[i] + h * k3[i]
    flexible_link_rhs(xt, torque, Minv, D, K, b_h, F_c, F_e, eps_v, extra, k4)
    for i in range(8):
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


def dynamics(t: float, x: np.ndarray, torque: float, p: FlexibleLinkParams, extra: bool = False):
    """dx/dt (8,) in plain numpy, for checks and the numpy baseline (t unused: autonomous)."""
    M, D, K = system_matrices(p)
    rhs = -D @ x[4:] - K @ x[:4]
    rhs[0] += torque - hub_friction(x[4], p.b_h, p.F_c, p.F_e, p.eps_v, extra)
    return np.concatenate([x[4:], np.linalg.solve(M, rhs)])


def energy(x: np.ndarray, p: FlexibleLinkParams) -> float:
    """Kinetic + elastic energy [J] of state x (8,)."""
    M, _, K = system_matrices(p)
    return 0.5 * x[4:] @ M @ x[4:] + 0.5 * x[:4] @ K @ x[:4]


# -- 3D view ---------------------------------------------------------------------------------
N_SEGMENTS = 10  # the drawn beam: boxes along w(x, t)
_HUB_HEIGHT = 0.3  # [m] the beam moves in a horizontal plane 0.3 m above the floor
_HUB_RADIUS = 0.06


def link_bodies(p: FlexibleLinkParams) -> list[Body]:
    """Pedestal, hub, the beam's segments, the tip (with a trail) and the reference ray."""
    seg = p.length / N_SEGMENTS
    beam = [
        # the 2 in side is vertical and the 1/8 in side horizontal: the beam bends in the
        # horizontal plane; the drawn thickness is doubled so it stays visible.
        Body(f"beam{i}", "box", (seg * 1.02, 2 * p.thickness, p.width), 0xC0C7D1)
        for i in range(N_SEGMENTS)
    ]
    return [
        Body("pedestal", "cylinder", (0.035, _HUB_HEIGHT - 0.04), 0x555B66),
        Body("hub", "cylinder", (_HUB_RADIUS, 0.08), 0x1F2937),
        *beam,
        Body("tip", "sphere", (0.025,), 0xF59E0B, trail=True),
        Body("reference", "box", (p.length, 0.004, 0.004), 0x22C55E, opacity=0.5),
    ]


class LinkView:
    """World poses of ``link_bodies`` from the hub angle and the modal amplitudes."""

    def __init__(self, p: FlexibleLinkParams) -> None:
        self.length = p.length
        self.xs = np.linspace(0.0, p.length, N_SEGMENTS + 1)
        self.phi = mode_shapes(self.xs, p.length)  # (nodes, modes)

    def poses(self, theta: float, delta: np.ndarray, q_d: float, exaggeration: float):
        """(N_SEGMENTS + 4, 4, 4): pedestal, hub, beam segments along w(x, t) with the
        deflection drawn ``exaggeration`` times, tip, reference ray at q_d [rad]."""
        xs, L = self.xs, self.length
        w = exaggeration * self.phi @ np.asarray(delta)
        R_hub = rotation_z(theta)[:3, :3]
        hub = np.array([0.0, 0.0, _HUB_HEIGHT])
        poses = np.tile(np.eye(4), (4 + N_SEGMENTS, 1, 1))
        # pedestal and hub are cylinders along z, the hub's axis
        poses[0, :3, 3] = (0.0, 0.0, (_HUB_HEIGHT - 0.04) / 2)
        poses[1, :3, :3] = R_hub
        poses[1, :3, 3] = hub
        for i in range(N_SEGMENTS):
            mid = np.array([0.5 * (xs[i] + xs[i + 1]), 0.5 * (w[i] + w[i + 1]), 0.0])
            slope = math.atan2(w[i + 1] - w[i], xs[i + 1] - xs[i])
            poses[2 + i, :3, :3] = R_hub @ rotation_z(slope)[:3, :3]
            poses[2 + i, :3, 3] = hub + R_hub @ mid
        poses[2 + N_SEGMENTS, :3, 3] = hub + R_hub @ np.array([L, w[-1], 0.0])
        R_ref = rotation_z(q_d)[:3, :3]
        poses[3 + N_SEGMENTS, :3, :3] = R_ref
        poses[3 + N_SEGMENTS, :3, 3] = hub + R_ref @ np.array([L / 2, 0.0, 0.045])
        return poses
