"""Paper 002 experiments (system: flexible_link): schema and builder.

Model: docs/models/p002_flexible_link.md (Gutierrez, Lewis & Lowe 1998); the simulation is
sim/systems/flexible_link.py.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from adaptlab.server.schema_types import (
    Finite,
    Name,
    NonNeg,
    Strict,
    TableModel,
    Vec2,
    run_values,
    table_field,
)
from adaptlab.sim.controllers.flexible_link_control import GAIN_SETS
from adaptlab.sim.references import Reference, Sinusoid, Step
from adaptlab.sim.systems.flexible_link import TABLE, FlexibleLinkSimulation

FLEX = TABLE  # every default, range and description below comes from the paper's table


class FlexPlant(TableModel):
    """The test bed's missing hub and actuator data [A]: docs/models/p002_flexible_link.md (d)."""

    TABLE, PREFIX = FLEX, "plant"
    J_h: float = table_field(FLEX, "plant.J_h")
    K_a: float = table_field(FLEX, "plant.K_a")
    damping_ratio: float = table_field(FLEX, "plant.damping_ratio")


class FlexFriction(TableModel):
    """Hub friction b_h qdot + F_c tanh(qdot/1e-3), and the paper's switchable extra term
    F_e tanh(qdot/1e-3) + 0.5 F_e qdot [A] (docs/models/p002_flexible_link.md (e))."""

    TABLE, PREFIX = FLEX, "friction"
    extra: bool = table_field(FLEX, "friction.extra")
    F_e: float = table_field(FLEX, "friction.F_e")
    F_c: float = table_field(FLEX, "friction.F_c")
    b_h: float = table_field(FLEX, "friction.b_h")


class _FlexCommon(TableModel):
    TABLE, PREFIX = FLEX, "controller"
    Kv: float = table_field(FLEX, "controller.Kv")
    Lambda: float = table_field(FLEX, "controller.Lambda")
    KpF: Vec2 = table_field(FLEX, "controller.KpF")
    KdF: Vec2 = table_field(FLEX, "controller.KdF")
    fast_loop: bool = table_field(FLEX, "controller.fast_loop")


class FlexPD(_FlexCommon):
    """PD with the fast loop: u = Kv r + u_F."""

    kind: Literal["pd"]


class FlexPID(_FlexCommon):
    """PID with the fast loop: u = Kv r + Ki int e dt + u_F."""

    kind: Literal["pid"]
    Ki: float = table_field(FLEX, "controller.Ki")


#: The NN keys a ``gains`` set provides when the lesson does not give them.
GAIN_KEYS = tuple(GAIN_SETS["simulation"])


class FlexNN(_FlexCommon):
    """PD + NN (33)-(35) with the fast loop; ``gains`` picks the paper's simulation set
    (F = G = 20, robust term on) or hardware set (F = 2, G = 20, no robust term); F, G,
    kappa and robust given here override the set."""

    kind: Literal["nn"]
    gains: Literal["simulation", "hardware"] = table_field(FLEX, "controller.gains")
    F: float = table_field(FLEX, "controller.F")
    G: float = table_field(FLEX, "controller.G")
    kappa: float = table_field(FLEX, "controller.kappa")
    robust: bool = table_field(FLEX, "controller.robust")
    Kz: float = table_field(FLEX, "controller.Kz")
    Zm: float = table_field(FLEX, "controller.Zm")
    alpha: float = table_field(FLEX, "controller.alpha")
    network: bool = table_field(FLEX, "controller.network")


FlexController = Annotated[FlexPD | FlexPID | FlexNN, Field(discriminator="kind")]


class FlexSinusoid(Strict):
    """q_d = amplitude sin(omega t) (paper: 0.05 sin(pi t), f = 0.5 Hz)."""

    kind: Literal["sinusoid"]
    amplitude: Finite = Field(0.05, description="[rad]")
    omega: Finite = Field(math.pi, description="[rad/s]")


class FlexStep(Strict):
    """q_d = amplitude for t >= t0 (Fig. 9; amplitude and time [A]: 0.05 rad at 0.5 s)."""

    kind: Literal["step"]
    amplitude: Finite = Field(0.05, description="[rad]")
    t0: NonNeg = Field(0.5, description="[s]")


FlexReference = Annotated[FlexSinusoid | FlexStep, Field(discriminator="kind")]


class FlexView(TableModel):
    """How the 3D view draws the link (live: a lesson control may change it)."""

    TABLE, PREFIX = FLEX, "view"
    exaggeration: float = table_field(FLEX, "view.exaggeration")


class FlexibleLinkExperiment(TableModel):
    """Paper 002 experiment: a single flexible link (docs/models/p002_flexible_link.md)."""

    TABLE, PREFIX = FLEX, ""

    system: Literal["flexible_link"]
    plant: FlexPlant = FlexPlant()
    friction: FlexFriction = FlexFriction()
    reference: FlexReference = FlexSinusoid(kind="sinusoid")
    controllers: dict[Name, FlexController] = Field(min_length=1, description="name -> controller")
    dt: float = Field(1e-3, ge=1e-4, le=0.005, description="output row step [s]")
    substeps: int = table_field(FLEX, "substeps")
    Ts: float = table_field(FLEX, "Ts")
    duration: float = Field(60.0, gt=0, le=600, description="batch run length [s]")
    seed: int = Field(0, ge=0, le=2**31 - 1)
    view: FlexView = FlexView()

    @model_validator(mode="after")
    def _ts_multiple_of_dt(self):
        ratio = self.Ts / self.dt  # finite: dt >= 1e-4, but check before round()
        if not (math.isfinite(ratio) and ratio >= 0.5 and abs(ratio - round(ratio)) <= 1e-9):
            raise ValueError(f"Ts = {self.Ts} s must be a whole multiple of dt = {self.dt} s")
        return self


def build(x: FlexibleLinkExperiment, name: str) -> FlexibleLinkSimulation:
    """The Simulation of controller ``name`` of a paper-002 experiment."""
    c = x.controllers[name]
    values = run_values(x, name, TABLE)
    if isinstance(c, FlexNN):  # keys the lesson leaves out come from the gains set
        values = {p: v for p, v in values.items()
                  if p.removeprefix("controller.") not in GAIN_KEYS
                  or p.removeprefix("controller.") in c.model_fields_set}  # fmt: skip
    r = x.reference
    ref: Reference
    if r.kind == "step":
        ref = Step(np.array([r.amplitude]), np.zeros(1), r.t0)
    else:
        ref = Sinusoid(np.array([r.amplitude]), np.array([r.omega]), np.zeros(1), np.zeros(1))
    return FlexibleLinkSimulation(
        name=name,
        controller=c.kind,
        values={p: np.array(v) if isinstance(v, list) else v for p, v in values.items()},
        reference=ref,
        dt=x.dt,
        seed=x.seed,
    )
