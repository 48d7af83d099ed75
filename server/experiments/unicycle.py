"""Paper 001 experiments (system: unicycle): schema and builder.

SPEC.md section 2 (Rossomando, Soria & Carelli 2013); the simulation is
sim/systems/unicycle.py.  Defaults are the paper's [P] or the spec's [A].
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from server.schema_types import Finite, Name, NonNeg, Strict
from sim.plants.unicycle import A_POI, KAPPA_LAT, KAPPA_S, U_MAX, W_MAX, X0
from sim.systems.unicycle import (
    MARTINS_GAMMA,
    MARTINS_SIGMA,
    FigureEight,
    UnicycleControllerConfig,
    UnicyclePlantConfig,
    UnicycleSimulation,
)

Robot = Literal["pioneer_3dx", "pioneer_2dx", "pioneer_2dx_4kg"]
Vec5 = Annotated[list[Finite], Field(min_length=5, max_length=5)]
Vec6 = Annotated[list[NonNeg], Field(min_length=6, max_length=6)]
Gain2 = Annotated[list[NonNeg], Field(min_length=2, max_length=2)]


class UnicyclePlant(Strict):
    """The true robot (Table 1 of paper 001) and its actuator limits [A: Martins toolbox]."""

    robot: Robot = Field("pioneer_2dx_4kg", description="true robot; the paper's carried 4 kg")
    a: float = Field(A_POI, gt=0, le=1, description="point of interest ahead of the axle [m]")
    u_max: float = Field(U_MAX, gt=0, le=2, description="|u_ref| saturation [m/s]")
    w_max: float = Field(W_MAX, gt=0, le=5, description="|w_ref| saturation [rad/s]")
    accel_limits: bool = Field(False, description="limit |u_dot| to 0.3 m/s^2, |w_dot| 1.745")
    x0: Vec5 = Field(
        X0.tolist(), description="initial [x_p, y_p, psi, u, w] [m, m, rad, m/s, rad/s]"
    )


class Slip(Strict):
    """Kinematic uncertainty: longitudinal slip and a lateral skid growing with u w [A]."""

    enabled: bool = Field(True, description="slip model on (off: ideal rolling)")
    kappa_s: float = Field(KAPPA_S, ge=0, le=0.5, description="longitudinal slip fraction")
    kappa_lat: float = Field(KAPPA_LAT, ge=0, le=0.5, description="lateral skid per u w [s]")


class FLCController(Strict):
    """Feedback linearisation (12) on the nominal model, no online calibration."""

    kind: Literal["flc"]
    nominal: Robot = Field("pioneer_2dx", description="the controller's model [A]")
    k: Gain2 = Field([4.0, 4.0], description="error gain k_x, k_y [1/s^2] [P]")


class MartinsController(Strict):
    """Martins et al. (2008) adaptive dynamic controller (SPEC 2(b).2, toolbox gains)."""

    kind: Literal["martins"]
    nominal: Robot = Field("pioneer_2dx", description="initial parameter estimate [A]")
    k_xy: float = Field(1.0, gt=0, le=20, description="kinematic gain [1/s] [A]")
    l_xy: float = Field(1.0, gt=0, le=10, description="kinematic saturation [m/s] [A]")
    k_u: NonNeg = Field(4.0, description="linear-velocity gain [1/s]")
    k_w: NonNeg = Field(4.0, description="angular-velocity gain [1/s]")
    gamma: Vec6 = Field(MARTINS_GAMMA.tolist(), description="estimator gains")
    sigma: Vec6 = Field(MARTINS_SIGMA.tolist(), description="sigma-modification [1/s]")
    adapt: bool = Field(True, description="parameter estimator on")


class ANSMCController(Strict):
    """Adaptive neural sliding-mode compensation (8), (23)-(30), (51)-(54)."""

    kind: Literal["ansmc"]
    nominal: Robot = Field("pioneer_2dx", description="the controller's model [A]")
    k: Gain2 = Field([4.0, 4.0], description="surface gain k_x, k_y [1/s^2] [P]")
    K_S: Gain2 = Field([4.0, 4.0], description="reaching gain [1/s] [A/R]")
    Gamma: Gain2 = Field([1e-3, 1e-3], description="switching gain [m/s^2] [P]")
    network: bool = Field(True, description="RBF compensator on")
    lambda_w: float = Field(5.0, ge=0, le=100, description="learning rate of w (51) [A]")
    lambda_phi: float = Field(0.1, ge=0, le=10, description="learning rate of phi (52) [A]")
    lambda_c: float = Field(0.0, ge=0, le=1, description="learning rate of centres (54) [A]")
    lambda_eta: float = Field(0.0, ge=0, le=1, description="learning rate of widths (53) [A]")
    freeze_when_saturated: bool = Field(
        True, description="pause adaptation while a command saturates [A]"
    )


UnicycleController = Annotated[
    FLCController | MartinsController | ANSMCController, Field(discriminator="kind")
]


class FigureEightReference(Strict):
    """x = R sin 2wt, y = R (cos wt - 1) [A: the toolbox's "Eight"]; starts at (0, 0)."""

    kind: Literal["figure_eight"] = "figure_eight"
    R: float = Field(1.0, gt=0, le=5, description="size [m]")
    w: float = Field(0.25, gt=0, le=1, description="frequency [rad/s]; a lap is 2 pi / w")


class UnicycleExperiment(Strict):
    """Paper 001 experiment: Pioneer 2DX unicycle on a figure eight (SPEC.md section 2)."""

    system: Literal["unicycle"]
    plant: UnicyclePlant = UnicyclePlant()
    slip: Slip = Slip()
    reference: FigureEightReference = FigureEightReference()
    controllers: dict[Name, UnicycleController] = Field(
        min_length=1, description="name -> controller"
    )
    dt: float = Field(0.01, gt=0, le=0.05, description="plant RK4 step [s]")
    Ts: float = Field(0.1, gt=0, le=1, description="controller sample time, zero-order hold [s]")
    duration: float = Field(150.0, gt=0, le=600, description="batch run length [s]")
    seed: int = Field(0, ge=0, le=2**31 - 1)

    @model_validator(mode="after")
    def _whole_number_of_steps(self):
        n = self.Ts / self.dt
        if self.Ts < self.dt or abs(n - round(n)) > 1e-9:
            raise ValueError(f"Ts = {self.Ts} s must be a whole multiple of dt = {self.dt} s")
        return self


def build(x: UnicycleExperiment, name: str) -> UnicycleSimulation:
    """The Simulation of controller ``name`` of a paper-001 experiment."""
    c = x.controllers[name]
    cfg = UnicycleControllerConfig(kind=c.kind, nominal=c.nominal)
    if isinstance(c, (FLCController, ANSMCController)):
        cfg.k = np.array(c.k, dtype=float)
    if isinstance(c, ANSMCController):
        cfg.K_S = np.array(c.K_S, dtype=float)
        cfg.Gamma = np.array(c.Gamma, dtype=float)
        cfg.network = c.network
        cfg.lambda_w, cfg.lambda_phi = c.lambda_w, c.lambda_phi
        cfg.lambda_c, cfg.lambda_eta = c.lambda_c, c.lambda_eta
        cfg.freeze_when_saturated = c.freeze_when_saturated
    if isinstance(c, MartinsController):
        cfg.k_xy, cfg.l_xy, cfg.k_u, cfg.k_w = c.k_xy, c.l_xy, c.k_u, c.k_w
        cfg.gamma = np.array(c.gamma, dtype=float)
        cfg.sigma = np.array(c.sigma, dtype=float)
        cfg.adapt = c.adapt
    p, s = x.plant, x.slip
    plant = UnicyclePlantConfig(
        robot=p.robot,
        a=p.a,
        u_max=p.u_max,
        w_max=p.w_max,
        accel_limits=p.accel_limits,
        slip=s.enabled,
        kappa_s=s.kappa_s,
        kappa_lat=s.kappa_lat,
        x0=np.array(p.x0, dtype=float),
    )
    return UnicycleSimulation(
        name=name,
        plant=plant,
        controller=cfg,
        reference=FigureEight(R=x.reference.R, w=x.reference.w),
        dt=x.dt,
        Ts=x.Ts,
        seed=x.seed,
    )
