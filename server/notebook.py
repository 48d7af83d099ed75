"""The lab from Python: run a lesson or a system headless, read named signals, plot them.

For a notebook or a script (docs/notebook.md, docs/examples/five_papers.ipynb)::

    from adaptlab import run_lesson

    r = run_lesson("p000_jump_nodes", {"experiment.controllers.augmented_nn.E": 20})
    r.signals["augmented_nn"]["e"]          # (T, 2) ndarray [rad], row k at t = r.t[k]
    r.metric("rms(e[1], last=2 s)")         # a float [rad], in the check language
    r.plot("e[1]", unit="mrad")             # a matplotlib Axes

This module is glue: every run goes through the code the command line uses, so a result
equals what ``adaptlab run --out x.json`` writes for the same lesson and settings, and
every bad key or value is refused by the validation the lab already has.

Two ways to run, as ``adaptlab run`` has:

* **plain** (no control values, no timed changes, no variant): each controller runs on
  its own from the lesson's values (:func:`adaptlab.server.headless.run_headless`, as
  ``adaptlab run [--set ...]``); a run that diverges stops alone.
* **live** (a control id or parameter path in ``overrides``, ``changes`` or a
  ``variant``): the lesson's runs side by side as a page runs them, with the changes at
  their times (a run file, :mod:`adaptlab.server.runfile`, recorded and replayed, as
  ``adaptlab run --at T:KEY=VALUE``); a run that diverges stops them all, as on the page.
  The result keeps the run file (:attr:`RunResult.run_file`), which ``adaptlab replay``
  and ``adaptlab export`` read.

``overrides`` keys are of three kinds: a *lesson key* (``experiment.controllers.pd.Kv``,
``experiment.seed``, ``compare``: anything under a top-level lesson key, as ``adaptlab
run --set`` takes it) changes the lesson before it is validated; a *control id* of the
lesson (``jump_nodes``) or a *parameter path* relative to one run (``controller.E``,
``friction.joint1.alpha0``) is set at t = 0, checked as a student's value is (a control's
declared range, then the parameter's own range).

Units are SI as the simulations declare them (``RunResult.units``; paper 003's tip error
is in mm, as in the paper). matplotlib is imported only by :meth:`RunResult.plot`, and
pandas only by :meth:`RunResult.to_dataframe`: the server never imports either.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast, get_args

import numpy as np
import yaml

from adaptlab.server.check_language import UNITS, compile_value
from adaptlab.server.grading import (
    RunData,
    control_values,
    namespace,
    prepare,
    set_control,
    set_parameter,
)
from adaptlab.server.headless import run_headless, summarize
from adaptlab.server.lesson import Lesson, apply_override, parse_lesson
from adaptlab.server.lesson_file import LessonError, load_yaml, read_file
from adaptlab.server.page import RUN_COLORS, run_label
from adaptlab.server.runfile import RunFile, RunFileError, record, replay
from adaptlab.server.settings import BUNDLED_LESSONS
from adaptlab.server.tasks import draw_variant

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from pydantic import BaseModel

    from adaptlab.server.history import History
    from adaptlab.server.page import Page
    from adaptlab.sim.simulate import Result, Simulation

__all__ = [
    "RunResult",
    "RunSetupError",
    "bundled_lessons",
    "run_lesson",
    "run_system",
    "systems",
]

MAX_SECONDS = 3600.0
"""Longest run [simulated s], as ``adaptlab run --duration`` allows."""

Change = tuple[float, str, Any]
"""A timed change: (t [s], control id or parameter path, value)."""


class RunSetupError(ValueError):
    """What is wrong with the arguments of a run, one line per problem, each naming the
    key (``overrides['jump_nodes']: jump_nodes must be within 0..4``)."""

    def __init__(self, problems: Sequence[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


# ---------------------------------------------------------------------------------------
# What can be run
# ---------------------------------------------------------------------------------------
def bundled_lessons() -> list[str]:
    """The ids of the lessons that come with the lab (``p000_jump_nodes``, ...)."""
    return sorted(p.stem for p in BUNDLED_LESSONS.glob("*.yaml"))


def systems() -> dict[str, list[str]]:
    """{system id: its controller kinds}, e.g. ``{"two_link_arm": ["pd", "pid", "nn"]}``
    (the experiment models of :data:`adaptlab.server.systems.SYSTEMS`)."""
    from adaptlab.server.systems import SYSTEMS

    found = {}
    for model in cast("list[type[BaseModel]]", list(SYSTEMS)):  # pydantic experiment models
        (system,) = get_args(model.model_fields["system"].annotation)
        found[system] = _controller_kinds(model)
    return found


def _controller_kinds(model: type[BaseModel]) -> list[str]:
    """The ``kind`` literals of an experiment model's controller specs, in their order."""
    _, spec = get_args(model.model_fields["controllers"].annotation)  # dict[Name, spec]
    return list(dict.fromkeys(_kind_literals(spec)))


def _kind_literals(spec: Any) -> list[str]:
    """Through Annotated[...] and unions down to the controller models' ``kind``."""
    if hasattr(spec, "model_fields"):
        return list(get_args(spec.model_fields["kind"].annotation))
    return [kind for arg in get_args(spec) for kind in _kind_literals(arg)]


# ---------------------------------------------------------------------------------------
# The result
# ---------------------------------------------------------------------------------------
@dataclass(repr=False)
class RunResult:
    """Every signal of every run of one headless run, time-major, in the units of
    ``units``.

    Attributes
    ----------
    lesson : the lesson's id (its file name), or the system id for :func:`run_system`
    title : the lesson's title
    runs : the run (controller) names, in the lesson's order (``compare``)
    t : (T,) ndarray [s], the time of each row, every step of ``dt`` from 0
    dt : [s] the fixed step
    signals : ``signals[run][name]``: (T,) ndarray for a one-column signal, (T, k) for a
        k-column one (a signal's width is the system's, never the run's); a run that
        stopped early is NaN after its last step
    units : ``units[run][name]``: the unit as the simulation declares it (``"rad"``,
        ``"N m"``; ``"m, m, rad"`` per column; ``""`` none)
    labels : ``labels[run][name]``: the column names (``("joint 1", "joint 2")``)
    stopped : {run: why it stopped before the end} for the runs that did; empty if none
    results : {run: :class:`adaptlab.sim.simulate.Result`}, the runs as run (unpadded)
    definition : the validated :class:`adaptlab.server.lesson.Lesson`, overrides applied
    run_file : the run file of a *live* run (module docstring), None for a plain one;
        ``Path("x.json").write_text(r.run_file.dumps())`` keeps it for ``adaptlab replay``
    """

    lesson: str
    title: str
    runs: list[str]
    t: np.ndarray
    dt: float
    signals: dict[str, dict[str, np.ndarray]]
    units: dict[str, dict[str, str]]
    labels: dict[str, dict[str, tuple[str, ...]]]
    stopped: dict[str, str]
    results: dict[str, Result]
    definition: Lesson
    run_file: RunFile | None = None
    # The runs rebuilt at t = 0 with the run's final settings: signal layout, control
    # and parameter values for metric() and parameter() (nothing is stepped).
    _probe: tuple[dict[str, Simulation], Page] | None = None

    def __repr__(self) -> str:
        names = ", ".join(next(iter(self.signals.values()), {}))
        end = f"{self.t[-1]:g}" if len(self.t) else "0"
        return (f"RunResult(lesson={self.lesson!r}, runs={self.runs}, t=0..{end} s "
                f"({len(self.t)} rows, dt={self.dt:g} s), signals=[{names}], "
                f"stopped={self.stopped})")  # fmt: skip

    @property
    def duration(self) -> float:
        """[s] simulated: the number of rows times ``dt`` (the check language's ``now``)."""
        return len(self.t) * self.dt

    # -- reading -------------------------------------------------------------------------
    def metric(self, expression: str, run: str | None = None) -> float:
        """The value of a check-language VALUE expression (docs/exercises.md) on this run,
        in SI (the unit of what it reduces), e.g. ``"rms(e[1], last=2 s)"``,
        ``"max(abs(run.pd.e[0]), start=5 s)"``, ``"settle(e[0], 5 mrad)"``.

        A bare signal name belongs to ``run`` (default: the first run); ``now`` is the end
        of the run. Every sample counts (a live page's goals read 200 Hz samples, so a
        page's number may differ in the last digits). Raises ValueError (a
        :class:`~adaptlab.server.check_language.CheckError`, with its column) when the
        expression is wrong; returns NaN, with a RuntimeWarning saying why, when the run
        cannot give a value (a window with no samples, a run that diverged in it)."""
        self._sim(run)  # a run that exists
        sims, page = self._probed()
        check = compile_value(expression, namespace(self.definition, sims, run))
        data = RunData(  # _Samples reads like the History a check reads
            cast("History", _Samples(self.results)), self.duration,
            float(self.definition.experiment.duration), control_values(page), sims,
            run or self.runs[0],
        )  # fmt: skip
        outcome = check.evaluate(data)
        if outcome.value is None:
            warnings.warn(f"{expression}: {outcome.message}", RuntimeWarning, stacklevel=2)
            return math.nan
        return float(outcome.value)

    def parameter(self, path: str, run: str | None = None) -> Any:
        """The value of parameter ``path`` (``controller.Lambda``) of ``run`` (default: the
        first) at the end of the run, after every change: a float, int, bool, str or
        (n,) ndarray, in the unit :meth:`parameters` lists."""
        sim = self._sim(run)
        if path not in sim.parameters():
            known = ", ".join(sorted(sim.parameters()))
            raise ValueError(f"{path!r} is not a parameter of {sim.name} (known: {known})")
        return sim.get(path)

    def parameters(self, run: str | None = None) -> dict[str, str]:
        """{parameter path: unit} of ``run`` (default: the first)."""
        return {path: p.unit for path, p in self._sim(run).parameters().items()}

    def summary(self, tail: float = 2.0) -> dict[str, dict[str, Any]]:
        """{run: the JSON summary ``adaptlab run`` prints}: RMS error over the run and the
        last ``tail`` s, final error, peak |tau|, per joint (server/headless.py)."""
        return {name: summarize(result, tail) for name, result in self.results.items()}

    def to_dataframe(self):
        """Every signal as a pandas DataFrame: index ``t [s]``, one column per signal
        column named ``<run>.<signal>[<i>]`` (as the CSV of ``adaptlab run --out``);
        ``df.attrs["units"]`` maps each column to its unit. Needs pandas."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("to_dataframe needs pandas: python -m pip install pandas") from None
        columns: dict[str, np.ndarray] = {}
        units: dict[str, str] = {}
        for run in self.runs:
            for name, values in self.signals[run].items():
                block = values.reshape(len(self.t), -1)
                for i in range(block.shape[1]):
                    column = f"{run}.{name}" + (f"[{i}]" if block.shape[1] > 1 else "")
                    columns[column] = block[:, i]
                    units[column] = _column_unit(self.units[run][name], block.shape[1], i)
        frame = pd.DataFrame(columns, index=pd.Index(self.t, name="t [s]"))
        frame.attrs["units"] = units
        return frame

    # -- plotting ------------------------------------------------------------------------
    def plot(
        self,
        signal: str,
        run: str | None = None,
        column: int | None = None,
        ax: Axes | None = None,
        *,
        unit: str | None = None,
    ) -> Axes:
        """Plot ``signal`` (``"e"``, or one column ``"e[1]"``, or ``column=1``) against t [s]
        for ``run`` (default: every run, each in its page colour, a line style per
        column) on ``ax`` (default: a new figure). The y axis is labelled with the
        signal's unit, or shown in ``unit`` (a unit of the check language: ``"mrad"``,
        ``"mm"``, ``"deg"``...). Returns the Axes."""
        import matplotlib.pyplot as plt

        name, index = _signal_column(signal, column)
        runs = [run] if run is not None else self.runs
        for r in runs:
            if r not in self.signals:
                raise ValueError(f"run: no run {r!r} (the runs are {', '.join(self.runs)})")
            if name not in self.signals[r]:
                known = ", ".join(self.signals[r])
                raise ValueError(f"{signal}: no signal {name!r} in run {r} (known: {known})")
        first = self.signals[runs[0]][name]
        width = 1 if first.ndim == 1 else first.shape[1]
        if index is not None and not 0 <= index < width:
            raise ValueError(f"{signal}: {name} has {width} column(s), 0 to {width - 1}")
        columns = [index] if index is not None else list(range(width))
        units = {_column_unit(self.units[runs[0]][name], width, c) for c in columns}
        declared = units.pop() if len(units) == 1 else self.units[runs[0]][name]
        if units and unit is not None:
            raise ValueError(f"unit: the columns of {name} have different units "
                             f"({declared}): plot one column, e.g. {name}[0]")  # fmt: skip
        scale, shown_unit = _display_scale(name, declared, unit)
        if ax is None:
            _, ax = plt.subplots(figsize=(7, 3.2))
        styles = ("-", "--", ":", "-.")
        for r in runs:
            values = self.signals[r][name].reshape(len(self.t), -1)
            colour = RUN_COLORS[self.runs.index(r) % len(RUN_COLORS)]
            for k, c in enumerate(columns):
                parts = [run_label(r)] + ([self.labels[r][name][c]] if len(columns) > 1 else [])
                ax.plot(
                    self.t, values[:, c] * scale, label=", ".join(parts),
                    # one run: a colour per column; several: the page's run colours
                    color=colour if len(runs) > 1 or len(columns) == 1 else None,
                    linestyle=styles[k % len(styles)] if len(runs) > 1 else "-",
                    linewidth=1.2,
                )  # fmt: skip
        shown = name if index is None or width == 1 else f"{name}[{index}]"
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{shown} [{shown_unit}]" if shown_unit else shown)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
        return ax

    def _probed(self) -> tuple[dict[str, Simulation], Page]:
        assert self._probe is not None
        return self._probe

    def _sim(self, run: str | None) -> Simulation:
        sims, _ = self._probed()
        if run is not None and run not in sims:
            raise ValueError(f"run: no run {run!r} (the runs are {', '.join(self.runs)})")
        return sims[run or self.runs[0]]


class _Samples:
    """Every sample of each run, as the check language reads a history
    (grading.RunData.history): nothing is decimated or dropped."""

    dropped_before = 0.0

    def __init__(self, results: Mapping[str, Result]) -> None:
        self.results = results

    def series(self, run: str, signal: str, column: int) -> tuple[np.ndarray, np.ndarray]:
        result = self.results[run]
        return result.t, result.signals[signal][:, column]


def _signal_column(signal: str, column: int | None) -> tuple[str, int | None]:
    """``"e[1]"`` -> ("e", 1); ``column`` is the other way to name the column."""
    name, bracket, rest = signal.partition("[")
    index = None
    if bracket:
        if not rest.endswith("]") or not rest[:-1].isdigit():
            raise ValueError(f"{signal!r}: write a signal as name or name[i], e.g. e[1]")
        index = int(rest[:-1])
    if column is not None:
        if index is not None and index != column:
            raise ValueError(f"{signal!r} and column={column} name different columns")
        index = column
    return name.strip(), index


def _column_unit(unit: str, width: int, column: int) -> str:
    """The unit of one column: a per-column list ("m, m, rad") is split."""
    parts = [p.strip() for p in unit.split(",")]
    return parts[column] if width > 1 and len(parts) == width else unit


def _display_scale(signal: str, declared: str, unit: str | None) -> tuple[float, str]:
    """(factor from the declared unit to ``unit``, the unit shown)."""
    if unit is None or unit == declared:
        return 1.0, declared
    if unit not in UNITS:
        raise ValueError(f"unit: unknown unit {unit!r} (known: {', '.join(UNITS)})")
    want, want_si = UNITS[unit]
    have, have_si = UNITS.get(declared, (1.0, declared))
    if want_si != have_si:
        raise ValueError(f"unit: {signal} is in {declared or 'no unit'}, not in {unit}")
    return have / want, unit


# ---------------------------------------------------------------------------------------
# Running
# ---------------------------------------------------------------------------------------
def run_lesson(
    lesson: str | Path,
    overrides: Mapping[str, Any] | None = None,
    duration: float | None = None,
    *,
    runs: Sequence[str] | None = None,
    changes: Iterable[Change] | None = None,
    seed: int | None = None,
    variant: int | Mapping[str, float] | None = None,
) -> RunResult:
    """Run a lesson headless and return every signal of every run.

    Parameters
    ----------
    lesson : the path of a lesson YAML file, or the id of a bundled lesson
        (:func:`bundled_lessons`, e.g. ``"p000_jump_nodes"``)
    overrides : {key: value}; a key is a lesson key (``experiment.controllers.
        augmented_nn.E``, as ``adaptlab run --set``), a control id (``jump_nodes``) or
        a parameter path (``friction.joint1.alpha0``), the last two set at t = 0 (as
        ``adaptlab run --at 0:KEY=VALUE``); see the module docstring
    duration : [s] simulated, in (0, 3600]; default the lesson's
    runs : the controllers to run (default: the lesson's ``compare``), in this order
    changes : [(t [s], key, value)], a control id or parameter path set before the step
        at t, as ``adaptlab run --at T:KEY=VALUE``
    seed : the experiment's random seed (``experiment.seed``; network weights, noise)
    variant : a student's variant: its number (the values drawn as for a student with
        that variant seed) or {parameter path: value} among the lesson's ``variants``

    Raises RunSetupError (a ValueError), naming the key and what is wrong, for a lesson
    that does not exist or does not validate, an unknown key, a value out of range.
    """
    path = _lesson_file(lesson)
    file = str(path)
    try:
        text = read_file(path, file)
    except LessonError as exc:
        raise RunSetupError([str(i) for i in exc.issues]) from None
    return _run(path.stem, file, text, overrides, duration, runs, changes, seed, variant)


def run_system(
    system: str,
    experiment: Mapping[str, Any] | None = None,
    duration: float | None = None,
    *,
    overrides: Mapping[str, Any] | None = None,
    runs: Sequence[str] | None = None,
    changes: Iterable[Change] | None = None,
    seed: int | None = None,
) -> RunResult:
    """Run a system without a lesson: ``experiment`` holds the keys of a lesson's
    ``experiment:`` block (``{"controllers": {"pd": {"kind": "pd", "Kv": 30}},
    "friction": {"model": "coulomb"}}``; ``system`` is added). Without ``controllers``
    every controller kind of the system runs with the paper's values, each named by its
    kind (:func:`systems`). ``overrides``, ``duration``, ``runs``, ``changes``, ``seed``
    as for :func:`run_lesson` (there are no controls: a timed change names a parameter
    path). Raises RunSetupError for an unknown system or a bad key or value."""
    known = systems()
    if system not in known:
        raise RunSetupError([f"system: no system {system!r} (known: {', '.join(known)})"])
    block = _plain(dict(experiment or {}))
    block.pop("system", None)
    block.setdefault("controllers", {kind: {"kind": kind} for kind in known[system]})
    data = {"title": f"{system} (no lesson)", "experiment": {"system": system, **block}}
    text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
    return _run(system, f"<{system}>", text, overrides, duration, runs, changes, seed, None)


def _lesson_file(lesson: str | Path) -> Path:
    path = Path(lesson)
    if path.is_file():
        return path
    bundled = BUNDLED_LESSONS / f"{lesson}.yaml"
    if isinstance(lesson, str) and "/" not in lesson and bundled.is_file():
        return bundled
    raise RunSetupError([f"lesson: {str(lesson)!r} is neither a lesson file nor a bundled "
                         f"lesson (bundled: {', '.join(bundled_lessons())})"])  # fmt: skip


def _run(
    lesson_id: str,
    file: str,
    text: str,
    overrides: Mapping[str, Any] | None,
    duration: float | None,
    runs: Sequence[str] | None,
    changes: Iterable[Change] | None,
    seed: int | None,
    variant: int | Mapping[str, float] | None,
) -> RunResult:
    """Validate the lesson with its lesson-key overrides, then run it plain or live
    (module docstring)."""
    try:
        _, data = load_yaml(text, file)
    except LessonError as exc:
        raise RunSetupError([str(i) for i in exc.issues]) from None
    controls = {str(c.get("id")) for c in _items(data, "controls") if isinstance(c, dict)}
    lesson_keys, timed = _sort_keys(overrides or {}, changes or (), controls)
    if seed is not None:
        lesson_keys.append(f"experiment.seed={_yaml_value(seed)}")
    if runs is not None:
        lesson_keys.append(f"compare={_yaml_value(list(runs))}")
    try:
        for item in lesson_keys:
            apply_override(data, item, file)
        definition = parse_lesson(text, file, data if lesson_keys else None)
    except LessonError as exc:
        raise RunSetupError([str(i) for i in exc.issues]) from None
    if lesson_keys:  # a run file holds the lesson it ran: the text with the overrides
        text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
    until = _seconds(definition.experiment.duration if duration is None else duration)
    if until is None or not 0 < until <= MAX_SECONDS:
        raise RunSetupError([f"duration: expected seconds in (0, {MAX_SECONDS:g}], "
                             f"got {duration!r}"])  # fmt: skip
    late = [where for t, _, _, where in timed if t > until]
    if late:
        raise RunSetupError([f"{where}: after the end of the run ({until:g} s)" for where in late])
    if not timed and variant is None:
        results = run_headless(definition.experiment, definition.runs, until)
        return _result(lesson_id, definition, results, until, prepare(definition, {}, {}), None)
    run_file = _record(lesson_id, text, definition, until, timed, variant)
    assert run_file.lesson is not None
    sims, page = prepare(run_file.lesson, run_file.variant, run_file.initial)
    for change in run_file.changes:  # the final settings, for metric() and parameter()
        if change.get("control") is not None:
            set_control(page, sims, change["control"], change["value"])
        else:
            set_parameter(sims, change["path"], change["value"])
    return _result(lesson_id, run_file.lesson, replay(run_file), until, (sims, page), run_file)


def _items(data: Any, key: str) -> list:
    """``data[key]`` of raw lesson data if it is a list (a broken file: parse_lesson says)."""
    value = data.get(key) if isinstance(data, dict) else None
    return value if isinstance(value, list) else []


Timed = tuple[float, str, Any, str]
"""A change to make at t [s]: (t, key, value, how the caller named it)."""


def _sort_keys(
    overrides: Mapping[str, Any], changes: Iterable[Change], controls: set[str]
) -> tuple[list[str], list[Timed]]:
    """The ``key=value`` items of ``--set`` (lesson keys), and the changes at a time (as
    ``--at``): the control ids and parameter paths of ``overrides`` at t = 0, then
    ``changes``."""
    def lesson_key(key: str) -> bool:
        return key not in controls and key.split(".")[0] in Lesson.model_fields

    lesson_keys: list[str] = []
    timed: list[Timed] = []
    for key, value in overrides.items():
        if lesson_key(str(key)):
            lesson_keys.append(f"{key}={_yaml_value(value)}")
        else:
            timed.append((0.0, str(key), value, f"overrides[{key!r}]"))
    for i, change in enumerate(changes):
        where = f"changes[{i}]"
        try:
            t, key, value = change
        except (TypeError, ValueError):
            raise RunSetupError([f"{where}: expected (t, key, value), got {change!r}"]) from None
        when = _seconds(t)
        if when is None or not 0 <= when <= MAX_SECONDS:
            raise RunSetupError([f"{where}: t must be seconds in [0, {MAX_SECONDS:g}], got {t!r}"])
        if lesson_key(str(key)):
            raise RunSetupError([f"{where}: {key} is a lesson key, fixed for the whole run; "
                                 "a timed change names a control id or a parameter path "
                                 "(pass a lesson key in overrides)"])  # fmt: skip
        timed.append((when, str(key), value, f"{where} ({key} at t = {when:g} s)"))
    return lesson_keys, timed


def _record(
    lesson_id: str,
    text: str,
    lesson: Lesson,
    until: float,
    timed: list[Timed],
    variant: int | Mapping[str, float] | None,
) -> RunFile:
    """The run file of a live run; its problems are reported by the caller's names."""
    from adaptlab.server.cli import timed_change  # the key resolution of --at

    events: list[tuple[dict[str, Any], str]] = []
    for t, key, value, where in timed:
        try:
            event = timed_change(f"{t!r}:{key}={_yaml_value(value)}", lesson)
        except (LessonError, ValueError) as exc:
            raise RunSetupError([f"{where}: {exc}"]) from None
        events.append((event, where))
    events.sort(key=lambda item: item[0]["row"])  # stable: same-time changes keep order
    variant_seed, values = None, {}
    if variant is not None:
        if not lesson.variants:
            raise RunSetupError(["variant: this lesson declares no variants"])
        if isinstance(variant, Mapping):
            values = {str(k): v for k, v in variant.items()}
        elif isinstance(variant, int) and not isinstance(variant, bool) and variant >= 0:
            variant_seed, values = variant, draw_variant(lesson.variants, variant)
        else:
            raise RunSetupError([f"variant: expected a variant number (>= 0) or "
                                 f"{{path: value}}, got {variant!r}"])  # fmt: skip
    try:
        return record(lesson_id, text, lesson, until=until, events=[e for e, _ in events],
                      variant_seed=variant_seed, variant=values)  # fmt: skip
    except RunFileError as exc:
        raise RunSetupError([_named(where, message, events, lesson)
                             for where, message in exc.problems]) from None  # fmt: skip


def _named(where: str, message: str, events: list, lesson: Lesson) -> str:
    """A run-file problem (``events.3.value: ...``) in the caller's words."""
    part, _, rest = where.partition(".")
    if part == "events" and rest.split(".")[0].isdigit():
        said = events[int(rest.split(".")[0])][1]
        if "live parameter" in message:
            ids = ", ".join(c.id for c in lesson.controls) or "none"
            message += (f" (the lesson's controls: {ids}; a value that is not live is set "
                        "by a lesson key, experiment....)")  # fmt: skip
        return f"{said}: {message}"
    if part == "variant":
        return f"variant: {rest}: {message}" if rest else f"variant: {message}"
    if part == "end":
        return f"duration: {message}"
    return f"{where}: {message}"


def _result(
    lesson_id: str,
    lesson: Lesson,
    results: dict[str, Result],
    until: float,
    probe: tuple[dict[str, Simulation], Page],
    run_file: RunFile | None,
) -> RunResult:
    sims, _ = probe
    dt = float(lesson.experiment.dt)
    longest = max(results.values(), key=lambda r: len(r.t))
    t = longest.t.copy()
    expected = round(until / dt)
    signals: dict[str, dict[str, np.ndarray]] = {}
    stopped: dict[str, str] = {}
    for name, result in results.items():
        signals[name] = {}
        for signal, values in result.signals.items():
            if signal == "t":
                continue
            block = np.full((len(t), values.shape[1]), np.nan)
            block[: len(values)] = values
            signals[name][signal] = block[:, 0] if values.shape[1] == 1 else block
        if result.diverged is not None:
            d, when = result.diverged, f"{result.diverged.t:.3f}"
            said = d.message if when in d.message else f"at t = {when} s: {d.message}"
            stopped[name] = f"{said} {d.advice}".strip()
        elif len(result.t) < expected:
            culprit = next((n for n, r in results.items() if r.diverged is not None), "a run")
            stopped[name] = (f"stopped at t = {len(result.t) * dt:.3f} s with the other runs, "
                             f"when {culprit} diverged (a live run stops every run, as a "
                             "page does)")  # fmt: skip
    return RunResult(
        lesson=lesson_id,
        title=lesson.title,
        runs=list(results),
        t=t,
        dt=dt,
        signals=signals,
        units={name: {k: u for k, u in r.units.items() if k != "t"} for name, r in results.items()},
        labels={
            name: {s.name: tuple(s.labels) for s in sims[name].signals.values() if s.name != "t"}
            for name in results
        },
        stopped=stopped,
        results=results,
        definition=lesson,
        run_file=run_file,
        _probe=probe,
    )


def _seconds(value: Any) -> float | None:
    """A finite number of seconds as a float, or None (a bool or a text is no time)."""
    if isinstance(value, bool | str) or not isinstance(value, int | float | np.number):
        return None
    return float(value) if math.isfinite(value) else None


def _plain(value: Any) -> Any:
    """numpy scalars and arrays as Python numbers and lists (YAML has no numpy)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray | np.generic):
        return value.tolist()
    return value


def _yaml_value(value: Any) -> str:
    """``value`` as the YAML text ``--set`` and ``--at`` read: a float keeps its digits and
    its type (1e-05 is written 1.0e-05, which YAML reads as a number), a string is quoted
    where YAML would read something else (``'on'``)."""
    text = yaml.safe_dump(_plain(value), default_flow_style=True, width=math.inf)
    return text.removesuffix("\n...\n").strip()
