"""Paper 004 experiments (system: mobile_manipulator): schema and builder.

Model: docs/models/p004_mobile_manipulator.md; the simulation is sim/systems/mobile_manipulator.py,
whose parameter table holds every default (the paper's [P] or the model page's
assumptions [A]), range and description used below.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from adaptlab.server.schema_types import Finite, Name, Strict, TableModel, run_values, table_field
from adaptlab.sim.systems.mobile_manipulator import TABLE, MobileManipulatorSimulation

MM = TABLE
Vec3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]


class ANNCController(TableModel):
    """Task-space ANNC (12) with adaptation (15) (docs/models/p004_mobile_manipulator.md (b))."""

    TABLE, PREFIX = MM, "controller"
    kind: Literal["annc"]
    hidden: int = table_field(MM, "controller.hidden")
    KP: float = table_field(MM, "controller.KP")
    KI: float = table_field(MM, "controller.KI")
    K: float = table_field(MM, "controller.K")
    Lambda: float = table_field(MM, "controller.Lambda")
    Gamma: float = table_field(MM, "controller.Gamma")
    phi_b: float = table_field(MM, "controller.phi_b")
    inputs: Literal["raw", "normalised"] = table_field(MM, "controller.inputs")
    nn: bool = table_field(MM, "controller.nn")
    knows_force: bool = table_field(MM, "controller.knows_force")
    self_motion_control: bool = table_field(MM, "controller.self_motion_control")
    sampled_network: bool = table_field(MM, "controller.sampled_network")
    w_ih_range: float = table_field(MM, "controller.w_ih_range")
    th_h_range: float = table_field(MM, "controller.th_h_range")


class MMPlant(TableModel):
    """The robot of docs/models/p004_mobile_manipulator.md (a) [A]: the paper gives none."""

    TABLE, PREFIX = MM, "plant"
    g: float = table_field(MM, "plant.g")


class HelixSpec(TableModel):
    """p_d = p_0 - e_0 + [a sin(w t), a (1 - cos(w t)), c t] [A]
    (docs/models/p004_mobile_manipulator.md (c))."""

    TABLE, PREFIX = MM, "reference"
    kind: Literal["helix"] = "helix"
    radius: float = table_field(MM, "reference.radius")
    omega: float = table_field(MM, "reference.omega")
    rise: float = table_field(MM, "reference.rise")
    initial_error: Vec3 = table_field(MM, "reference.initial_error")


class ForceSpec(TableModel):
    """External force on the end effector [N], world frame (paper: 1 N along Z_m, t >= 2 s).
    YAML key ``enabled``, since ``on`` reads as a boolean."""

    TABLE, PREFIX = MM, "force"
    enabled: bool = table_field(MM, "force.enabled")
    fx: float = table_field(MM, "force.fx")
    fy: float = table_field(MM, "force.fy")
    fz: float = table_field(MM, "force.fz")
    t_on: float = table_field(MM, "force.t_on")
    t_off: float = table_field(MM, "force.t_off")


class MobileManipulatorExperiment(Strict):
    """Paper 004 experiment: mobile manipulator + ANNC (docs/models/p004_mobile_manipulator.md)."""

    system: Literal["mobile_manipulator"]
    plant: MMPlant = MMPlant()
    reference: HelixSpec = HelixSpec()
    force: ForceSpec = ForceSpec()
    controllers: dict[Name, ANNCController] = Field(min_length=1, description="name -> ANNC")
    dt: float = Field(1e-3, ge=1e-4, le=0.01, description="output row step [s]")
    substeps: int = Field(
        2, ge=1, le=100, description="integration steps per row (h = dt/substeps = 0.5 ms)"
    )
    implicit_feedback: bool = Field(
        True, description="velocity feedback of (12) implicit in the step; off needs h <= 5e-5 s"
    )
    duration: float = Field(10.0, gt=0, le=600, description="batch run length [s] [P: 10 s]")
    seed: int = Field(0, ge=0, le=2**31 - 1)


def build(x: MobileManipulatorExperiment, name: str) -> MobileManipulatorSimulation:
    """The Simulation of controller ``name`` of a paper-004 experiment."""
    values = {p: np.array(v) if isinstance(v, list) else v
              for p, v in run_values(x, name, TABLE).items()}  # fmt: skip
    return MobileManipulatorSimulation(
        name=name,
        controller=x.controllers[name].kind,
        values=values,
        dt=x.dt,
        substeps=x.substeps,
        implicit_feedback=x.implicit_feedback,
        seed=x.seed,
    )
