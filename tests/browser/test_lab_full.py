"""A full lab (server/capacity.py) as a student sees it: the page says the lab is full,
how many are working and what to do, retries by itself, and gets in once a place is
free. Two real servers: one to measure what a session of the lesson costs, one whose
capacity holds one such session and not two."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from tests.browser.test_lesson_page import Server, Watched, _get_json

REPO = Path(__file__).resolve().parents[2]
LESSON = "p000_step"

pytestmark = pytest.mark.browser


def test_a_student_past_capacity_is_told_the_lab_is_full_and_gets_in_later(
    browser, tmp_path: Path
) -> None:
    lessons = tmp_path / "lessons"
    lessons.mkdir()
    shutil.copy(REPO / "lessons" / f"{LESSON}.yaml", lessons)
    measuring = Server(lessons=lessons, data=tmp_path / "data-1").start()
    try:
        per_session = _get_json(f"{measuring.url}/api/status")["capacity"]["lesson_se"][LESSON]
    finally:
        measuring.stop()

    server = Server(lessons=lessons, data=tmp_path / "data-2",
                    env={"ADAPTLAB_CAPACITY": str(1.5 * per_session)}).start()  # fmt: skip
    try:
        first_context, second_context = browser.new_context(), browser.new_context()
        first = first_context.new_page()
        first.goto(f"{server.url}/lessons/{LESSON}")
        first.wait_for_function("() => window.adaptlab.framesReceived > 5")

        second = second_context.new_page()
        watched = Watched(second)
        second.goto(f"{server.url}/lessons/{LESSON}")
        status = second.locator("[data-testid=status]")
        status.filter(has_text="The lab is full: 1 student is working").wait_for()
        assert "ask your instructor" in status.inner_text()
        status.filter(has_text="This page tries again in").wait_for()
        assert second.evaluate("window.adaptlab.hellos") == 0

        first_context.close()  # the first student leaves: a place is free
        second.wait_for_function("() => window.adaptlab.framesReceived > 5", timeout=30_000)
        assert "full" not in status.inner_text()
        # The refusal is an error message on the socket, not a failed request.
        watched.assert_clean()
        second_context.close()
    finally:
        server.stop()
