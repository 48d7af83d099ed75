"""Paper 003's moves and load schedule for the 3-DOF DD arm (docs/models/p003_dd_arm.md (c)).

    PointToPoint.evaluate(t (T,)) -> (q_r, qd_r, qdd_r), each (T, 3) [rad, rad/s, rad/s^2]
    LoadSchedule.evaluate(t (T,), mode) -> (T,) int64: 1 while the 4.7 kg load is attached

Both are plain dataclasses: their defaults are the lesson's defaults
(server/systems/dd_arm.py reads them from here).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from adaptlab.sim.references import Reference

LOAD_MODES = ("schedule", "on", "off")  # on the events, always attached, never


@dataclass
class PointToPoint(Reference):
    """Point-to-point moves, the same for all joints [P] (Fig. 2), trapezoidal velocity
    with a constant-velocity part [P]; numbers [A] (docs/models/p003_dd_arm.md (c)).

    q_c : (3,) start position [rad]; amplitude : (3,) [rad]; a_max [rad/s^2];
    v_max [rad/s]; starts : move start times [s], alternating out (0 -> A) and back.
    With the defaults: 0.2 s acceleration, 0.55 s cruise, 0.2 s deceleration.
    """

    q_c: np.ndarray = field(default_factory=lambda: np.full(3, -0.75))
    amplitude: np.ndarray = field(default_factory=lambda: np.full(3, 1.5))
    a_max: float = 10.0
    v_max: float = 2.0
    starts: tuple[float, ...] = (1.0, 5.0, 9.0, 13.0, 17.0, 21.0)

    @property
    def n(self) -> int:
        return 3

    def move_time(self) -> float:
        A = float(np.max(np.abs(self.amplitude)))
        vp = min(self.v_max, np.sqrt(A * self.a_max))
        return vp / self.a_max * 2 + max(0.0, A / vp - vp / self.a_max)

    def _profile(self, tau: np.ndarray):
        """Normalised s(tau) in [0, 1] with rates, time-scaled so that every joint
        finishes together (the joint with the largest amplitude sets the timing)."""
        A = float(np.max(np.abs(self.amplitude)))
        if A == 0.0:
            z = np.zeros_like(tau)
            return z, z, z
        a, vp = self.a_max, min(self.v_max, np.sqrt(A * self.a_max))
        ta = vp / a
        tc = max(0.0, A / vp - ta)
        T = 2 * ta + tc
        tau = np.clip(tau, 0.0, T)
        s = np.where(
            tau < ta,
            0.5 * a * tau**2,
            np.where(
                tau < ta + tc, 0.5 * a * ta**2 + vp * (tau - ta), A - 0.5 * a * (T - tau) ** 2
            ),
        )
        sd = np.where(tau < ta, a * tau, np.where(tau < ta + tc, vp, a * (T - tau)))
        sdd = np.where(tau < ta, a, np.where(tau < ta + tc, 0.0, -a))
        sdd = np.where(tau >= T, 0.0, sdd)
        sd = np.where(tau >= T, 0.0, sd)
        return s / A, sd / A, sdd / A

    def evaluate(self, t: np.ndarray):
        """(q_r, qd_r, qdd_r), each (T, 3), at times t : (T,) [s]."""
        t = np.asarray(t, dtype=float)
        starts = np.asarray(self.starts, dtype=float)
        idx = np.searchsorted(starts, t, side="right") - 1
        started = idx >= 0
        tau = np.where(started, t - starts[np.maximum(idx, 0)], 0.0)
        s, sd, sdd = self._profile(tau)
        s, sd, sdd = (np.where(started, x, 0.0) for x in (s, sd, sdd))
        back = (idx % 2 == 1) & started
        sgn = np.where(back, -1.0, 1.0)
        base = np.where(back, 1.0, 0.0)
        A = np.asarray(self.amplitude, dtype=float)[None, :]
        q = np.asarray(self.q_c, dtype=float)[None, :] + A * (base + sgn * s)[:, None]
        return q, A * (sgn * sd)[:, None], A * (sgn * sdd)[:, None]


@dataclass
class LoadSchedule:
    """The 4.7 kg load [P]: attached / released at the ``events`` times [s], attach
    first [A: 3, 11, 19 s, in dwells, docs/models/p003_dd_arm.md (c)]."""

    events: tuple[float, ...] = (3.0, 11.0, 19.0)

    def evaluate(self, t: np.ndarray, mode: str) -> np.ndarray:
        """(T,) int64, 1 while the load is attached; ``mode`` one of ``LOAD_MODES``."""
        if mode == "on":
            return np.ones(len(t), dtype=np.int64)
        if mode == "off":
            return np.zeros(len(t), dtype=np.int64)
        n = np.searchsorted(np.asarray(self.events, dtype=float), t, side="right")
        return (n % 2).astype(np.int64)
