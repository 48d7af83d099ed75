"""A student does an exercise in a real browser against a real server.

Debian's chromium drives the jump-nodes lesson as a student would: give a name, fail a
check, open a hint, change the controls, reset, pass; reload and still see the pass;
the catalogue counts it. The server (started by the fixtures of test_lesson_page, with
its data in a fresh temporary directory) grades everything; the page only shows.
"""

from __future__ import annotations

import pytest

from tests.browser.test_lesson_page import Watched

pytestmark = pytest.mark.browser

LESSON = "p000_jump_nodes"
TASK = "become_standard"


def _hello_exercise(page) -> dict:
    page.wait_for_function("() => window.adaptlab && window.adaptlab.hellos >= 1")
    return page.evaluate("() => window.adaptlab.hello.exercise")


def _to_step_of_task(page) -> None:
    card = page.locator(f"[data-testid=task-{TASK}]")
    for _ in range(10):
        if card.count():
            return
        page.locator("[data-role=step-next]").click()
    raise AssertionError(f"no step shows the task {TASK}")


def test_a_student_fails_gets_a_hint_changes_the_controls_and_passes(
    watched: Watched,
    base_url: str,
) -> None:
    page = watched.page
    page.goto(f"{base_url}/lessons/{LESSON}")
    assert _hello_exercise(page)["saved"] is False

    # Give a name once: the page reloads as that student.
    page.locator("[data-testid=join-form] input[name=display_name]").fill("Ada Lovelace")
    page.locator("[data-testid=join-form] button[type=submit]").click()
    page.wait_for_selector("[data-testid=student-name]")
    exercise = _hello_exercise(page)
    assert exercise["student"] == "Ada Lovelace" and exercise["saved"] is True

    # Fail: the defaults are the augmented NN, not the standard one. Before t = 5 s the
    # server only says when to check; at 5 s it checks by itself; then the student asks.
    page.locator("[data-testid=speed]").select_option("10")
    _to_step_of_task(page)
    card = page.locator(f"[data-testid=task-{TASK}]")
    assert "not passed yet" in card.locator("[data-role=badge]").inner_text()
    page.wait_for_function(
        "() => window.adaptlab.results.some((r) => r.task === 'become_standard' && r.auto)",
        timeout=30_000,
    )
    card.locator("[data-role=check]").click()
    verdict = card.locator("[data-role=verdict]")
    page.wait_for_function(
        "() => window.adaptlab.results.filter((r) => r.task === 'become_standard').length >= 2"
    )
    assert verdict.inner_text().startswith("Not yet.")
    assert "goal < 1 urad" in verdict.inner_text()

    # The failed check unlocked a hint; open it.
    hint_button = card.locator("[data-role=hint]")
    assert hint_button.is_enabled()
    hint_button.click()
    card.locator("[data-testid=hint]").first.wait_for()
    assert "controls" in card.locator("[data-testid=hint]").first.inner_text()

    # Do what the hint says: no jump nodes, no fast bias row, reset, let it run fast.
    slider = page.locator("[data-control=jump_nodes] [data-control-input]")
    slider.focus()
    page.keyboard.press("Home")
    page.locator("[data-control=fast_bias] [data-control-input]").click()
    page.wait_for_function(
        "() => ['jump_nodes', 'fast_bias'].every((id) => window.adaptlab.acks.some("
        "(a) => a.id === id && (a.value === 0 || a.value === false)))",
        timeout=10_000,
    )
    page.locator("[data-testid=reset]").click()
    page.wait_for_function(
        "() => window.adaptlab.results.some((r) => r.task === 'become_standard' && r.passed)",
        timeout=30_000,
    )
    assert verdict.inner_text().startswith("Checked by the server")
    assert "Passed." in verdict.inner_text()
    assert "passed ✓" in card.locator("[data-role=badge]").inner_text()

    # A reload keeps it: the pass is the server's, stored in its database.
    page.reload()
    exercise = _hello_exercise(page)
    assert exercise["tasks"][TASK]["passed"] is True
    _to_step_of_task(page)
    assert "passed ✓" in page.locator(f"[data-testid=task-{TASK}] [data-role=badge]").inner_text()

    # The catalogue shows the student's progress.
    page.goto(f"{base_url}/")
    progress = page.locator(f"[data-lesson={LESSON}] [data-testid=progress]")
    progress.wait_for()
    assert progress.inner_text() == f"1 of {len(exercise['tasks'])} tasks passed"
    assert "Ada Lovelace" in page.locator("[data-testid=student-name]").inner_text()
    watched.assert_clean()
