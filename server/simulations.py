"""From a validated lesson experiment to ``sim`` objects (headless runs: server/headless.py).

``build_simulations`` is the one place where lesson experiments meet simulation classes
(through ``server.systems.SYSTEMS``); ``check_against_simulations`` is what
``adaptlab check`` adds to the schema: control paths and ranges, plotted signals.
"""

from __future__ import annotations

from adaptlab.server.lesson import Lesson
from adaptlab.server.lesson_file import LessonIssue, line_finder
from adaptlab.server.systems import SYSTEMS
from adaptlab.sim.simulate import Simulation


def build_simulations(experiment, names: list[str] | None = None) -> dict[str, Simulation]:
    """One Simulation per controller (all of them, or ``names``), all with the same seed."""
    names = list(experiment.controllers) if names is None else names
    unknown = [n for n in names if n not in experiment.controllers]
    if unknown:
        raise KeyError(
            f"no controller {', '.join(unknown)} in this experiment "
            f"(it has {', '.join(experiment.controllers)})"
        )
    build = SYSTEMS[type(experiment)]
    return {n: build(experiment, n) for n in names}


def check_against_simulations(lesson: Lesson, file: str) -> list[LessonIssue]:
    """Checks that need the built simulations: control paths and ranges, plot signals.

    Each issue carries the line of the offending key in ``file`` (when it can be read).
    """
    from adaptlab.server.check_language import CheckError
    from adaptlab.server.grading import unit_factor  # server.grading builds on this module

    issues: list[LessonIssue] = []
    lines = line_finder(file)

    def issue(loc: tuple, shown: str, message: str) -> None:
        issues.append(LessonIssue(file, lines(loc), shown, message))

    sims = build_simulations(lesson.experiment)
    for i, c in enumerate(lesson.controls):
        targets = [c.target] if c.target else lesson.runs
        having = [sims[t] for t in targets if c.path in sims[t].parameters()]
        if not having:
            issue(("controls", i, "path"), f"controls.{c.id}.path",
                  f"no run of this lesson has a parameter {c.path!r}")
            continue
        p = having[0].parameters()[c.path]
        if c.min is not None and c.max is not None and (c.min < p.lo or c.max > p.hi):
            issue(("controls", i, "max" if c.max > p.hi else "min"), f"controls.{c.id}",
                  f"range [{c.min}, {c.max}] exceeds what {c.path} accepts [{p.lo:g}, {p.hi:g}]")
        if c.widget == "toggle" and p.kind != "bool":
            issue(("controls", i, "widget"), f"controls.{c.id}.widget",
                  f"a toggle needs a true/false parameter; {c.path} is {p.kind}")
        if c.widget == "select" and p.kind == "choice":
            bad = [o.value for o in c.options or [] if o.value not in p.choices]
            if bad:
                issue(("controls", i, "options"), f"controls.{c.id}.options",
                      f"{bad} not among {', '.join(p.choices)}")
    any_sim = next(iter(sims.values()))
    for i, plot in enumerate(lesson.plots):
        for k, name in enumerate(plot.signals):
            base = name.split("[")[0]
            sig = any_sim.signals.get(base)
            if sig is None:
                issue(("plots", i, "signals", k), f"plots.{plot.id}.signals",
                      f"unknown signal {name!r} (known: {', '.join(any_sim.signals)})")
            elif "[" in name and int(name.split("[")[1][:-1]) >= sig.width:
                issue(("plots", i, "signals", k), f"plots.{plot.id}.signals",
                      f"{name}: {base} has {sig.width} columns")
        for k, run_name in enumerate(plot.runs or []):
            if run_name not in sims:
                issue(("plots", i, "runs", k), f"plots.{plot.id}.runs",
                      f"{run_name!r} is not a controller")
    for i, metric in enumerate(lesson.numbers):
        base, _, index = metric.signal.partition("[")
        sig = any_sim.signals.get(base)
        if sig is None:
            issue(("numbers", i, "signal"), f"numbers.{i}.signal",
                  f"unknown signal {metric.signal!r} (known: {', '.join(any_sim.signals)})")
        elif (int(index[:-1]) if index else 0) >= sig.width or (not index and sig.width > 1):
            issue(("numbers", i, "signal"), f"numbers.{i}.signal",
                  f"{metric.signal}: name one column of {base} ({sig.width} columns)")
        if metric.unit:
            try:
                unit_factor(metric.unit)
            except CheckError as exc:
                issue(("numbers", i, "unit"), f"numbers.{i}.unit", exc.message)
        for k, run_name in enumerate(metric.runs or []):
            if run_name not in sims:
                issue(("numbers", i, "runs", k), f"numbers.{i}.runs",
                      f"{run_name!r} is not a controller")
    return issues  # fmt: skip
