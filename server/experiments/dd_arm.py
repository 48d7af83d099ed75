"""Paper 003 experiments (system: dd_arm): schema and builder.

SPEC.md section 4; the simulation is sim/systems/dd_arm.py.  Defaults are the paper's
[P] or the spec's assumptions [A]; every vector is per joint (joint 1, 2, 3).
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from server.schema_types import Finite, Name, NonNeg, Strict
from sim.plants.dd_arm import DDFriction
from sim.systems.dd_arm import (
    DDArmSimulation,
    DDControllerConfig,
    DDPlantConfig,
    LoadSchedule,
    PointToPoint,
)

Vec3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
Pos3 = Annotated[
    list[Annotated[float, Field(ge=0.0, allow_inf_nan=False)]], Field(min_length=3, max_length=3)
]


class CTController(Strict):
    """Computed torque (6)-(9) on an inexact model without the load (SPEC 4(b).1)."""

    kind: Literal["ct"]
    Kp: Pos3 = Field([100.0, 300.0, 900.0], description="position gain [1/s^2] [P]")
    Kv: Pos3 = Field([20.0, 35.0, 60.0], description="velocity gain [1/s] [P]")
    m2_scale: NonNeg = Field(0.85, le=3, description="model link-2 mass / true [A]")
    c2_scale: NonNeg = Field(0.90, le=3, description="model link-2 COM / true [A]")
    m3_scale: NonNeg = Field(0.85, le=3, description="model link-3 mass / true [A]")
    I2_scale: NonNeg = Field(0.8, le=3, description="model link-2 inertia / true [A]")
    armature_scale: NonNeg = Field(0.5, le=3, description="model rotor inertias / true [A]")
    friction_comp: bool = Field(True, description="add the measured friction (10)")


class FLSController(Strict):
    """CT-like adaptive fuzzy system (18)-(29), Table 1 rule base (SPEC 4(b).2)."""

    kind: Literal["fls"]
    Kp: Pos3 = Field([1000.0, 2400.0, 1200.0], description="position gain [1/s^2] [P]")
    Kv: Pos3 = Field([64.0, 98.0, 70.0], description="velocity gain [1/s] [P]")
    M_bar: Pos3 = Field([3.5, 2.5, 0.13], description="average inertia [kg m^2] [P]")
    alpha: Pos3 = Field([1.0, 1.0, 1.0], description="adaptation rate, per sample [P/A]")
    a1: Pos3 = Field([44.0, 50.0, 7.0], description="position weight of (27) [P]")
    a2: Pos3 = Field([0.7, 1.0, 0.2], description="velocity weight of (27) [P]")
    X: Pos3 = Field([1.5, 6.0, 50.0], description="outer MF centres: rad, rad/s, rad/s^2 [A]")
    sigma_ratio: float = Field(0.5, gt=0, le=5, description="MF width / X [A]")
    slope: float = Field(2.0, gt=0, le=10, description="bell slope b of (21) [A]")
    adapt: bool = Field(True, description="adaptation (26) on")
    p0: NonNeg = Field(0.01, le=10, description="P(0) ~ U(-p0, p0) [N m] [A]")


class SMNNController(Strict):
    """Continuous sliding mode with a per-joint NN (30)-(57) (SPEC 4(b).3)."""

    kind: Literal["smnn"]
    Kp: Pos3 = Field([115.0, 150.0, 180.0], description="sliding-surface Kp [1/s^2] [P]")
    Kv: Pos3 = Field([25.0, 40.0, 20.0], description="sliding-surface Kv [1/s] [P]")
    d: Pos3 = Field([15.0, 23.0, 20.0], description="decay d of (33) [1/s] [P]")
    M_hat: Pos3 = Field([3.5, 2.5, 0.13], description="average inertia [kg m^2] [A]")
    eta1: Pos3 = Field([4e-7, 6e-6, 6e-6], description="rate of output N1 [P/R]")
    eta2: Pos3 = Field([4e-7, 6e-6, 6e-6], description="rate of output N2 [P/R]")
    eta_h: Pos3 = Field([4e-7, 6e-6, 6e-6], description="hidden-layer rate [A]")
    N1_max: Pos3 = Field([6.0, 6.0, 6.0], description="clamp of N1 [rad/s] [A]")
    N2_max: Pos3 = Field([60.0, 60.0, 250.0], description="clamp of N2 [rad/s^2] [A]")
    learn: bool = Field(True, description="NN learning on")
    nn: bool = Field(True, description="NN on (off = plain continuous SM)")


DDController = Annotated[CTController | FLSController | SMNNController, Field(discriminator="kind")]


class DDPlant(Strict):
    """The true arm (SPEC 4(a)): friction (10), motor limits, the load."""

    friction_b: Pos3 = Field([1.04, 4.05, 0.35], description="viscous b [N m s/rad] [P]")
    friction_Lf: Pos3 = Field([3.38, 3.30, 2.06], description="Coulomb L_f [N m] [P]")
    torque_limit: Pos3 = Field([220.0, 160.0, 60.0], description="motor limits [N m] [P]")
    load_mass: float = Field(4.7, ge=0, le=20, description="load [kg] [P]")
    r_load: float = Field(0.15, ge=0, le=0.4, description="load on the forearm [m] [A]")
    quantization: bool = Field(False, description="16-bit resolver positions [A]")


class DDLoad(Strict):
    """Load schedule: attach at events[0], release at events[1], ... [A]."""

    mode: Literal["schedule", "on", "off"] = "schedule"
    events: list[NonNeg] = Field([3.0, 11.0, 19.0], max_length=50)

    @model_validator(mode="after")
    def _increasing(self):
        if any(b <= a for a, b in zip(self.events, self.events[1:], strict=False)):
            raise ValueError("load events must increase")
        return self


class DDReference(Strict):
    """Point-to-point moves, the same for every joint, trapezoidal velocity [A]."""

    kind: Literal["point_to_point"] = "point_to_point"
    q_c: Vec3 = Field([-0.75, -0.75, -0.75], description="start position [rad]")
    amplitude: Vec3 = Field([1.5, 1.5, 1.5], description="move [rad]")
    a_max: float = Field(10.0, gt=0, le=100, description="[rad/s^2]")
    v_max: float = Field(2.0, gt=0, le=6, description="[rad/s] (motors: 6 rad/s [P])")
    starts: list[NonNeg] = Field([1.0, 5.0, 9.0, 13.0, 17.0, 21.0], min_length=1, max_length=200)

    @model_validator(mode="after")
    def _no_overlap(self):
        T = PointToPoint(
            np.array(self.q_c), np.array(self.amplitude), self.a_max, self.v_max
        ).move_time()
        if any(b - a < T for a, b in zip(self.starts, self.starts[1:], strict=False)):
            raise ValueError(f"move starts must be at least one move ({T:.3f} s) apart")
        return self


class DDArmExperiment(Strict):
    """Paper 003 experiment: DD arm, load on/off, CT / FLS / SM-NN (SPEC.md section 4)."""

    system: Literal["dd_arm"]
    plant: DDPlant = DDPlant()
    load: DDLoad = DDLoad()
    reference: DDReference = DDReference()
    controllers: dict[Name, DDController] = Field(min_length=1, description="name -> controller")
    dt: float = Field(1e-3, gt=0, le=0.01, description="controller sample Ts [s] [A]")
    substeps: int = Field(4, ge=1, le=64, description="plant steps per sample (dt = Ts/4)")
    duration: float = Field(24.0, gt=0, le=600, description="batch run length [s]")
    seed: int = Field(0, ge=0, le=2**31 - 1)


def build(x: DDArmExperiment, name: str) -> DDArmSimulation:
    """The Simulation of controller ``name`` of a paper-003 experiment."""
    c = x.controllers[name]
    fields = c.model_dump()
    kind = fields.pop("kind")
    cfg = DDControllerConfig(kind=kind)
    for key, val in fields.items():
        if key in ("M_hat",):
            key = "M_bar"  # the same slot: the controller's average inertia
        setattr(cfg, key, np.array(val, dtype=float) if isinstance(val, list) else val)
    p = x.plant
    plant = DDPlantConfig(
        friction=DDFriction(np.array(p.friction_b), np.array(p.friction_Lf)),
        torque_limit=np.array(p.torque_limit),
        load_mass=p.load_mass,
        r_load=p.r_load,
        quantization=p.quantization,
    )
    r = x.reference
    ref = PointToPoint(np.array(r.q_c), np.array(r.amplitude), r.a_max, r.v_max, tuple(r.starts))
    return DDArmSimulation(
        name=name,
        controller=cfg,
        plant=plant,
        reference=ref,
        load=LoadSchedule(tuple(x.load.events), x.load.mode),
        dt=x.dt,
        substeps=x.substeps,
        seed=x.seed,
    )
