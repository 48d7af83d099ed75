"""What a lesson page shows of a session, and what it may send back.

The page is described once, in the ``hello`` message: the lesson (title, narrative,
controls with their current values, plots), the runs of the comparison with their
legend and colour, the column layout of every signal, and the rates. The ``scene``
message describes the 3D view. Both are built here from the validated
:class:`~server.lesson.Lesson` and the session's simulations; nothing here steps a
simulation or keeps playback state (that is :mod:`adaptlab.server.session`).

The other direction: a ``set`` from the browser names a control and a value, which
:meth:`Page.control` and :func:`validate_control_value` check against the lesson's
declaration (never trust the browser) before the session touches a simulation.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from pydantic import BaseModel

from adaptlab.server import scene
from adaptlab.server.protocol import (
    HelloMessage,
    PlaybackState,
    ProtocolError,
    RunDescription,
    SceneMessage,
    SignalDescription,
    to_jsonable,
)
from adaptlab.server.tasks import public_task

if TYPE_CHECKING:
    from adaptlab.server.lesson import Control, Lesson, Metric
    from adaptlab.sim.simulate import Simulation

RUN_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b")
"""Plot colour of the n-th run (matplotlib's tab10 order)."""

ControlValue = bool | int | float | str
"""What a ``set`` may carry (protocol.SetControl.value)."""

_SIGNAL_INDEX_SUFFIX = "["
_ACRONYMS = frozenset({"nn", "pd", "pid", "ct", "rbf", "fls", "sm", "flc", "annc", "ansmc"})


class PlotLike(Protocol):
    """What :func:`plotted_signal_names` reads of a lesson plot (server.lesson.Plot)."""

    @property
    def signals(self) -> Sequence[str]: ...

    @property
    def runs(self) -> Sequence[str] | None: ...


def plotted_signal_names(plots: Iterable[PlotLike], runs: Sequence[str]) -> dict[str, list[str]]:
    """{run: [signal names]} that the lesson's plots (and numbers rows) read; ``q[1]``
    counts as ``q``.

    Only these (plus ``t``) are streamed: a frame carries what the page shows.
    """
    wanted: dict[str, list[str]] = {run: [] for run in runs}
    for plot in plots:
        plot_runs = plot.runs or runs
        for item in plot.signals:
            name = str(item).split(_SIGNAL_INDEX_SUFFIX, 1)[0].strip()
            for run in plot_runs:
                if run in wanted and name not in wanted[run] and name != "t":
                    wanted[run].append(name)
    return wanted


def run_label(name: str) -> str:
    """``augmented_nn`` -> ``augmented NN``: the legend of a run."""
    return " ".join(w.upper() if w in _ACRONYMS else w for w in name.split("_"))


def plain_value(value: Any) -> Any:
    """A parameter value for JSON; a vector whose entries are equal shows as one number
    (sliders set a vector parameter by broadcasting one value)."""
    if isinstance(value, np.ndarray) and value.size > 0 and np.all(value == value.flat[0]):
        return to_jsonable(value.flat[0])
    return to_jsonable(value)


def validate_control_value(control: Control, value: ControlValue) -> ControlValue:
    """Check ``value`` against the lesson's declared control (never trust the browser).

    Raises ProtocolError ``bad_value`` (wrong type) or ``out_of_range``.
    """
    cid = control.id
    if control.widget == "toggle":
        if not isinstance(value, bool):
            raise ProtocolError("bad_value", f"{cid} is a toggle: send true or false", "value")
        return value
    if control.widget == "select":
        allowed = [option.value for option in control.options or ()]
        if value not in allowed or isinstance(value, bool) != any(
            isinstance(a, bool) for a in allowed if a == value
        ):
            shown = ", ".join(map(str, allowed))
            raise ProtocolError("out_of_range", f"{cid} must be one of: {shown}", "value")
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ProtocolError("bad_value", f"{cid} takes a number, not {value!r}", "value")
    lo, hi = control.min, control.max
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        span = f"{lo if lo is not None else '-inf'}..{hi if hi is not None else 'inf'}"
        raise ProtocolError(
            "out_of_range", f"{cid} must be within {span} {control.unit}".rstrip(), "value"
        )
    return value


@dataclass
class RunInfo:
    """One run of the comparison as the page sees it, and the signals it streams."""

    name: str
    label: str
    color: str
    ghost: bool
    signals: list[str] = field(default_factory=list)

    def describe(self) -> RunDescription:
        """``hello.runs[i]``."""
        return RunDescription(name=self.name, label=self.label, color=self.color, ghost=self.ghost)


class Page:
    """The page of one session: its lesson, runs and controls (read-only after creation).

    Methods that read a simulation (:meth:`control_value`, :meth:`hello`, :meth:`scene`)
    run where the session's simulations are stepped: on its worker.
    """

    def __init__(self, lesson_id: str, lesson: Lesson, sims: Mapping[str, Simulation]) -> None:
        self.lesson_id = lesson_id
        self.lesson = lesson
        self.sims = sims
        self.controls: dict[str, Control] = {c.id: c for c in lesson.controls}
        # The numbers table reads its signals from the same stream as the plots.
        wanted = plotted_signal_names([*lesson.plots, *lesson.numbers], list(sims))
        self.runs = [
            RunInfo(
                name=name,
                label=run_label(name),
                color=RUN_COLORS[index % len(RUN_COLORS)],
                ghost=index > 0,
                signals=[s for s in wanted[name] if s in sim.signals],
            )
            for index, (name, sim) in enumerate(sims.items())
        ]

    # -- controls ----------------------------------------------------------------------
    def control(self, control_id: str, value: ControlValue) -> tuple[Control, ControlValue]:
        """The declared control ``control_id`` and ``value`` checked against it.

        Raises ProtocolError ``unknown_control``, ``bad_value`` or ``out_of_range``.
        """
        control = self.controls.get(control_id)
        if control is None:
            known = ", ".join(self.controls) or "none"
            raise ProtocolError(
                "unknown_control",
                f"no control {control_id[:40]!r} in this lesson (known: {known})",
                "id",
            )
        return control, validate_control_value(control, value)

    def control_runs(self, control: Control) -> list[str]:
        """The runs a control applies to: its target, or every run with its parameter."""
        if control.target:
            return [control.target] if control.target in self.sims else []
        return [run for run, sim in self.sims.items() if control.path in sim.parameters()]

    def control_value(self, control: Control) -> Any:
        """*worker* Current value of a control (from the first run it applies to)."""
        for run in self.control_runs(control):
            return plain_value(self.sims[run].get(control.path))
        return None

    def divergence_advice(
        self, run: str, culprits: Sequence[str], lesson_values: Mapping[str, Any]
    ) -> str | None:
        """*worker* What to change after ``run`` stopped, in this lesson's own controls:
        those bound to a ``culprits`` path (the simulation's suspects, most likely first)
        that the student moved away from ``lesson_values``. None when the student moved
        none of them: then the simulation's own advice is the true one (a run that stops
        at the lesson's values stops for a reason of the model, e.g. a pose out of reach).
        No direction is given: a control is brought back towards its lesson value."""
        rank = {path: i for i, path in enumerate(culprits)}
        offered = [
            c for c in self.controls.values()
            if c.path in rank and run in self.control_runs(c)
        ]  # fmt: skip
        now = {c.id: self.control_value(c) for c in offered}
        moved = sorted(
            (c for c in offered if now[c.id] != lesson_values.get(c.id)), key=lambda c: rank[c.path]
        )
        if not moved:
            return None
        named = [
            f"{c.label} ({_shown(now[c.id])} now, {_shown(lesson_values.get(c.id))} in the lesson)"
            for c in moved[:3]
        ]
        return f"Bring {' or '.join(named)} back towards the lesson's value, then press reset."

    # -- messages ----------------------------------------------------------------------
    def hello(
        self,
        *,
        session: str,
        dt: float,
        frame_hz: float,
        plot_hz: float,
        state: PlaybackState,
        speed: float,
    ) -> HelloMessage:
        """*worker* The first message: the lesson, runs, signal layout, rates, state."""
        lesson = self.lesson
        controls = []
        for control in self.controls.values():
            entry = _dump(control)
            entry["value"] = self.control_value(control)
            controls.append(entry)
        signals: dict[str, SignalDescription] = {}
        for run in self.runs:
            for name, sig in self.sims[run.name].signals.items():
                signals.setdefault(
                    name,
                    SignalDescription(
                        width=sig.width, unit=sig.unit, labels=list(sig.labels), runs=[]
                    ),
                )["runs"].append(run.name)
        return HelloMessage(
            type="hello",
            session=session,
            lesson={
                "id": self.lesson_id,
                "title": lesson.title,
                "summary": lesson.summary,
                "steps": [
                    {
                        "title": step.title,
                        "text": step.text,
                        "settings": dict(step.settings),
                        "tasks": [public_task(task) for task in step.tasks],
                    }
                    for step in lesson.steps
                ],
                "controls": controls,
                "plots": [_dump(plot) for plot in lesson.plots],
                "numbers": [self._metric(metric) for metric in lesson.numbers],
                "duration": float(lesson.experiment.duration),
            },
            runs=[run.describe() for run in self.runs],
            signals=signals,
            dt=dt,
            frame_hz=frame_hz,
            plot_hz=plot_hz,
            state=state,
            speed=speed,
        )

    def _metric(self, metric: Metric) -> dict[str, Any]:
        """``hello.lesson.numbers[i]``: the lesson's row, its runs, its display unit and
        the factor that turns the signal's value into it (value / factor; a signal not in
        SI, e.g. paper 003's tip error in mm, is converted from its own unit)."""
        from adaptlab.server.grading import unit_factor

        base = metric.signal.split("[")[0]
        sim = self.sims[self.runs[0].name]
        si_unit = sim.signals[base].unit if base in sim.signals else ""
        unit = metric.unit or si_unit
        factor = unit_factor(metric.unit) / _si_factor(si_unit) if metric.unit else 1.0
        runs = [r.name for r in self.runs if metric.runs is None or r.name in metric.runs]
        return {**_dump(metric), "unit": unit, "factor": factor, "runs": runs}

    def scene(self) -> SceneMessage:
        """*worker* The viewer commands that build the 3D scene of every run, each run's
        robot and trail in its legend colour."""
        bodies = {run: sim.bodies for run, sim in self.sims.items()}
        colors = {run.name: run.color for run in self.runs}
        return SceneMessage(
            type="scene",
            commands=scene.scene_commands(bodies, colors),
            trails=scene.trails(bodies, colors),
        )


def _si_factor(unit: str) -> float:
    """SI value of one ``unit`` (1 for a unit the check language does not know)."""
    from adaptlab.server.check_language import CheckError
    from adaptlab.server.grading import unit_factor

    try:
        return unit_factor(unit)
    except CheckError:
        return 1.0


def _shown(value: Any) -> str:
    """A control's value in a sentence: 35 rather than 35.0, on/off for a toggle."""
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _dump(model: BaseModel) -> dict[str, Any]:
    """A lesson model (pydantic) as JSON-ready data, unset optional fields left out."""
    data: dict[str, Any] = model.model_dump(mode="json", exclude_none=True)
    return data
