"""Paper 003: 3-DOF direct-drive (DD) PUMA-configuration arm with a 4.7 kg load on/off.

Equation (1) [P]:  T = M(theta) theta_dd + h(theta, theta_d) + G(theta) + F(theta_d) + T_n,
with friction (10) [P]  F_k = b_k theta_d_k + L_f,k sgn(theta_d_k),
b = (1.04, 4.05, 0.35) N m s, L_f = (3.38, 3.30, 2.06) N m; motor limits (220, 160, 60) N m.

The paper's own model [11] is unavailable; this is the PUMA-configuration substitute of
docs/models/p003_dd_arm.md (a) [A]:
  * joint 1 RevoluteZ on a 0.5 m pedestal; joint 2 RevoluteY d1 = 0.50 m above it;
    joint 3 RevoluteY a2 = 0.40 m along x of link 2; tool point a3 = 0.40 m along link 3;
    gravity along -z; negative q2 lifts the arm;
  * links (mass [kg], COM in the joint frame [m], inertia about the COM [kg m^2]):
    link 1: 15.0, on axis, (0.30, 0.30, 1.00); link 2: 12.0, (0.25, 0, 0),
    (0.03, 0.35, 0.35); link 3: 2.0, (0.15, 0, 0), (0.002, 0.04, 0.04);
  * DD rotor inertias (0.08, 0.06, 0.02) kg m^2 as pinocchio ``armature``;
  * load [A]: a point mass of 4.7 kg [P] on link 3 at r_load = 0.15 m from joint 3
    (forearm clamp; r_load = 0.40 m, the tip, is the stress case).

Pinocchio (``build_model``) is the reference model; the hot loop uses ``rnea`` below, a
recursive Newton-Euler for this chain in numba (link-frame recursion, classical
accelerations, gravity as an upward base acceleration).  tests/sim/test_paper003.py
checks it against ``pin.rnea``, ``pin.crba`` and ``pin.computeGeneralizedGravity`` to
1e-9, unloaded and loaded.

Kernel layouts (float64):
  links : (3, 10) per link  [m, cx, cy, cz, Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (COM frame axes
          = joint frame axes); arm : (3,) armature [kg m^2].
  Joint axes are fixed: z, y, y.  Placements: joint 2 at (0, 0, d1) in frame 1, joint 3
  at (a2, 0, 0) in frame 2 (the pedestal height does not enter the dynamics).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numba import njit

from adaptlab.sim.linalg import Z_TO_Y, cross, rotation_y, rotation_z, translation
from adaptlab.sim.simulate import Body

G0 = 9.81  # [m/s^2] [A], docs/models/p003_dd_arm.md (d)
PEDESTAL = 0.5  # [m] height of joint 1 above the floor [A]
AXES = np.array([2, 1, 1], dtype=np.int64)  # joint axis index per joint: z, y, y
N_LINK = 10
N_WORK = 28  # rows of the rnea scratch array


@dataclass(frozen=True)
class DDArmParams:
    """The substitute DD arm of docs/models/p003_dd_arm.md (a) [A].  Lengths [m], masses
    [kg], inertias about the COM [kg m^2] as (xx, yy, zz) per link, COM offsets along the
    link x axis."""

    d1: float = 0.50
    a2: float = 0.40
    a3: float = 0.40
    m: tuple[float, float, float] = (15.0, 12.0, 2.0)
    com_x: tuple[float, float, float] = (0.0, 0.25, 0.15)
    inertia: tuple[tuple[float, float, float], ...] = (
        (0.30, 0.30, 1.00),
        (0.03, 0.35, 0.35),
        (0.002, 0.04, 0.04),
    )
    armature: tuple[float, float, float] = (0.08, 0.06, 0.02)
    g: float = G0

    def links(self, load_mass: float = 0.0, r_load: float = 0.15) -> np.ndarray:
        """(3, 10) kernel layout; a point load ``load_mass`` [kg] at ``r_load`` [m] on
        link 3's x axis is merged into link 3 (parallel-axis theorem)."""
        L = np.zeros((3, N_LINK))
        for i in range(3):
            L[i, 0] = self.m[i]
            L[i, 1] = self.com_x[i]
            L[i, 4:7] = self.inertia[i]
        if load_mass > 0.0:
            m3, c3 = L[2, 0], L[2, 1]
            mt = m3 + load_mass
            c = (m3 * c3 + load_mass * r_load) / mt
            # About the new COM: link inertia shifted by (c3 - c), point mass at (r - c);
            # the shift is along x, so it adds to yy and zz only.
            dI = m3 * (c3 - c) ** 2 + load_mass * (r_load - c) ** 2
            L[2, 0], L[2, 1] = mt, c
            L[2, 5] += dI
            L[2, 6] += dI
        return L

    def perturbed(
        self, m2: float, c2: float, m3: float, I2: float, armature: float
    ) -> DDArmParams:
        """The CT controller's "inaccurate Lagrangian model" [A]
        (docs/models/p003_dd_arm.md (b)): link-2 mass, COM and inertia and link-3 mass
        scaled, rotor inertias scaled (the scales are the ``controller.*_scale`` specs of
        sim/systems/dd_arm_parameters.py)."""
        m = (self.m[0], self.m[1] * m2, self.m[2] * m3)
        com = (self.com_x[0], self.com_x[1] * c2, self.com_x[2])
        i2 = self.inertia[1]
        inertia = (self.inertia[0], (I2 * i2[0], I2 * i2[1], I2 * i2[2]), self.inertia[2])
        a = self.armature
        arm = (armature * a[0], armature * a[1], armature * a[2])
        return replace(self, m=m, com_x=com, inertia=inertia, armature=arm)

    def armature_array(self) -> np.ndarray:
        return np.array(self.armature, dtype=np.float64)


# -- pinocchio reference model ---------------------------------------------------------
def build_model(params: DDArmParams | None = None, load_mass: float = 0.0, r_load: float = 0.15):
    """The arm as a pinocchio Model built in code (docs/models/p003_dd_arm.md (a)); frames
    "tip" and "load".

    Joint 1 sits on the pedestal (z = 0.5 m); gravity (0, 0, -g).  A load is merged into
    link 3 exactly as ``DDArmParams.links`` does (the two must agree: tested).
    """
    import pinocchio as pin

    p = params or DDArmParams()
    L = p.links(load_mass, r_load)
    model = pin.Model()
    model.gravity.linear = np.array([0.0, 0.0, -p.g])
    joints = (pin.JointModelRZ(), pin.JointModelRY(), pin.JointModelRY())
    places = (
        pin.SE3(np.eye(3), np.array([0.0, 0.0, PEDESTAL])),
        pin.SE3(np.eye(3), np.array([0.0, 0.0, p.d1])),
        pin.SE3(np.eye(3), np.array([p.a2, 0.0, 0.0])),
    )
    parent = 0
    for i in range(3):
        jid = model.addJoint(parent, joints[i], places[i], f"joint{i + 1}")
        Ic = np.array(
            [
                [L[i, 4], L[i, 7], L[i, 8]],
                [L[i, 7], L[i, 5], L[i, 9]],
                [L[i, 8], L[i, 9], L[i, 6]],
            ]
        )
        model.appendBodyToJoint(jid, pin.Inertia(L[i, 0], L[i, 1:4].copy(), Ic), pin.SE3.Identity())
        parent = jid
    model.armature = np.array(p.armature, dtype=float)
    model.addFrame(
        pin.Frame(
            "tip", 3, 0, pin.SE3(np.eye(3), np.array([p.a3, 0.0, 0.0])), pin.FrameType.OP_FRAME
        )
    )
    model.addFrame(
        pin.Frame(
            "load", 3, 0, pin.SE3(np.eye(3), np.array([r_load, 0, 0])), pin.FrameType.OP_FRAME
        )
    )
    return model


# -- compiled dynamics ------------------------------------------------------------------
@njit(cache=True, inline="always")
def _rot_t(axis, c, s, v, out):
    """out = R(axis, q)^T v with c = cos q, s = sin q (R maps child to parent)."""
    if axis == 2:
        out[0] = c * v[0] + s * v[1]
        out[1] = -s * v[0] + c * v[1]
        out[2] = v[2]
    else:  # y
        out[0] = c * v[0] - s * v[2]
        out[1] = v[1]
        out[2] = s * v[0] + c * v[2]


@njit(cache=True, inline="always")
def _rot(axis, c, s, v, out):
    """out = R(axis, q) v."""
    if axis == 2:
        out[0] = c * v[0] - s * v[1]
        out[1] = s * v[0] + c * v[1]
        out[2] = v[2]
    else:
        out[0] = c * v[0] + s * v[2]
        out[1] = v[1]
        out[2] = -s * v[0] + c * v[2]


@njit(cache=True, error_model="numpy")
def rnea(links, arm, d1, a2, g, q, v, a, tau, w):
    """Inverse dynamics tau = M(q) a + h(q, v) + g * G1(q) of (1), friction excluded.

    links : (3, 10), arm : (3,) [kg m^2] (module layout); d1, a2 [m]; g [m/s^2] (0 drops
    gravity); q, v, a : (3,) [rad, rad/s, rad/s^2]; tau : (3,) out [N m];
    w : (N_WORK, 3) scratch.  Equal to pin.rnea (armature included) on ``build_model``.
    """
    om, dom, acc = w[0:3], w[3:6], w[6:9]
    F, N = w[9:12], w[12:15]
    t1, t2, t3, t4 = w[15], w[16], w[17], w[18]
    cs, sn = w[19], w[20]
    pvec = w[21:24]
    po, pdo, pa = w[24], w[25], w[26]
    for i in range(3):
        for k in range(3):
            pvec[i, k] = 0.0
            po[k] = 0.0
            pdo[k] = 0.0
            pa[k] = 0.0
    pvec[1, 2] = d1
    pvec[2, 0] = a2
    pa[2] = g  # base accelerating upwards = gravity
    for i in range(3):
        ax = 2 if i == 0 else 1
        cs[i] = np.cos(q[i])
        sn[i] = np.sin(q[i])
        p = pvec[i]
        # origin acceleration in the parent frame, then rotate into frame i
        cross(pdo, p, t2)
        cross(po, p, t3)
        cross(po, t3, t4)
        for k in range(3):
            t1[k] = pa[k] + t2[k] + t4[k]
        _rot_t(ax, cs[i], sn[i], t1, acc[i])
        _rot_t(ax, cs[i], sn[i], po, om[i])
        _rot_t(ax, cs[i], sn[i], pdo, dom[i])
        # joint rate about the local axis; dom += om_parent x (axis qd)
        t2[0] = 0.0
        t2[1] = 0.0
        t2[2] = 0.0
        t2[ax] = v[i]
        cross(om[i], t2, t3)
        for k in range(3):
            dom[i, k] += t3[k]
        om[i, ax] += v[i]
        dom[i, ax] += a[i]
        for k in range(3):
            po[k] = om[i, k]
            pdo[k] = dom[i, k]
            pa[k] = acc[i, k]
    for i in range(3):
        m = links[i, 0]
        c = links[i, 1:4]
        Ixx, Iyy, Izz = links[i, 4], links[i, 5], links[i, 6]
        Ixy, Ixz, Iyz = links[i, 7], links[i, 8], links[i, 9]
        # COM acceleration
        cross(dom[i], c, t2)
        cross(om[i], c, t3)
        cross(om[i], t3, t4)
        for k in range(3):
            F[i, k] = m * (acc[i, k] + t2[k] + t4[k])
        o = om[i]
        Iw0 = Ixx * o[0] + Ixy * o[1] + Ixz * o[2]
        Iw1 = Ixy * o[0] + Iyy * o[1] + Iyz * o[2]
        Iw2 = Ixz * o[0] + Iyz * o[1] + Izz * o[2]
        t3[0], t3[1], t3[2] = Iw0, Iw1, Iw2
        cross(o, t3, t4)
        dd = dom[i]
        N[i, 0] = Ixx * dd[0] + Ixy * dd[1] + Ixz * dd[2] + t4[0]
        N[i, 1] = Ixy * dd[0] + Iyy * dd[1] + Iyz * dd[2] + t4[1]
        N[i, 2] = Ixz * dd[0] + Iyz * dd[1] + Izz * dd[2] + t4[2]
        # moment about the frame origin
        cross(c, F[i], t2)
        for k in range(3):
            N[i, k] += t2[k]
    for i in range(2, -1, -1):
        if i < 2:
            ax = 1  # child joints 2, 3 both rotate about y
            _rot(ax, cs[i + 1], sn[i + 1], F[i + 1], t2)
            _rot(ax, cs[i + 1], sn[i + 1], N[i + 1], t3)
            cross(pvec[i + 1], t2, t4)
            for k in range(3):
                F[i, k] += t2[k]
                N[i, k] += t3[k] + t4[k]
        ax = 2 if i == 0 else 1
        tau[i] = N[i, ax] + arm[i] * a[i]


@njit(cache=True, error_model="numpy")
def mass_matrix(links, arm, d1, a2, q, M, w, zc):
    """Joint-space inertia M(q) : (3, 3) [kg m^2] by unit-acceleration RNEA columns
    (no velocity, no gravity); armature on the diagonal.  w : (N_WORK, 3), zc : (3, 3)
    scratch."""
    z = zc[0]
    e = zc[1]
    col = zc[2]
    for j in range(3):
        for k in range(3):
            z[k] = 0.0
            e[k] = 0.0
        e[j] = 1.0
        rnea(links, arm, d1, a2, 0.0, q, z, e, col, w)
        for i in range(3):
            M[i, j] = col[i]
    for i in range(3):
        for j in range(i + 1, 3):
            s = 0.5 * (M[i, j] + M[j, i])
            M[i, j] = s
            M[j, i] = s


@njit(cache=True, error_model="numpy")
def tip_position(d1, a2, a3, q, out):
    """Tool point p = FK(q) : (3,) [m] in the world frame (floor z = 0), for (11)."""
    r = a2 * np.cos(q[1]) + a3 * np.cos(q[1] + q[2])
    out[0] = np.cos(q[0]) * r
    out[1] = np.sin(q[0]) * r
    out[2] = PEDESTAL + d1 - a2 * np.sin(q[1]) - a3 * np.sin(q[1] + q[2])


def frames(params: DDArmParams, q: np.ndarray) -> list[np.ndarray]:
    """World transforms (4, 4) of joint frames 1, 2, 3 and the tip at q (numpy)."""

    T1 = translation(0, 0, PEDESTAL) @ rotation_z(q[0])
    T2 = T1 @ translation(0, 0, params.d1) @ rotation_y(q[1])
    T3 = T2 @ translation(params.a2) @ rotation_y(q[2])
    return [T1, T2, T3, T3 @ translation(params.a3)]


def dynamics_terms(params: DDArmParams, q, v, load_mass=0.0, r_load=0.15):
    """(M (3,3), h + G (3,), G (3,)) at one state, new arrays; for checks and notebooks."""
    L = params.links(load_mass, r_load)
    arm = params.armature_array()
    q = np.ascontiguousarray(q, dtype=np.float64)
    v = np.ascontiguousarray(v, dtype=np.float64)
    w = np.empty((N_WORK, 3))
    M = np.empty((3, 3))
    mass_matrix(L, arm, params.d1, params.a2, q, M, w, np.empty((3, 3)))
    nle = np.empty(3)
    rnea(L, arm, params.d1, params.a2, params.g, q, v, np.zeros(3), nle, w)
    G = np.empty(3)
    rnea(L, arm, params.d1, params.a2, params.g, q, np.zeros(3), np.zeros(3), G, w)
    return M, nle, G


# -- 3D view -----------------------------------------------------------------------------


def tip_line(params: DDArmParams, q_start: np.ndarray, move: np.ndarray,
             n: int = 40) -> tuple[tuple[float, float, float], ...]:  # fmt: skip
    """World points of the tip along the joint-space line q_start + s move, s in [0, 1]
    (the path of a point-to-point move, drawn on the view)."""
    s = np.linspace(0.0, 1.0, n)
    qs = np.asarray(q_start)[None, :] + s[:, None] * np.asarray(move)[None, :]
    tips = [frames(params, q)[3][:3, 3] for q in qs]
    return tuple((float(p[0]), float(p[1]), float(p[2])) for p in tips)


def arm_bodies(params: DDArmParams, path: tuple[tuple[float, float, float], ...]) -> list[Body]:
    """Pedestal, motors, links, the load box, the tip (with a trail), the reference tip
    and the tip ``path`` of the moves (``tip_line``)."""
    p = params
    return [
        Body("pedestal", "box", (0.35, 0.35, PEDESTAL), 0x555B66),
        Body("motor1", "cylinder", (0.16, 0.12), 0x1F2937),
        Body("column", "cylinder", (0.07, p.d1), 0x3B82F6),
        Body("motor2", "cylinder", (0.13, 0.16), 0x1F2937),
        Body("upper_arm", "box", (p.a2, 0.08, 0.08), 0x3B82F6),
        Body("motor3", "cylinder", (0.09, 0.12), 0x1F2937),
        Body("forearm", "box", (p.a3, 0.06, 0.06), 0xF59E0B),
        Body("load", "box", (0.12, 0.12, 0.12), 0xDC2626),
        Body("tip", "sphere", (0.03,), 0x10B981, trail=True),
        Body("tip_ref", "sphere", (0.025,), 0xA3A3A3, opacity=0.5),
        Body("tip_path", "line", (), 0x9CA3AF, points=path),
    ]


def arm_poses(params: DDArmParams, q: np.ndarray, q_r: np.ndarray, loaded: bool,
              r_load: float) -> np.ndarray:  # fmt: skip
    """(11, 4, 4) world poses of ``arm_bodies``: the load box hangs under the forearm at
    r_load [m] (shown only while attached, ``arm_visibility``); tip_ref sits at FK(q_r).
    Cylinders lie along their body's z axis (sim.simulate.Body)."""
    p = params
    T1, T2, T3, Tt = frames(p, q)
    poses = np.empty((11, 4, 4))
    poses[0] = translation(0.0, 0.0, PEDESTAL / 2)
    poses[1] = T1 @ translation(0, 0, 0.06)  # joint-1 axis is z, as the cylinder's
    poses[2] = T1 @ translation(0, 0, p.d1 / 2)
    poses[3] = T2 @ Z_TO_Y  # joint-2 and joint-3 axes are y
    poses[4] = T2 @ translation(p.a2 / 2)
    poses[5] = T3 @ Z_TO_Y
    poses[6] = T3 @ translation(p.a3 / 2)
    poses[7] = T3 @ translation(r_load, 0, -0.09)
    poses[8] = Tt
    poses[9] = translation(*frames(p, q_r)[3][:3, 3])
    poses[10] = np.eye(4)
    return poses


def arm_visibility(loaded: bool) -> np.ndarray:
    """(11,) bool: every body of ``arm_bodies`` but the load box while no load is attached."""
    shown = np.ones(11, dtype=bool)
    shown[7] = loaded
    return shown
