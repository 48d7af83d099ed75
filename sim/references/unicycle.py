"""Paths of paper 001's unicycle (Rossomando, Soria & Carelli 2013): the point of
interest's desired position y_ref = (x_ref, y_ref) [m] as a function of time [s].
Model: docs/models/p001_unicycle.md (c).

    ref.evaluate(t (T,)) -> (y_ref, y_ref_dot, y_ref_ddot), each (T, 2)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adaptlab.sim.references import Reference


@dataclass
class FigureEight(Reference):
    """x_ref = R sin(2 w t), y_ref = R (cos(w t) - 1) [A: the toolbox "Eight" block].

    R [m] (1 m), w [rad/s] (0.25 rad/s, a lap of 2 pi / w = 25.1 s).  Starts at (0, 0).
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

    @property
    def lap(self) -> float:
        """Duration of one figure eight [s]."""
        return 2 * np.pi / float(self.w)

    def path(self, samples: int = 400) -> np.ndarray:
        """(samples, 2) points [m] of one lap, for drawing."""
        y, _, _ = self.evaluate(np.linspace(0.0, self.lap, samples))
        return y
