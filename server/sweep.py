"""Parameter sweeps of a lesson: ``adaptlab sweep`` on a process pool or a Ray cluster.

::

    adaptlab sweep lessons/p000_step.yaml --grid controller.E=1,10,35,100 --grid seed=0..9 \\
        --metric "rms(run.augmented_nn.e[1], last=2 s)" --out sweep.csv --plot sweep.png

A sweep runs the lesson's live runs (its ``compare`` list) headless once per point of
the Cartesian product of the ``--grid`` axes, exactly as a ``predict`` task's truth is
computed (:func:`adaptlab.server.grading.headless_history`: the same chunked stepping,
the same 200 Hz check history), and evaluates each ``--metric``, a value expression of
the check language (:func:`adaptlab.server.check_language.compile_value`), at the end of
the run. One row per point, in grid order (the last axis varies fastest).

Grid keys, tried in this order:

* ``seed``: the experiment's seed (``experiment.seed``), which draws whatever the
  system makes random: the initial network weights of papers 000, 003 and 004. The
  flexible link (002) and the unicycle (001) draw nothing; a sweep whose seeds all give
  the same metric values says so rather than showing a spread it does not have.
* ``variant``: a student variant number (the lesson's ``variants:``, drawn as for a
  student with :func:`adaptlab.server.tasks.draw_variant`): the randomness of a lesson
  whose system has none.
* a control id of the lesson (``jump_nodes``): set at t = 0 as the page would, with the
  control's range and target.
* a lesson key, as ``adaptlab run --set`` takes it (``experiment.controllers.pd.Kv``).
* a parameter path (``controller.E``): a path exactly one control is bound to is that
  control; any other is set at t = 0 on every run that has it (as ``adaptlab run --at``).

Every value of every axis, and every metric, is checked before the first run starts
(:func:`plan_sweep` raises :class:`SweepError`, whose message names the argument).

One code path runs a point: :func:`run_point`, a plain module-level function, is what
the in-process loop, each :class:`~concurrent.futures.ProcessPoolExecutor` worker and
each Ray task call. A process loads the lesson text once (parsed lesson, probe runs,
compiled metrics are cached per process) and warms the compiled kernels before it
times its first run, so the ``wall time [s]`` column is the run alone.

The table (:func:`write_table`): the grid keys, ``seed``, one column per metric named by
its expression and SI unit (``rms(run.pd.e[1], last=2 s) [rad]``), ``wall time [s]``
and ``status`` (``ok``, or ``stopped: <why>`` for a run that diverged: its metrics are
left empty, since a window "at the end of the run" is not where it stopped). CSV, or
Parquet when the name ends in ``.parquet`` (pyarrow, optional). ``--plot`` (matplotlib,
optional) draws each metric against the first grid axis, one line per value of the
others, mean and standard deviation over the seeds and variants.
"""

from __future__ import annotations

import copy
import csv
import hashlib
import itertools
import json
import math
import multiprocessing
import os
import re
import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Literal

import numpy as np
import yaml

from adaptlab.server.check_language import Check, CheckError, compile_value
from adaptlab.server.grading import headless_history, namespace, prepare
from adaptlab.server.lesson import Lesson, apply_override, parse_lesson
from adaptlab.server.lesson_file import LessonError, load_yaml, read_file
from adaptlab.server.protocol import ProtocolError
from adaptlab.server.tasks import draw_variant
from adaptlab.sim.simulate import ParameterError

MAX_POINTS = 100_000
"""Most runs one sweep may ask for (a typo such as ``seed=0..99999999`` is refused)."""

MAX_SEED = 2**31 - 1
"""The experiments' ``seed`` field accepts 0..MAX_SEED."""

MAX_DURATION = 3600.0
"""Longest simulated run of a point [s], as ``adaptlab run --duration``."""

RAY_INSTALL = "pip install 'adaptlab[ray]'  (or: pip install 'ray>=2.9')"
PYARROW_INSTALL = "pip install pyarrow"
MATPLOTLIB_INSTALL = "pip install matplotlib"

KeyKind = Literal["seed", "variant", "control", "lesson", "parameter"]
REPLICATES: tuple[KeyKind, ...] = ("seed", "variant")
"""Axes a plot averages over (the spread of a result), not draws along."""

_RANGE = re.compile(r"^\s*([+-]?\d+)\s*\.\.\s*([+-]?\d+)\s*$")
_LOOKS_LIKE_RANGE = re.compile(r"^[^\[\]\"']*\.\.[^\[\]\"']*$")
_FLOAT = re.compile(r"^\s*[+-]?(\d+\.?\d*|\.\d+)[eE][+-]?\d+\s*$")


class SweepError(ValueError):
    """A sweep that cannot start: the message names the argument and what is wrong."""


# ---------------------------------------------------------------------------------------
# Grid axes
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class GridAxis:
    """One ``--grid`` argument: its key, what the key is, and its values in order."""

    key: str
    kind: KeyKind
    values: tuple[Any, ...]
    argument: str  # the --grid text as typed, for messages
    target: str = ""  # the control id a parameter path resolved to ("" otherwise)


def split_values(text: str) -> list[str]:
    """``text`` split at the commas outside brackets and quotes: ``1,[1, 2],"a,b"`` ->
    ``["1", "[1, 2]", '"a,b"']``."""
    items, depth, quote, start = [], 0, "", 0
    for i, char in enumerate(text):
        if quote:
            quote = "" if char == quote else quote
        elif char in "\"'":
            quote = char
        elif char in "[{":
            depth += 1
        elif char in "]}":
            depth -= 1
        elif char == "," and depth == 0:
            items.append(text[start:i])
            start = i + 1
    items.append(text[start:])
    return items


def _scalar(raw: str, argument: str) -> Any:
    """One grid value read as YAML (``1.5``, ``true``, ``[1, 2]``, ``stribeck``); a
    number in exponent notation (``1e-3``, a string to YAML 1.1) is a number."""
    if _FLOAT.match(raw):
        return float(raw)
    try:
        _, value = load_yaml(raw, "--grid")
    except LessonError as exc:
        problem = exc.issues[0].message if exc.issues else "not a value"
        raise SweepError(
            f"--grid {argument}: cannot read the value {raw.strip()!r}: {problem}"
        ) from None
    try:
        json.dumps(value, allow_nan=False)
        plain = value is not None and not isinstance(value, dict)
    except (TypeError, ValueError):  # a date, .inf, ...: nothing a parameter takes
        plain = False
    if not plain:
        raise SweepError(f"--grid {argument}: {raw.strip()!r} is not a value (a finite "
                         "number, true/false, a word or a [list])")  # fmt: skip
    return value


def parse_grid(argument: str) -> tuple[str, list[Any]]:
    """``KEY=V1,V2,...`` (each value YAML) or ``KEY=A..B`` (whole numbers, inclusive), or a
    mix (``seed=0..4,10``) -> (KEY, values in order). Raises SweepError."""
    key, eq, text = argument.partition("=")
    key = key.strip()
    if not eq or not key:
        raise SweepError(f"--grid {argument}: expected KEY=V1,V2,... or KEY=A..B, "
                         "e.g. controller.E=1,10,35 or seed=0..9")  # fmt: skip
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z0-9_]+)*", key):
        raise SweepError(f"--grid {argument}: {key!r} is not a key (a control id, a lesson "
                         "key path, a parameter path, seed or variant)")  # fmt: skip
    if not text.strip():
        raise SweepError(f"--grid {argument}: no values after '='")
    values: list[Any] = []
    for position, raw in enumerate(split_values(text), start=1):
        if not raw.strip():
            raise SweepError(f"--grid {argument}: value {position} is empty (a stray comma?)")
        match = _RANGE.match(raw)
        if match:
            lo, hi = int(match.group(1)), int(match.group(2))
            if lo > hi:
                raise SweepError(f"--grid {argument}: the range {raw.strip()} is empty "
                                 f"({lo} > {hi}); write {hi}..{lo}")  # fmt: skip
            if hi - lo >= MAX_POINTS:
                raise SweepError(f"--grid {argument}: the range {raw.strip()} has "
                                 f"{hi - lo + 1} values, at most {MAX_POINTS}")  # fmt: skip
            values.extend(range(lo, hi + 1))
        elif _LOOKS_LIKE_RANGE.match(raw):
            raise SweepError(f"--grid {argument}: a range A..B takes whole numbers, not "
                             f"{raw.strip()!r}; list other values: {key}=0.5,1,1.5")  # fmt: skip
        else:
            values.append(_scalar(raw, argument))
    seen: set[str] = set()
    for value in values:
        shown = json.dumps(value)
        if shown in seen:
            raise SweepError(f"--grid {argument}: the value {shown} is listed twice")
        seen.add(shown)
    return key, values


# ---------------------------------------------------------------------------------------
# A lesson as a process keeps it
# ---------------------------------------------------------------------------------------
@dataclass
class LoadedLesson:
    """A lesson text parsed once per process: the base lesson, its raw data (for lesson
    key overrides), probe runs (what parameter paths exist) and per-point caches."""

    text: str
    file: str
    lesson: Lesson
    data: Any
    parameters: dict[str, set[str]]  # parameter path -> the runs that have it
    warm: bool = False  # its kernels have run once in this process
    _lessons: dict[str, Lesson] = field(default_factory=dict)
    _checks: dict[tuple[str, tuple[str, ...]], list[Check]] = field(default_factory=dict)
    _kinds: dict[str, tuple[KeyKind, str]] = field(default_factory=dict)

    @classmethod
    def parse(cls, text: str, file: str = "<lesson>") -> LoadedLesson:
        lesson = parse_lesson(text, file)
        _, data = load_yaml(text, file)
        sims, _ = prepare(lesson, {}, {})
        parameters: dict[str, set[str]] = {}
        for run, sim in sims.items():
            for path in sim.parameters():
                parameters.setdefault(path, set()).add(run)
        return cls(text, file, lesson, data, parameters)

    def kind_of(self, key: str) -> tuple[KeyKind, str]:
        """(what ``key`` is, the control id a bound parameter path stands for or "")."""
        if key not in self._kinds:
            self._kinds[key] = self._resolve(key)
        return self._kinds[key]

    def _resolve(self, key: str) -> tuple[KeyKind, str]:
        lesson = self.lesson
        if key in REPLICATES:
            return key, ""  # type: ignore[return-value]
        controls = {c.id for c in lesson.controls}
        if key in controls:
            return "control", key
        if key.split(".")[0] in Lesson.model_fields:
            return "lesson", ""
        bound = [c.id for c in lesson.controls if c.path == key]
        if len(bound) == 1:
            return "control", bound[0]
        if key in self.parameters:
            return "parameter", ""
        paths = sorted(self.parameters)
        shown = ", ".join(paths[:12]) + (", ..." if len(paths) > 12 else "")
        raise SweepError(
            f"{key!r} is neither seed, variant, a control of this lesson "
            f"({', '.join(sorted(controls)) or 'none'}), a lesson key (experiment.…, as "
            f"adaptlab run --set takes it) nor a parameter path of its runs ({shown})"
        )

    def lesson_for(self, overrides: Sequence[tuple[str, Any]]) -> Lesson:
        """The lesson with lesson-key ``overrides`` applied (LessonError if refused)."""
        if not overrides:
            return self.lesson
        name = json.dumps(overrides)
        if name not in self._lessons:
            data = copy.deepcopy(self.data)
            for key, value in overrides:
                apply_override(data, f"{key}={_yaml_text(value)}", "--grid")
            if len(self._lessons) > 256:
                self._lessons.clear()
            self._lessons[name] = parse_lesson(self.text, self.file, data)
        return self._lessons[name]

    def checks_for(
        self, overrides: Sequence[tuple[str, Any]], metrics: Sequence[str]
    ) -> list[Check]:
        """The metrics compiled against the lesson of ``overrides`` (CheckError if wrong)."""
        name = (json.dumps(overrides), tuple(metrics))
        if name not in self._checks:
            lesson = self.lesson_for(overrides)
            sims, _ = prepare(lesson, {}, {})
            names = namespace(lesson, sims, None)
            self._checks[name] = [compile_value(text, names) for text in metrics]
        return self._checks[name]


def _yaml_text(value: Any) -> str:
    """``value`` as YAML flow text that reads back as the same value (``1e-05`` would
    read back as a string under YAML 1.1; PyYAML writes ``1.0e-05``)."""
    return yaml.safe_dump(value, default_flow_style=True).removesuffix("\n...\n").strip()


_LOADED: dict[str, LoadedLesson] = {}
"""This process's lessons by the sha256 of their text (a worker keeps the one it runs)."""


def load(lesson: str | Path, file: str | None = None, warm: bool = True) -> LoadedLesson:
    """The lesson ``lesson`` (a path, or the YAML text itself) as this process keeps it;
    with ``warm``, its runs have taken one step (numba loads, or compiles, each kernel on
    its first call), so no timed run pays for that."""
    if isinstance(lesson, Path) or ("\n" not in lesson and lesson.endswith((".yaml", ".yml"))):
        path = Path(lesson)
        file = file or str(path)
        lesson = read_file(path, file)
    digest = hashlib.sha256(lesson.encode()).hexdigest()
    loaded = _LOADED.get(digest)
    if loaded is None:
        loaded = LoadedLesson.parse(lesson, file or "<lesson>")
        if len(_LOADED) > 8:
            _LOADED.clear()
        _LOADED[digest] = loaded
    if warm and not loaded.warm:
        sims, _ = prepare(loaded.lesson, {}, {})
        for sim in sims.values():
            sim.step(1)
        loaded.warm = True
    return loaded


# ---------------------------------------------------------------------------------------
# One point
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PointSetup:
    """What one point changes: the lesson (with its seed), the variant drawn, the control
    values and parameter changes at t = 0."""

    lesson: Lesson
    overrides: tuple[tuple[str, Any], ...]
    variant: dict[str, float]
    initial: dict[str, Any]
    log: tuple[dict[str, Any], ...]

    @property
    def seed(self) -> int:
        return int(self.lesson.experiment.seed)


def setup_point(loaded: LoadedLesson, values: Mapping[str, Any]) -> PointSetup:
    """Sort ``values`` {grid key: value} by what each key is. Raises LessonError or
    SweepError (a key that is nothing of this lesson)."""
    overrides: list[tuple[str, Any]] = []
    variant: dict[str, float] = {}
    initial: dict[str, Any] = {}
    log: list[dict[str, Any]] = []
    seed = None
    for key, value in values.items():
        kind, control = loaded.kind_of(key)
        if kind == "seed":
            seed = value
        elif kind == "variant":
            variant = draw_variant(loaded.lesson.variants, int(value))
        elif kind == "control":
            initial[control] = value
        elif kind == "lesson":
            overrides.append((key, value))
        else:
            log.append({"row": 0, "path": key, "value": value})
    lesson = loaded.lesson_for(overrides)
    if seed is not None:
        # The seed is a validated int field: no need to parse the whole lesson again.
        experiment = lesson.experiment.model_copy(update={"seed": int(seed)})
        lesson = lesson.model_copy(update={"experiment": experiment})
    return PointSetup(lesson, tuple(overrides), variant, initial, tuple(log))


def run_point(
    lesson: str | Path,
    values: Mapping[str, Any],
    metrics: Sequence[str],
    duration: float,
) -> dict[str, Any]:
    """Run one point of a sweep and evaluate its metrics: the one function the
    in-process loop, the pool's workers and Ray's tasks all call.

    ``lesson``: a path, or the lesson's YAML text (what a Ray task is sent);
    ``values``: {grid key: value}; ``metrics``: value expressions; ``duration`` [s].
    Returns ``{"seed": int, "metrics": [float, ...] (SI, NaN when not measured),
    "units": [str, ...], "wall_s": float, "status": "ok" | "stopped: ..." | "error: ..."}``.
    """
    loaded = load(lesson)
    start = time.perf_counter()
    try:
        point = setup_point(loaded, values)
        checks = loaded.checks_for(point.overrides, metrics)
    except (LessonError, SweepError, CheckError) as exc:
        return _failed(f"error: {exc}", len(metrics), start)
    needs = frozenset().union(*(check.needs for check in checks))
    try:
        run = headless_history(point.lesson, variant=point.variant, initial=point.initial,
                               needs=needs, until=duration, log=point.log,
                               keep_s=duration)  # fmt: skip
    except (ProtocolError, ParameterError) as exc:  # a value plan_sweep could not foresee
        return _failed(f"error: {exc}", len(metrics), start, point.seed)
    values_out: list[float] = []
    notes: list[str] = []
    if run.diverged is None:
        data = run.data(point.lesson, None)
        for text, check in zip(metrics, checks, strict=True):
            outcome = check.evaluate(data)
            if outcome.value is None:
                notes.append(f"{text}: {outcome.message}")
            values_out.append(math.nan if outcome.value is None else float(outcome.value))
        status = "ok" if not notes else "ok; not measured: " + "; ".join(notes)
    else:
        values_out = [math.nan] * len(metrics)
        status = f"stopped: {run.diverged}"
    return {
        "seed": point.seed,
        "metrics": values_out,
        "units": [check.unit for check in checks],
        "wall_s": time.perf_counter() - start,
        "status": status,
    }


def _failed(status: str, n: int, start: float, seed: int | None = None) -> dict[str, Any]:
    return {"seed": seed, "metrics": [math.nan] * n, "units": [""] * n,
            "wall_s": time.perf_counter() - start, "status": status}  # fmt: skip


def _init_worker(lesson: str, file: str) -> None:
    """A pool worker's start: load the lesson once and warm the compiled kernels."""
    load(lesson, file)


# ---------------------------------------------------------------------------------------
# The plan: everything checked before a run starts
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Sweep:
    """A validated sweep: the lesson text, the axes, the metrics and their SI units."""

    lesson_text: str
    file: str
    title: str
    axes: tuple[GridAxis, ...]
    metrics: tuple[str, ...]
    units: tuple[str, ...]
    duration: float

    def points(self) -> list[dict[str, Any]]:
        """{key: value} of every point, in grid order (the last axis varies fastest)."""
        keys = [axis.key for axis in self.axes]
        return [dict(zip(keys, combo, strict=True))
                for combo in itertools.product(*(axis.values for axis in self.axes))]  # fmt: skip

    @property
    def size(self) -> int:
        return math.prod(len(axis.values) for axis in self.axes)

    def metric_columns(self) -> list[str]:
        """A metric's column: its expression, then its SI unit in brackets (if any)."""
        return [f"{m} [{u}]" if u else m for m, u in zip(self.metrics, self.units, strict=True)]


def plan_sweep(
    lesson_path: Path,
    grid: Sequence[str],
    metrics: Sequence[str],
    duration: float | None = None,
) -> Sweep:
    """Read the lesson, resolve and check every ``--grid`` value and compile every
    ``--metric``; raises SweepError (its message names the argument) before anything runs."""
    try:
        text = read_file(Path(lesson_path), str(lesson_path))
        loaded = load(text, str(lesson_path), warm=False)
    except LessonError as exc:
        raise SweepError(str(exc)) from None
    lesson = loaded.lesson
    if duration is None:
        duration = float(lesson.experiment.duration)
    if not (0 < duration <= MAX_DURATION):
        raise SweepError(f"--duration: expected seconds in (0, {MAX_DURATION:g}], got {duration}")
    if not grid:
        raise SweepError("--grid: give at least one axis, e.g. --grid seed=0..9")
    if not metrics:
        raise SweepError('--metric: give at least one, e.g. --metric "rms(e[1], last=2 s)"')
    axes: list[GridAxis] = []
    for argument in grid:
        key, values = parse_grid(argument)
        if any(axis.key == key for axis in axes):
            raise SweepError(f"--grid {argument}: {key} is already an axis")
        try:
            kind, control = loaded.kind_of(key)
        except SweepError as exc:
            raise SweepError(f"--grid {argument}: {exc}") from None
        axes.append(GridAxis(key, kind, tuple(values), argument, control))
    size = math.prod(len(axis.values) for axis in axes)
    if size > MAX_POINTS:
        raise SweepError(f"--grid: {size} runs, at most {MAX_POINTS}")
    _check_same_target(axes)
    for axis in axes:
        _check_axis(loaded, axis)
    _check_combinations(loaded, axes)
    checks = _compile_metrics(loaded, metrics)
    return Sweep(text, str(lesson_path), lesson.title, tuple(axes), tuple(metrics),
                 tuple(check.unit for check in checks), float(duration))  # fmt: skip


def _check_same_target(axes: Sequence[GridAxis]) -> None:
    """Two axes must not set the same thing (the later would silently win)."""
    seen: dict[str, str] = {}
    for axis in axes:
        what = axis.key
        if axis.kind == "seed" or axis.key == "experiment.seed":
            what = "experiment.seed"
        elif axis.kind == "control":
            what = f"control {axis.target}"
        if what in seen:
            raise SweepError(f"--grid {axis.argument}: sets the same thing as --grid "
                             f"{seen[what]} ({what})")  # fmt: skip
        seen[what] = axis.argument


def _check_axis(loaded: LoadedLesson, axis: GridAxis) -> None:
    """Every value of one axis against the base lesson."""
    lesson = loaded.lesson
    where = f"--grid {axis.argument}"
    if axis.kind == "seed":
        for value in axis.values:
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= MAX_SEED:
                raise SweepError(f"{where}: a seed is a whole number in 0..{MAX_SEED}, "
                                 f"not {value!r}")  # fmt: skip
        return
    if axis.kind == "variant":
        if not lesson.variants:
            raise SweepError(f"{where}: this lesson declares no variants: grid the "
                             "parameters themselves, or seed")  # fmt: skip
        for value in axis.values:
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2**32:
                raise SweepError(f"{where}: a variant is a whole number in 0..{2**32 - 1}, "
                                 f"not {value!r}")  # fmt: skip
        return
    if axis.kind == "lesson":
        for value in axis.values:
            try:
                loaded.lesson_for([(axis.key, value)])
            except LessonError as exc:
                raise SweepError(
                    f"{where}: the value {json.dumps(value)}: {_issues(exc)}"
                ) from None
        return
    _check_live_values(lesson, [axis], where)


def _issues(exc: LessonError) -> str:
    """A lesson's problems in one line, by key path (the line numbers are the file's, not
    the command's)."""
    return "; ".join(f"{i.path}: {i.message}" if i.path else i.message for i in exc.issues)


def _check_live_values(lesson: Lesson, axes: Iterable[GridAxis], where: str) -> None:
    """Control and parameter values as the page and the simulations check them."""
    sims, page = prepare(lesson, {}, {})
    for axis in axes:
        here = where or f"--grid {axis.argument}"
        for value in axis.values:
            try:
                if axis.kind == "control":
                    page.control(axis.target, value)
                elif axis.kind == "parameter":
                    having = [s for s in sims.values() if axis.key in s.parameters()]
                    if not having:
                        raise ParameterError(f"no run of this lesson has {axis.key}")
                    for sim in having:
                        sim.set(axis.key, value)
            except (ProtocolError, ParameterError) as exc:
                raise SweepError(f"{here}: the value {json.dumps(value)}: {exc}") from None


def _check_combinations(loaded: LoadedLesson, axes: Sequence[GridAxis]) -> None:
    """Lesson-key axes change the lesson the other values apply to: check each
    combination of lesson-key values as a whole, and the live values on it."""
    lesson_axes = [axis for axis in axes if axis.kind == "lesson"]
    live_axes = [axis for axis in axes if axis.kind in ("control", "parameter")]
    if not lesson_axes:
        return
    for combo in itertools.product(*(axis.values for axis in lesson_axes)):
        overrides = [(axis.key, value) for axis, value in zip(lesson_axes, combo, strict=True)]
        named = " with ".join(f"{k}={json.dumps(v)}" for k, v in overrides)
        try:
            lesson = loaded.lesson_for(overrides)
        except LessonError as exc:
            raise SweepError(f"--grid: the combination {named}: {_issues(exc)}") from None
        if live_axes:
            _check_live_values(lesson, live_axes, f"--grid (with {named})")


def _compile_metrics(loaded: LoadedLesson, metrics: Sequence[str]) -> list[Check]:
    checks: list[Check] = []
    for text in metrics:
        try:
            checks.extend(loaded.checks_for((), [text]))
        except CheckError as exc:
            hint = ""
            if re.search(r"\blast\s+\d", text):
                hint = " (a window is written last=2 s)"
            raise SweepError(
                f"--metric {text!r}: column {exc.column}: {exc.message}{hint}"
            ) from None
    return checks


# ---------------------------------------------------------------------------------------
# Running: in process, on a process pool, on Ray
# ---------------------------------------------------------------------------------------
class Progress:
    """``done/total, runs/s, ETA`` on ``stream``: rewritten in place on a terminal, one
    line per tenth of the sweep otherwise (a log stays short)."""

    def __init__(self, total: int, stream: IO[str] | None = None, label: str = "sweep") -> None:
        self.total, self.done, self.label = total, 0, label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start = time.perf_counter()
        self._tenths = 0
        self._shown = 0.0

    def line(self) -> str:
        elapsed = max(time.perf_counter() - self.start, 1e-9)
        rate = self.done / elapsed
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        eta = f"ETA {left:.0f} s" if math.isfinite(left) else "ETA ?"
        percent = 100.0 * self.done / self.total if self.total else 100.0
        return (f"{self.label}: {self.done}/{self.total} runs ({percent:.0f}%), "
                f"{rate:.1f} runs/s, {eta}")

    def advance(self, n: int = 1) -> None:
        self.done += n
        if self.tty:
            now = time.perf_counter()
            if now - self._shown >= 0.1 or self.done >= self.total:
                self._shown = now
                self.stream.write("\r" + self.line() + "\x1b[K")
                self.stream.flush()
            return
        tenths = (10 * self.done) // self.total if self.total else 10
        if tenths > self._tenths:
            self._tenths = tenths
            self.stream.write(self.line() + "\n")
            self.stream.flush()

    def close(self, summary: str) -> None:
        elapsed = time.perf_counter() - self.start
        rate = self.done / elapsed if elapsed > 0 else math.inf
        runs = "run" if self.done == 1 else "runs"
        text = f"{self.label}: {self.done} {runs} in {elapsed:.1f} s ({rate:.1f} runs/s): {summary}"
        self.stream.write(("\r" + text + "\x1b[K\n") if self.tty else text + "\n")
        self.stream.flush()


def _mp_context() -> multiprocessing.context.BaseContext:
    """forkserver where there is one (a clean process forked from a server that imported
    the lab once), else spawn; never fork, which copies a process with threads."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["adaptlab.server.sweep"])
        return context
    return multiprocessing.get_context("spawn")


def run_sweep(
    sweep: Sweep,
    workers: int | None = None,
    ray_address: str | None = None,
    progress: Progress | None = None,
) -> list[dict[str, Any]]:
    """Run every point of ``sweep``; returns run_point's results in grid order.

    ``workers``: processes (default os.cpu_count(); 1 runs in this process);
    ``ray_address``: run on Ray instead (``auto``, an address, or ``local`` to start a
    local instance with ``workers`` CPUs); an instance already initialised is used as is.
    """
    points = sweep.points()
    workers = workers or os.cpu_count() or 1
    progress = progress or Progress(len(points))
    if ray_address is not None:
        return _run_on_ray(sweep, points, workers, ray_address, progress)
    results: list[dict[str, Any] | None] = [None] * len(points)
    if workers == 1:
        load(sweep.lesson_text, sweep.file)
        for i, values in enumerate(points):
            results[i] = run_point(sweep.lesson_text, values, sweep.metrics, sweep.duration)
            progress.advance()
        return results  # type: ignore[return-value]
    with ProcessPoolExecutor(max_workers=min(workers, len(points)), mp_context=_mp_context(),
                             initializer=_init_worker,
                             initargs=(sweep.lesson_text, sweep.file)) as pool:  # fmt: skip
        futures = {
            pool.submit(run_point, sweep.lesson_text, values, sweep.metrics, sweep.duration): i
            for i, values in enumerate(points)
        }
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    results[futures[future]] = future.result()
                progress.advance(len(done))
        except BaseException:
            for future in pending:
                future.cancel()
            raise
    return results  # type: ignore[return-value]


def import_ray():
    """The ray module, or SweepError saying how to install it."""
    try:
        import ray
    except ImportError:
        raise SweepError(f"--ray needs Ray, which is not installed: {RAY_INSTALL}") from None
    return ray


def _run_on_ray(
    sweep: Sweep, points: list[dict[str, Any]], workers: int, address: str, progress: Progress
) -> list[dict[str, Any]]:
    import logging

    ray = import_ray()
    started = False
    if not ray.is_initialized():
        try:
            if address == "local":
                ray.init(num_cpus=workers, include_dashboard=False,
                         logging_level=logging.WARNING)  # fmt: skip
            else:
                ray.init(address=address, logging_level=logging.WARNING)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise SweepError(f"--ray {address}: Ray did not start: {exc}") from None
        started = True
    try:
        task = ray.remote(num_cpus=1)(run_point)
        text = ray.put(sweep.lesson_text)  # sent to each node once, not with every task
        refs = [task.remote(text, values, sweep.metrics, sweep.duration) for values in points]
        where = {ref: i for i, ref in enumerate(refs)}
        results: list[dict[str, Any] | None] = [None] * len(points)
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=len(pending), timeout=0.2)
            for ref, result in zip(done, ray.get(done), strict=True):
                results[where[ref]] = result
            if done:
                progress.advance(len(done))
        return results  # type: ignore[return-value]
    finally:
        if started:
            ray.shutdown()


# ---------------------------------------------------------------------------------------
# The table, notes and the plot
# ---------------------------------------------------------------------------------------
def table_columns(sweep: Sweep) -> list[str]:
    """The grid keys, ``seed`` (when it is not an axis), the metrics, wall time, status."""
    keys = [axis.key for axis in sweep.axes]
    seed = [] if "seed" in keys else ["seed"]
    return [*keys, *seed, *sweep.metric_columns(), "wall time [s]", "status"]


def table_rows(sweep: Sweep, results: Sequence[Mapping[str, Any]]) -> list[list[Any]]:
    """One row per point, in grid order, in the order of :func:`table_columns`."""
    seeded = "seed" in (axis.key for axis in sweep.axes)
    rows = []
    for values, result in zip(sweep.points(), results, strict=True):
        row = list(values.values())
        if not seeded:
            row.append(result["seed"])
        rows.append([*row, *result["metrics"], result["wall_s"], result["status"]])
    return rows


def _cell(value: Any) -> str:
    """A CSV cell: numbers read back exactly (repr), NaN as empty, lists as JSON."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value)
    return "" if value is None else str(value)


def require_writer(out: Path) -> None:
    """SweepError for an output name we cannot write (checked before the runs)."""
    if out.suffix not in (".csv", ".parquet"):
        raise SweepError(f"--out {out}: expected a .csv or .parquet file name")
    if out.suffix == ".parquet":
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise SweepError(f"--out {out}: Parquet needs pyarrow: {PYARROW_INSTALL} "
                             "(or write a .csv)") from None  # fmt: skip
    if not out.parent.exists():
        raise SweepError(f"--out {out}: no folder {out.parent}")


def require_plotting(png: Path) -> None:
    if png.suffix != ".png":
        raise SweepError(f"--plot {png}: expected a .png file name")
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise SweepError(f"--plot needs matplotlib: {MATPLOTLIB_INSTALL}") from None
    if not png.parent.exists():
        raise SweepError(f"--plot {png}: no folder {png.parent}")


def write_table(sweep: Sweep, results: Sequence[Mapping[str, Any]], out: Path,
                notes: Sequence[str] = ()) -> None:  # fmt: skip
    """The table as CSV, or Parquet for a ``.parquet`` name (``notes`` and the sweep's
    arguments go into the Parquet file's metadata; a CSV has no place for them)."""
    columns, rows = table_columns(sweep), table_rows(sweep, results)
    if out.suffix != ".parquet":
        with out.open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(columns)
            writer.writerows([_cell(v) for v in row] for row in rows)
        return
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrays = {}
    for j, name in enumerate(columns):
        cells = [row[j] for row in rows]
        try:
            arrays[name] = pa.array(cells)
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed kinds: one text column
            arrays[name] = pa.array([_cell(v) for v in cells])
    about = {"lesson": sweep.file, "title": sweep.title, "duration_s": sweep.duration,
             "grid": [a.argument for a in sweep.axes], "metrics": list(sweep.metrics),
             "notes": list(notes)}  # fmt: skip
    table = pa.table(arrays).replace_schema_metadata({"adaptlab.sweep": json.dumps(about)})
    pq.write_table(table, out)


def sweep_notes(sweep: Sweep, results: Sequence[Mapping[str, Any]], lesson: Lesson) -> list[str]:
    """What a reader must know about the table: seeds that changed nothing."""
    notes: list[str] = []
    seed_axis = next((a for a in sweep.axes if a.kind == "seed"), None)
    if seed_axis is None or len(seed_axis.values) < 2:
        return notes
    groups: dict[str, set[str]] = {}
    for values, result in zip(sweep.points(), results, strict=True):
        if not result["status"].startswith("ok"):
            continue
        others = json.dumps([v for k, v in values.items() if k != seed_axis.key])
        groups.setdefault(others, set()).add(json.dumps(result["metrics"]))
    if groups and all(len(found) == 1 for found in groups.values()):
        note = (f"seed: every seed gave the same metric values: nothing these runs "
                f"compute is drawn from the seed ({lesson.experiment.system})")  # fmt: skip
        if lesson.variants:
            paths = ", ".join(v.path for v in lesson.variants)
            note += f"; the lesson's variants vary {paths}: try --grid variant=1..10"
        notes.append(note)
    return notes


def plot_sweep(sweep: Sweep, results: Sequence[Mapping[str, Any]], png: Path,
               notes: Sequence[str] = ()) -> None:  # fmt: skip
    """Each metric against the first grid axis that is not a seed or variant, one line
    per combination of the other such axes, mean ± standard deviation over the seeds and
    variants (dots: the single runs; a point with no finite value, e.g. every run
    stopped, leaves a gap). Logarithmic axes where all values are positive and span a
    factor of 50 or more; there the band stops at the lowest run, not at mean - s.d.
    (which may be negative)."""
    from matplotlib.figure import Figure

    drawn = [a for a in sweep.axes if a.kind not in REPLICATES] or [sweep.axes[0]]
    x_axis, line_axes = drawn[0], drawn[1:]
    x_values = list(x_axis.values)
    numeric_x = all(_is_number(v) for v in x_values)
    positions = x_values if numeric_x else list(range(len(x_values)))
    n = len(sweep.metrics)
    groups: dict[tuple[str, tuple[str, ...]], list[Sequence[float]]] = {}
    for values, result in zip(sweep.points(), results, strict=True):
        where = (_cell(values[x_axis.key]), tuple(_cell(values[a.key]) for a in line_axes))
        groups.setdefault(where, []).append(result["metrics"])
    fig = Figure(figsize=(6.4, 2.6 * n + 0.8), layout="constrained")
    axes = fig.subplots(n, 1, squeeze=False, sharex=True)[:, 0]
    combos = list(itertools.product(*(a.values for a in line_axes)))
    bands: list[tuple[Any, ...]] = []
    for k, (ax, column) in enumerate(zip(axes, sweep.metric_columns(), strict=True)):
        all_y: list[float] = []
        for combo in combos:
            line_key = tuple(_cell(v) for v in combo)
            label = ", ".join(f"{a.key}={c}" for a, c in zip(line_axes, line_key, strict=True))
            means, spreads, lowest = [], [], []
            for x, pos in zip(x_values, positions, strict=True):
                ys = [m[k] for m in groups.get((_cell(x), line_key), [])]
                ys = [y for y in ys if math.isfinite(y)]
                all_y.extend(ys)
                if len(ys) > 1:
                    ax.plot([pos] * len(ys), ys, ".", color="0.6", markersize=2, zorder=1)
                means.append(float(np.mean(ys)) if ys else math.nan)
                spreads.append(float(np.std(ys, ddof=1)) if len(ys) > 1 else 0.0)
                lowest.append(min(ys) if ys else math.nan)
            mean, spread = np.array(means), np.array(spreads)
            (line,) = ax.plot(positions, mean, "o-", label=label or None, zorder=3,
                              markersize=4)  # fmt: skip
            if np.any(spread > 0):
                bands.append((ax, positions, mean, spread, np.array(lowest), line.get_color()))
        ax.set_title(column, fontsize=8, loc="left")
        ax.set_ylabel(f"[{sweep.units[k]}]" if sweep.units[k] else "", fontsize=8)
        log_y = bool(all_y) and min(all_y) > 0 and max(all_y) / min(all_y) >= 50
        if log_y:
            ax.set_yscale("log")
        for band_ax, xs, mean, spread, lowest, color in bands:
            # mean - s.d. may be negative: on a log axis the band stops at the lowest run.
            below = np.maximum(mean - spread, lowest) if log_y else mean - spread
            band_ax.fill_between(xs, below, mean + spread, alpha=0.15, color=color, zorder=2)
        bands.clear()
        ax.grid(True, alpha=0.3)
        if combos != [()]:
            ax.legend(fontsize=7)
    bottom = axes[-1]
    bottom.set_xlabel(x_axis.key)
    if numeric_x:
        xs = [float(v) for v in x_values]
        if min(xs) > 0 and max(xs) / min(xs) >= 50:
            bottom.set_xscale("log")
        if len(xs) <= 12:
            bottom.set_xticks(xs, [_cell(v) for v in x_values])
    else:
        bottom.set_xticks(positions, [_cell(v) for v in x_values])
    replicates = [a.key for a in sweep.axes if a.kind in REPLICATES and a is not x_axis]
    over = f"; mean ± s.d. over {', '.join(replicates)}" if replicates else ""
    title = f"{sweep.title}\n{sweep.duration:g} s runs{over}"
    if notes:
        title += "\n(every seed gave the same values)"
    fig.suptitle(title, fontsize=9)
    fig.savefig(png, dpi=80)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


# ---------------------------------------------------------------------------------------
# The command
# ---------------------------------------------------------------------------------------
def sweep_command(
    lesson: Path,
    grid: Sequence[str],
    metrics: Sequence[str],
    out: Path,
    *,
    duration: float | None = None,
    workers: int | None = None,
    ray: str | None = None,
    plot: Path | None = None,
    stderr: IO[str] | None = None,
) -> int:
    """``adaptlab sweep``: 0 when every point ran (a diverged point is a result, with
    status "stopped"), 1 when some point failed otherwise, 2 when nothing ran because an
    argument is wrong (the message names it)."""
    err = stderr if stderr is not None else sys.stderr
    try:
        if workers is not None and workers < 1:
            raise SweepError(f"--workers: expected 1 or more, got {workers}")
        require_writer(out)
        if plot is not None:
            require_plotting(plot)
        if ray is not None:
            import_ray()
        sweep = plan_sweep(lesson, grid, metrics, duration)
    except SweepError as exc:
        print(f"adaptlab sweep: {exc}", file=err)
        return 2
    where = f"Ray ({ray})" if ray else (
        "this process" if (workers or os.cpu_count()) == 1
        else f"{workers or os.cpu_count()} worker processes")  # fmt: skip
    runs = "run" if sweep.size == 1 else "runs"
    print(f"sweep: {sweep.size} {runs} of {sweep.duration:g} s of {lesson} on {where}", file=err)
    progress = Progress(sweep.size, err)
    try:
        results = run_sweep(sweep, workers=workers, ray_address=ray, progress=progress)
    except SweepError as exc:  # Ray could not start: still nothing ran
        print(f"adaptlab sweep: {exc}", file=err)
        return 2
    loaded = load(sweep.lesson_text, sweep.file, warm=False)
    notes = sweep_notes(sweep, results, loaded.lesson)
    write_table(sweep, results, out, notes)
    if plot is not None:
        plot_sweep(sweep, results, plot, notes)
    counts: dict[str, int] = {}
    for result in results:
        status = result["status"]
        word = "not measured" if status.startswith("ok;") else status.split(":")[0]
        counts[word] = counts.get(word, 0) + 1
    summary = ", ".join(f"{n} {word}" for word, n in counts.items())
    progress.close(summary)
    print(f"sweep: wrote {out}" + (f" and {plot}" if plot else ""), file=err)
    for note in notes:
        print(f"note: {note}", file=err)
    for result in results:
        if result["status"].startswith("error"):
            print(f"sweep: {result['status']}", file=err)
            break
    return 1 if counts.get("error") else 0
