"""Unicycle mobile robot (Pioneer 2DX) with velocity inputs: De La Cruz & Carelli (2006).

Paper 001 (Rossomando, Soria & Carelli 2013), eqs. (55)-(57); the model page is
docs/models/p001_unicycle.md (a).
The printed equations are missing from the paper's text; the model below is
reconstructed [R] from the cited model (Martins et al. 2008):

    x_p_dot = u cos(psi) - a w sin(psi) + delta_x                     (55) kinematics
    y_p_dot = u sin(psi) + a w cos(psi) + delta_y
    psi_dot = w
    u_dot   = (th3/th1) w^2 - (th4/th1) u + u_ref/th1 + delta_u       (56) dynamics
    w_dot   = -(th5/th2) u w - (th6/th2) w + w_ref/th2 + delta_w

State x = [x_p, y_p, psi, u, w] : (5,) in [m, m, rad, m/s, rad/s]; (x_p, y_p) is the
point of interest h, a = 0.2 m [A] ahead of the wheel-axle midpoint.  Inputs
v_ref = [u_ref, w_ref] : (2,) [m/s, rad/s], the references of the robot's internal
velocity loops, saturated at |u_ref| <= 0.75 m/s, |w_ref| <= 1.745 rad/s [A, Martins
toolbox].  delta_u = delta_w = 0 [A]: the dynamic uncertainty is the mismatch of
the identified parameters theta (Table 1 [P]) between the true and nominal robot.

Kinematic uncertainty (the paper: "functions of slip velocities and orientation";
the form is an assumption [A], docs/models/p001_unicycle.md (a)):

    delta_x = -kappa_s u cos(psi) - nu_lat sin(psi)
    delta_y = -kappa_s u sin(psi) + nu_lat cos(psi),   nu_lat = -kappa_lat u w

kappa_s = 0.10 (10 % longitudinal slip), kappa_lat = 0.05 s (skid growing with the
centripetal acceleration u w).

Output y = [x_p, y_p] has relative degree 2 in each channel (eq. (58)):

    y_ddot = A(x) + B(x) v_ref     (slip-free part; the controllers use nominal theta)
    B = [[cos psi / th1, -a sin psi / th2], [sin psi / th1, a cos psi / th2]],
    det B = a / (th1 th2) != 0   (Assumption 4 of the paper).

Pinocchio is not used (docs/models/p001_unicycle.md (f)): the model is phenomenological
(theta lumps motor, PD-loop and mass properties), with no multibody part.  The 3D view of
the robot is ``unicycle_bodies`` (what is drawn) and ``unicycle_poses`` (where, from the
state).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from adaptlab.sim.linalg import Z_TO_Y, rotation_z, translation
from adaptlab.sim.simulate import Body

#: Identified parameters theta = [th1 .. th6] of Table 1 [P]; units th1, th2 [s],
#: th3 [s m/rad^2], th4, th6 [-], th5 [s/m].
ROBOTS: dict[str, np.ndarray] = {
    "pioneer_3dx": np.array([0.24089, 0.2424, -9.3603e-4, 0.99629, -3.725e-3, 1.0915]),
    "pioneer_2dx": np.array([0.3037, 0.2768, -4.018e-4, 0.9835, -3.818e-3, 1.0725]),
    "pioneer_2dx_4kg": np.array([0.1992, 0.13736, -1.954e-3, 0.9907, -1.554e-2, 0.9866]),
}
ROBOT_LABELS = {
    "pioneer_3dx": "Pioneer 3DX",
    "pioneer_2dx": "Pioneer 2DX",
    "pioneer_2dx_4kg": "Pioneer 2DX + 4 kg load",
}

A_POI = 0.2  # [m] point of interest ahead of the axle [A] (Martins toolbox a = 0.2)
U_MAX = 0.75  # [m/s] |u_ref| limit [A] (toolbox umax)
W_MAX = 1.745  # [rad/s] |w_ref| limit [A] (toolbox wmax)
DU_MAX = 0.3  # [m/s^2] optional |u_dot| limit [A] (toolbox dumax)
DW_MAX = 1.745  # [rad/s^2] optional |w_dot| limit [A] (toolbox dwmax)
KAPPA_S = 0.10  # [-] longitudinal slip [A]
KAPPA_LAT = 0.05  # [s] lateral skid per unit centripetal acceleration [A]
X0 = np.array([0.2, -0.2, 0.0, 0.0, 0.0])  # initial state [A]; the reference starts at 0


@njit(cache=True, error_model="numpy", nogil=True)
def slip_velocity(x, kappa_s, kappa_lat, out):
    """Kinematic uncertainty [delta_x, delta_y] : (2,) [m/s] of the slip model [A]."""
    psi, u, w = x[2], x[3], x[4]
    c, s = np.cos(psi), np.sin(psi)
    nu_lat = -kappa_lat * u * w
    out[0] = -kappa_s * u * c - nu_lat * s
    out[1] = -kappa_s * u * s + nu_lat * c


@njit(cache=True, error_model="numpy", nogil=True)
def unicycle_derivative(x, v, theta, a, kappa_s, kappa_lat, accel_limit, dx):
    """dx/dt : (5,) of (55)-(56) for state x (5,), held input v = [u_ref, w_ref] (2,),
    true parameters theta (6,), a [m]; slip model on when kappa_s or kappa_lat != 0;
    accel_limit: clip |u_dot| <= DU_MAX, |w_dot| <= DW_MAX (optional toolbox limits)."""
    psi, u, w = x[2], x[3], x[4]
    c, s = np.cos(psi), np.sin(psi)
    nu_lat = -kappa_lat * u * w
    dx[0] = u * c - a * w * s - kappa_s * u * c - nu_lat * s
    dx[1] = u * s + a * w * c - kappa_s * u * s + nu_lat * c
    dx[2] = w
    th1, th2, th3, th4, th5, th6 = theta[0], theta[1], theta[2], theta[3], theta[4], theta[5]
    du = (th3 * w * w - th4 * u + v[0]) / th1
    dw = (-th5 * u * w - th6 * w + v[1]) / th2
    if accel_limit:
        du = min(max(du, -DU_MAX), DU_MAX)
        dw = min(max(dw, -DW_MAX), DW_MAX)
    dx[3] = du
    dx[4] = dw


@njit(cache=True, error_model="numpy", nogil=True)
def rk4_step(x, v, theta, a, kappa_s, kappa_lat, accel_limit, dt, k1, k2, k3, k4, xs):
    """One classical Runge-Kutta step of length dt [s] with v held (zero-order hold),
    in place on x (5,); k1..k4, xs : (5,) work arrays."""
    unicycle_derivative(x, v, theta, a, kappa_s, kappa_lat, accel_limit, k1)
    for j in range(5):
        xs[j] = x[j] + 0.5 * dt * k1[j]
    unicycle_derivative(xs, v, theta, a, kappa_s, kappa_lat, accel_limit, k2)
    for j in range(5):
        xs[j] = x[j] + 0.5 * dt * k2[j]
    unicycle_derivative(xs, v, theta, a, kappa_s, kappa_lat, accel_limit, k3)
    for j in range(5):
        xs[j] = x[j] + dt * k3[j]
    unicycle_derivative(xs, v, theta, a, kappa_s, kappa_lat, accel_limit, k4)
    for j in range(5):
        x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])


@njit(cache=True, error_model="numpy", nogil=True)
def output_rate(x, a, out):
    """y_dot = L_f h : (2,) [m/s], the slip-free kinematics of (55) from (psi, u, w)."""
    psi, u, w = x[2], x[3], x[4]
    c, s = np.cos(psi), np.sin(psi)
    out[0] = u * c - a * w * s
    out[1] = u * s + a * w * c


@njit(cache=True, error_model="numpy", nogil=True)
def drift_and_gain(x, theta, a, A, B):
    """A(x) (2,) [m/s^2] and B(x) (2, 2) of y_ddot = A + B v_ref for parameters theta
    (the Lie derivatives (58) [P/R], docs/models/p001_unicycle.md (a)); slip is not part
    of this model."""
    psi, u, w = x[2], x[3], x[4]
    c, s = np.cos(psi), np.sin(psi)
    th1, th2, th3, th4, th5, th6 = theta[0], theta[1], theta[2], theta[3], theta[4], theta[5]
    fu = th3 / th1 * w * w - th4 / th1 * u  # u_dot with v_ref = 0
    fw = -th5 / th2 * u * w - th6 / th2 * w  # w_dot with v_ref = 0
    A[0] = fu * c - u * w * s - a * fw * s - a * w * w * c
    A[1] = fu * s + u * w * c + a * fw * c - a * w * w * s
    B[0, 0] = c / th1
    B[0, 1] = -a * s / th2
    B[1, 0] = s / th1
    B[1, 1] = a * c / th2


def axle_pose(x: np.ndarray, a: float = A_POI) -> tuple[float, float, float]:
    """(x, y, psi) of the axle midpoint [m, m, rad]: the point of interest minus a ahead."""
    return x[0] - a * np.cos(x[2]), x[1] - a * np.sin(x[2]), x[2]


# -- 3D view -----------------------------------------------------------------------------
# Pioneer 2DX-like geometry [m] (drawing only): 44 x 33 cm red body, 19 cm wheels.
_WHEEL_R, _WHEEL_W, _TRACK = 0.095, 0.05, 0.38
_BODY = (0.44, 0.33, 0.16)
_BODY_Z = 0.07 + _BODY[2] / 2  # the body's underside clears the floor by 7 cm
_BODY_BACK = 0.06  # the body's centre sits behind the wheel axle
_CASTOR_R, _CASTOR_BACK = 0.035, 0.20
PATH_HEIGHT = 0.005  # [m] the reference path is drawn just above the floor


def unicycle_bodies(path: np.ndarray) -> list[Body]:
    """Chassis, deck, wheels, castor, the point of interest (with a trail), the desired
    point and the reference ``path`` (N, 2) [m] drawn on the floor."""
    points = tuple((float(a), float(b), PATH_HEIGHT) for a, b in path)
    return [
        Body("chassis", "box", _BODY, 0xC62828),
        Body("deck", "box", (0.30, 0.26, 0.02), 0x212121),
        Body("wheel_left", "cylinder", (_WHEEL_R, _WHEEL_W), 0x1A1A1A),
        Body("wheel_right", "cylinder", (_WHEEL_R, _WHEEL_W), 0x1A1A1A),
        Body("castor", "sphere", (_CASTOR_R,), 0x9E9E9E),
        Body("point_of_interest", "sphere", (0.025,), 0xFDD835, trail=True),
        Body("desired_point", "sphere", (0.04,), 0x2E7D32, opacity=0.8),
        Body("reference_path", "line", (), 0x1565C0, points=points),
    ]


def _frame(x: float, y: float, z: float, psi: float) -> np.ndarray:
    return translation(x, y, z) @ rotation_z(psi)


def unicycle_poses(x: np.ndarray, a: float, y_ref: np.ndarray) -> np.ndarray:
    """(8, 4, 4) world transforms of ``unicycle_bodies`` for state x (5,), a [m] and the
    desired point y_ref (2,) [m]: the axle midpoint lies a behind the point of interest;
    a wheel (a cylinder along its z axis) is turned onto the robot's axle, its y axis."""
    ax, ay, psi = axle_pose(x, a)
    psi = float(psi)
    c, s = np.cos(psi), np.sin(psi)

    def along(d_fwd: float, d_left: float, z: float) -> np.ndarray:
        return _frame(ax + d_fwd * c - d_left * s, ay + d_fwd * s + d_left * c, z, psi)

    poses = np.empty((8, 4, 4))
    poses[0] = along(-_BODY_BACK, 0.0, _BODY_Z)
    poses[1] = along(-_BODY_BACK, 0.0, _BODY_Z + _BODY[2] / 2 + 0.01)
    poses[2] = along(0.0, _TRACK / 2, _WHEEL_R) @ Z_TO_Y
    poses[3] = along(0.0, -_TRACK / 2, _WHEEL_R) @ Z_TO_Y
    poses[4] = along(-_CASTOR_BACK, 0.0, _CASTOR_R)
    poses[5] = _frame(float(x[0]), float(x[1]), 0.05, psi)
    poses[6] = _frame(float(y_ref[0]), float(y_ref[1]), 0.04, 0.0)
    poses[7] = np.eye(4)
    return poses
