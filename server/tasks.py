"""Classroom exercises in a lesson file: tasks, hints and per-student variants.

A narrative step may carry ``tasks:``; a lesson may declare ``variants:``. This module is
the *schema* of both (pydantic, like :mod:`adaptlab.server.lesson`); what the server does with
them (checks on the live run, headless truths, the self-test of ``adaptlab check``) is
:mod:`adaptlab.server.grading`, and the check expressions are :mod:`adaptlab.server.check_language`.

Three kinds of task::

    tasks:
      - id: two_nodes                 # unique in the lesson
        kind: goal                    # a check that must hold on the student's own run
        prompt: "Hold joint 2 within 2 mrad with at most 2 jump nodes."
        check: "rms(e[1], last=2 s) < 2 mrad and control.jump_nodes <= 2"
        at: 10                        # simulated s at which the server checks by itself
        hints: ["...", "..."]         # unlocked one at a time (``unlock``)
        solution: {jump_nodes: 2}     # control id -> value at t = 0, for the self-test
      - id: guess
        kind: predict                 # a number entered before running
        prompt: "What RMS error will the standard NN leave over the last 2 s?"
        answer: "rms(run.standard_nn.e[1], last=2 s)"   # on a headless run of the variant
        unit: mrad                    # what the student types in
        settings: {jump_nodes: 0}     # control id -> value of that headless run
        tolerance: {relative: 0.3}
      - id: why
        kind: choice
        prompt: "Which part carries the gain?"
        options: [{id: jump, text: "..."}, {id: bias, text: "..."}]
        correct: [bias]

Nothing in a task's ``check``, ``answer``, ``correct`` or ``solution`` ever reaches the
browser (:func:`public_task`): the page gets the prompt, the options and the number
of hints, and the server grades.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from adaptlab.server.schema_types import Finite, Name, Strict

if TYPE_CHECKING:
    from adaptlab.server.catalogue import LessonEntry
    from adaptlab.server.gradebook import GradeColumn
    from adaptlab.server.lesson import Lesson

Expression = Annotated[str, Field(min_length=1, max_length=2000)]
Markdown = Annotated[str, Field(max_length=4000)]
SolutionValue = bool | int | float | str


class HintRule(Strict):
    """When the next hint unlocks: any one of these since the last hint was opened
    (or since the task was shown, for the first). Default: after one failed attempt."""

    attempts: int | None = Field(1, ge=1, le=100, description="failed attempts")
    seconds: float | None = Field(
        None, gt=0, le=3600, description="seconds of exploration on the page"
    )
    moved: Name | None = Field(None, description="a control id that was moved")


class _TaskBase(Strict):
    id: Name
    prompt: Markdown = Field(min_length=1, description="Markdown; $...$ for math")
    hints: list[Markdown] = Field(default_factory=list, max_length=10)
    unlock: HintRule = Field(default_factory=HintRule)
    points: float = Field(1.0, gt=0, le=100, allow_inf_nan=False)


class GoalTask(_TaskBase):
    """A check expression that must hold on the student's own live run."""

    kind: Literal["goal"]
    check: Expression
    run: Name | None = Field(None, description="run of unqualified signals (default: first)")
    at: float | None = Field(
        None,
        gt=0,
        le=3600,
        allow_inf_nan=False,
        description="simulated time [s] at which the server checks by itself "
        "(default: the experiment's duration)",
    )
    solution: dict[Name, SolutionValue] = Field(
        description="control id -> value applied at t = 0; `adaptlab check` runs it and "
        "asserts that it passes while the lesson's defaults do not",
    )


class Tolerance(Strict):
    relative: float | None = Field(None, gt=0, le=10, allow_inf_nan=False)
    absolute: float | None = Field(
        None, gt=0, allow_inf_nan=False, description="in the task's unit"
    )

    @model_validator(mode="after")
    def _one(self):
        if (self.relative is None) == (self.absolute is None):
            raise ValueError("give exactly one of relative or absolute")
        return self


class PredictTask(_TaskBase):
    """A number the student predicts; the truth is ``answer`` on a headless run."""

    kind: Literal["predict"]
    answer: Expression
    unit: str = Field("", max_length=20, description="the unit the student types in")
    run: Name | None = None
    settings: dict[Name, SolutionValue] = Field(
        default_factory=dict, description="control id -> value for the headless run"
    )
    duration: float | None = Field(None, gt=0, le=120, allow_inf_nan=False)
    tolerance: Tolerance = Field(default_factory=lambda: Tolerance(relative=0.25))
    attempts: int = Field(1, ge=1, le=10, description="answers allowed")


class ChoiceOption(Strict):
    id: Name
    text: Markdown = Field(min_length=1)


class ChoiceTask(_TaskBase):
    """A multiple-choice question; ``correct`` lists every right option."""

    kind: Literal["choice"]
    options: list[ChoiceOption] = Field(min_length=2, max_length=10)
    correct: list[Name] = Field(min_length=1)
    attempts: int = Field(1, ge=1, le=10, description="answers allowed")

    @model_validator(mode="after")
    def _known(self):
        ids = [o.id for o in self.options]
        if len(set(ids)) != len(ids):
            raise ValueError("option ids must be unique")
        unknown = [c for c in self.correct if c not in ids]
        if unknown:
            raise ValueError(f"correct: {unknown} are not options ({', '.join(ids)})")
        return self


Task = Annotated[GoalTask | PredictTask | ChoiceTask, Field(discriminator="kind")]


class Variant(Strict):
    """One parameter drawn per student: uniform in [min, max], or one of ``values``."""

    path: str = Field(pattern=r"^[a-z][A-Za-z0-9_]*(\.[A-Za-z0-9_]+)+$")
    min: Finite | None = None
    max: Finite | None = None
    values: list[Finite] | None = Field(None, min_length=1, max_length=100)
    round: int | None = Field(None, ge=0, le=9, description="decimals of a drawn value")
    target: Name | None = Field(None, description="the run it applies to; default every run")
    show: bool = Field(False, description="show the student their value")
    label: str = Field("", max_length=80)
    unit: str = Field("", max_length=20)

    @model_validator(mode="after")
    def _range(self):
        if self.values is None:
            if self.min is None or self.max is None or not self.min < self.max:
                raise ValueError("give min < max, or values")
            if not math.isfinite(self.max - self.min):
                raise ValueError("the range is too wide")
        elif self.min is not None or self.max is not None:
            raise ValueError("give min/max or values, not both")
        return self

    def draw(self, rng: np.random.Generator) -> float:
        if self.values is not None:
            return float(self.values[int(rng.integers(len(self.values)))])
        assert self.min is not None and self.max is not None
        value = float(rng.uniform(self.min, self.max))
        return round(value, self.round) if self.round is not None else value


def variant_seed(student_id: str, lesson_id: str) -> int:
    """The student's variant number for a lesson: stable across reloads and restarts,
    different between students and between lessons (sha256, not Python's salted hash)."""
    digest = hashlib.sha256(f"{student_id}\x00{lesson_id}".encode()).digest()
    return int.from_bytes(digest[:4], "big")


def draw_variant(variants: Iterable[Variant], seed: int | None) -> dict[str, float]:
    """{path: value} of variant number ``seed``; None (no student) means the lesson's
    own values, i.e. no variant at all."""
    if seed is None:
        return {}
    rng = np.random.default_rng(seed)
    return {v.path: v.draw(rng) for v in variants}


def lesson_tasks(lesson: Lesson) -> list[Task]:
    """Every task of the lesson, in the order of its steps."""
    return [task for step in lesson.steps for task in step.tasks]


def task_locations(lesson: Lesson) -> list[tuple[int, int]]:
    """(step index, index in the step) of each task of :func:`lesson_tasks`, for locating
    errors in the file."""
    return [(i, k) for i, step in enumerate(lesson.steps) for k in range(len(step.tasks))]


def task_reference_problems(lesson: Lesson) -> list[tuple[int, str, str]]:
    """Cross-references a task may break: (index in :func:`lesson_tasks`, key, message)
    for a duplicate id, a control or run that the lesson does not have. ``adaptlab
    check`` reports them at their line; a live session treats such a task as broken."""
    problems: list[tuple[int, str, str]] = []
    controls = {c.id for c in lesson.controls}
    runs = set(lesson.runs)
    seen: set[str] = set()
    for index, task in enumerate(lesson_tasks(lesson)):
        if task.id in seen:
            problems.append((index, "id", f"task id {task.id!r} is used twice in the lesson"))
        seen.add(task.id)
        key = "solution" if isinstance(task, GoalTask) else "settings"
        for control_id in solution_of(task):
            if control_id not in controls:
                problems.append((index, key, f"{control_id} is not a control of this lesson "
                                 f"(controls: {', '.join(sorted(controls)) or 'none'})"))
        if task.unlock.moved is not None and task.unlock.moved not in controls:
            problems.append((index, "unlock", f"{task.unlock.moved} is not a control"))
        run = getattr(task, "run", None)
        if run is not None and run not in runs:
            problems.append((index, "run", f"{run!r} is not a run ({', '.join(lesson.runs)})"))
    return problems  # fmt: skip


def public_task(task: Task, hints_open: int = 0) -> dict[str, Any]:
    """What the page may know of a task: never the check, answer, correct options or
    solution. ``hints_open`` hints are included (they were unlocked and opened)."""
    out: dict[str, Any] = {
        "id": task.id,
        "kind": task.kind,
        "prompt": task.prompt,
        "points": task.points,
        "hints_total": len(task.hints),
        "hints": task.hints[:hints_open],
    }
    if isinstance(task, PredictTask):
        out["unit"] = task.unit
        out["attempts"] = task.attempts
    if isinstance(task, ChoiceTask):
        out["options"] = [{"id": o.id, "text": o.text} for o in task.options]
        out["multiple"] = len(task.correct) > 1
        out["attempts"] = task.attempts
    return out


def grade_columns(entries: Iterable[LessonEntry]) -> list[GradeColumn]:
    """Gradebook columns of the valid lessons among catalogue ``entries``: one per task,
    in the catalogue's order (a broken lesson has none; ``adaptlab check`` reports it)."""
    from adaptlab.server.gradebook import GradeColumn

    return [
        GradeColumn(entry.id, task.id, f"{entry.id}: {task.id}", float(task.points))
        for entry in entries
        if entry.lesson is not None
        for task in lesson_tasks(entry.lesson)
    ]


def lesson_columns(lessons_dir: Path) -> list[GradeColumn]:
    """Gradebook columns of the lessons in ``lessons_dir`` (``adaptlab grades``)."""
    from adaptlab.server.catalogue import LessonCatalog

    return grade_columns(LessonCatalog(lessons_dir).refresh().values())


def solution_of(task: Task) -> Mapping[str, SolutionValue]:
    """The control settings of a task's self-test (a goal's solution, a predict's settings)."""
    if isinstance(task, GoalTask):
        return task.solution
    if isinstance(task, PredictTask):
        return task.settings
    return {}
