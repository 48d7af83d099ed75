"""Nonholonomic mobile modular manipulator: a two-wheel platform with a castor and a
3-DOF arm (paper 004, Li, Liu & Yan 2005; model: docs/models/p004_mobile_manipulator.md (a)).

Coordinates [P]:
  zeta = [x_m, y_m, phi_m, phi_L, phi_R, q1, q2, q3] (8,) [m, m, rad, rad x 5]:
  O_m is the midpoint of the driving-wheel axle, phi_m the heading, phi_L/R the wheel
  angles, q1 (yaw), q2, q3 (pitch) the arm joints.
  Independent velocities qdot = [phi_L_dot, phi_R_dot, q1_dot, q2_dot, q3_dot] (5,).

Nonholonomic constraints A(xi) S(xi) = 0, eq. (1) [R]: zeta_dot = S_bar qdot with
  S(xi) = [[rf c/2, rf c/2], [rf s/2, rf s/2], [-rf/dm, rf/dm], [1, 0], [0, 1]],
  S_bar = blockdiag(S, I_3) (8, 5),  zeta_ddot = S_bar qddot + S_bar_dot qdot.

Constrained dynamics (3) [P], reduced by S_bar^T (S_bar^T C lambda = 0, S_bar^T B = I_5):
  S_bar^T H S_bar qddot + S_bar^T (H S_bar_dot qdot + V zeta_dot + G) = tau + J^T F_ext.

Kinematics (2), (4): x = ee position (3,) [m], J = (dx/dzeta) S_bar (3, 5), xdot = J qdot.

The rigid-body model (docs/models/p004_mobile_manipulator.md (a)) is the chain
PX -> PY -> RZ (platform, at axle height, so its pinocchio configuration is
[x_m, y_m, phi_m]), two RevoluteY wheels at y = +-dm/2 (left at +dm/2; a positive wheel
rotation drives forward, so v_wheel = rf phi_dot) and the arm RZ -> RY -> RY with a frame
"ee" at the tip of link 3.
``build_model`` builds it in pinocchio (poses and cross-checks); the compiled loop uses
the small numba tree algorithms below (RNEA, CRBA, world-aligned point Jacobian) on the
same tree, tested against pinocchio's crba, nonLinearEffects and frame Jacobian.

Robot parameters: the paper gives none; the values of docs/models/p004_mobile_manipulator.md (a) are
[A] (a Li & Liu-like platform with PowerCube-type modules), including the rotational
inertias of the arm modules: module 1 is a solid cylinder of radius 0.05 m, links 2-3
uniform rods with a radius of 0.04 m. The castor is massless and unconstrained [A], so
it is drawn only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from adaptlab.sim.linalg import Z_TO_Y, cross, matmul, matmul_tn, solve_spd, translation
from adaptlab.sim.simulate import Body

# Joint types of the tree: prismatic along x/y/z (0, 1, 2), revolute about x/y/z (3, 4, 5).
PX, PY, PZ, RX, RY, RZ = 0, 1, 2, 3, 4, 5
N_JOINTS = 8
#: joint i's parent (-1 is the floor): platform chain 0-1-2, wheels 3, 4 on the platform
#: 2, arm 5-6-7 on the platform.
PARENTS = np.array([-1, 0, 1, 2, 2, 2, 5, 6], dtype=np.int64)
JOINT_TYPES = np.array([PX, PY, RZ, RY, RY, RZ, RY, RY], dtype=np.int64)
JOINT_NAMES = ("x_m", "y_m", "phi_m", "wheel_L", "wheel_R", "q1", "q2", "q3")
EE_JOINT = 7
#: the initial state (docs/models/p004_mobile_manipulator.md (a)): arm raised, elbow bent down [A].
ZETA0 = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.6, 1.2])


@dataclass(frozen=True)
class MobileManipulatorParams:
    """Robot parameters (docs/models/p004_mobile_manipulator.md (a), all [A]: the paper
    gives none). SI units."""

    rf: float = 0.10  # driving-wheel radius [m]
    dm: float = 0.40  # track, wheel to wheel [m] (docs/models/p004_mobile_manipulator.md (e))
    m_p: float = 30.0  # platform mass [kg]
    l_G: float = 0.10  # COM ahead of O_m [m]
    h_G: float = 0.10  # COM above the axle [m]
    I_p: tuple[float, float, float] = (0.6, 0.8, 1.2)  # platform inertia about G [kg m^2]
    m_w: float = 1.0  # wheel mass [kg]; I_yy = m rf^2 / 2, I_xx = I_zz = m rf^2 / 4
    arm_base: tuple[float, float, float] = (0.15, 0.0, 0.30)  # in the platform frame [m]
    h1: float = 0.15  # module 1 height [m]
    m1: float = 2.0  # module 1 mass [kg]
    l2: float = 0.30  # link 2 length [m]
    m2: float = 2.5  # link 2 mass [kg]
    l3: float = 0.30  # link 3 length [m]
    m3: float = 1.5  # link 3 mass [kg]
    g: float = 9.81  # gravity [m/s^2], along -z

    def body_inertias(self):
        """(mass (8,), com (8, 3), inertia about the COM (8, 3, 3)) in joint frames."""
        mass = np.zeros(N_JOINTS)
        com = np.zeros((N_JOINTS, 3))
        inertia = np.zeros((N_JOINTS, 3, 3))
        mass[2], com[2] = self.m_p, (self.l_G, 0.0, self.h_G)
        inertia[2] = np.diag(self.I_p)
        rw2 = self.m_w * self.rf**2
        for j in (3, 4):
            mass[j] = self.m_w
            inertia[j] = np.diag([rw2 / 4, rw2 / 2, rw2 / 4])
        r1, rl = 0.05, 0.04  # [A] module radii
        mass[5], com[5] = self.m1, (0.0, 0.0, self.h1 / 2)
        i1 = self.m1 * (3 * r1**2 + self.h1**2) / 12
        inertia[5] = np.diag([i1, i1, self.m1 * r1**2 / 2])
        for j, m, length in ((6, self.m2, self.l2), (7, self.m3, self.l3)):
            mass[j], com[j] = m, (length / 2, 0.0, 0.0)
            il = m * length**2 / 12
            inertia[j] = np.diag([m * rl**2 / 2, il, il])
        return mass, com, inertia

    def placements(self) -> np.ndarray:
        """(8, 3) joint origins in the parent joint frame [m] (all rotations identity)."""
        p = np.zeros((N_JOINTS, 3))
        p[0] = (0.0, 0.0, self.rf)  # the platform frame sits at axle height
        p[3] = (0.0, self.dm / 2, 0.0)
        p[4] = (0.0, -self.dm / 2, 0.0)
        p[5] = self.arm_base
        p[6] = (0.0, 0.0, self.h1)
        p[7] = (self.l2, 0.0, 0.0)
        return p

    def ee_offset(self) -> np.ndarray:
        """(3,) ee point in the frame of joint q3 [m]: the tip of link 3."""
        return np.array([self.l3, 0.0, 0.0])

    def as_arrays(self):
        """The tuple the kernels take: (placements (8,3), mass (8,), com (8,3),
        inertia (8,3,3), ee offset (3,), geometry (rf, dm, g) (3,))."""
        mass, com, inertia = self.body_inertias()
        return (
            self.placements(),
            mass,
            com,
            inertia,
            self.ee_offset(),
            np.array([self.rf, self.dm, self.g]),
        )


def build_model(p: MobileManipulatorParams | None = None):
    """The pinocchio model of docs/models/p004_mobile_manipulator.md (a): PX-PY-RZ platform, two
    RevoluteY wheels, arm RZ-RY-RY, frame "ee"; gravity (0, 0, -g). Returns (model, ee
    frame id)."""
    import pinocchio as pin

    p = p or MobileManipulatorParams()
    model = pin.Model()
    model.gravity.linear = np.array([0.0, 0.0, -p.g])
    kinds = {
        PX: pin.JointModelPX,
        PY: pin.JointModelPY,
        RY: pin.JointModelRY,
        RZ: pin.JointModelRZ,
    }
    mass, com, inertia = p.body_inertias()
    place = p.placements()
    ids: list[int] = []
    for i in range(N_JOINTS):
        parent = 0 if PARENTS[i] < 0 else ids[PARENTS[i]]
        jid = model.addJoint(
            parent,
            kinds[int(JOINT_TYPES[i])](),
            pin.SE3(np.eye(3), place[i]),
            JOINT_NAMES[i],
        )
        model.appendBodyToJoint(jid, pin.Inertia(mass[i], com[i], inertia[i]), pin.SE3.Identity())
        ids.append(jid)
    fid = model.addFrame(
        pin.Frame("ee", ids[EE_JOINT], pin.SE3(np.eye(3), p.ee_offset()), pin.FrameType.OP_FRAME)
    )
    return model, fid


# -- compiled tree algorithms (featherstone, linear-first spatial vectors) ----------------


@njit(cache=True)
def _joint_local(jtype, qi, place, R, p):
    """Pose (R (3,3), p (3,)) of a joint frame in its parent frame for joint value qi."""
    for a in range(3):
        p[a] = place[a]
        for b in range(3):
            R[a, b] = 1.0 if a == b else 0.0
    if jtype < 3:
        p[jtype] += qi
    else:
        c, s = np.cos(qi), np.sin(qi)
        ax = jtype - 3
        i, j = (ax + 1) % 3, (ax + 2) % 3
        R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c


@njit(cache=True)
def forward_kinematics(placements, zeta, Rl, pl, oR, op):
    """Local (Rl, pl) and world (oR (8,3,3), op (8,3)) poses of the 8 joint frames."""
    for i in range(N_JOINTS):
        _joint_local(JOINT_TYPES[i], zeta[i], placements[i], Rl[i], pl[i])
        par = PARENTS[i]
        if par < 0:
            oR[i] = Rl[i]
            op[i] = pl[i]
        else:
            for a in range(3):
                acc = op[par, a]
                for b in range(3):
                    acc += oR[par, a, b] * pl[i, b]
                op[i, a] = acc
                for b in range(3):
                    s = 0.0
                    for c in range(3):
                        s += oR[par, a, c] * Rl[i, c, b]
                    oR[i, a, b] = s


@njit(cache=True)
def rnea(placements, mass, com, inertia, g, zeta, zeta_dot, zeta_ddot, Rl, pl, tau):
    """Inverse dynamics tau = H zeta_ddot + V zeta_dot + G (8,) [N, N m] of the tree.

    Rl, pl: local joint poses from ``forward_kinematics`` at zeta. Gravity enters as an
    upward acceleration g of the floor (the usual RNEA trick). Spatial vectors are
    linear-first (v, w); a joint type's code is the index of its axis in that 6-vector.
    """
    v = np.zeros((N_JOINTS, 6))
    a = np.zeros((N_JOINTS, 6))
    f = np.zeros((N_JOINTS, 6))
    src = np.empty(6)
    tmp = np.empty(3)
    sv = np.empty(3)
    h = np.empty(6)
    for i in range(N_JOINTS):
        par = PARENTS[i]
        R = Rl[i]
        p = pl[i]
        for which in range(2):
            # parent velocity / acceleration moved to the child origin, child coordinates
            if par < 0:
                src[:] = 0.0
                if which == 1:
                    src[2] = g
            else:
                src[:] = v[par] if which == 0 else a[par]
            dst = v[i] if which == 0 else a[i]
            tmp[0] = src[4] * p[2] - src[5] * p[1]
            tmp[1] = src[5] * p[0] - src[3] * p[2]
            tmp[2] = src[3] * p[1] - src[4] * p[0]
            for r in range(3):
                s_lin = 0.0
                s_ang = 0.0
                for c in range(3):
                    s_lin += R[c, r] * (src[c] + tmp[c])
                    s_ang += R[c, r] * src[3 + c]
                dst[r] = s_lin
                dst[3 + r] = s_ang
        ax = JOINT_TYPES[i]
        qd = zeta_dot[i]
        # a_i += v_i x (S qd): (v, w) x (s_v, s_w) = (w x s_v + v x s_w, w x s_w)
        vi = v[i]
        if ax < 3:
            ai = ax
            # w x (qd e_ax)
            sv[:] = 0.0
            sv[ai] = qd
            tmp[0] = vi[4] * sv[2] - vi[5] * sv[1]
            tmp[1] = vi[5] * sv[0] - vi[3] * sv[2]
            tmp[2] = vi[3] * sv[1] - vi[4] * sv[0]
            for r in range(3):
                a[i, r] += tmp[r]
        else:
            sw = sv
            sw[:] = 0.0
            sw[ax - 3] = qd
            tmp[0] = vi[1] * sw[2] - vi[2] * sw[1]
            tmp[1] = vi[2] * sw[0] - vi[0] * sw[2]
            tmp[2] = vi[0] * sw[1] - vi[1] * sw[0]
            for r in range(3):
                a[i, r] += tmp[r]
            tmp[0] = vi[4] * sw[2] - vi[5] * sw[1]
            tmp[1] = vi[5] * sw[0] - vi[3] * sw[2]
            tmp[2] = vi[3] * sw[1] - vi[4] * sw[0]
            for r in range(3):
                a[i, 3 + r] += tmp[r]
        v[i, ax] += qd
        a[i, ax] += zeta_ddot[i]
        # f_i = I a_i + v_i x* (I v_i), (v, w) x* (f, n) = (w x f, w x n + v x f)
        _spatial_inertia_times(mass[i], com[i], inertia[i], a[i], f[i])
        _spatial_inertia_times(mass[i], com[i], inertia[i], v[i], h)
        w0, w1, w2 = vi[3], vi[4], vi[5]
        f[i, 0] += w1 * h[2] - w2 * h[1]
        f[i, 1] += w2 * h[0] - w0 * h[2]
        f[i, 2] += w0 * h[1] - w1 * h[0]
        f[i, 3] += w1 * h[5] - w2 * h[4] + vi[1] * h[2] - vi[2] * h[1]
        f[i, 4] += w2 * h[3] - w0 * h[5] + vi[2] * h[0] - vi[0] * h[2]
        f[i, 5] += w0 * h[4] - w1 * h[3] + vi[0] * h[1] - vi[1] * h[0]
    fp = np.empty(3)
    np_ = np.empty(3)
    for i in range(N_JOINTS - 1, -1, -1):
        tau[i] = f[i, JOINT_TYPES[i]]
        par = PARENTS[i]
        if par >= 0:
            # child force to the parent: f_p = R f, n_p = R n + p x f_p
            R = Rl[i]
            p = pl[i]
            for r in range(3):
                s_lin = 0.0
                s_ang = 0.0
                for c in range(3):
                    s_lin += R[r, c] * f[i, c]
                    s_ang += R[r, c] * f[i, 3 + c]
                fp[r] = s_lin
                np_[r] = s_ang
            f[par, 0] += fp[0]
            f[par, 1] += fp[1]
            f[par, 2] += fp[2]
            f[par, 3] += np_[0] + p[1] * fp[2] - p[2] * fp[1]
            f[par, 4] += np_[1] + p[2] * fp[0] - p[0] * fp[2]
            f[par, 5] += np_[2] + p[0] * fp[1] - p[1] * fp[0]


@njit(cache=True)
def _spatial_inertia_times(m, c, Ic, mot, out):
    """out = I mot: f = m (v - c x w), n = Ic w + c x f (about the body origin)."""
    cw = np.empty(3)
    cross(c, mot[3:], cw)
    for r in range(3):
        out[r] = m * (mot[r] - cw[r])
    cross(c, out[:3], cw)
    for r in range(3):
        s = cw[r]
        for k in range(3):
            s += Ic[r, k] * mot[3 + k]
        out[3 + r] = s


@njit(cache=True)
def spatial_inertias(mass, com, inertia, I6):
    """I6 (8, 6, 6): the constant body spatial inertias in their joint frames,
    [[m 1, -m [c]x], [m [c]x, Ic - m [c]x [c]x]] (linear-first)."""
    for i in range(N_JOINTS):
        m = mass[i]
        c = com[i]
        cx = np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]])
        for r in range(3):
            for k in range(3):
                cc = 0.0
                for q in range(3):
                    cc += cx[r, q] * cx[q, k]
                I6[i, r, k] = m if r == k else 0.0
                I6[i, r, 3 + k] = -m * cx[r, k]
                I6[i, 3 + r, k] = m * cx[r, k]
                I6[i, 3 + r, 3 + k] = inertia[i, r, k] - m * cc


@njit(cache=True)
def crba(I6, Rl, pl, H, Ic, X, T6):
    """Joint-space inertia H(zeta) (8, 8) [kg, kg m, kg m^2] by composite rigid bodies.

    I6 from ``spatial_inertias``; Ic (8, 6, 6), X (6, 6), T6 (6, 6) are workspace.
    """
    Ic[:, :, :] = I6
    for i in range(N_JOINTS - 1, -1, -1):
        par = PARENTS[i]
        if par >= 0:
            _motion_transform(Rl[i], pl[i], X)
            matmul(Ic[i], X, T6)  # Ic_par += X^T Ic_i X
            for r in range(6):
                for k in range(6):
                    acc = 0.0
                    for q in range(6):
                        acc += X[q, r] * T6[q, k]
                    Ic[par, r, k] += acc
    H[:, :] = 0.0
    F = np.empty(6)
    G = np.empty(6)
    for i in range(N_JOINTS):
        ax = JOINT_TYPES[i]
        for r in range(6):
            F[r] = Ic[i, r, ax]
        H[i, i] = F[ax]
        j = i
        while PARENTS[j] >= 0:
            _motion_transform(Rl[j], pl[j], X)
            for r in range(6):
                acc = 0.0
                for q in range(6):
                    acc += X[q, r] * F[q]
                G[r] = acc
            F[:] = G
            j = PARENTS[j]
            H[i, j] = F[JOINT_TYPES[j]]
            H[j, i] = H[i, j]


@njit(cache=True)
def _motion_transform(R, p, X):
    """X (6, 6): motion parent -> child for a child frame (R, p) in the parent frame,
    [[R^T, -R^T [p]x], [0, R^T]]."""
    for r in range(3):
        # row r of -R^T [p]x is -(R[:, r] x p)... written out: (R^T [p]x)[r, k]
        c0, c1, c2 = R[0, r], R[1, r], R[2, r]
        X[r, 3] = -(c1 * p[2] - c2 * p[1])
        X[r, 4] = -(c2 * p[0] - c0 * p[2])
        X[r, 5] = -(c0 * p[1] - c1 * p[0])
        for k in range(3):
            X[r, k] = R[k, r]
            X[3 + r, 3 + k] = R[k, r]
            X[3 + r, k] = 0.0


@njit(cache=True)
def ee_position_jacobian(ee_offset, oR, op, x, Jz):
    """ee position x (3,) [m] and its world-aligned Jacobian dx/dzeta Jz (3, 8)."""
    for a in range(3):
        s = op[EE_JOINT, a]
        for b in range(3):
            s += oR[EE_JOINT, a, b] * ee_offset[b]
        x[a] = s
    Jz[:, :] = 0.0
    arm = np.empty(3)
    col = np.empty(3)
    j = EE_JOINT
    while j >= 0:
        jt = JOINT_TYPES[j]
        ax = jt % 3
        if jt < 3:
            for a in range(3):
                Jz[a, j] = oR[j, a, ax]
        else:
            for a in range(3):
                arm[a] = x[a] - op[j, a]
            cross(oR[j, :, ax].copy(), arm, col)
            for a in range(3):
                Jz[a, j] = col[a]
        j = PARENTS[j]


@njit(cache=True)
def s_bar(geom, zeta, S):
    """S_bar(zeta) (8, 5) of eq. (1): zeta_dot = S_bar qdot. geom = (rf, dm, g)."""
    rf, dm = geom[0], geom[1]
    c, s = np.cos(zeta[2]), np.sin(zeta[2])
    S[:, :] = 0.0
    S[0, 0] = S[0, 1] = rf * c / 2
    S[1, 0] = S[1, 1] = rf * s / 2
    S[2, 0] = -rf / dm
    S[2, 1] = rf / dm
    S[3, 0] = 1.0
    S[4, 1] = 1.0
    S[5, 2] = S[6, 3] = S[7, 4] = 1.0


@njit(cache=True)
def s_bar_dot_qdot(geom, zeta, qdot, out):
    """S_bar_dot qdot (8,): only the platform rows depend on phi_m."""
    rf, dm = geom[0], geom[1]
    v = rf * (qdot[0] + qdot[1]) / 2
    w = rf * (qdot[1] - qdot[0]) / dm
    out[:] = 0.0
    out[0] = -np.sin(zeta[2]) * w * v
    out[1] = np.cos(zeta[2]) * w * v


@njit(cache=True)
def reduced_dynamics(model, I6, zeta, qdot, S, Mr, b, Rl, pl):
    """Reduced dynamics (3): Mr = S_bar^T H S_bar (5, 5) and
    b = S_bar^T (H S_bar_dot qdot + V zeta_dot + G) (5,), so Mr qddot + b = tau + J^T F.

    model = (placements, mass, com, inertia, ee_offset, geom); I6 from
    ``spatial_inertias``; S = S_bar (8, 5) at zeta; Rl, pl from ``forward_kinematics``
    at zeta. One RNEA with zeta_ddot = S_bar_dot qdot gives the whole bias term.
    """
    placements, mass, com, inertia, _, geom = model
    H = np.empty((N_JOINTS, N_JOINTS))
    Ic = np.empty((N_JOINTS, 6, 6))
    X = np.empty((6, 6))
    T6 = np.empty((6, 6))
    crba(I6, Rl, pl, H, Ic, X, T6)
    zd = np.empty(N_JOINTS)
    for a in range(N_JOINTS):
        acc = 0.0
        for c in range(5):
            acc += S[a, c] * qdot[c]
        zd[a] = acc
    zdd = np.empty(N_JOINTS)
    s_bar_dot_qdot(geom, zeta, qdot, zdd)
    full = np.empty(N_JOINTS)
    rnea(placements, mass, com, inertia, geom[2], zeta, zd, zdd, Rl, pl, full)
    HS = np.empty((N_JOINTS, 5))
    matmul(H, S, HS)
    matmul_tn(S, HS, Mr)
    for c in range(5):
        acc = 0.0
        for a in range(N_JOINTS):
            acc += S[a, c] * full[a]
        b[c] = acc


@njit(cache=True)
def task_jacobian(model, zeta, Rl, pl, oR, op, Jz, S, x, J):
    """Kinematics (1), (2), (4) at zeta: joint poses (Rl, pl local; oR, op world, from
    ``forward_kinematics``), ee position x (3,) [m], S = S_bar (8, 5) and the task Jacobian
    J = (dx/dzeta) S_bar (3, 5); Jz (3, 8) receives dx/dzeta. ``model`` as in
    ``reduced_dynamics``."""
    forward_kinematics(model[0], zeta, Rl, pl, oR, op)
    ee_position_jacobian(model[4], oR, op, x, Jz)
    s_bar(model[5], zeta, S)
    matmul(Jz, S, J)


@njit(cache=True)
def accelerations(Mr, b, tau, J, F, rhs, qdd):
    """qddot (5,) of the reduced dynamics (3): Mr qddot = tau + J^T F_ext - b, with Mr
    symmetric positive definite (Cholesky); rhs (5,) is workspace."""
    for c in range(5):
        acc = tau[c] - b[c]
        for a in range(3):
            acc += J[a, c] * F[a]
        rhs[c] = acc
    solve_spd(Mr, rhs, qdd)


@njit(cache=True)
def integrate(h, S, qdd, qdot, zeta):
    """One semi-implicit Euler step (docs/models/p004_mobile_manipulator.md (a)):
    qdot += h qddot, then zeta += h S_bar qdot."""
    for c in range(5):
        qdot[c] += h * qdd[c]
    for a in range(N_JOINTS):
        acc = 0.0
        for c in range(5):
            acc += S[a, c] * qdot[c]
        zeta[a] += h * acc


def dynamics_terms(params: MobileManipulatorParams, zeta, zeta_dot, zeta_ddot):
    """Python entry for tests: (H (8,8), rnea tau (8,), x (3,), Jz (3,8)) at a state."""
    placements, mass, com, inertia, ee, geom = params.as_arrays()
    Rl = np.empty((N_JOINTS, 3, 3))
    pl = np.empty((N_JOINTS, 3))
    oR = np.empty((N_JOINTS, 3, 3))
    op = np.empty((N_JOINTS, 3))
    forward_kinematics(placements, np.asarray(zeta, float), Rl, pl, oR, op)
    H = np.empty((8, 8))
    I6 = np.empty((N_JOINTS, 6, 6))
    spatial_inertias(mass, com, inertia, I6)
    crba(I6, Rl, pl, H, np.empty((N_JOINTS, 6, 6)), np.empty((6, 6)), np.empty((6, 6)))
    tau = np.empty(8)
    rnea(
        placements,
        mass,
        com,
        inertia,
        geom[2],
        np.asarray(zeta, float),
        np.asarray(zeta_dot, float),
        np.asarray(zeta_ddot, float),
        Rl,
        pl,
        tau,
    )
    x = np.empty(3)
    Jz = np.empty((3, 8))
    ee_position_jacobian(ee, oR, op, x, Jz)
    return H, tau, x, Jz


# -- 3D view -----------------------------------------------------------------------------
_PLATFORM = (0.60, 0.30, 0.25)  # box [m]; top at the arm base (0.30 m above the axle)
_PLATFORM_CENTER = np.array([0.10, 0.0, 0.175])
_CASTOR = np.array([0.32, 0.0, -0.05])  # in the platform frame: touches the floor
_WHEEL_WIDTH = 0.04
_ARROW_LENGTH = 0.15  # [m per N] drawn length of the force arrow, capped
_Z_TO_Y = Z_TO_Y[:3, :3]  # a cylinder's axis (z) onto a wheel's axle (y)


def manipulator_bodies(p: MobileManipulatorParams, path: np.ndarray) -> list[Body]:
    """Platform, wheels (with spokes, so that they show their turning), castor, the three
    arm modules, the end effector (with a trail), the desired point, the desired ``path``
    (N, 3) [m] as a line and the force arrow."""
    return [
        Body("platform", "box", _PLATFORM, 0x64748B),
        Body("wheel_L", "cylinder", (p.rf, _WHEEL_WIDTH), 0x1F2937),
        Body("wheel_R", "cylinder", (p.rf, _WHEEL_WIDTH), 0x1F2937),
        Body("spoke_L", "box", (1.8 * p.rf, 0.01, 0.03), 0xF8FAFC),
        Body("spoke_R", "box", (1.8 * p.rf, 0.01, 0.03), 0xF8FAFC),
        Body("castor", "sphere", (0.05,), 0x374151),
        Body("module1", "cylinder", (0.05, p.h1), 0x3B82F6),
        Body("link2", "box", (p.l2, 0.06, 0.06), 0xF59E0B),
        Body("link3", "box", (p.l3, 0.05, 0.05), 0x10B981),
        Body("ee", "sphere", (0.025,), 0xEF4444, trail=True),
        Body("ee_desired", "sphere", (0.02,), 0x22C55E, opacity=0.5),
        Body("helix", "line", (), 0x22C55E, points=tuple(map(tuple, path.tolist()))),
        Body("force_arrow", "cylinder", (0.008, _ARROW_LENGTH), 0xA855F7),
    ]


def _pose(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = translation(*p)
    T[:3, :3] = R
    return T


def manipulator_poses(p: MobileManipulatorParams, placements: np.ndarray, zeta: np.ndarray,
                      x_d: np.ndarray, F: np.ndarray, shift: np.ndarray) -> np.ndarray:
    """(13, 4, 4) world poses of ``manipulator_bodies`` at zeta (8,); x_d (3,) the desired
    point, F (3,) [N] the force on the hand (the arrow is shown only while F != 0,
    ``manipulator_visibility``), ``shift`` (3,) [m] the offset of the drawn path.
    Cylinders lie along their body's z axis (sim.simulate.Body)."""  # fmt: skip
    oR = np.empty((N_JOINTS, 3, 3))
    op = np.empty((N_JOINTS, 3))
    forward_kinematics(placements, zeta, np.empty((N_JOINTS, 3, 3)), np.empty((N_JOINTS, 3)),
                       oR, op)  # fmt: skip
    poses = np.empty((13, 4, 4))
    Rp, pp = oR[2], op[2]
    poses[0] = _pose(Rp, pp + Rp @ _PLATFORM_CENTER)
    for k, j in enumerate((3, 4)):
        side = 1.0 if j == 3 else -1.0
        poses[1 + k] = _pose(oR[j] @ _Z_TO_Y, op[j])
        # the spoke sits on the outer face so that the wheel's rotation shows
        out = np.array([0.0, side * (_WHEEL_WIDTH / 2 + 0.006), 0.0])
        poses[3 + k] = _pose(oR[j], op[j] + oR[j] @ out)
    poses[5] = _pose(Rp, pp + Rp @ _CASTOR)
    poses[6] = _pose(oR[5], op[5] + oR[5] @ np.array([0.0, 0.0, p.h1 / 2]))
    poses[7] = _pose(oR[6], op[6] + oR[6] @ np.array([p.l2 / 2, 0.0, 0.0]))
    poses[8] = _pose(oR[7], op[7] + oR[7] @ np.array([p.l3 / 2, 0.0, 0.0]))
    ee = op[7] + oR[7] @ p.ee_offset()
    poses[9] = translation(*ee)
    poses[10] = translation(*x_d)
    poses[11] = translation(*shift)
    f_norm = float(np.linalg.norm(F))
    poses[12] = translation(*ee)
    if f_norm > 0.0:
        z = F / f_norm  # the arrow (the cylinder's z axis) points along the force
        helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        xa = np.cross(helper, z)
        xa /= np.linalg.norm(xa)
        poses[12] = _pose(np.column_stack([xa, np.cross(z, xa), z]), ee + z * (_ARROW_LENGTH / 2))
    return poses


def manipulator_visibility(F: np.ndarray) -> np.ndarray:
    """(13,) bool: every body of ``manipulator_bodies`` but the force arrow while F = 0."""
    shown = np.ones(13, dtype=bool)
    shown[12] = bool(np.any(np.asarray(F) != 0.0))
    return shown
