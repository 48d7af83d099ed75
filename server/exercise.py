"""The exercise side of one live session: its tasks' state, history and grades.

A :class:`Session` owns one :class:`Exercise` and calls it on its worker: after every
block of steps (:meth:`Exercise.record`), on every control change and reset, and for
the browser's ``check``, ``hint`` and ``answer`` messages. Everything is graded here,
on the server (server/grading.py); the page only ever receives verdicts.

What is kept since the last reset: the check history (only the columns the lesson's
goals read, bounded: server/history.py), the control values at the reset and the timed
control changes since (the *log*, stored with every attempt as its evidence), and which
goals the server has already checked by itself.

Attempts and opened hints are handed to the hub as records in :attr:`Exercise.records`
(the database is written off the worker, server/app.py); an anonymous session (no
student name) is graded the same way and nothing is stored.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping
from concurrent.futures import Executor, Future
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from adaptlab.server.check_language import Check, CheckError
from adaptlab.server.database import AttemptRecord
from adaptlab.server.grading import (
    Evidence,
    Grade,
    RunData,
    TruthCache,
    compile_task,
    control_values,
    goal_time,
    grade_choice,
    grade_goal,
    grade_predict,
    new_history,
)
from adaptlab.server.protocol import HintMessage, ProtocolError, ResultMessage
from adaptlab.server.tasks import (
    ChoiceTask,
    GoalTask,
    PredictTask,
    Task,
    lesson_tasks,
    public_task,
    solution_of,
    task_reference_problems,
)

if TYPE_CHECKING:
    from adaptlab.server.lesson import Lesson
    from adaptlab.server.page import Page
    from adaptlab.sim.simulate import Simulation

log = logging.getLogger("adaptlab.exercise")


@dataclass
class StudentContext:
    """Who works in a session and what they did before (read from the database)."""

    student_id: str | None = None  # None: anonymous, nothing is stored
    display_name: str = ""
    lesson_hash: str = ""
    version: str = ""
    variant_seed: int | None = None
    variant: dict[str, float] = field(default_factory=dict)
    best: dict[str, float] = field(default_factory=dict)  # task -> best points so far
    answers: dict[str, int] = field(default_factory=dict)  # task -> answers given
    hints_open: dict[str, int] = field(default_factory=dict)  # task -> hints opened


@dataclass(frozen=True)
class OpenedHint:
    """A hint a student opened (``index`` 0-based), to be stored."""

    student_id: str
    lesson_id: str
    task_id: str
    index: int


@dataclass
class _TaskState:
    failed_since_hint: int = 0
    since: float = 0.0  # monotonic time of the last hint opened (or of the start)
    moved_since_hint: bool = False


class Exercise:
    """Tasks, history and grades of one session (every method runs on its worker, except
    where a predict's truth is computed: on ``pool``)."""

    def __init__(
        self,
        *,
        lesson_id: str,
        lesson: Lesson,
        sims: Mapping[str, Simulation],
        page: Page,
        context: StudentContext,
        truths: TruthCache,
        pool: Executor,
        now: float | None = None,
    ) -> None:
        self.lesson_id = lesson_id
        self.lesson = lesson
        self.sims = sims
        self.page = page
        self.context = context
        self.truths = truths
        self.pool = pool
        self.tasks: dict[str, Task] = {t.id: t for t in lesson_tasks(lesson)}
        self.checks: dict[str, Check] = {}
        self.broken: dict[str, str] = {}
        listed = lesson_tasks(lesson)
        for index, key, message in task_reference_problems(lesson):
            self.broken[listed[index].id] = f"{key}: {message}"
        for task in listed:  # a predict's headless run takes its settings as the page would
            for control_id, value in (
                solution_of(task).items() if isinstance(task, PredictTask) else ()
            ):
                try:
                    page.control(control_id, value)
                except ProtocolError as exc:
                    self.broken.setdefault(task.id, f"settings: {exc.message}")
        for task in self.tasks.values():
            if task.id in self.broken:
                continue
            try:
                check = compile_task(task, lesson, sims)
            except CheckError as exc:  # `adaptlab check` reports it; the page says so
                self.broken[task.id] = f"column {exc.column}: {exc.message}"
                continue
            if check is not None:
                self.checks[task.id] = check
        needs = {
            need
            for task_id, check in self.checks.items()
            if isinstance(self.tasks[task_id], GoalTask)
            for need in check.needs
        }
        self.history = new_history(needs, sims)
        self.dt = float(next(iter(sims.values())).dt)
        started = time.monotonic() if now is None else now
        self.state = {task_id: _TaskState(since=started) for task_id in self.tasks}
        self.truth_jobs: dict[str, Future[tuple[float, str]]] = {}
        self.records: list[AttemptRecord | OpenedHint] = []
        self.log: list[dict[str, Any]] = []
        self.initial: dict[str, Any] = {}
        self.changed: dict[str, float] = {}
        self.auto_done: set[str] = set()
        self.reset()

    # -- the run ---------------------------------------------------------------------
    def reset(self) -> None:
        """A new run from t = 0 with the controls as they are now."""
        self.history.clear()
        self.log = []
        self.initial = control_values(self.page)
        self.changed = {}
        self.auto_done = set()

    def restored(self, initial: Mapping[str, Any], changes: list[dict[str, Any]], row: int) -> None:
        """A stored run was re-run to step ``row`` (server/session.py; the history was
        recorded on the way): its initial values and changes become this run's, so a
        check and its evidence read the restored run as if it had been played here. The
        goals whose time has passed are not checked by themselves again (the student
        may press Check): a restore after a restart must not grade them twice."""
        self.initial = {**self.initial, **initial}  # reset() took the values at the start
        self.log = [{**e, "t": e["row"] * self.dt} for e in changes]
        self.changed = {e["control"]: e["row"] * self.dt for e in changes if "control" in e}
        t = row * self.dt
        self.auto_done = {
            task_id
            for task_id, task in self.tasks.items()
            if isinstance(task, GoalTask) and t >= goal_time(task, self.lesson) - 1e-9
        }

    def record(self, blocks: Mapping[str, Any], first_row: int, k: int) -> None:
        self.history.record(blocks, first_row, k)

    def control_changed(self, control_id: str, value: Any, row: int) -> None:
        """A control took ``value`` before step ``row`` of the run."""
        if row == 0:  # before the first step: as if it had been set at the reset
            self.initial[control_id] = value
        else:
            self.log.append({"row": row, "t": row * self.dt, "control": control_id, "value": value})
            self.changed[control_id] = row * self.dt
        for task_id, task in self.tasks.items():
            if task.unlock.moved == control_id:
                self.state[task_id].moved_since_hint = True

    def due(self, row: int, now: float) -> list[ResultMessage]:
        """Goals whose time has come in this run and that are not passed: checked by the
        server itself, once per run."""
        out: list[ResultMessage] = []
        t = row * self.dt
        for task_id, task in self.tasks.items():
            if (
                isinstance(task, GoalTask)
                and task_id in self.checks
                and task_id not in self.auto_done
                and task_id not in self.context.best
                and t >= goal_time(task, self.lesson) - 1e-9
            ):
                self.auto_done.add(task_id)
                out.append(self._grade_goal(task, row, now, auto=True))
        return out

    # -- the browser's requests ------------------------------------------------------------
    def task(self, task_id: str) -> Task:
        task = self.tasks.get(task_id)
        if task is None:
            known = ", ".join(self.tasks) or "none"
            raise ProtocolError(
                "unknown_task", f"no task {task_id!r} here (tasks: {known})", "task"
            )
        if task_id in self.broken:
            raise ProtocolError(
                "task_refused",
                f"this task's expression is broken ({self.broken[task_id]}); tell your "
                "instructor (adaptlab check shows it)",
                "task",
            )
        return task

    def check(self, task_id: str, row: int, now: float) -> ResultMessage:
        task = self.task(task_id)
        if not isinstance(task, GoalTask):
            raise ProtocolError(
                "task_refused", f"{task_id} is a {task.kind} task: answer it", "task"
            )
        return self._grade_goal(task, row, now, auto=False)

    def answer(
        self, task_id: str, value: float | None, choice: tuple[str, ...] | None, now: float
    ) -> ResultMessage | None:
        """Grade a predict or choice answer; None while a predict's truth is computed
        (the session asks again at its next service)."""
        task = self.task(task_id)
        if isinstance(task, GoalTask):
            raise ProtocolError("task_refused", f"{task_id} is a goal: press Check", "task")
        used = self.context.answers.get(task_id, 0)
        if used >= task.attempts:
            raise ProtocolError(
                "task_refused", f"{task_id}: no answers left ({task.attempts} allowed)", "task"
            )
        if isinstance(task, PredictTask):
            if value is None:
                raise ProtocolError("bad_value", f"{task_id} takes a number", "value")
            job = self.truth_jobs.get(task_id)
            if job is None:
                job = self.pool.submit(
                    self.truths.truth,
                    self.lesson,
                    self.context.lesson_hash,
                    task,
                    dict(self.context.variant),
                )
                self.truth_jobs[task_id] = job
            if not job.done():
                return None
            truth, unit = job.result()
            grade = grade_predict(task, truth, unit, value)
            entered: Any = {"value": value, "unit": task.unit}
        else:
            assert isinstance(task, ChoiceTask)
            if choice is None:
                raise ProtocolError("bad_value", f"{task_id} takes a choice of options", "choice")
            known = {o.id for o in task.options}
            unknown = [c for c in choice if c not in known]
            if unknown:
                raise ProtocolError("bad_value", f"{task_id}: {unknown} are not options", "choice")
            grade = grade_choice(task, choice)
            entered = list(choice)
        self.context.answers[task_id] = used + 1
        return self._result(task, grade, now, auto=False, answer=entered, evidence=None)

    def hint(self, task_id: str, now: float) -> HintMessage:
        task = self.task(task_id)
        opened = self.context.hints_open.get(task_id, 0)
        if opened >= len(task.hints):
            raise ProtocolError("task_refused", f"{task_id} has no more hints", "task")
        if not self._hint_unlocked(task, now):
            raise ProtocolError("task_refused", self._hint_rule_text(task, now), "task")
        self.context.hints_open[task_id] = opened + 1
        state = self.state[task_id]
        state.failed_since_hint, state.since, state.moved_since_hint = 0, now, False
        if self.context.student_id is not None:
            self.records.append(
                OpenedHint(self.context.student_id, self.lesson_id, task_id, opened)
            )
        return HintMessage(
            type="hint",
            task=task_id,
            index=opened,
            text=task.hints[opened],
            left=len(task.hints) - opened - 1,
            available=self._hints_available(task, now),
        )

    # -- description -----------------------------------------------------------------
    def describe(self, now: float) -> dict[str, Any]:
        """``hello.exercise``: the student, their variant (what the lesson shows), and
        per task what the page may know of it and where the student stands."""
        shown = [
            {"label": v.label or v.path, "value": self.context.variant[v.path], "unit": v.unit}
            for v in self.lesson.variants
            if v.show and v.path in self.context.variant
        ]
        tasks = {}
        for task_id, task in self.tasks.items():
            entry = public_task(task, self.context.hints_open.get(task_id, 0))
            entry["passed"] = task_id in self.context.best
            entry["hints_available"] = self._hints_available(task, now)
            if isinstance(task, PredictTask | ChoiceTask):
                entry["answers_left"] = task.attempts - self.context.answers.get(task_id, 0)
            if task_id in self.broken:
                entry["broken"] = self.broken[task_id]
            tasks[task_id] = entry
        return {
            "student": self.context.display_name,  # "" for anonymous (no null on the wire)
            "saved": self.context.student_id is not None,
            "variant": shown,
            "tasks": tasks,
        }

    # -- inside ------------------------------------------------------------------------
    def _grade_goal(self, task: GoalTask, row: int, now: float, *, auto: bool) -> ResultMessage:
        check = self.checks[task.id]
        data = RunData(
            self.history,
            row * self.dt,
            float(self.lesson.experiment.duration),
            control_values(self.page),
            self.sims,
            task.run or self.lesson.runs[0],
        )
        started = time.perf_counter()
        grade = grade_goal(check, data, self.changed)
        elapsed = time.perf_counter() - started
        if elapsed > 0.05:
            log.warning("check of %s/%s took %.0f ms", self.lesson_id, task.id, 1e3 * elapsed)
        evidence = Evidence(
            lesson_id=self.lesson_id,
            lesson_hash=self.context.lesson_hash,
            version=self.context.version,
            seed=int(self.lesson.experiment.seed),
            variant_seed=self.context.variant_seed,
            variant=dict(self.context.variant),
            initial=dict(self.initial),
            log=list(self.log),
            row=row,
        )
        return self._result(task, grade, now, auto=auto, answer=None, evidence=evidence)

    def _result(
        self,
        task: Task,
        grade: Grade,
        now: float,
        *,
        auto: bool,
        answer: Any,
        evidence: Evidence | None,
    ) -> ResultMessage:
        points = float(task.points) if grade.passed else 0.0
        if grade.passed:
            self.context.best[task.id] = max(points, self.context.best.get(task.id, 0.0))
        elif grade.measurable:  # "not there yet" is no attempt: it unlocks no hint either
            self.state[task.id].failed_since_hint += 1
        if self.context.student_id is not None and grade.measurable:
            measured = grade.measured()
            if measured["value"] is not None and not math.isfinite(measured["value"]):
                measured["value"] = None  # JSON has no infinity (a never-settling run)
            self.records.append(
                AttemptRecord(
                    student_id=self.context.student_id,
                    lesson_id=self.lesson_id,
                    lesson_hash=self.context.lesson_hash,
                    task_id=task.id,
                    kind=task.kind,
                    passed=grade.passed,
                    points=points,
                    max_points=float(task.points),
                    measured=measured,
                    answer=answer,
                    hints_used=self.context.hints_open.get(task.id, 0),
                    auto=auto,
                    evidence=evidence.to_json() if evidence is not None else {},
                )
            )
        result = ResultMessage(
            type="result",
            task=task.id,
            kind=task.kind,
            passed=grade.passed,
            measured=grade.measurable,
            text=grade.text,
            points=points,
            auto=auto,
            best=task.id in self.context.best,
            hints_available=self._hints_available(task, now),
            saved=self.context.student_id is not None,
        )
        if isinstance(task, PredictTask | ChoiceTask):
            result["answers_left"] = task.attempts - self.context.answers.get(task.id, 0)
        return result

    def _hint_unlocked(self, task: Task, now: float) -> bool:
        rule, state = task.unlock, self.state[task.id]
        return (
            (rule.attempts is not None and state.failed_since_hint >= rule.attempts)
            or (rule.seconds is not None and now - state.since >= rule.seconds)
            or (rule.moved is not None and state.moved_since_hint)
        )

    def _hints_available(self, task: Task, now: float) -> int:
        opened = self.context.hints_open.get(task.id, 0)
        return int(opened < len(task.hints) and self._hint_unlocked(task, now))

    def _hint_rule_text(self, task: Task, now: float) -> str:
        rule, state = task.unlock, self.state[task.id]
        ways = []
        if rule.attempts is not None:
            left = rule.attempts - state.failed_since_hint
            ways.append(f"after {left} more failed {'check' if left == 1 else 'checks'}")
        if rule.seconds is not None:
            ways.append(f"in {max(0.0, rule.seconds - (now - state.since)):.0f} s")
        if rule.moved is not None:
            ways.append(f"once you have moved {rule.moved}")
        return "the next hint unlocks " + " or ".join(ways)
