"""An exported run (server/export.py) opened from disk in Debian's chromium with the
network cut off: the 3D view draws the run's robots, the plots hold the data, the time
slider scrubs (the time and the poses change), Play plays, each plot saves a PNG, and
nothing but the file itself is ever requested."""

from __future__ import annotations

import base64
import io
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from adaptlab.server.export import export_html
from adaptlab.server.lesson import load_lesson
from adaptlab.server.lesson_file import read_file
from adaptlab.server.runfile import record
from tests.browser.test_lesson_page import CHROMIUM, CHROMIUM_ARGS, playwright_sync
from tests.conftest import LESSONS

pytestmark = pytest.mark.browser

LESSON = LESSONS / "p000_jump_nodes.yaml"
LINK = ["adaptlab", "augmented_nn", "link2"]


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> Path:
    """3 s of paper 000's jump nodes, switched off at t = 1 s, as an HTML file."""
    lesson = load_lesson(LESSON)
    run = record(LESSON.stem, read_file(LESSON, str(LESSON)), lesson, until=3.0,
                 events=[{"row": 1000, "control": "jump_nodes", "value": 0}])  # fmt: skip
    out = tmp_path_factory.mktemp("export") / "run.html"
    out.write_text(export_html(run), encoding="utf-8")
    return out


@pytest.fixture(scope="module")
def offline_browser():
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)")
    with playwright_sync.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


class Opened:
    def __init__(self, page, requests: list[str], errors: list[str]) -> None:
        self.page, self.requests, self.errors = page, requests, errors

    def js(self, expression: str):
        return self.page.evaluate(expression)

    def wait_for(self, expression: str, timeout_s: float = 10.0) -> None:
        """Poll ``expression`` until it is true (``page.wait_for_function`` evaluates its
        predicate with eval, which the file's policy forbids, as it should)."""
        deadline = time.monotonic() + timeout_s
        while not self.page.evaluate(expression):
            assert time.monotonic() < deadline, f"not true within {timeout_s} s: {expression}"
            self.page.wait_for_timeout(50)


@pytest.fixture
def opened(offline_browser, exported: Path) -> Iterator[Opened]:
    context = offline_browser.new_context(viewport={"width": 1366, "height": 900},
                                          offline=True, accept_downloads=True)  # fmt: skip
    requests: list[str] = []
    errors: list[str] = []

    def only_the_file(route) -> None:
        requests.append(route.request.url)
        if route.request.url.startswith("file:"):
            route.continue_()
        else:
            route.abort()

    context.route("**/*", only_the_file)
    page = context.new_page()
    page.set_default_timeout(20_000)
    page.on("console", lambda m: m.type == "error" and errors.append(m.text))
    page.on("pageerror", lambda e: errors.append(f"uncaught: {e}"))
    page.goto(exported.as_uri())
    opened = Opened(page, requests, errors)
    opened.wait_for("window.adaptlabExport !== undefined")
    try:
        yield opened
    finally:
        context.close()


def _saturated_pixels(png: bytes) -> int:
    """Pixels of a clearly coloured (not grey) shade: the runs' robots, not the floor."""
    from PIL import Image

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)
    return int((rgb.max(axis=2) - rgb.min(axis=2) > 60).sum())


def test_the_file_opens_offline_and_draws_the_run(opened: Opened, exported: Path) -> None:
    page = opened.page
    title = page.locator("[data-testid=title]").inner_text()
    assert title == "Jump nodes: learning the friction jump"
    assert "Jump nodes per joint" in page.locator("[data-testid=changes]").inner_text()
    # The 3D view: the runs' bodies are in the viewer's scene tree, and drawn.
    for run in ("augmented_nn", "standard_nn"):
        found = opened.js(f"Boolean(window.adaptlabExport.viewer.viewer.scene_tree"
                          f".find(['adaptlab', '{run}', 'link2']).object)")  # fmt: skip
        assert found, f"{run}'s link2 is not in the 3D scene"
    page.wait_for_timeout(300)  # meshcat renders on the next animation frame
    drawn = _saturated_pixels(page.locator("[data-testid=viewer]").screenshot())
    assert drawn > 500, f"the 3D view shows {drawn} coloured pixels: no robot drawn"
    # The plots hold the whole run (the page opens at its end).
    lengths = opened.js("window.adaptlabExport.panel.plots.map((p) => p.chart.data[1].length)")
    assert len(lengths) == 5 and min(lengths) == 300, lengths
    assert opened.requests == [exported.as_uri()], f"requests besides the file: {opened.requests}"
    assert not opened.errors, opened.errors


def test_the_slider_scrubs_time_poses_and_plots(opened: Opened) -> None:
    page = opened.page
    path = "/" + "/".join(LINK)
    # The drawn pose of link2 is the file's pose at the slider's frame (meshcat applies a
    # transform on its next animation frame, hence the polling).
    drawn_is_frame = (
        "((k) => { const x = window.adaptlabExport;"
        f" const m = x.viewer.viewer.scene_tree.find({LINK}).object.matrix.elements;"
        f" const a = x.data.frames.poses['{path}'].slice(12 * k, 12 * k + 12);"
        " return [0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14].every((j, i) =>"
        " Math.abs(m[j] - a[i]) < 1e-6); })"
    )
    frames = opened.js("window.adaptlabExport.data.frames.t.length")
    opened.wait_for(f"{drawn_is_frame}({frames - 1})")
    for frame in (15, 30, 75):
        page.locator("[data-testid=scrub]").fill(str(frame))
        state = opened.js("window.adaptlabExport.state()")
        assert state["frame"] == frame and abs(state["t"] - frame / 30) < 1e-9
        assert page.locator("[data-testid=sim-time]").inner_text() == f"t = {frame / 30:.2f} s"
        opened.wait_for(f"{drawn_is_frame}({frame})")
    poses = opened.js(f"[15, 30].map((k) => window.adaptlabExport.data.frames.poses['{path}']"
                      ".slice(12 * k + 9, 12 * k + 12))")  # fmt: skip
    moved = max(abs(a - b) for a, b in zip(*poses, strict=True))
    assert moved > 0.01, f"link2 moved {moved} m between t = 0.5 s and 1 s: no animation"
    page.locator("[data-testid=scrub]").fill("15")
    page.wait_for_timeout(100)  # the plots redraw on the next animation frame
    lengths = opened.js("window.adaptlabExport.panel.plots.map((p) => p.chart.data[1].length)")
    assert set(lengths) == {51}, f"the plots should hold t = 0..0.5 s (51 samples): {lengths}"
    assert not opened.errors, opened.errors


def test_play_runs_from_the_start(opened: Opened) -> None:
    page = opened.page
    page.locator("[data-testid=play]").click()  # at the end: plays again from t = 0
    opened.wait_for("window.adaptlabExport.state().t > 0.3")
    state = opened.js("window.adaptlabExport.state()")
    assert state["playing"] and state["t"] < 3.0
    page.locator("[data-testid=pause]").click()
    t = opened.js("window.adaptlabExport.state().t")
    page.wait_for_timeout(200)
    assert opened.js("window.adaptlabExport.state().t") == t, "Pause did not stop the playback"


def test_each_plot_saves_a_png(opened: Opened) -> None:
    page = opened.page
    buttons = page.locator("[data-role=png]")
    assert buttons.count() == 5
    with page.expect_download() as download:
        buttons.first.click()
    assert download.value.suggested_filename == "p000_jump_nodes-error.png"
    url = opened.js("window.adaptlabExport.png('error')")
    assert url.startswith("data:image/png;base64,")
    png = base64.b64decode(url.split(",", 1)[1])
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and _saturated_pixels(png) > 200, "an empty plot image"
    assert not opened.errors, opened.errors
