"""Reference trajectories and disturbances, always functions of time in seconds.

A reference is evaluated on a block of sample times at once (vectorised numpy), so
the compiled loop receives arrays and any new trajectory is a small class here:

    ref.evaluate(t) -> (q_d, qdot_d, qddot_d), each (T, n),   t : (T,) [s]

Joint-space references are here; each robot's own paths, schedules and forces are modules
of this package (`sim/references/<topic>.py`).

Disturbances have the same shape: ``dist.evaluate(t) -> (T, n)`` generalised forces.
Both are plain dataclasses whose fields are live-settable parameters.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


class Reference:
    """Base class: a desired trajectory of n coordinates (``n`` is a property)."""

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError


@dataclass
class Step(Reference):
    """q_d = amplitude for t >= t0, else ``initial`` (paper 000 [A]: 1 rad from rest).

    amplitude, initial : (n,) [rad];  t0 [s].  Derivatives are zero (an ideal step).
    """

    amplitude: np.ndarray = field(default_factory=lambda: np.array([1.0, 1.0]))
    initial: np.ndarray = field(default_factory=lambda: np.zeros(2))
    t0: float = 0.0

    @property
    def n(self) -> int:
        return len(self.amplitude)

    def evaluate(self, t):
        on = (np.asarray(t) >= self.t0)[:, None]
        q_d = np.where(on, np.asarray(self.amplitude)[None, :], np.asarray(self.initial)[None, :])
        zeros = np.zeros_like(q_d)
        return q_d, zeros, zeros.copy()


@dataclass
class Sinusoid(Reference):
    """q_d,i = offset_i + amplitude_i sin(omega_i t + phase_i).

    Paper 000's sinusoid test [A]: q_d = (sin t, cos t), i.e. amplitude (1, 1) rad,
    omega (1, 1) rad/s, phase (0, pi/2).
    """

    amplitude: np.ndarray = field(default_factory=lambda: np.array([1.0, 1.0]))
    omega: np.ndarray = field(default_factory=lambda: np.array([1.0, 1.0]))
    phase: np.ndarray = field(default_factory=lambda: np.array([0.0, np.pi / 2]))
    offset: np.ndarray = field(default_factory=lambda: np.zeros(2))

    @property
    def n(self) -> int:
        return len(self.amplitude)

    def evaluate(self, t):
        t = np.asarray(t)[:, None]
        a, w = np.asarray(self.amplitude)[None, :], np.asarray(self.omega)[None, :]
        arg = w * t + np.asarray(self.phase)[None, :]
        return (
            np.asarray(self.offset)[None, :] + a * np.sin(arg),
            a * w * np.cos(arg),
            -a * w * w * np.sin(arg),
        )


@dataclass
class Waypoints(Reference):
    """Point-to-point moves: hold at each waypoint, move with a cubic blend.

    times : (K,) [s] instants at which the trajectory reaches points[k] (K, n);
    between two waypoints the motion is a C1 cubic with zero end velocities, and the
    position is held after the last.  For later papers' load schedules and moves.
    """

    times: np.ndarray = field(default_factory=lambda: np.array([0.0, 2.0]))
    points: np.ndarray = field(default_factory=lambda: np.array([[0.0, 0.0], [1.0, 1.0]]))

    @property
    def n(self) -> int:
        return np.asarray(self.points).shape[1]

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        times, pts = np.asarray(self.times, float), np.asarray(self.points, float)
        k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1)
        k1 = np.minimum(k + 1, len(times) - 1)
        span = np.where(k1 > k, times[k1] - times[k], 1.0)
        s = np.clip((t - times[k]) / span, 0.0, 1.0)[:, None]
        moving = (k1 > k)[:, None] & (s > 0) & (s < 1)
        d = pts[k1] - pts[k]
        h = 3 * s**2 - 2 * s**3
        dh = (6 * s - 6 * s**2) / span[:, None]
        ddh = (6 - 12 * s) / span[:, None] ** 2
        return pts[k] + d * h, np.where(moving, d * dh, 0.0), np.where(moving, d * ddh, 0.0)


class Disturbance:
    """Base class: a generalised force on the plant, evaluate(t (T,)) -> (T, n)."""

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        raise NotImplementedError


@dataclass
class NoDisturbance(Disturbance):
    """tau_d = 0 (paper 000 [A])."""

    n: int = 2

    def evaluate(self, t):
        return np.zeros((len(t), self.n))


@dataclass
class TorquePulse(Disturbance):
    """tau_d = magnitude (n,) [N m] for t_on <= t < t_off (t_off = inf: a persistent step)."""

    magnitude: np.ndarray = field(default_factory=lambda: np.zeros(2))
    t_on: float = 0.0
    t_off: float = float("inf")

    def evaluate(self, t):
        t = np.asarray(t)
        on = ((t >= self.t_on) & (t < self.t_off))[:, None]
        return np.where(on, np.asarray(self.magnitude)[None, :], 0.0)


REFERENCES: dict[str, type[Reference]] = {
    "step": Step,
    "sinusoid": Sinusoid,
    "waypoints": Waypoints,
}
DISTURBANCES: dict[str, type[Disturbance]] = {
    "none": NoDisturbance,
    "torque_pulse": TorquePulse,
}
