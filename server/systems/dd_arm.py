"""Paper 003 experiments (system: dd_arm): schema and builder.

Model: docs/models/p003_dd_arm.md; the simulation is sim/systems/dd_arm.py.  Every default,
range and description of a parameter comes from its table (``TABLES``: the gains' defaults
differ per controller kind); the moves and the load schedule default to sim/references/dd_arm.py.
Every vector is per joint (joint 1, 2, 3).
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from adaptlab.server.schema_types import (
    Finite,
    Name,
    NonNeg,
    Strict,
    TableModel,
    run_values,
    table_field,
)
from adaptlab.sim.references.dd_arm import LOAD_MODES, LoadSchedule, PointToPoint
from adaptlab.sim.systems.dd_arm import TABLE, TABLES, DDArmSimulation

Vec3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
CT, FLS, SM, DD = TABLES["ct"], TABLES["fls"], TABLES["smnn"], TABLE


class CTController(TableModel):
    """Computed torque (6)-(9), inexact model, no load (docs/models/p003_dd_arm.md (b))."""

    TABLE, PREFIX = CT, "controller"
    kind: Literal["ct"]
    Kp: Vec3 = table_field(CT, "controller.Kp")
    Kv: Vec3 = table_field(CT, "controller.Kv")
    m2_scale: float = table_field(CT, "controller.m2_scale")
    c2_scale: float = table_field(CT, "controller.c2_scale")
    m3_scale: float = table_field(CT, "controller.m3_scale")
    I2_scale: float = table_field(CT, "controller.I2_scale")
    armature_scale: float = table_field(CT, "controller.armature_scale")
    friction_comp: bool = table_field(CT, "controller.friction_comp")


class FLSController(TableModel):
    """CT-like adaptive fuzzy system (18)-(29), Table 1 rules (docs/models/p003_dd_arm.md (b))."""

    TABLE, PREFIX = FLS, "controller"
    kind: Literal["fls"]
    Kp: Vec3 = table_field(FLS, "controller.Kp")
    Kv: Vec3 = table_field(FLS, "controller.Kv")
    M_bar: Vec3 = table_field(FLS, "controller.M_bar")
    alpha: Vec3 = table_field(FLS, "controller.alpha")
    a1: Vec3 = table_field(FLS, "controller.a1")
    a2: Vec3 = table_field(FLS, "controller.a2")
    X: Vec3 = table_field(FLS, "controller.X")
    sigma_ratio: float = table_field(FLS, "controller.sigma_ratio")
    slope: float = table_field(FLS, "controller.slope")
    adapt: bool = table_field(FLS, "controller.adapt")
    p0: float = table_field(FLS, "controller.p0")


class SMNNController(TableModel):
    """Continuous sliding mode with a per-joint NN (30)-(57) (docs/models/p003_dd_arm.md (b))."""

    TABLE, PREFIX = SM, "controller"
    kind: Literal["smnn"]
    Kp: Vec3 = table_field(SM, "controller.Kp")
    Kv: Vec3 = table_field(SM, "controller.Kv")
    d: Vec3 = table_field(SM, "controller.d")
    M_hat: Vec3 = table_field(SM, "controller.M_hat")
    eta1: Vec3 = table_field(SM, "controller.eta1")
    eta2: Vec3 = table_field(SM, "controller.eta2")
    eta_h: Vec3 = table_field(SM, "controller.eta_h")
    N1_max: Vec3 = table_field(SM, "controller.N1_max")
    N2_max: Vec3 = table_field(SM, "controller.N2_max")
    learn: bool = table_field(SM, "controller.learn")
    nn: bool = table_field(SM, "controller.nn")
    clamp_guard: bool = table_field(SM, "controller.clamp_guard")


DDController = Annotated[CTController | FLSController | SMNNController, Field(discriminator="kind")]


class DDPlant(TableModel):
    """True arm (docs/models/p003_dd_arm.md (a)): friction (10), motor limits, load, resolver."""

    TABLE, PREFIX = DD, "plant"
    friction_b: Vec3 = table_field(DD, "plant.friction_b")
    friction_Lf: Vec3 = table_field(DD, "plant.friction_Lf")
    torque_limit: Vec3 = table_field(DD, "plant.torque_limit")
    load_mass: float = table_field(DD, "plant.load_mass")
    r_load: float = table_field(DD, "plant.r_load")
    quantization: bool = table_field(DD, "plant.quantization")


class DDLoad(TableModel):
    """Load schedule: attach at events[0], release at events[1], ... [A]."""

    TABLE, PREFIX = DD, "load"
    mode: Literal[LOAD_MODES] = table_field(DD, "load.mode")  # type: ignore[valid-type]
    events: list[NonNeg] = Field(default_factory=lambda: list(LoadSchedule().events),
                                 max_length=50, description="attach/release times [s]")  # fmt: skip

    @model_validator(mode="after")
    def _increasing(self):
        if any(b <= a for a, b in zip(self.events, self.events[1:], strict=False)):
            raise ValueError("load events must increase")
        return self


_P2P = PointToPoint()  # the defaults of the moves


class DDReference(Strict):
    """Point-to-point moves, the same for every joint, trapezoidal velocity [A]."""

    kind: Literal["point_to_point"] = "point_to_point"
    q_c: Vec3 = Field(default_factory=lambda: _P2P.q_c.tolist(), description="start position [rad]")
    amplitude: Vec3 = Field(default_factory=lambda: _P2P.amplitude.tolist(),
                            description="move [rad]")  # fmt: skip
    a_max: float = Field(_P2P.a_max, gt=0, le=100, description="[rad/s^2]")
    v_max: float = Field(_P2P.v_max, gt=0, le=6, description="[rad/s] (motors: 6 rad/s [P])")
    starts: list[NonNeg] = Field(default_factory=lambda: list(_P2P.starts), min_length=1,
                                 max_length=200)  # fmt: skip

    @model_validator(mode="after")
    def _no_overlap(self):
        T = PointToPoint(
            np.array(self.q_c), np.array(self.amplitude), self.a_max, self.v_max
        ).move_time()
        if any(b - a < T for a, b in zip(self.starts, self.starts[1:], strict=False)):
            raise ValueError(f"move starts must be at least one move ({T:.3f} s) apart")
        return self


class DDArmExperiment(TableModel):
    """Paper 003 experiment: DD arm, load on/off, CT / FLS / SM-NN (docs/models/p003_dd_arm.md)."""

    TABLE, PREFIX = DD, ""

    system: Literal["dd_arm"]
    plant: DDPlant = DDPlant()
    load: DDLoad = DDLoad()
    reference: DDReference = DDReference()
    controllers: dict[Name, DDController] = Field(min_length=1, description="name -> controller")
    dt: float = Field(1e-3, ge=1e-4, le=0.01, description="controller sample Ts [s] [A]")
    substeps: int = table_field(DD, "substeps")
    duration: float = Field(24.0, gt=0, le=600, description="batch run length [s]")
    seed: int = Field(0, ge=0, le=2**31 - 1)


def build(x: DDArmExperiment, name: str) -> DDArmSimulation:
    """The Simulation of controller ``name`` of a paper-003 experiment."""
    kind = x.controllers[name].kind
    values = {p: np.array(v) if isinstance(v, list) else v
              for p, v in run_values(x, name, TABLES[kind]).items()}  # fmt: skip
    r = x.reference
    ref = PointToPoint(np.array(r.q_c), np.array(r.amplitude), r.a_max, r.v_max, tuple(r.starts))
    return DDArmSimulation(name=name, controller=kind, values=values, reference=ref,
                           load=LoadSchedule(tuple(x.load.events)), dt=x.dt,
                           seed=x.seed)  # fmt: skip
