"""Paper 002 experiments (system: flexible_link): schema and builder.

SPEC.md section 3 (Gutierrez, Lewis & Lowe 1998); the simulation is
sim/systems/flexible_link.py.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from server.schema_types import Finite, Name, NonNeg, Strict, Vec2
from sim.controllers.flexible_link_control import GAIN_SETS
from sim.plants.flexible_link import FlexibleLinkParams
from sim.references import Reference, Sinusoid, Step
from sim.systems.flexible_link import FlexControllerConfig, FlexibleLinkSimulation


class FlexPlant(Strict):
    """The flexible-link test bed's missing hub and actuator data [A] (SPEC 3(a))."""

    J_h: float = Field(0.5, gt=0, le=20, description="motor + gearbox + hub inertia [kg m^2]")
    K_a: float = Field(
        0.05, gt=0, le=10, description="actuator gain: hub torque = K_a u [N m per unit]"
    )
    damping_ratio: float = Field(0.02, ge=0, le=1, description="structural damping per mode")


class FlexFriction(Strict):
    """Hub friction b_h qdot + F_c tanh(qdot/1e-3), and the paper's switchable extra term
    F_e tanh(qdot/1e-3) + 0.5 F_e qdot [A] (SPEC 3(a), 3(e).5)."""

    extra: bool = Field(False, description="the 'extra friction term' of the paper on")
    F_e: NonNeg = Field(0.3, le=10, description="extra friction level [N m]")
    F_c: NonNeg = Field(0.3, le=10, description="hub Coulomb friction [N m]")
    b_h: NonNeg = Field(1.0, le=20, description="hub viscous friction [N m s/rad]")


class _FlexCommon(Strict):
    Kv: NonNeg = Field(36.0, description="PD gain Kv [u s/rad] (paper: 36)")
    Lambda: NonNeg = Field(200.0 / 36.0, description="filtered-error gain [1/s] (paper: 200/36)")
    KpF: Vec2 = Field([-8.0, 10.0], description="fast-loop gains K_pF/eps^2 of (17) [u/rad]")
    KdF: Vec2 = Field([0.0, 0.0], description="fast-loop gains K_dF/eps of (17) [u s/rad]")
    fast_loop: bool = Field(True, description="fast flexible-mode loop u_F (17) on")


class FlexPD(_FlexCommon):
    """PD with the fast loop: u = Kv r + u_F."""

    kind: Literal["pd"]


class FlexPID(_FlexCommon):
    """PID with the fast loop: u = Kv r + Ki int e dt + u_F."""

    kind: Literal["pid"]
    Ki: NonNeg = Field(100.0, description="integral gain [u/(rad s)] (paper: 100)")


class FlexNN(_FlexCommon):
    """PD + NN (33)-(35) with the fast loop; ``gains`` picks the paper's simulation set
    (F = G = 20, robust term on) or hardware set (F = 2, G = 20, no robust term); F, G,
    kappa and robust given here override the set."""

    kind: Literal["nn"]
    gains: Literal["simulation", "hardware"] = "simulation"
    F: NonNeg | None = Field(None, description="learning rate of W (35)")
    G: NonNeg | None = Field(None, description="learning rate of V (35)")
    kappa: NonNeg | None = Field(None, description="e-modification gain (paper: 1e-6)")
    robust: bool | None = Field(None, description="robustifying term v (34)")
    Kz: NonNeg = Field(0.2, description="robust gain (34) (paper: 0.2)")
    Zm: NonNeg = Field(50.0, description="weight bound (34) (paper: 50)")
    alpha: float = Field(1.0, gt=0, le=10, description="sigmoid slopes k alpha, k = 1..10")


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


class FlexView(Strict):
    exaggeration: float = Field(10.0, ge=0, le=200, description="drawn deflection factor")


class FlexibleLinkExperiment(Strict):
    """Paper 002 experiment: a single flexible link (SPEC.md section 3)."""

    system: Literal["flexible_link"]
    plant: FlexPlant = FlexPlant()
    friction: FlexFriction = FlexFriction()
    reference: FlexReference = FlexSinusoid(kind="sinusoid")
    controllers: dict[Name, FlexController] = Field(min_length=1, description="name -> controller")
    dt: float = Field(1e-3, gt=0, le=0.005, description="output row step [s]")
    substeps: int = Field(2, ge=1, le=20, description="RK4 steps per row (dt/2 = 5e-4 s)")
    Ts: float = Field(5e-3, gt=0, le=0.1, description="controller sample period [s] (5 ms)")
    duration: float = Field(60.0, gt=0, le=600, description="batch run length [s]")
    seed: int = Field(0, ge=0, le=2**31 - 1)
    view: FlexView = FlexView()

    @model_validator(mode="after")
    def _ts_multiple_of_dt(self):
        ratio = self.Ts / self.dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(f"Ts = {self.Ts} s must be a whole multiple of dt = {self.dt} s")
        return self


def build(x: FlexibleLinkExperiment, name: str) -> FlexibleLinkSimulation:
    """The Simulation of controller ``name`` of a paper-002 experiment."""
    c = x.controllers[name]
    common: dict[str, Any] = dict(
        kind=c.kind,
        Kv=c.Kv,
        Lambda=c.Lambda,
        KpF=np.array(c.KpF),
        KdF=np.array(c.KdF),
        fast_loop=c.fast_loop,
    )
    if isinstance(c, FlexNN):
        g = GAIN_SETS[c.gains]
        ctrl = FlexControllerConfig(
            **common,
            F=g["F"] if c.F is None else c.F,
            G=g["G"] if c.G is None else c.G,
            kappa=g["kappa"] if c.kappa is None else c.kappa,
            robust=bool(g["robust"]) if c.robust is None else c.robust,
            Kz=c.Kz,
            Zm=c.Zm,
            alpha=c.alpha,
        )
    elif isinstance(c, FlexPID):
        ctrl = FlexControllerConfig(**common, Ki=c.Ki)
    else:
        ctrl = FlexControllerConfig(**common)
    r = x.reference
    ref: Reference
    if r.kind == "step":
        ref = Step(np.array([r.amplitude]), np.zeros(1), r.t0)
    else:
        ref = Sinusoid(np.array([r.amplitude]), np.array([r.omega]), np.zeros(1), np.zeros(1))
    f, p = x.friction, x.plant
    plant = FlexibleLinkParams(
        J_h=p.J_h,
        K_a=p.K_a,
        damping_ratios=(p.damping_ratio,) * 3,
        b_h=f.b_h,
        F_c=f.F_c,
        F_e=f.F_e,
    )
    return FlexibleLinkSimulation(
        name=name,
        plant=plant,
        controller=ctrl,
        reference=ref,
        extra_friction=f.extra,
        dt=x.dt,
        substeps=x.substeps,
        Ts=x.Ts,
        exaggeration=x.view.exaggeration,
        seed=x.seed,
    )
