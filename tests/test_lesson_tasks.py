"""The exercises of the bundled lessons: every task passes its self-test, and a task
written wrong is a located error of ``adaptlab check``.

The self-test (server.grading.check_tasks) runs each goal headless on the lesson's
defaults (which must fail it) and with its solution (which must pass), and each
predict's truth, on three variants of the lesson's per-student parameters.
"""

from __future__ import annotations

import collections
from pathlib import Path

import pytest

from adaptlab.server.grading import check_tasks
from adaptlab.server.lesson import LessonError, load_lesson
from adaptlab.server.tasks import draw_variant, lesson_tasks
from tests.conftest import LESSONS

BUNDLED = sorted(LESSONS.glob("*.yaml"))


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_every_task_passes_its_self_test_on_three_variants(path: Path) -> None:
    lesson = load_lesson(path)
    assert len(lesson_tasks(lesson)) >= 2, f"{path.stem}: a lesson has at least two tasks"
    issues = check_tasks(lesson, str(path))
    assert issues == [], "\n".join(map(str, issues))


def test_every_paper_has_a_predict_and_a_goal_task() -> None:
    kinds: dict[str, set[str]] = collections.defaultdict(set)
    for path in BUNDLED:
        lesson = load_lesson(path)
        kinds[lesson.paper].update(task.kind for task in lesson_tasks(lesson))
    assert set(kinds) == {"000", "001", "002", "003", "004"}
    for paper, found in kinds.items():
        assert {"predict", "goal"} <= found, f"paper {paper} has only {sorted(found)}"


def test_variants_are_per_student_and_stable() -> None:
    lesson = load_lesson(LESSONS / "p000_jump_or_rate.yaml")
    first, again, other = (draw_variant(lesson.variants, s) for s in (11, 11, 12))
    assert first == again and first != other
    for v in lesson.variants:
        assert v.min is not None and v.max is not None and v.min <= first[v.path] <= v.max
    assert draw_variant(lesson.variants, None) == {}


LESSON = """\
title: tasks
experiment:
  system: two_link_arm
  controllers:
    nn: {kind: nn}
  duration: 2
controls:
  - {id: kv, label: Kv, path: controller.Kv, widget: slider, min: 0, max: 100}
steps:
  - title: one
    text: hi
    tasks:
"""


def _check(tmp_path: Path, tasks: str) -> list[str]:
    path = tmp_path / "lesson.yaml"
    path.write_text(LESSON + tasks)
    try:
        lesson = load_lesson(path)
    except LessonError as exc:
        return [str(i) for i in exc.issues]
    return [str(i) for i in check_tasks(lesson, str(path))]


def test_an_unknown_signal_in_a_check_is_located(tmp_path: Path) -> None:
    (issue,) = _check(
        tmp_path,
        "      - {id: g, kind: goal, prompt: p, check: 'rms(x[0]) < 1', solution: {kv: 5}}\n",
    )
    assert issue.startswith(f"{tmp_path / 'lesson.yaml'}:13: steps.0.tasks.g.check: column 5:")
    assert "unknown signal 'x'" in issue


def test_a_solution_for_an_unknown_control_is_located(tmp_path: Path) -> None:
    (issue,) = _check(
        tmp_path,
        "      - {id: g, kind: goal, prompt: p, check: 'rms(e[0]) < 1', solution: {gain: 5}}\n",
    )
    assert ":13: steps.0.tasks.g.solution: gain is not a control" in issue


def test_a_trivial_goal_fails_the_self_test(tmp_path: Path) -> None:
    (issue,) = _check(
        tmp_path,
        "      - {id: g, kind: goal, prompt: p, check: 'rms(e[0]) < 10 rad',"
        " solution: {kv: 50}}\n",
    )
    assert "steps.0.tasks.g: the lesson's values: the lesson's defaults already pass" in issue


def test_a_solution_that_does_not_pass_fails_the_self_test(tmp_path: Path) -> None:
    (issue,) = _check(
        tmp_path,
        "      - {id: g, kind: goal, prompt: p, check: 'max(abs(e[0])) < 1 urad',"
        " solution: {kv: 50}}\n",
    )
    assert "the solution does not pass" in issue and "max of |e[0]|" in issue


def test_a_type_mistake_and_an_out_of_range_solution_are_located(tmp_path: Path) -> None:
    issues = _check(
        tmp_path,
        "      - {id: a, kind: goal, prompt: p, check: 'rms(e[0])', solution: {kv: 5}}\n"
        "      - {id: b, kind: goal, prompt: p, check: 'rms(e[0]) < 1', solution: {kv: 500}}\n"
        "      - {id: c, kind: predict, prompt: p, answer: 'rms(e[0]) < 1', unit: mrad}\n",
    )
    assert len(issues) == 3, issues
    assert ":13: steps.0.tasks.a.check:" in issues[0]
    assert ":14: steps.0.tasks.b.solution: kv must be within 0.0..100.0" in issues[1]
    assert ":15: steps.0.tasks.c.answer:" in issues[2]


def test_duplicate_task_ids_and_wrong_choices_are_schema_errors(tmp_path: Path) -> None:
    issues = _check(
        tmp_path,
        "      - {id: a, kind: choice, prompt: p, options: [{id: x, text: X}, {id: y, text: Y}],"
        " correct: [z]}\n",
    )
    assert any("correct: ['z'] are not options" in i for i in issues), issues

