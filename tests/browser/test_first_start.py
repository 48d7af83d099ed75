"""A first start on a machine whose compile cache is empty (server/warmup.py).

The server must answer HTTP while it compiles, print a progress line per system, and a
lesson page opened meanwhile must say that the simulation is being prepared, then start
by itself. The real server, with ``NUMBA_CACHE_DIR`` pointing at an empty directory, so
numba compiles every kernel as on a fresh machine (about 40 s for the two systems here).
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest

from tests.browser.test_lesson_page import Server, Watched, _get_json

REPO = Path(__file__).resolve().parents[2]
LESSONS = ("p000_step", "p004_self_motion")  # the first system compiled, and the slowest

pytestmark = [pytest.mark.browser, pytest.mark.slow]


def test_a_page_opened_while_its_system_compiles_says_so_and_then_runs(
    browser, tmp_path: Path
) -> None:
    lessons = tmp_path / "lessons"
    lessons.mkdir()
    for name in LESSONS:
        shutil.copy(REPO / "lessons" / f"{name}.yaml", lessons)
    server = Server(lessons=lessons, data=tmp_path / "data",
                    env={"NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")})  # fmt: skip
    server.start(compiled=False)
    try:
        status = _get_json(f"{server.url}/api/status")
        assert "mobile_manipulator" in status["compiling"], (
            f"the compile should still be running: {status}\n{server.output()}"
        )
        began = time.monotonic()
        assert len(_get_json(f"{server.url}/api/lessons")) == len(LESSONS)
        assert time.monotonic() - began < 5.0, "HTTP must answer while the core compiles"

        context = browser.new_context()
        try:
            page = context.new_page()
            watched = Watched(page)
            page.goto(f"{server.url}/lessons/p004_self_motion")
            status_line = page.locator("[data-testid=status]")
            status_line.filter(has_text="Preparing the simulation").wait_for(timeout=30_000)
            preparing = page.evaluate("window.adaptlab.preparing")
            assert preparing["system"] == "mobile_manipulator" and preparing["seconds"] >= 1
            assert page.evaluate("window.adaptlab.hellos") == 0
            page.wait_for_function("() => window.adaptlab.framesReceived > 5", timeout=240_000)
            assert "Preparing" not in status_line.inner_text()
            assert page.evaluate("window.adaptlab.preparing") is None
            watched.assert_clean()
        finally:
            context.close()
        deadline = time.monotonic() + 120
        while _get_json(f"{server.url}/api/status")["compiling"]:
            assert time.monotonic() < deadline, server.output()
            time.sleep(0.5)
        output = server.output()
        assert "simulation core: mobile_manipulator ready in" in output, output
        assert "simulation core: two_link_arm ready in" in output, output
        assert "adaptlab: simulation core ready" in output, output
    finally:
        server.stop()
