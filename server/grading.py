"""Grading the tasks of a lesson (server/tasks.py) on the server, never in the browser.

* ``goal``: the task's check (server/check_language.py) on the student's own live run,
  read from the session's :class:`~server.history.History`;
* ``predict``: the student's number against the task's ``answer`` expression on a
  headless run of the student's own variant with the task's settings;
* ``choice``: the options chosen against ``correct``.

The same headless runner (:func:`headless_history`) gives a predict's truth, the
self-test of ``adaptlab check`` (the defaults must fail a goal, the solution must
pass it, on several variants) and the replay of a pass's evidence (the timed control
changes since the reset), so all three see exactly what a live session would.

A goal reads the controls' *current* values (``control.jump_nodes``), so a control the
check names must have kept its value since the reset: a student cannot run with four
jump nodes and set two just before checking. Such a check fails and says why.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from adaptlab.server.check_language import (
    Check,
    CheckError,
    Namespace,
    SignalInfo,
    compile_check,
    compile_value,
    format_quantity,
)
from adaptlab.server.history import CHECK_HZ, HISTORY_S, History
from adaptlab.server.lesson_file import LessonIssue, line_finder
from adaptlab.server.page import Page
from adaptlab.server.protocol import ProtocolError
from adaptlab.server.session import finite_prefix
from adaptlab.server.simulations import build_simulations
from adaptlab.server.tasks import (
    ChoiceTask,
    GoalTask,
    PredictTask,
    Task,
    draw_variant,
    lesson_tasks,
    solution_of,
    task_locations,
    task_reference_problems,
)

if TYPE_CHECKING:
    from adaptlab.server.lesson import Control, Lesson
    from adaptlab.sim.simulate import Simulation

SELF_TEST_VARIANTS = (1, 2, 3)
"""Variant numbers ``adaptlab check`` runs every task on (a lesson without variants
runs once)."""

HEADLESS_CHUNK = 250
"""Steps per kernel call of a headless run: the GIL is handed back between calls, so a
predict's truth computed beside live sessions delays their frames by one chunk at most."""


# ---------------------------------------------------------------------------------------
# Compiling a lesson's checks
# ---------------------------------------------------------------------------------------
def control_kind(control: Control) -> str:
    """The check language's type of a control's value."""
    if control.widget == "toggle":
        return "bool"
    if control.widget == "select" and any(isinstance(o.value, str) for o in control.options or ()):
        return "string"
    return "number"


def namespace(lesson: Lesson, sims: Mapping[str, Simulation], run: str | None) -> Namespace:
    """What a check of ``lesson`` may name: every run's signals, the lesson's controls,
    the numeric parameters of the default run ``run`` (default: the first run)."""
    default = run or lesson.runs[0]
    runs = {
        name: {
            sig.name: SignalInfo(sig.width, sig.unit, tuple(sig.labels))
            for sig in sim.signals.values()
            if sig.name != "t"
        }
        for name, sim in sims.items()
    }
    controls: dict[str, tuple[str, str]] = {}
    for c in lesson.controls:
        unit = c.unit
        for sim in sims.values():
            if not unit and c.path in sim.parameters():
                unit = sim.parameters()[c.path].unit
        controls[c.id] = (control_kind(c), unit)
    params = {
        path: p.unit for path, p in sims[default].parameters().items() if p.kind in ("float", "int")
    }
    return Namespace(runs=runs, default_run=default, controls=controls, params=params)


def compile_task(task: Task, lesson: Lesson, sims: Mapping[str, Simulation]) -> Check | None:
    """A goal's check or a predict's answer, compiled (CheckError if it is wrong)."""
    if isinstance(task, GoalTask):
        return compile_check(task.check, namespace(lesson, sims, task.run))
    if isinstance(task, PredictTask):
        return compile_value(task.answer, namespace(lesson, sims, task.run))
    return None


def goal_time(task: GoalTask, lesson: Lesson) -> float:
    """When the server checks a goal by itself [simulated s]."""
    return float(task.at if task.at is not None else lesson.experiment.duration)


# ---------------------------------------------------------------------------------------
# Runs: variants, control changes, headless history
# ---------------------------------------------------------------------------------------
def apply_variant(lesson: Lesson, sims: Mapping[str, Simulation], values: Mapping[str, float]):
    """Set each variant parameter on its target run, or on every run that has it."""
    for v in lesson.variants:
        if v.path not in values:
            continue
        runs = [v.target] if v.target else list(sims)
        for run in runs:
            if run in sims and v.path in sims[run].parameters():
                sims[run].set(v.path, values[v.path])


def set_control(page: Page, sims: Mapping[str, Simulation], control_id: str, value: Any) -> Any:
    """Validate ``value`` as the page would and set it on every run of the control;
    returns the value. Raises ProtocolError or ParameterError (a ValueError)."""
    control, checked = page.control(control_id, value)
    for run in page.control_runs(control):
        sims[run].set(control.path, checked)
    return checked


def control_values(page: Page) -> dict[str, Any]:
    """{control id: current value} (from the first run each control applies to)."""
    return {cid: page.control_value(c) for cid, c in page.controls.items()}


def _decimation(dt: float) -> int:
    return max(1, round(1.0 / (CHECK_HZ * dt)))


def new_history(needs, sims: Mapping[str, Simulation], keep_s: float = HISTORY_S) -> History:
    """The history a session (or headless run) keeps for checks reading ``needs``: the
    last ``keep_s`` simulated seconds (a live session keeps HISTORY_S)."""
    dt = float(next(iter(sims.values())).dt)
    decimation = _decimation(dt)
    return History(needs, sims, decimation, int(keep_s / (decimation * dt)) + 1)


@dataclass
class RunData:
    """A run as a check reads it (check_language.CheckData)."""

    history: History
    now: float
    duration: float
    controls: Mapping[str, Any]
    sims: Mapping[str, Simulation]
    default_run: str

    @property
    def kept_from(self) -> float:
        """[s] the oldest time the history still holds (samples before were dropped)."""
        return self.history.dropped_before

    def series(self, run: str, signal: str, column: int) -> tuple[np.ndarray, np.ndarray]:
        return self.history.series(run, signal, column)

    def control(self, control_id: str) -> Any:
        return self.controls[control_id]

    def param(self, path: str) -> float:
        value = self.sims[self.default_run].get(path)
        return float(np.asarray(value).reshape(-1)[0])


@dataclass
class HeadlessRun:
    """A lesson run headless to ``rows`` steps: its runs, page and check history."""

    sims: dict[str, Simulation]
    page: Page
    history: History
    rows: int
    diverged: str | None

    def data(self, lesson: Lesson, default_run: str | None) -> RunData:
        dt = float(next(iter(self.sims.values())).dt)
        return RunData(
            self.history,
            self.rows * dt,
            float(lesson.experiment.duration),
            control_values(self.page),
            self.sims,
            default_run or lesson.runs[0],
        )


def set_parameter(sims: Mapping[str, Simulation], path: str, value: Any) -> None:
    """Set parameter ``path`` on every run that has it (ParameterError if out of range)."""
    for sim in sims.values():
        if path in sim.parameters():
            sim.set(path, value)


def prepare(
    lesson: Lesson, variant: Mapping[str, float], initial: Mapping[str, Any]
) -> tuple[dict[str, Simulation], Page]:
    """The lesson's live runs at t = 0 as a session starts them: the variant, then the
    ``initial`` control values (validated as the page's)."""
    sims = build_simulations(lesson.experiment, lesson.runs)
    sims = {name: sims[name] for name in lesson.runs}
    apply_variant(lesson, sims, variant)
    page = Page("", lesson, sims)
    for control_id, value in initial.items():
        set_control(page, sims, control_id, value)
    return sims, page


BlockSink = Callable[[Mapping[str, np.ndarray], int, int], None]
"""Sees each chunk stepped: (run -> (n, columns) signal rows, first row, finite rows)."""


def advance(
    sims: Mapping[str, Simulation],
    page: Page,
    until: float,
    log: Sequence[Mapping[str, Any]] = (),
    sink: BlockSink | None = None,
    stops: Sequence[int] = (),
) -> tuple[int, str | None]:
    """Step ``sims`` from t = 0 to ``until`` [s] in chunks, applying every ``log`` entry
    before step ``row``: ``{"row": step, "control": id, "value": v}`` (a lesson control)
    or ``{"row": step, "path": p, "value": v}`` (a parameter of every run that has it).
    A chunk also ends at each row of ``stops``, so ``sink`` can read the runs' state
    there (e.g. the poses of an exported frame). Returns (rows stepped, why it stopped
    early or None)."""
    dt = float(next(iter(sims.values())).dt)
    end = round(until / dt)
    marks = sorted(set(stops))
    pending = sorted(
        (int(e["row"]), i, e)
        for i, e in enumerate(log)
        if e.get("control") is not None or e.get("path") is not None
    )
    row, diverged = 0, None
    while row < end and diverged is None:
        while pending and pending[0][0] <= row:
            entry = pending.pop(0)[2]
            if entry.get("control") is not None:
                set_control(page, sims, entry["control"], entry["value"])
            else:
                set_parameter(sims, entry["path"], entry["value"])
        while marks and marks[0] <= row:
            marks.pop(0)
        stop = min(end, row + HEADLESS_CHUNK, pending[0][0] if pending else end,
                   marks[0] if marks else end)  # fmt: skip
        n = max(1, stop - row)
        blocks = {name: sim.step(n) for name, sim in sims.items()}
        k = min(block.shape[0] for block in blocks.values())
        finite = min(finite_prefix(block[:k]) for block in blocks.values())
        if sink is not None:
            sink(blocks, row, finite)
        row += finite
        if finite < n:
            bad = next((name for name, sim in sims.items() if sim.diverged), next(iter(sims)))
            why = sims[bad].diverged
            diverged = f"{bad} diverged at t = {row * dt:.3f} s" + (
                f": {why.message}" if why is not None else ""
            )
    return row, diverged


def headless_history(
    lesson: Lesson,
    *,
    variant: Mapping[str, float],
    initial: Mapping[str, Any],
    needs,
    until: float,
    log: Sequence[Mapping[str, Any]] = (),
    keep_s: float = HISTORY_S,
) -> HeadlessRun:
    """Run the lesson's live runs headless to ``until`` [s] as a session would
    (:func:`prepare`, :func:`advance`), recording the ``needs`` columns as a session
    records them. The history keeps the last ``keep_s`` s, as a live session's (an
    expectation about a whole run longer than that keeps it all)."""
    sims, page = prepare(lesson, variant, initial)
    history = new_history(needs, sims, max(keep_s, HISTORY_S))
    rows, diverged = advance(sims, page, until, log, history.record)
    return HeadlessRun(sims, page, history, rows, diverged)


# ---------------------------------------------------------------------------------------
# Grades
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Grade:
    """The server's verdict on one attempt, as the student reads it."""

    passed: bool
    text: str
    value: float | None = None
    unit: str = ""
    measurable: bool = True  # False: the run has not reached the check's window yet

    def measured(self) -> dict[str, Any]:
        return {"value": self.value, "unit": self.unit, "text": self.text}


def grade_goal(check: Check, data: RunData, changed_since_reset: Mapping[str, float]) -> Grade:
    """The goal's check on ``data``; a control it names must not have changed since the
    reset (``changed_since_reset``: control id -> time of its last change [s])."""
    outcome = check.evaluate(data)
    if outcome.message and not outcome.clauses:  # e.g. no samples in the window yet
        return Grade(False, outcome.message, measurable=False)
    moved = sorted(c for c in check.controls if c in changed_since_reset)
    if moved:
        which = ", ".join(f"{c} at t = {changed_since_reset[c]:.2f} s" for c in moved)
        return Grade(
            False,
            f"you changed {which} during this run; the goal needs the value you check "
            f"with to hold from the start: press reset, then let it run. ({outcome.describe()})",
            outcome.value,
            outcome.unit,
        )
    return Grade(bool(outcome.passed), outcome.describe(), outcome.value, outcome.unit)


def grade_predict(task: PredictTask, truth: float, truth_unit: str, entered: float) -> Grade:
    """``entered`` (in the task's unit) against ``truth`` (SI, ``truth_unit``)."""
    factor = unit_factor(task.unit)
    guess = entered * factor
    if task.tolerance.relative is not None:
        band = abs(truth) * task.tolerance.relative
        allowed = f"within {task.tolerance.relative:.0%}"
    else:
        assert task.tolerance.absolute is not None
        band = task.tolerance.absolute * factor
        allowed = f"within ±{format_quantity(band, truth_unit)}"
    passed = math.isfinite(truth) and abs(guess - truth) <= band
    shown = format_quantity(guess, truth_unit)
    text = (
        f"you predicted {shown}; the run gives {format_quantity(truth, truth_unit)} "
        f"({allowed} counts)"
    )
    return Grade(passed, text, truth, truth_unit)


def grade_choice(task: ChoiceTask, chosen: Sequence[str]) -> Grade:
    right = set(task.correct)
    picked = set(chosen)
    passed = picked == right
    names = ", ".join(o.id for o in task.options if o.id in right)
    if passed:
        return Grade(True, "right")
    return Grade(False, f"not quite: the right answer is {names}")


def unit_factor(unit: str) -> float:
    """SI factor of a unit the student types in (check_language's table; 1 for none)."""
    if not unit:
        return 1.0
    check = compile_value(f"1 {unit}", Namespace({}, "", {}, {}))
    value = check.evaluate(_NO_DATA).value
    return float(value) if value is not None else 1.0


class _NoData:
    now = 0.0
    duration = 0.0

    def series(self, run, signal, column):  # pragma: no cover - never read by a literal
        raise KeyError(run)

    def control(self, control_id):  # pragma: no cover
        raise KeyError(control_id)

    def param(self, path):  # pragma: no cover
        raise KeyError(path)


_NO_DATA = _NoData()


# ---------------------------------------------------------------------------------------
# A predict's truth, computed once per lesson text, task and variant
# ---------------------------------------------------------------------------------------
class TruthCache:
    """Headless truths of predict tasks: {(lesson hash, task, variant): (value, unit)}."""

    def __init__(self, max_entries: int = 2048) -> None:
        self._values: dict[tuple, tuple[float, str]] = {}
        self._lock = threading.Lock()
        self.max_entries = max_entries

    def truth(
        self, lesson: Lesson, lesson_hash: str, task: PredictTask, variant: Mapping[str, float]
    ) -> tuple[float, str]:
        key = (lesson_hash, task.id, tuple(sorted(variant.items())))
        with self._lock:
            if key in self._values:
                return self._values[key]
        value = predict_truth(lesson, task, variant)
        with self._lock:
            if len(self._values) >= self.max_entries:
                self._values.clear()
            self._values[key] = value
        return value


def predict_truth(
    lesson: Lesson, task: PredictTask, variant: Mapping[str, float]
) -> tuple[float, str]:
    """(value SI, unit) of a predict task's answer on a headless run of ``variant``."""
    probe = build_simulations(lesson.experiment, lesson.runs)
    check = compile_value(task.answer, namespace(lesson, probe, task.run))
    until = task.duration if task.duration is not None else lesson.experiment.duration
    run = headless_history(
        lesson, variant=variant, initial=task.settings, needs=check.needs, until=until
    )
    outcome = check.evaluate(run.data(lesson, task.run))
    value = outcome.value if outcome.value is not None else math.nan
    return float(value), outcome.unit


# ---------------------------------------------------------------------------------------
# adaptlab check: compile every task, then its self-test
# ---------------------------------------------------------------------------------------
def check_tasks(lesson: Lesson, file: str, self_test: bool = True) -> list[LessonIssue]:
    """Every task's expressions compile against the lesson's runs and controls, its
    solution is a valid setting of the lesson's controls, variants name live parameters;
    with ``self_test``, each goal fails on the defaults and passes with its solution, and
    each predict's truth is a finite number, on the variants of ``SELF_TEST_VARIANTS``."""
    issues: list[LessonIssue] = []
    lines = line_finder(file)
    where = task_locations(lesson)
    tasks = lesson_tasks(lesson)
    sims = build_simulations(lesson.experiment, lesson.runs)
    sims = {name: sims[name] for name in lesson.runs}
    page = Page("", lesson, sims)

    def issue(index: int, key: str | None, message: str) -> None:
        step, k = where[index]
        loc: tuple = ("steps", step, "tasks", k) + ((key,) if key else ())
        shown = f"steps.{step}.tasks.{tasks[index].id}" + (f".{key}" if key else "")
        issues.append(LessonIssue(file, lines(loc), shown, message))

    for i, v in enumerate(lesson.variants):
        runs = [v.target] if v.target else list(sims)
        having = [sims[r] for r in runs if r in sims and v.path in sims[r].parameters()]
        if not having:
            issues.append(
                LessonIssue(
                    file,
                    lines(("variants", i, "path")),
                    f"variants.{i}.path",
                    f"no run of this lesson has a live parameter {v.path!r}",
                )
            )
            continue
        p = having[0].parameters()[v.path]
        lo = v.min if v.values is None else min(v.values)
        hi = v.max if v.values is None else max(v.values)
        if lo is not None and hi is not None and (lo < p.lo or hi > p.hi):
            issues.append(LessonIssue(file, lines(("variants", i)), f"variants.{i}",
                                      f"[{lo:g}, {hi:g}] exceeds what {v.path} accepts "
                                      f"[{p.lo:g}, {p.hi:g}]"))  # fmt: skip
    for index, key, message in task_reference_problems(lesson):
        issue(index, key, message)
    if issues:
        return issues
    checks: dict[str, Check] = {}
    for index, task in enumerate(tasks):
        key = "check" if isinstance(task, GoalTask) else "answer"
        try:
            check = compile_task(task, lesson, sims)
        except CheckError as exc:
            issue(index, key, f"column {exc.column}: {exc.message}")
            continue
        if check is not None:
            checks[task.id] = check
        for control_id, value in solution_of(task).items():
            try:
                page.control(control_id, value)
            except ProtocolError as exc:
                issue(index, "solution" if isinstance(task, GoalTask) else "settings",
                      exc.message)  # fmt: skip
        if isinstance(task, PredictTask):
            try:
                unit_factor(task.unit)
            except CheckError as exc:
                issue(index, "unit", exc.message)
    if issues or not self_test:
        return issues
    seeds = SELF_TEST_VARIANTS if lesson.variants else (None,)
    for seed in seeds:
        variant = draw_variant(lesson.variants, seed)
        named = f"variant {seed}" if seed is not None else "the lesson's values"
        for index, task in enumerate(tasks):
            problems: list[str] = []
            if isinstance(task, GoalTask):
                problems = _self_test_goal(lesson, task, checks[task.id], variant)
            elif isinstance(task, PredictTask):
                value, _ = predict_truth(lesson, task, variant)
                if not math.isfinite(value):
                    problems = ["the answer is not a finite number on the headless run"]
            for problem in problems:
                issue(index, None, f"{named}: {problem}")
    return issues


def _self_test_goal(
    lesson: Lesson, task: GoalTask, check: Check, variant: Mapping[str, float]
) -> list[str]:
    """Why a goal fails its self-test (empty: it passes)."""
    problems: list[str] = []
    until = goal_time(task, lesson)
    default = headless_history(lesson, variant=variant, initial={}, needs=check.needs, until=until)
    grade = grade_goal(check, default.data(lesson, task.run), {})
    if grade.passed:
        problems.append(f"the lesson's defaults already pass this goal ({grade.text})")
    solved = headless_history(
        lesson, variant=variant, initial=task.solution, needs=check.needs, until=until
    )
    grade = grade_goal(check, solved.data(lesson, task.run), {})
    if not grade.passed:
        reason = f"; {solved.diverged}" if solved.diverged else ""
        problems.append(f"the solution does not pass ({grade.text}{reason})")
    return problems


# ---------------------------------------------------------------------------------------
# Evidence: what a pass stores, and its replay
# ---------------------------------------------------------------------------------------
@dataclass
class Evidence:
    """Everything needed to regenerate a checked run: never the state itself."""

    lesson_id: str
    lesson_hash: str
    version: str
    seed: int
    variant_seed: int | None
    variant: dict[str, float]
    initial: dict[str, Any]
    log: list[dict[str, Any]] = field(default_factory=list)
    row: int = 0  # the step at which the check was made

    def to_json(self) -> dict[str, Any]:
        return {
            "lesson_id": self.lesson_id,
            "lesson_hash": self.lesson_hash,
            "version": self.version,
            "seed": self.seed,
            "variant_seed": self.variant_seed,
            "variant": dict(self.variant),
            "initial": dict(self.initial),
            "log": list(self.log),
            "row": self.row,
        }


def replay_goal(lesson: Lesson, task: GoalTask, evidence: Mapping[str, Any]) -> Grade:
    """Re-run a goal's evidence headless and grade it again (the same verdict, numbers
    equal to the live ones bit for bit on the same machine and version)."""
    probe = build_simulations(lesson.experiment, lesson.runs)
    check = compile_check(task.check, namespace(lesson, probe, task.run))
    dt = float(next(iter(probe.values())).dt)
    run = headless_history(
        lesson,
        variant=evidence["variant"],
        initial=evidence["initial"],
        needs=check.needs,
        until=int(evidence["row"]) * dt,
        log=evidence["log"],
    )
    changed = {
        e["control"]: int(e["row"]) * dt
        for e in evidence["log"]
        if e.get("control") is not None and int(e["row"]) > 0
    }
    return grade_goal(check, run.data(lesson, task.run), changed)
