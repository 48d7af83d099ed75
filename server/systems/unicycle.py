"""Paper 001 experiments (system: unicycle): schema and builder.

Model: docs/models/p001_unicycle.md (Rossomando, Soria & Carelli 2013); the simulation
is sim/systems/unicycle.py, whose ``TABLE`` holds every default, range and description
below ([P] the paper's, [A] the lab's assumptions, listed in
docs/models/p001_unicycle.md (e)).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from adaptlab.server.schema_types import (
    Finite,
    Name,
    Strict,
    TableModel,
    Vec2,
    run_values,
    table_field,
)
from adaptlab.sim.references.unicycle import FigureEight
from adaptlab.sim.simulate import ParameterError
from adaptlab.sim.systems.unicycle import DT, TABLE, UnicycleSimulation, substeps

UNI = TABLE  # every default, range and description of the table models comes from here

Robot = Literal["pioneer_3dx", "pioneer_2dx", "pioneer_2dx_4kg"]
Vec5 = Annotated[list[Finite], Field(min_length=5, max_length=5)]
Vec6 = Annotated[list[Finite], Field(min_length=6, max_length=6)]


class UnicyclePlant(TableModel):
    """The true robot (Table 1 of paper 001) and its actuator limits [A: Martins toolbox]."""

    TABLE, PREFIX = UNI, "plant"
    robot: Robot = table_field(UNI, "plant.robot")
    a: float = table_field(UNI, "plant.a")
    u_max: float = table_field(UNI, "plant.u_max")
    w_max: float = table_field(UNI, "plant.w_max")
    accel_limits: bool = table_field(UNI, "plant.accel_limits")
    x0: Vec5 = table_field(UNI, "plant.x0")


class Slip(TableModel):
    """Kinematic uncertainty: longitudinal slip and a lateral skid growing with u w [A]."""

    TABLE, PREFIX = UNI, "slip"
    enabled: bool = table_field(UNI, "slip.enabled")
    kappa_s: float = table_field(UNI, "slip.kappa_s")
    kappa_lat: float = table_field(UNI, "slip.kappa_lat")


class FLCController(TableModel):
    """Feedback linearisation (12) on the nominal model, no online calibration."""

    TABLE, PREFIX = UNI, "controller"
    kind: Literal["flc"]
    nominal: Robot = table_field(UNI, "controller.nominal")
    k: Vec2 = table_field(UNI, "controller.k")


class MartinsController(TableModel):
    """Martins et al. (2008) adaptive dynamic controller: docs/models/p001_unicycle.md (b)."""

    TABLE, PREFIX = UNI, "controller"
    kind: Literal["martins"]
    nominal: Robot = table_field(UNI, "controller.nominal")
    k_xy: float = table_field(UNI, "controller.k_xy")
    l_xy: float = table_field(UNI, "controller.l_xy")
    k_u: float = table_field(UNI, "controller.k_u")
    k_w: float = table_field(UNI, "controller.k_w")
    gamma: Vec6 = table_field(UNI, "controller.gamma")
    sigma: Vec6 = table_field(UNI, "controller.sigma")
    adapt: bool = table_field(UNI, "controller.adapt")


class ANSMCController(TableModel):
    """Adaptive neural sliding-mode compensation (8), (23)-(30), (51)-(54)."""

    TABLE, PREFIX = UNI, "controller"
    kind: Literal["ansmc"]
    nominal: Robot = table_field(UNI, "controller.nominal")
    k: Vec2 = table_field(UNI, "controller.k")
    K_S: Vec2 = table_field(UNI, "controller.K_S")
    Gamma: Vec2 = table_field(UNI, "controller.Gamma")
    network: bool = table_field(UNI, "controller.network")
    lambda_w: float = table_field(UNI, "controller.lambda_w")
    lambda_phi: float = table_field(UNI, "controller.lambda_phi")
    lambda_c: float = table_field(UNI, "controller.lambda_c")
    lambda_eta: float = table_field(UNI, "controller.lambda_eta")
    freeze_when_saturated: bool = table_field(UNI, "controller.freeze_when_saturated")


UnicycleController = Annotated[
    FLCController | MartinsController | ANSMCController, Field(discriminator="kind")
]


class FigureEightReference(Strict):
    """x = R sin 2wt, y = R (cos wt - 1) [A: the toolbox's "Eight"]; starts at (0, 0)."""

    kind: Literal["figure_eight"] = "figure_eight"
    R: float = Field(1.0, gt=0, le=5, description="size [m]")
    w: float = Field(0.25, gt=0, le=1, description="frequency [rad/s]; a lap is 2 pi / w")


class UnicycleExperiment(TableModel):
    """Paper 001 experiment: a Pioneer 2DX on a figure eight (docs/models/p001_unicycle.md)."""

    TABLE, PREFIX = UNI, ""

    system: Literal["unicycle"]
    plant: UnicyclePlant = UnicyclePlant()
    slip: Slip = Slip()
    reference: FigureEightReference = FigureEightReference()
    controllers: dict[Name, UnicycleController] = Field(
        min_length=1, description="name -> controller"
    )
    dt: float = Field(DT, ge=1e-4, le=0.05, description="plant RK4 step [s]")
    Ts: float = table_field(UNI, "Ts")
    duration: float = Field(150.0, gt=0, le=600, description="batch run length [s]")
    seed: int = Field(0, ge=0, le=2**31 - 1, description="unused: nothing here is random")

    @model_validator(mode="after")
    def _whole_number_of_steps(self):
        try:
            substeps(self.Ts, self.dt)
        except ParameterError as exc:
            raise ValueError(str(exc)) from None
        return self


def build(x: UnicycleExperiment, name: str) -> UnicycleSimulation:
    """The Simulation of controller ``name`` of a paper-001 experiment."""
    return UnicycleSimulation(
        name=name,
        controller=x.controllers[name].kind,
        values=run_values(x, name, TABLE),
        reference=FigureEight(R=x.reference.R, w=x.reference.w),
        dt=x.dt,
        seed=x.seed,
    )
