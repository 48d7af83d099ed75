"""Every parameter of paper 003's closed loop (sim/systems/dd_arm.py), declared once.

The direct-drive arm under computed torque ("ct"), the adaptive fuzzy system ("fls") and
sliding mode + NN ("smnn"); equations of the paper as cited in each doc, [P] the paper's
value, [A] an assumption, [R] a reconstruction (docs/models/p003_dd_arm.md (d)). The
gains Kp and Kv have one paper value per controller kind: ``TABLES[kind]`` is the table
with that kind's defaults.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from adaptlab.sim.parameters import Spec, Table
from adaptlab.sim.plants.dd_arm import DDArmParams
from adaptlab.sim.references.dd_arm import LOAD_MODES

KINDS = {"ct": 0, "fls": 1, "smnn": 2}
RESOLVER_STEP = 2.0 * np.pi / 2**16  # [rad] 16-bit resolver [A]
_CT, _FLS, _SM = ("ct",), ("fls",), ("smnn",)


@dataclass(frozen=True)
class KindSpec(Spec):
    """A spec whose paper value differs per controller kind (the gains Kp, Kv of the
    three laws): ``by_kind`` holds (kind, default) pairs; ``default`` is the first."""

    by_kind: tuple[tuple[str, Any], ...] = ()

    def for_kind(self, kind: str) -> KindSpec:
        return replace(self, default=dict(self.by_kind)[kind])


def _per_kind(path: str, **kw: Any) -> KindSpec:
    by_kind = tuple((k, kw.pop(k)) for k in KINDS)
    return KindSpec(path, by_kind[0][1], kind="vector", width=3, by_kind=by_kind, **kw)


def _vec(path: str, default: Any, **kw: Any) -> Spec:
    return Spec(path, default, kind="vector", width=3, **kw)


_J = " per joint"
#: Every parameter of paper 003's closed loop, declared once (sim/parameters.py).
TABLE = Table("dd_arm", [
    _per_kind("controller.Kp", ct=(100.0, 300.0, 900.0), fls=(1000.0, 2400.0, 1200.0),
              smnn=(115.0, 150.0, 180.0), lo=0.0, hi=1e5, unit="1/s^2",
              doc="position gain Kp" + _J + ": CT (7), FLS (18), SM-NN surface (56) [P]"),
    _per_kind("controller.Kv", ct=(20.0, 35.0, 60.0), fls=(64.0, 98.0, 70.0),
              smnn=(25.0, 40.0, 20.0), lo=1e-3, hi=1e3, unit="1/s",
              doc="velocity gain Kv" + _J + " [P] (CT's is printed as a second Kp list; "
                  "critical damping (9) [R])"),
    *(Spec(f"controller.{key}", value, lo=0.0, hi=3.0, controllers=_CT,
           doc=f"CT model {what} / true, 1 = exact (docs/models/p003_dd_arm.md (b)) [A]")
      for key, value, what in (("m2_scale", 0.85, "link-2 mass"), ("c2_scale", 0.90,
                               "link-2 COM distance"), ("m3_scale", 0.85, "link-3 mass"),
                               ("I2_scale", 0.8, "link-2 inertia"),
                               ("armature_scale", 0.5, "rotor inertias"))),
    Spec("controller.friction_comp", True, kind="bool", controllers=_CT,
         doc="add the measured friction F_hat (10) in CT (6)"),
    _vec("controller.M_bar", (3.5, 2.5, 0.13), lo=1e-3, hi=100.0, unit="kg m^2", controllers=_FLS,
         doc="average inertia M_bar" + _J + " (18) [P]"),
    _vec("controller.alpha", 1.0, lo=0.0, hi=100.0, controllers=_FLS,
         doc="adaptation rate alpha (26)" + _J + ", an increment per sample [P/A]"),
    _vec("controller.a1", (44.0, 50.0, 7.0), lo=0.0, hi=1e4, unit="N m/rad", controllers=_FLS,
         doc="position weight a1 of (27)" + _J + " [P]"),
    _vec("controller.a2", (0.7, 1.0, 0.2), lo=0.0, hi=1e3, unit="N m s/rad", controllers=_FLS,
         doc="velocity weight a2 of (27)" + _J + " [P]"),
    _vec("controller.X", (1.5, 6.0, 50.0), lo=1e-3, hi=1e3, controllers=_FLS,
         doc="outer membership centres of (21) for theta [rad], theta_d [rad/s], "
             "th_dd_r [rad/s^2] [A]"),
    Spec("controller.sigma_ratio", 0.5, lo=1e-3, hi=5.0, controllers=_FLS,
         doc="membership width sigma / X (21) [A]"),
    Spec("controller.slope", 2.0, lo=0.01, hi=10.0, controllers=_FLS,
         doc="bell slope b of (21) [A]"),
    Spec("controller.adapt", True, kind="bool", controllers=_FLS,
         doc="adaptation (26) on (off: frozen consequents)"),
    Spec("controller.p0", 0.01, lo=0.0, hi=10.0, unit="N m", controllers=_FLS, live=False,
         doc="initial consequents P(0) ~ U(-p0, p0), 'very small random values' [A]"),
    _vec("controller.M_hat", (3.5, 2.5, 0.13), lo=1e-3, hi=100.0, unit="kg m^2", controllers=_SM,
         doc="average inertia M_hat" + _J + " (55) [A]"),
    _vec("controller.d", (15.0, 23.0, 20.0), lo=0.0, hi=1e3, unit="1/s", controllers=_SM,
         doc="sliding-surface decay d" + _J + " (33) [P]"),
    *(_vec(f"controller.{key}", (4e-7, 6e-6, 6e-6), lo=0.0, hi=1e-3, controllers=_SM,
           doc=f"learning rate of {what}{_J} (57) {src}")
      for key, what, src in (("eta1", "output N1", "[P/R]"), ("eta2", "output N2", "[P/R]"),
                             ("eta_h", "the hidden layer (backpropagation)", "[A]"))),
    _vec("controller.N1_max", 6.0, lo=0.0, hi=1e3, unit="rad/s", controllers=_SM,
         doc="clamp of the NN output N1" + _J + " (46) [P/A]"),
    _vec("controller.N2_max", (60.0, 60.0, 250.0), lo=0.0, hi=1e4, unit="rad/s^2",
         controllers=_SM, doc="clamp of the NN output N2" + _J + " (46) [P/A]"),
    Spec("controller.learn", True, kind="bool", controllers=_SM, doc="NN learning (57) on"),
    Spec("controller.nn", True, kind="bool", controllers=_SM,
         doc="NN on (off: N = 0, plain continuous sliding mode (55))"),
    Spec("controller.clamp_guard", True, kind="bool", controllers=_SM,
         doc="[A] not in the paper: skip an NN output's update that would push it further "
             "past its clamp (off: backpropagation through the clamp as printed, (57))"),
    _vec("plant.friction_b", (1.04, 4.05, 0.35), lo=0.0, hi=50.0, unit="N m s/rad",
         doc="true viscous friction b (10)" + _J + " [P]; CT's model F_hat keeps the value "
             "the run started with (the measured one)"),
    _vec("plant.friction_Lf", (3.38, 3.30, 2.06), lo=0.0, hi=50.0, unit="N m",
         doc="true Coulomb friction L_f (10)" + _J + " [P]; CT's F_hat as for b"),
    _vec("plant.torque_limit", (220.0, 160.0, 60.0), lo=0.0, hi=1e3, unit="N m",
         doc="motor torque limit" + _J + " [P]"),
    Spec("plant.load_mass", 4.7, lo=0.0, hi=20.0, unit="kg", doc="the load [P]"),
    Spec("plant.r_load", 0.15, lo=0.0, hi=DDArmParams.a3, unit="m",
         doc="load position on the forearm from joint 3: 0.15 the clamp, 0.40 the tip [A]"),
    Spec("plant.quantization", False, kind="bool",
         doc="16-bit resolver quantisation of the measured positions [A]"),
    Spec("load.mode", "schedule", kind="choice", choices=LOAD_MODES,
         doc="the load on the schedule's events, always on, or never"),
    Spec("substeps", 4, kind="int", lo=1, hi=64, live=False,
         doc="plant steps per controller sample, dt = Ts / substeps [A] "
             "(docs/models/p003_dd_arm.md (a))"),
])  # fmt: skip
#: The table of each controller kind: its gains' defaults (``KindSpec``) filled in.
TABLES = {k: Table(TABLE.system, [s.for_kind(k) if isinstance(s, KindSpec) else s
                                  for s in TABLE]) for k in KINDS}  # fmt: skip
