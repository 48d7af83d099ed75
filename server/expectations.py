"""What a narrative step claims the student will see, as checks ``adaptlab check`` runs.

A step that tells the student to watch something carries that claim in ``expect:``;
each item is a check expression (:mod:`adaptlab.server.check_language`) that must hold on a
headless run of the lesson with the settings the step assumes::

    steps:
      - title: "3. Switch the jump nodes off"
        text: "... the error of joint 1 grows five-fold after the reversal ..."
        settings: {jump_nodes: 0}          # what the step assumes (the page offers it)
        expect:
          - says: "without jump nodes the error after the reversal is 5x larger"
            check: "rms(e[0], start=5 s, end=6 s) > 5 * rms(run.augmented_nn.e[0], ...)"
            with: {rate_E: 35}             # on top of the step's settings, from the reset
            changes: [{at: 5, set: {jump_nodes: 4}}]   # applied at a simulated time
            until: 10                      # run time [s]; default the lesson's duration
            on: every_variant              # or lesson_values (the numbers the text quotes)

The run starts from the lesson's values, then the step's ``settings``, then the item's
``with`` (all control id -> value, checked as the page checks a student's value),
then each ``changes`` entry at its time. ``on: every_variant`` (the default) runs the
claim on the lesson's own values *and* on the self-test variants of
:data:`adaptlab.server.grading.SELF_TEST_VARIANTS`, since a student sees their own variant; a
claim about the numbers the text quotes for the paper's values says
``on: lesson_values``.

A control the check names (``control.jump_nodes``) reads its value at the end of the
run. Expectations are for the instructor: the page never receives them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Literal

from pydantic import Field, model_validator

from adaptlab.server.schema_types import Name, Strict
from adaptlab.server.tasks import Expression, SolutionValue

if TYPE_CHECKING:
    from adaptlab.server.lesson import Lesson
    from adaptlab.server.lesson_file import LessonIssue


class Change(Strict):
    """Control values set at a simulated time of the run."""

    at: float = Field(ge=0, le=3600, allow_inf_nan=False, description="simulated time [s]")
    set: dict[Name, SolutionValue] = Field(min_length=1, description="control id -> value")


class Expectation(Strict):
    """One claim of a narrative step, checked headless by ``adaptlab check``."""

    check: Expression = Field(description="a check expression (docs/exercises.md) that must hold")
    says: str = Field("", max_length=300, description="the claim in words, for the report")
    with_: dict[Name, SolutionValue] = Field(
        default_factory=dict,
        alias="with",
        description="control id -> value from the reset, on top of the step's settings",
    )
    changes: list[Change] = Field(default_factory=list, max_length=20)
    until: float | None = Field(
        None, gt=0, le=3600, allow_inf_nan=False,
        description="run time [s] (default: the experiment's duration)",
    )  # fmt: skip
    run: Name | None = Field(None, description="run of unqualified signals (default: first)")
    on: Literal["every_variant", "lesson_values"] = "every_variant"

    @model_validator(mode="after")
    def _ordered(self):
        times = [c.at for c in self.changes]
        if times != sorted(times):
            raise ValueError("changes must be in order of time")
        if self.until is not None and times and times[-1] >= self.until:
            raise ValueError(f"a change at {times[-1]:g} s is not before until ({self.until:g} s)")
        return self


def expectation_settings(lesson: Lesson, step: int, item: Expectation) -> dict[str, Any]:
    """Control values of an expectation's run from the reset: step settings, then ``with``."""
    return {**lesson.steps[step].settings, **item.with_}


def check_expectations(lesson: Lesson, file: str, self_test: bool = True) -> list[LessonIssue]:
    """Every step's settings and expectations name real controls with valid values, each
    check compiles; with ``self_test``, each claim holds on its headless run(s).

    Issues are located at ``steps.N.expect.K`` (or ``steps.N.settings``) in ``file``."""
    from adaptlab.server.check_language import CheckError, compile_check
    from adaptlab.server.grading import (
        SELF_TEST_VARIANTS,
        grade_goal,
        headless_history,
        namespace,
    )
    from adaptlab.server.lesson_file import LessonIssue, line_finder
    from adaptlab.server.page import Page
    from adaptlab.server.protocol import ProtocolError
    from adaptlab.server.simulations import build_simulations
    from adaptlab.server.tasks import draw_variant

    issues: list[LessonIssue] = []
    lines = line_finder(file)
    sims = build_simulations(lesson.experiment, lesson.runs)
    sims = {name: sims[name] for name in lesson.runs}
    page = Page("", lesson, sims)

    def issue(loc: tuple, message: str) -> None:
        shown = ".".join(str(p) for p in loc)
        issues.append(LessonIssue(file, lines(loc), shown, message))

    def bad_values(loc: tuple, values: Mapping[str, Any]) -> bool:
        bad = False
        for control_id, value in values.items():
            try:
                page.control(control_id, value)
            except ProtocolError as exc:
                issue((*loc, control_id), exc.message)
                bad = True
        return bad

    compiled = []
    for s, step in enumerate(lesson.steps):
        bad_values(("steps", s, "settings"), step.settings)
        for k, item in enumerate(step.expect):
            loc = ("steps", s, "expect", k)
            broken = bad_values((*loc, "with"), item.with_)
            for c, change in enumerate(item.changes):
                broken |= bad_values((*loc, "changes", c, "set"), change.set)
            if item.run is not None and item.run not in lesson.runs:
                issue((*loc, "run"), f"{item.run!r} is not a run ({', '.join(lesson.runs)})")
                continue
            try:
                check = compile_check(item.check, namespace(lesson, sims, item.run))
            except CheckError as exc:
                issue((*loc, "check"), f"column {exc.column}: {exc.message}")
                continue
            if not broken:
                compiled.append((s, k, item, check))
    if issues or not self_test:
        return issues
    dt = float(next(iter(sims.values())).dt)
    for s, k, item, check in compiled:
        seeds: tuple[int | None, ...] = (None,)
        if item.on == "every_variant" and lesson.variants:
            seeds += SELF_TEST_VARIANTS
        until = float(item.until if item.until is not None else lesson.experiment.duration)
        log = [
            {"row": round(change.at / dt), "control": cid, "value": value}
            for change in item.changes
            for cid, value in change.set.items()
        ]
        for seed in seeds:
            run = headless_history(
                lesson,
                variant=draw_variant(lesson.variants, seed),
                initial=expectation_settings(lesson, s, item),
                needs=check.needs,
                until=until,
                log=log,
                keep_s=until,
            )
            grade = grade_goal(check, run.data(lesson, item.run), {})
            if grade.passed:
                continue
            named = f"variant {seed}" if seed is not None else "the lesson's values"
            claim = f" ({item.says})" if item.says else ""
            why = f"; {run.diverged}" if run.diverged else ""
            verdict = "cannot be measured" if not grade.measurable else "is false"
            issue(("steps", s, "expect", k), f"{named}: the claim{claim} {verdict}: "
                  f"{grade.text}{why}")  # fmt: skip
    return issues
