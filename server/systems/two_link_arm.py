"""Paper 000 experiments (system: two_link_arm): schema and builder.

Model: docs/models/p000_two_link_arm.md; the simulation is sim/systems/arm_friction.py.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from adaptlab.server.schema_types import (
    Name,
    NonNeg,
    Strict,
    TableModel,
    Vec2,
    run_values,
    table_field,
)
from adaptlab.sim.friction import PARAMETER_NAMES
from adaptlab.sim.references import NoDisturbance, Reference, Sinusoid, Step, TorquePulse, Waypoints
from adaptlab.sim.systems.arm_friction import TABLE, ArmFrictionSimulation

ARM = TABLE  # every default, range and description below comes from the paper's table


class ArmPlant(TableModel):
    """The true two-link arm (paper 000, Sec. 7). Lengths [m], masses [kg]."""

    TABLE, PREFIX = ARM, "plant"
    a1: float = table_field(ARM, "plant.a1")
    a2: float = table_field(ARM, "plant.a2")
    m1: float = table_field(ARM, "plant.m1")
    m2: float = table_field(ARM, "plant.m2")
    g: float = table_field(ARM, "plant.g")
    q0: Vec2 | None = Field(
        None, description="initial angles [rad]; default 0, or on the reference"
    )
    qdot0: Vec2 | None = Field(None, description="initial velocities [rad/s]")


class JointFriction(TableModel):
    """Friction parameters of one joint, eq. (3.1) (both joints have the same ranges)."""

    TABLE, PREFIX = ARM, "friction.joint1"
    alpha0: float = Field(description=ARM["friction.joint1.alpha0"].describe())
    alpha1: float = Field(description=ARM["friction.joint1.alpha1"].describe())
    alpha2: float = Field(description=ARM["friction.joint1.alpha2"].describe())
    beta1: float = Field(description=ARM["friction.joint1.beta1"].describe())
    beta2: float = Field(description=ARM["friction.joint1.beta2"].describe())


def _joint_default(j: int) -> JointFriction:
    return JointFriction(**{n: ARM.default(f"friction.joint{j}.{n}") for n in PARAMETER_NAMES})


class ArmFriction(TableModel):
    """Per-joint friction model and parameters (paper 000, Sec. 3.1; sim/friction.py)."""

    TABLE, PREFIX = ARM, "friction"
    model: Literal[
        "coulomb", "coulomb_viscous", "static_coulomb_viscous", "stribeck", "stribeck_viscous"
    ] = table_field(ARM, "friction.model")
    joint1: JointFriction = Field(default_factory=lambda: _joint_default(1))
    joint2: JointFriction = Field(default_factory=lambda: _joint_default(2))

    @model_validator(mode="before")
    @classmethod
    def _joint_defaults(cls, data: Any) -> Any:
        """A joint's keys left out keep the paper's values for that joint."""
        if isinstance(data, dict):
            data = dict(data)
            for j in (1, 2):
                given = data.get(f"joint{j}")
                if isinstance(given, dict):
                    data[f"joint{j}"] = {**_joint_default(j).model_dump(), **given}
        return data


class PDController(TableModel):
    """PD on the filtered error, tau = Kv r, r = e_dot + Lambda e (2.10)."""

    TABLE, PREFIX = ARM, "controller"
    kind: Literal["pd"]
    Lambda: Vec2 = table_field(ARM, "controller.Lambda")
    Kv: Vec2 = table_field(ARM, "controller.Kv")


class PIDController(TableModel):
    """PID on the filtered error, tau = Kv r + Ki integral(e) [A: not in paper 000]."""

    TABLE, PREFIX = ARM, "controller"
    kind: Literal["pid"]
    Lambda: Vec2 = table_field(ARM, "controller.Lambda")
    Kv: Vec2 = table_field(ARM, "controller.Kv")
    Ki: Vec2 = table_field(ARM, "controller.Ki")


class NNController(TableModel):
    """Standard (jump_nodes: 0, fast_bias: false) or augmented NN controller of paper 000,
    (6.18)-(6.29)."""

    TABLE, PREFIX = ARM, "controller"
    kind: Literal["nn"]
    Lambda: Vec2 = table_field(ARM, "controller.Lambda")
    Kv: Vec2 = table_field(ARM, "controller.Kv")
    hidden: int = table_field(ARM, "controller.hidden")
    S: float = table_field(ARM, "controller.S")
    T: float = table_field(ARM, "controller.T")
    E: float = table_field(ARM, "controller.E")
    k: float = table_field(ARM, "controller.k")
    jump_nodes: int = table_field(ARM, "controller.jump_nodes")
    fast_bias: bool = table_field(ARM, "controller.fast_bias")
    two_sided: bool = table_field(ARM, "controller.two_sided")
    jump_basis: Literal["polynomial", "sigmoid_jump", "sigmoid_ratio", "tanh"] = table_field(
        ARM, "controller.jump_basis"
    )
    left_continuous: bool = table_field(ARM, "controller.left_continuous")
    robust: bool = table_field(ARM, "controller.robust")
    Kz: float = table_field(ARM, "controller.Kz")
    Zb: float = table_field(ARM, "controller.Zb")


ArmController = Annotated[
    PDController | PIDController | NNController, Field(discriminator="kind")
]


class StepReference(Strict):
    """q_d = amplitude for t >= t0 (paper 000: 1 rad from rest)."""

    kind: Literal["step"]
    amplitude: Vec2 = [1.0, 1.0]
    initial: Vec2 = [0.0, 0.0]
    t0: NonNeg = 0.0


class SinusoidReference(Strict):
    """q_d = offset + amplitude sin(omega t + phase); the arm starts on it."""

    kind: Literal["sinusoid"]
    amplitude: Vec2 = [1.0, 1.0]
    omega: Vec2 = [1.0, 1.0]
    phase: Vec2 = [0.0, math.pi / 2]
    offset: Vec2 = [0.0, 0.0]


class WaypointsReference(Strict):
    """Point-to-point moves reaching points[k] at times[k], cubic blends."""

    kind: Literal["waypoints"]
    times: list[NonNeg] = Field(min_length=2)
    points: list[Vec2] = Field(min_length=2)

    @model_validator(mode="after")
    def _consistent(self):
        if len(self.times) != len(self.points):
            raise ValueError("times and points must have the same length")
        if any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)):
            raise ValueError("times must increase")
        return self


ArmReference = Annotated[
    StepReference | SinusoidReference | WaypointsReference, Field(discriminator="kind")
]


class TorquePulseSpec(Strict):
    """A disturbance torque tau_d [N m] acting for t_on <= t < t_off."""

    kind: Literal["torque_pulse"]
    magnitude: Vec2
    t_on: NonNeg = 0.0
    t_off: float | None = Field(None, gt=0, description="end [s]; omitted: a persistent step")


class ArmExperiment(Strict):
    """Paper 000 experiment: two-link arm with friction (docs/models/p000_two_link_arm.md)."""

    system: Literal["two_link_arm"]
    plant: ArmPlant = ArmPlant()
    friction: ArmFriction = ArmFriction()
    reference: ArmReference = StepReference(kind="step")
    disturbance: TorquePulseSpec | None = None
    controllers: dict[Name, ArmController] = Field(min_length=1, description="name -> controller")
    dt: float = Field(1e-3, ge=1e-4, le=0.01, description="fixed step [s]")
    duration: float = Field(10.0, gt=0, le=600, description="batch run length [s]")
    seed: int = Field(0, ge=0, le=2**31 - 1)


Experiment = ArmExperiment  # a discriminated union on `system` as papers are added


def build(x: ArmExperiment, name: str) -> ArmFrictionSimulation:
    """The Simulation of controller ``name`` of a paper-000 experiment."""
    r = x.reference
    ref: Reference
    if r.kind == "step":
        ref = Step(np.array(r.amplitude), np.array(r.initial), r.t0)
    elif r.kind == "sinusoid":
        ref = Sinusoid(
            np.array(r.amplitude), np.array(r.omega), np.array(r.phase), np.array(r.offset)
        )
    else:
        ref = Waypoints(np.array(r.times), np.array(r.points))
    d = x.disturbance
    dist = (
        NoDisturbance(2)
        if d is None
        else TorquePulse(np.array(d.magnitude), d.t_on, math.inf if d.t_off is None else d.t_off)
    )
    values = {p: np.array(v) if isinstance(v, list) else v
              for p, v in run_values(x, name, TABLE).items()}  # fmt: skip
    return ArmFrictionSimulation(
        name=name,
        controller=x.controllers[name].kind,
        values=values,
        reference=ref,
        disturbance=dist,
        dt=x.dt,
        seed=x.seed,
        q0=None if x.plant.q0 is None else np.array(x.plant.q0),
        qdot0=None if x.plant.qdot0 is None else np.array(x.plant.qdot0),
    )
