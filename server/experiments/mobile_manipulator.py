"""Paper 004 experiments (system: mobile_manipulator): schema and builder.

SPEC.md section 5; the simulation is sim/systems/mobile_manipulator.py.  Defaults are
the paper's [P] or the spec's assumptions [A].
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from server.schema_types import Finite, Name, NonNeg, Strict
from sim.plants.mobile_manipulator import MobileManipulatorParams
from sim.systems.mobile_manipulator import (
    ANNCConfig,
    EndEffectorForce,
    HelixReference,
    MobileManipulatorSimulation,
)

Vec3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]


class ANNCController(Strict):
    """Task-space adaptive NN control (12) with adaptation (15) (SPEC 5(b))."""

    kind: Literal["annc"]
    hidden: int = Field(200, ge=1, le=400, description="hidden tanh units per network [P]")
    KP: NonNeg = Field(50.0, le=1e4, description="K_P [N s/m] (times I_5) [P]")
    KI: NonNeg = Field(10.0, le=1e4, description="K_I [N/m] [P]")
    K: NonNeg = Field(50.0, le=1e3, description="robust gain K [N] [P]")
    Lambda: NonNeg = Field(2.0, le=100, description="Lambda [1/s] [P]")
    Gamma: NonNeg = Field(0.01, le=1e3, description="learning rate of (15) [P]")
    phi_b: NonNeg = Field(0.2, le=10, description="boundary layer of sat(r/phi_b) [m/s] [A]")
    inputs: Literal["raw", "normalised"] = Field(
        "raw", description="raw: the paper's 28 inputs [P]; normalised: SPEC 5(d) [A]"
    )
    nn: bool = Field(True, description="network on; off = the PID + robust terms alone")
    knows_force: bool = Field(False, description="controller cancels J^T F_ext (12) [A: off]")
    self_motion_control: bool = Field(
        True, description="control the self-motion x_aleph [P]; off: u[3:] = 0 (a what-if)"
    )


class MMPlant(Strict):
    """The robot of SPEC 5(a) [A] (the paper gives no parameters)."""

    g: float = Field(9.81, ge=0, le=20, description="gravity [m/s^2]")


class HelixSpec(Strict):
    """p_d = p_0 - e_0 + [a sin(w t), a (1 - cos(w t)), c t] (SPEC 5(c) [A])."""

    kind: Literal["helix"] = "helix"
    radius: float = Field(0.2, ge=0, le=0.4, description="a [m]")
    omega: float = Field(0.2 * math.pi, ge=0, le=3, description="w [rad/s]")
    rise: float = Field(0.02, ge=-0.1, le=0.1, description="c [m/s]")
    initial_error: Vec3 = Field([0.0, 0.0, 0.0], description="e_0 [m] (SPEC: 2 cm option)")


class ForceSpec(Strict):
    """External force on the end effector [N], world frame (paper: 1 N along Z_m, t >= 2 s)."""

    enabled: bool = Field(True, description="the force acts (YAML: enabled, since on is a boolean)")
    magnitude: Vec3 = Field([0.0, 0.0, 1.0], description="force [N]")
    t_on: NonNeg = Field(2.0, description="start [s]")
    t_off: float | None = Field(None, gt=0, description="end [s]; omitted: a persistent step")


class MobileManipulatorExperiment(Strict):
    """Paper 004 experiment: nonholonomic mobile manipulator + ANNC (SPEC.md section 5)."""

    system: Literal["mobile_manipulator"]
    plant: MMPlant = MMPlant()
    reference: HelixSpec = HelixSpec()
    force: ForceSpec = ForceSpec()
    controllers: dict[Name, ANNCController] = Field(min_length=1, description="name -> ANNC")
    dt: float = Field(1e-3, gt=0, le=0.01, description="output row step [s]")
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
    c = x.controllers[name]
    ctrl = ANNCConfig(
        hidden=c.hidden,
        KP=c.KP,
        KI=c.KI,
        K=c.K,
        Lambda=c.Lambda,
        Gamma=c.Gamma,
        phi_b=c.phi_b,
        inputs=c.inputs,
        nn=c.nn,
        knows_force=c.knows_force,
        self_motion_control=c.self_motion_control,
    )
    plant = MobileManipulatorParams(g=x.plant.g)
    r, f = x.reference, x.force
    return MobileManipulatorSimulation(
        name=name,
        plant=plant,
        controller=ctrl,
        reference=HelixReference(
            radius=r.radius,
            omega=r.omega,
            rise=r.rise,
            initial_error=np.array(r.initial_error, dtype=float),
        ),
        force=EndEffectorForce(
            np.array(f.magnitude, dtype=float),
            f.t_on,
            math.inf if f.t_off is None else f.t_off,
            f.enabled,
        ),
        dt=x.dt,
        substeps=x.substeps,
        implicit_feedback=x.implicit_feedback,
        seed=x.seed,
    )
