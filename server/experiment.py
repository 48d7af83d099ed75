"""From a validated lesson experiment to ``sim`` objects, and headless runs.

``build_simulations`` is the one place where lesson keys meet simulation classes, so a
new paper adds a branch here and a model in server/lesson.py.
"""

from __future__ import annotations

import numpy as np

from server.lesson import ArmExperiment, Lesson, LessonIssue, NNController
from sim.references import NoDisturbance, Sinusoid, Step, TorquePulse, Waypoints
from sim.simulate import Result, Simulation, run
from sim.systems.arm_friction import (
    ArmFrictionSimulation,
    ControllerConfig,
    FrictionConfig,
)
from sim.plants.two_link_arm import TwoLinkArmParams


def build_simulations(experiment, names: list[str] | None = None) -> dict[str, Simulation]:
    """One Simulation per controller (all of them, or ``names``), all with the same seed."""
    names = list(experiment.controllers) if names is None else names
    unknown = [n for n in names if n not in experiment.controllers]
    if unknown:
        raise KeyError(f"no controller {', '.join(unknown)} in this experiment "
                       f"(it has {', '.join(experiment.controllers)})")
    if isinstance(experiment, ArmExperiment):
        return {n: _build_arm(experiment, n) for n in names}
    raise TypeError(f"unknown experiment system {experiment!r}")


def _build_arm(x: ArmExperiment, name: str) -> ArmFrictionSimulation:
    c = x.controllers[name]
    if isinstance(c, NNController):
        ctrl = ControllerConfig(
            kind="nn", lam=np.array(c.Lambda), kv=np.array(c.Kv), hidden=c.hidden, S=c.S, T=c.T,
            E=c.E, k=c.k, jump_nodes=c.jump_nodes, two_sided=c.two_sided,
            jump_basis=c.jump_basis, left_continuous=c.left_continuous, robust=c.robust,
            Kz=c.Kz, Zb=c.Zb,
        )
    else:
        ctrl = ControllerConfig(kind="pd", lam=np.array(c.Lambda), kv=np.array(c.Kv),
                                jump_nodes=0)
    f = x.friction
    fric = FrictionConfig(
        model=f.model,
        params=np.array([[j.alpha0, j.alpha1, j.alpha2, j.beta1, j.beta2]
                         for j in (f.joint1, f.joint2)]),
    )
    r = x.reference
    if r.kind == "step":
        ref = Step(np.array(r.amplitude), np.array(r.initial), r.t0)
    elif r.kind == "sinusoid":
        ref = Sinusoid(np.array(r.amplitude), np.array(r.omega), np.array(r.phase),
                       np.array(r.offset))
    else:
        ref = Waypoints(np.array(r.times), np.array(r.points))
    d = x.disturbance
    dist = NoDisturbance(2) if d is None else TorquePulse(np.array(d.magnitude), d.t_on, d.t_off)
    p = x.plant
    return ArmFrictionSimulation(
        name=name, plant=TwoLinkArmParams(p.a1, p.a2, p.m1, p.m2, p.g), friction=fric,
        controller=ctrl, reference=ref, disturbance=dist, dt=x.dt, seed=x.seed,
        q0=None if p.q0 is None else np.array(p.q0),
        qdot0=None if p.qdot0 is None else np.array(p.qdot0),
    )


def check_against_simulations(lesson: Lesson, file: str) -> list[LessonIssue]:
    """Checks that need the built simulations: control paths and ranges, plot signals."""
    issues: list[LessonIssue] = []
    sims = build_simulations(lesson.experiment)
    for c in lesson.controls:
        targets = [c.target] if c.target else lesson.runs
        having = [sims[t] for t in targets if c.path in sims[t].parameters()]
        if not having:
            issues.append(LessonIssue(file, 0, f"controls.{c.id}.path",
                                      f"no run of this lesson has a parameter {c.path!r}"))
            continue
        p = having[0].parameters()[c.path]
        if c.widget in ("slider", "number") and (c.min < p.lo or c.max > p.hi):
            issues.append(LessonIssue(file, 0, f"controls.{c.id}",
                                      f"range [{c.min}, {c.max}] exceeds what {c.path} accepts "
                                      f"[{p.lo:g}, {p.hi:g}]"))
        if c.widget == "toggle" and p.kind != "bool":
            issues.append(LessonIssue(file, 0, f"controls.{c.id}.widget",
                                      f"a toggle needs a true/false parameter; {c.path} is {p.kind}"))
        if c.widget == "select" and p.kind == "choice":
            bad = [o.value for o in c.options or [] if o.value not in p.choices]
            if bad:
                issues.append(LessonIssue(file, 0, f"controls.{c.id}.options",
                                          f"{bad} not among {', '.join(p.choices)}"))
    any_sim = next(iter(sims.values()))
    for plot in lesson.plots:
        for s in plot.signals:
            base = s.split("[")[0]
            sig = any_sim.signals.get(base)
            if sig is None:
                issues.append(LessonIssue(file, 0, f"plots.{plot.id}.signals",
                                          f"unknown signal {s!r} (known: "
                                          f"{', '.join(any_sim.signals)})"))
            elif "[" in s and int(s.split("[")[1][:-1]) >= sig.width:
                issues.append(LessonIssue(file, 0, f"plots.{plot.id}.signals",
                                          f"{s}: {base} has {sig.width} columns"))
        for r in plot.runs or []:
            if r not in sims:
                issues.append(LessonIssue(file, 0, f"plots.{plot.id}.runs",
                                          f"{r!r} is not a controller"))
    return issues


def run_headless(experiment, names: list[str] | None = None,
                 duration: float | None = None) -> dict[str, Result]:
    """Batch-run every (or the named) controller for ``duration`` s (default the lesson's)."""
    sims = build_simulations(experiment, names)
    T = experiment.duration if duration is None else duration
    return {n: run(s, T) for n, s in sims.items()}


def summarize(result: Result, tail: float = 2.0) -> dict:
    """The JSON summary of one run: RMS error over the run and the last ``tail`` s,
    final error and peak |tau|, per joint."""
    e = result.signals["e"]
    tau = result.signals["tau"]
    dt = float(result.t[1] - result.t[0]) if len(result.t) > 1 else 0.0
    n_tail = max(1, int(round(tail / dt))) if dt > 0 else len(e)
    out = {
        "controller": result.name,
        "duration_s": float(result.t[-1] + dt) if len(result.t) else 0.0,
        "rms_error": np.sqrt(np.mean(e**2, axis=0)).tolist() if len(e) else [],
        f"rms_error_last_{tail:g}s": np.sqrt(np.mean(e[-n_tail:] ** 2, axis=0)).tolist()
        if len(e) else [],
        "final_error": e[-1].tolist() if len(e) else [],
        "max_abs_tau": np.max(np.abs(tau), axis=0).tolist() if len(tau) else [],
        "diverged": None if result.diverged is None else {
            "t": result.diverged.t, "message": result.diverged.message,
            "advice": result.diverged.advice},
    }
    return out
