"""The mobile manipulator's task-space path and the push on its hand (paper 004, Li, Liu &
Yan 2005). The values (the paper's or the assumptions [A]) are the system's parameter
table, sim/systems/mobile_manipulator.py: these classes hold no defaults of their own.

Model: docs/models/p004_mobile_manipulator.md (c).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adaptlab.sim.references import Disturbance, Reference


@dataclass
class HelixReference(Reference):
    """Desired end-effector path [A] (the paper's Fig. 3a shows a helix, with no formula):
    p_d(t) = p_0 - e_0 + [a sin(w t), a (1 - cos(w t)), c t],
    a = ``radius`` [m], w = ``omega`` [rad/s], c = ``rise`` [m/s]; p_0 (3,) [m] the initial
    end-effector position, e_0 = ``initial_error`` (3,) [m] (so that e(0) = e_0).
    ``evaluate(t)`` -> (p_d, p_d_dot, p_d_ddot), each (T, 3)."""

    p0: np.ndarray
    radius: float
    omega: float
    rise: float
    initial_error: np.ndarray

    def evaluate(self, t):
        t = np.asarray(t, dtype=np.float64)[:, None]
        a, w = self.radius, self.omega
        s, c = np.sin(w * t[:, 0]), np.cos(w * t[:, 0])
        base = np.asarray(self.p0) - np.asarray(self.initial_error)
        pos = base[None, :] + np.stack([a * s, a * (1.0 - c), self.rise * t[:, 0]], axis=1)
        vel = np.stack([a * w * c, a * w * s, np.full_like(s, self.rise)], axis=1)
        acc = np.stack([-a * w * w * s, a * w * w * c, np.zeros_like(s)], axis=1)
        return pos, vel, acc


@dataclass
class EndEffectorForce(Disturbance):
    """External force (fx, fy, fz) on the end effector, world frame [N], for
    t_on <= t < t_off [s] when ``on``. Paper 004 [P]: 1 N along Z_m from t = 2 s on;
    [A] a persistent step along +z. ``evaluate(t)`` -> (T, 3)."""

    fx: float
    fy: float
    fz: float
    t_on: float
    t_off: float
    on: bool

    def evaluate(self, t):
        t = np.asarray(t, dtype=np.float64)
        active = (t >= self.t_on) & (t < self.t_off) & self.on
        return active[:, None] * np.array([self.fx, self.fy, self.fz], dtype=np.float64)[None, :]
