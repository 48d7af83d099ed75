"""What the narratives claim: every step's ``expect:`` items hold headless on the
lesson's values (and on the self-test variants, unless a claim is about the quoted
numbers), and a claim written wrong or a false claim is a located error of
``adaptlab check`` (server/expectations.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from adaptlab.server.expectations import check_expectations
from adaptlab.server.lesson import LessonError, load_lesson, parse_lesson
from tests.conftest import LESSONS

BUNDLED = sorted(LESSONS.glob("*.yaml"))


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_every_claim_of_every_bundled_lesson_holds(path: Path) -> None:
    lesson = load_lesson(path)
    for number, step in enumerate(lesson.steps, 1):
        assert step.expect, f"{path.stem}: step {number} ({step.title!r}) claims nothing"
    issues = check_expectations(lesson, str(path))
    assert issues == [], "\n".join(map(str, issues))


LESSON = """\
title: claims
experiment:
  system: two_link_arm
  controllers:
    nn: {kind: nn}
    pd: {kind: pd}
  duration: 2
controls:
  - {id: kv, label: Kv, path: controller.Kv, widget: slider, min: 1, max: 100}
steps:
  - title: one
    text: "the network ends closer than PD"
    settings: {kv: 20}
    expect:
"""


def _write(tmp_path: Path, items: str, name: str = "claims.yaml") -> Path:
    path = tmp_path / name
    path.write_text(LESSON + items)
    return path


def _issues(path: Path, self_test: bool = True) -> list[str]:
    return [str(i) for i in check_expectations(load_lesson(path), str(path), self_test)]


def test_a_true_claim_passes_and_a_false_one_names_its_line_and_the_measured_value(
    tmp_path: Path,
) -> None:
    path = _write(
        tmp_path,
        '      - {says: "NN closer", check: "rms(e[0], last=1 s) < rms(run.pd.e[0], last=1 s)"}\n'
        '      - {says: "NN within a nanorad", check: "rms(e[0], last=1 s) < 1e-9"}\n',
    )
    issues = _issues(path)
    assert len(issues) == 1, issues
    assert issues[0].startswith(f"{path}:16: steps.0.expect.1: the lesson's values: ")
    assert "(NN within a nanorad) is false: RMS of e[0] over 1.00–2.00 s:" in issues[0]


def test_with_and_timed_changes_are_applied(tmp_path: Path) -> None:
    """Kv read back at the end of the run: the step's 20, the item's 50, the change's 70."""
    path = _write(
        tmp_path,
        '      - {check: "control.kv == 20"}\n'
        '      - {with: {kv: 50}, check: "control.kv == 50"}\n'
        '      - {with: {kv: 50}, changes: [{at: 1, set: {kv: 70}}], check: "control.kv == 70"}\n'
        '      - {with: {kv: 50}, changes: [{at: 1, set: {kv: 70}}], check: "control.kv == 50"}\n',
    )
    issues = _issues(path)
    assert len(issues) == 1 and "steps.0.expect.3:" in issues[0], issues


def test_a_window_past_the_run_cannot_be_measured(tmp_path: Path) -> None:
    path = _write(tmp_path, '      - {until: 1, check: "rms(e[0], start=1.5 s) < 1"}\n')
    (issue,) = _issues(path)
    assert "steps.0.expect.0" in issue and "cannot be measured" in issue


@pytest.mark.parametrize(
    ("item", "where", "message"),
    [
        ('{with: {gain: 1}, check: "rms(e[0]) < 1"}', "steps.0.expect.0.with.gain",
         "no control 'gain'"),
        ('{with: {kv: 500}, check: "rms(e[0]) < 1"}', "steps.0.expect.0.with.kv",
         "kv must be within"),
        ('{changes: [{at: 1, set: {kv: true}}], check: "rms(e[0]) < 1"}',
         "steps.0.expect.0.changes.0.set.kv", "kv"),
        ('{check: "rms(q_dot[0]) < 1"}', "steps.0.expect.0.check", "column 5:"),
        ('{check: "rms(e[0]) < 1", run: ghost}', "steps.0.expect.0.run", "'ghost' is not a run"),
    ],
)  # fmt: skip
def test_a_claim_written_wrong_is_a_located_error_before_anything_runs(
    tmp_path: Path, item: str, where: str, message: str
) -> None:
    path = _write(tmp_path, f"      - {item}\n")
    issues = _issues(path, self_test=False)
    assert len(issues) == 1 and f": {where}: " in issues[0] and message in issues[0], issues


def test_a_step_setting_that_is_not_a_control_is_located(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(LESSON.replace("{kv: 20}", "{kv: 20, ki: 3}") + '      - {check: "1 < 2"}\n')
    (issue,) = _issues(path, self_test=False)
    assert f"{path}:13: steps.0.settings.ki: no control 'ki'" in issue


def test_changes_out_of_order_or_after_the_run_are_refused_by_the_schema() -> None:
    for item, message in [
        ('{until: 2, changes: [{at: 1, set: {kv: 2}}, {at: 0.5, set: {kv: 3}}], check: "1 < 2"}',
         "changes must be in order of time"),
        ('{until: 1, changes: [{at: 1, set: {kv: 2}}], check: "1 < 2"}',
         "is not before until"),
    ]:  # fmt: skip
        with pytest.raises(LessonError) as info:
            parse_lesson(LESSON + f"      - {item}\n", "x.yaml")
        assert message in str(info.value)


def test_the_page_never_receives_the_claims() -> None:
    from adaptlab.server.page import Page
    from adaptlab.server.simulations import build_simulations

    lesson = parse_lesson(LESSON + '      - {check: "rms(e[0]) < 12345"}\n')
    sims = build_simulations(lesson.experiment, lesson.runs)
    hello = Page("claims", lesson, sims).hello(
        session="s", dt=0.001, frame_hz=30, plot_hz=60, state="playing", speed=1.0
    )
    step = hello["lesson"]["steps"][0]
    assert step["settings"] == {"kv": 20} and "expect" not in step
    assert "12345" not in repr(hello)


def test_on_is_a_key_not_a_yaml_boolean(tmp_path: Path) -> None:
    """YAML 1.1 reads ``on:`` as true; a lesson key keeps its text."""
    path = _write(tmp_path, '      - {on: lesson_values, check: "rms(e[0]) > 0"}\n')
    lesson = load_lesson(path)
    assert lesson.steps[0].expect[0].on == "lesson_values"
    assert _issues(path) == []
