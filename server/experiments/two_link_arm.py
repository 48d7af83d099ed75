"""Paper 000 experiments (system: two_link_arm): schema and builder.

SPEC.md section 1; the simulation is sim/systems/arm_friction.py.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from server.schema_types import Name, NonNeg, Strict, Vec2
from sim.plants.two_link_arm import TwoLinkArmParams
from sim.references import NoDisturbance, Reference, Sinusoid, Step, TorquePulse, Waypoints
from sim.systems.arm_friction import ArmFrictionSimulation, ControllerConfig, FrictionConfig


class ArmPlant(Strict):
    """The true two-link arm (paper 000, Sec. 7). Lengths [m], masses [kg]."""

    a1: float = Field(1.1, gt=0, le=10, description="length of link 1 [m]")
    a2: float = Field(1.0, gt=0, le=10, description="length of link 2 [m]")
    m1: float = Field(3.0, gt=0, le=100, description="point mass at the tip of link 1 [kg]")
    m2: float = Field(2.3, gt=0, le=100, description="point mass at the tip of link 2 [kg]")
    g: float = Field(9.8, ge=0, le=30, description="gravity [m/s^2] (9.8 as in the Lewis book)")
    q0: Vec2 | None = Field(
        None, description="initial angles [rad]; default 0, or on the reference"
    )
    qdot0: Vec2 | None = Field(None, description="initial velocities [rad/s]")


class JointFriction(Strict):
    """Friction parameters of one joint, eq. (3.1)."""

    alpha0: NonNeg = Field(description="Coulomb level [N m]")
    alpha1: NonNeg = Field(description="static minus Coulomb level [N m] (Stribeck peak)")
    alpha2: NonNeg = Field(
        description="viscous term [N m] in (3.1), [N m s/rad] in the viscous models"
    )
    beta1: NonNeg = Field(description="Stribeck decay [s/rad]")
    beta2: NonNeg = Field(description="viscous saturation rate [s/rad]")


class ArmFriction(Strict):
    """Per-joint friction model and parameters (paper 000, Sec. 3.1; sim/friction.py)."""

    model: Literal[
        "coulomb", "coulomb_viscous", "static_coulomb_viscous", "stribeck", "stribeck_viscous"
    ] = "stribeck"
    joint1: JointFriction = JointFriction(alpha0=35, alpha1=1.1, alpha2=0.9, beta1=50, beta2=65)
    joint2: JointFriction = JointFriction(alpha0=38, alpha1=1.0, alpha2=0.95, beta1=55, beta2=60)


class PDController(Strict):
    """PD on the filtered error, tau = Kv r, r = e_dot + Lambda e."""

    kind: Literal["pd"]
    Lambda: Vec2 = Field([5.0, 5.0], description="filtered-error gain [1/s]")
    Kv: Vec2 = Field([20.0, 20.0], description="gain [N m s/rad]")


class NNController(Strict):
    """Standard (jump_nodes: 0) or augmented NN controller of paper 000, (6.18)-(6.29)."""

    kind: Literal["nn"]
    Lambda: Vec2 = Field([5.0, 5.0], description="filtered-error gain [1/s]")
    Kv: Vec2 = Field([20.0, 20.0], description="gain [N m s/rad]")
    hidden: int = Field(10, ge=1, le=100, description="sigmoid hidden units L")
    S: NonNeg = Field(10.0, description="learning rate of W1 (6.27)")
    T: NonNeg = Field(10.0, description="learning rate of V1 (6.28)")
    E: NonNeg = Field(35.0, description="learning rate of W2 (6.29)")
    k: NonNeg = Field(0.01, description="e-modification gain")
    jump_nodes: int = Field(3, ge=0, le=6, description="jump nodes per joint; 0 = standard NN")
    two_sided: bool = Field(False, description="nodes phi_k(qdot) and phi_k(-qdot)")
    jump_basis: Literal["polynomial", "sigmoid_jump", "sigmoid_ratio", "tanh"] = "sigmoid_jump"
    left_continuous: bool = False
    robust: bool = Field(False, description="robustifying term (6.25)")
    Kz: NonNeg = 0.1
    Zb: NonNeg = 10.0


ArmController = Annotated[PDController | NNController, Field(discriminator="kind")]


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
    """Paper 000 experiment: two-link arm with friction (SPEC.md section 1)."""

    system: Literal["two_link_arm"]
    plant: ArmPlant = ArmPlant()
    friction: ArmFriction = ArmFriction()
    reference: ArmReference = StepReference(kind="step")
    disturbance: TorquePulseSpec | None = None
    controllers: dict[Name, ArmController] = Field(min_length=1, description="name -> controller")
    dt: float = Field(1e-3, gt=0, le=0.01, description="fixed step [s]")
    duration: float = Field(10.0, gt=0, le=600, description="batch run length [s]")
    seed: int = Field(0, ge=0, le=2**31 - 1)


Experiment = ArmExperiment  # a discriminated union on `system` as papers are added


def build(x: ArmExperiment, name: str) -> ArmFrictionSimulation:
    """The Simulation of controller ``name`` of a paper-000 experiment."""
    c = x.controllers[name]
    if isinstance(c, NNController):
        ctrl = ControllerConfig(
            kind="nn",
            lam=np.array(c.Lambda),
            kv=np.array(c.Kv),
            hidden=c.hidden,
            S=c.S,
            T=c.T,
            E=c.E,
            k=c.k,
            jump_nodes=c.jump_nodes,
            two_sided=c.two_sided,
            jump_basis=c.jump_basis,
            left_continuous=c.left_continuous,
            robust=c.robust,
            Kz=c.Kz,
            Zb=c.Zb,
        )
    else:
        ctrl = ControllerConfig(kind="pd", lam=np.array(c.Lambda), kv=np.array(c.Kv), jump_nodes=0)
    f = x.friction
    fric = FrictionConfig(
        model=f.model,
        params=np.array(
            [[j.alpha0, j.alpha1, j.alpha2, j.beta1, j.beta2] for j in (f.joint1, f.joint2)]
        ),
    )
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
    p = x.plant
    return ArmFrictionSimulation(
        name=name,
        plant=TwoLinkArmParams(p.a1, p.a2, p.m1, p.m2, p.g),
        friction=fric,
        controller=ctrl,
        reference=ref,
        disturbance=dist,
        dt=x.dt,
        seed=x.seed,
        q0=None if p.q0 is None else np.array(p.q0),
        qdot0=None if p.qdot0 is None else np.array(p.qdot0),
    )
