"""Two-link planar arm in the vertical plane with point masses at the link tips.

Paper 000 (Selmic & Lewis), eqs. (7.1)-(7.2); Lewis, Abdallah & Dawson (1993) [17].
docs/models/p000_two_link_arm.md (a):  M(q) qdd + Vm(q, qdot) qdot + G(q) + F(qdot) + tau_d = tau.

q = (theta1, theta2) [rad]: theta1 from the horizontal, theta2 relative to link 1.
Parameters [P]: a1 = 1.1 m, a2 = 1.0 m, m1 = 3 kg, m2 = 2.3 kg; g = 9.8 m/s^2 [A].

The closed form is what the compiled loop uses; ``build_model`` builds the same arm
in pinocchio (two RevoluteZ joints in the x-y plane, gravity along -y, point masses
with zero rotational inertia) for link poses and for cross-checks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from adaptlab.sim.linalg import Y_TO_Z, translation
from adaptlab.sim.simulate import Body


@dataclass(frozen=True)
class TwoLinkArmParams:
    """Arm parameters (paper 000, Sec. 7). Lengths [m], masses [kg], g [m/s^2]."""

    a1: float = 1.1
    a2: float = 1.0
    m1: float = 3.0
    m2: float = 2.3
    g: float = 9.8

    def as_array(self) -> np.ndarray:
        """(5,) float64 array (a1, a2, m1, m2, g), the layout the kernels use."""
        return np.array([self.a1, self.a2, self.m1, self.m2, self.g], dtype=np.float64)


@njit(cache=True)
def mass_matrix(p: np.ndarray, q: np.ndarray, M: np.ndarray) -> None:
    """Inertia matrix M(q) (7.1)-(7.2) into M : (2, 2) [kg m^2]. p : (5,) arm parameters."""
    a1, a2, m1, m2 = p[0], p[1], p[2], p[3]
    c2 = np.cos(q[1])
    M[0, 0] = (m1 + m2) * a1 * a1 + m2 * a2 * a2 + 2.0 * m2 * a1 * a2 * c2
    M[0, 1] = m2 * a2 * a2 + m2 * a1 * a2 * c2
    M[1, 0] = M[0, 1]
    M[1, 1] = m2 * a2 * a2


@njit(cache=True)
def coriolis_matrix(p: np.ndarray, q: np.ndarray, qdot: np.ndarray, Vm: np.ndarray) -> None:
    """Skew-consistent Coriolis/centripetal matrix Vm(q, qdot) into Vm : (2, 2) [kg m^2/s].

    Vm = m2 a1 a2 sin(theta2) [[-th2dot, -(th1dot + th2dot)], [th1dot, 0]], so that
    Vm qdot is the velocity term of (7.1)-(7.2) and Mdot - 2 Vm is skew-symmetric.
    """
    k = p[3] * p[0] * p[1] * np.sin(q[1])
    Vm[0, 0] = -k * qdot[1]
    Vm[0, 1] = -k * (qdot[0] + qdot[1])
    Vm[1, 0] = k * qdot[0]
    Vm[1, 1] = 0.0


@njit(cache=True)
def gravity(p: np.ndarray, q: np.ndarray, G: np.ndarray) -> None:
    """Gravity torque G(q) (7.1)-(7.2) into G : (2,) [N m]."""
    a1, a2, m1, m2, g = p[0], p[1], p[2], p[3], p[4]
    c12 = np.cos(q[0] + q[1])
    G[0] = (m1 + m2) * g * a1 * np.cos(q[0]) + m2 * g * a2 * c12
    G[1] = m2 * g * a2 * c12


def dynamics_terms(params: TwoLinkArmParams, q: np.ndarray, qdot: np.ndarray):
    """(M (2,2), Vm (2,2), G (2,)) at one state, as new arrays; a convenience for checks."""
    p = params.as_array()
    M = np.empty((2, 2))
    Vm = np.empty((2, 2))
    G = np.empty(2)
    q = np.ascontiguousarray(q, dtype=np.float64)
    qdot = np.ascontiguousarray(qdot, dtype=np.float64)
    mass_matrix(p, q, M)
    coriolis_matrix(p, q, qdot, Vm)
    gravity(p, q, G)
    return M, Vm, G


def build_model(params: TwoLinkArmParams):
    """The arm as a pinocchio Model: joints "joint1", "joint2" (RevoluteZ), frame "tip".

    Point masses m1, m2 at (a1, 0, 0) and (a2, 0, 0) of each joint frame, zero rotational
    inertia; gravity (0, -g, 0), so the x-y plane is the vertical plane of the paper.
    """
    import pinocchio as pin

    model = pin.Model()
    model.gravity.linear = np.array([0.0, -params.g, 0.0])
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "joint1")
    model.appendBodyToJoint(
        j1,
        pin.Inertia(params.m1, np.array([params.a1, 0.0, 0.0]), np.zeros((3, 3))),
        pin.SE3.Identity(),
    )
    placement2 = pin.SE3(np.eye(3), np.array([params.a1, 0.0, 0.0]))
    j2 = model.addJoint(j1, pin.JointModelRZ(), placement2, "joint2")
    model.appendBodyToJoint(
        j2,
        pin.Inertia(params.m2, np.array([params.a2, 0.0, 0.0]), np.zeros((3, 3))),
        pin.SE3.Identity(),
    )
    model.addFrame(
        pin.Frame(
            "tip", j2, pin.SE3(np.eye(3), np.array([params.a2, 0.0, 0.0])), pin.FrameType.OP_FRAME
        )
    )
    return model


# -- 3D view -----------------------------------------------------------------------------
# The arm moves in the x-y plane with y up (pinocchio model); the viewer is z-up, so the
# world frame of the 3D view is rotated +90 deg about x: (x, y, z) -> (x, -z, y).
_BASE_HEIGHT = 2.3  # [m] the shoulder sits above the floor so that the arm never hits it
_WORLD = translation(0.0, 0.0, _BASE_HEIGHT) @ Y_TO_Z
_PEDESTAL = translation(0.0, 0.25, _BASE_HEIGHT / 2)


def arm_bodies(p: TwoLinkArmParams) -> list[Body]:
    """Pedestal, two links, two joint drums and the two point masses (the tip leaves a trail)."""
    return [
        Body("pedestal", "box", (0.3, 0.3, _BASE_HEIGHT), 0x555B66),
        Body("link1", "box", (p.a1, 0.08, 0.08), 0x3B82F6),
        Body("link2", "box", (p.a2, 0.07, 0.07), 0xF59E0B),
        Body("joint1", "cylinder", (0.09, 0.14), 0x1F2937),
        Body("joint2", "cylinder", (0.08, 0.13), 0x1F2937),
        Body("mass1", "sphere", (0.11,), 0x1E40AF),
        Body("mass2", "sphere", (0.10,), 0xB45309, trail=True),
    ]


class ArmView:
    """World poses of ``arm_bodies`` from the joint angles, by pinocchio's kinematics."""

    def __init__(self, p: TwoLinkArmParams) -> None:
        self.model = build_model(p)
        self.data = self.model.createData()
        # link1, link2, joint1, joint2, mass1, mass2 in the frame of their joint.
        # The joint drums are cylinders along the joint axis, the model's z: no offset.
        self.offsets = np.stack((translation(p.a1 / 2), translation(p.a2 / 2), np.eye(4),
                                 np.eye(4), translation(p.a1), translation(p.a2)))  # fmt: skip

    def poses(self, q: np.ndarray) -> np.ndarray:
        """(7, 4, 4) world transforms for q : (2,) [rad]."""
        import pinocchio as pin

        pin.forwardKinematics(self.model, self.data, q)
        o1 = self.data.oMi[1].homogeneous
        o2 = self.data.oMi[2].homogeneous
        poses = np.empty((7, 4, 4))
        poses[0] = _PEDESTAL
        # Bodies 1..6 alternate between the frames of joint 1 and joint 2.
        poses[1:] = _WORLD @ (np.stack((o1, o2, o1, o2, o1, o2)) @ self.offsets)
        return poses
