"""The live plots and the numbers table in a real browser, against a real server.

What a student relies on: a plot keeps the whole run (t = 0 is still there after the
run has gone on), the sliding-window toggle follows the newest seconds, hovering reads
the values with their unit, a drag zooms and stays put while the run goes on, the
numbers table shows what the server's own run gives, the run legend hides a run on
every plot and tells the 3D view, a 15-rule plot names its curves and lets the student
pick some, and small values get tick labels that differ.

The server runs on a lessons directory of this module's own (``_LESSON``, plus copies of
two bundled lessons), so the numbers and windows tested here do not depend on what the
bundled lessons happen to declare today. Fixtures: tests/browser/test_lesson_page.py.
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.browser.test_lesson_page import (
    REPO,
    Server,
    Watched,
)

pytestmark = pytest.mark.browser

# Two runs, three plots (one with a 2 s window), one metric of each kind. 12 s: the
# run goes past the default 10 s window.
_LESSON = """
title: "Plots test: PD and the augmented NN on a step"
summary: "Fixture for tests/browser/test_plots.py; not shown to students."
paper: "000"
steps:
  - title: "Only step"
    text: "Watch the error."
experiment:
  system: two_link_arm
  reference: {kind: step, amplitude: [1.0, 1.0]}
  controllers:
    pd: {kind: pd}
    augmented_nn: {kind: nn, jump_nodes: 3}
  dt: 0.001
  duration: 12
  seed: 0
compare: [pd, augmented_nn]
plots:
  - {id: error, title: "Position error", signals: [e], unit: rad}
  - {id: error_window, title: "Position error, joint 2", signals: ["e[1]"], unit: rad, window: 2}
numbers:
  - {label: "RMS e2, whole run", signal: "e[1]", reduce: rms, unit: mrad}
  - {label: "RMS e2, last 2 s", signal: "e[1]", reduce: rms, last: 2, unit: mrad}
  - {label: "max |e1|", signal: "e[0]", reduce: max_abs, unit: rad}
  - {label: "e2 now", signal: "e[1]", reduce: final, unit: mrad, runs: [augmented_nn]}
"""
LESSON_ID = "plots_test"


def _copy_bundled(name: str, out: Path, extra_plots: list[dict] = ()) -> None:
    """A bundled lesson without its numbers table (so the "no numbers" case is known),
    with ``extra_plots`` added."""
    data = yaml.safe_load((REPO / "lessons" / f"{name}.yaml").read_text())
    data.pop("numbers", None)
    data["plots"] = list(data.get("plots", [])) + list(extra_plots)
    (out / f"{name}.yaml").write_text(yaml.safe_dump(data, sort_keys=False))


@pytest.fixture(scope="module")
def lessons_dir() -> Iterator[Path]:
    with tempfile.TemporaryDirectory(prefix="adaptlab-plots-") as tmp:
        lessons = Path(tmp) / "lessons"
        lessons.mkdir()
        (lessons / f"{LESSON_ID}.yaml").write_text(_LESSON)
        _copy_bundled("p003_inside_fuzzy", lessons)
        # The second bending mode alone: a few 1e-5 rad, the axis that read "0 / 0 / -0".
        mode2 = {"id": "mode2", "title": "Bending mode 2", "signals": ["q_f[1]"], "unit": "rad"}
        _copy_bundled("p002_pd_pid_nn", lessons, [mode2])
        yield lessons


@pytest.fixture(scope="module")
def base_url(lessons_dir: Path) -> Iterator[str]:
    server = Server(lessons=lessons_dir, data=lessons_dir.parent / "data").start()
    try:
        yield server.url
    finally:
        server.stop()


# --------------------------------------------------------------------------- helpers


def _open(w: Watched, base_url: str, lesson_id: str) -> dict:
    w.page.goto(f"{base_url}/lessons/{lesson_id}")
    w.page.wait_for_function("() => window.adaptlab && window.adaptlab.hellos >= 1")
    return w.page.evaluate("() => window.adaptlab.hello")


def _view(page, plot_id: str) -> dict:
    return page.evaluate(f"() => window.adaptlab.plots.view({json.dumps(plot_id)})")


def _play_until(page, t: float, speed: str = "10") -> None:
    page.locator("[data-testid=speed]").select_option(speed)
    page.locator("[data-testid=play]").click()
    page.wait_for_function(
        f"() => window.adaptlab.lastFrame && window.adaptlab.lastFrame.t >= {t}", timeout=60_000
    )


def _pause(page) -> None:
    page.locator("[data-testid=pause]").click()
    page.wait_for_function("() => window.adaptlab.lastFrame.state === 'paused'")
    # The pause's own frame carries the last samples: let the page draw them.
    page.wait_for_timeout(400)


def _plot(page, plot_id: str):
    return page.locator(f"[data-testid='plot-{plot_id}']")


def _hover(page, plot_id: str, fraction: float) -> str:
    """Move the mouse to ``fraction`` of the plot's width; the readout's text."""
    over = _plot(page, plot_id).locator(".u-over")
    over.scroll_into_view_if_needed()
    box = over.bounding_box()
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + box["width"] * fraction - 5, y)
    page.mouse.move(box["x"] + box["width"] * fraction, y, steps=2)
    readout = _plot(page, plot_id).locator("[data-role=hover]")
    readout.wait_for(state="visible")
    return readout.inner_text()


# --------------------------------------------------------------------------- tests


def test_a_plot_keeps_the_whole_run_and_toggles_a_sliding_window(
    watched: Watched, base_url: str
) -> None:
    page = watched.page
    hello = _open(watched, base_url, LESSON_ID)
    assert hello["lesson"]["plots"][1]["window"] == 2
    _play_until(page, 11.0)
    _pause(page)

    whole = _view(page, "error")
    assert whole["mode"] == "all" and whole["zoom"] is None
    assert whole["firstT"] == pytest.approx(0.0, abs=0.02), f"t = 0 was dropped: {whole}"
    assert whole["xMin"] == pytest.approx(0.0, abs=1e-9), f"the whole run starts at 0: {whole}"
    assert whole["xMax"] >= whole["lastT"] - 1e-6 >= 11.0 - 1e-6, whole

    # The lesson's window is the default of its plot; it follows the newest 2 s and
    # still keeps the run from t = 0 for the whole-run view.
    windowed = _view(page, "error_window")
    assert windowed["mode"] == "window"
    assert windowed["xMin"] == pytest.approx(windowed["lastT"] - 2.0, abs=0.02), windowed
    assert windowed["firstT"] == pytest.approx(0.0, abs=0.02), windowed
    whole_run = _plot(page, "error_window").locator("[data-role=window-all]")
    whole_run.click()
    assert _view(page, "error_window")["xMin"] == pytest.approx(0.0, abs=1e-9)
    assert whole_run.get_attribute("aria-pressed") == "true"

    # The other way round on the whole-run plot: the last 10 s (its default window).
    last = _plot(page, "error").locator("[data-role=window-last]")
    assert last.inner_text() == "last 10 s"
    last.click()
    now = _view(page, "error")
    assert now["mode"] == "window"
    assert now["xMin"] == pytest.approx(now["lastT"] - 10.0, abs=0.02), now

    # A reset (time back to 0) empties the plots.
    page.locator("[data-testid=reset]").click()
    page.wait_for_function("() => window.adaptlab.lastFrame.t < 1")
    page.wait_for_timeout(300)
    assert _view(page, "error")["rows"] < 100
    watched.assert_clean()


def test_hover_reads_values_and_a_zoom_stays_put_until_double_click(
    watched: Watched, base_url: str
) -> None:
    page = watched.page
    _open(watched, base_url, LESSON_ID)
    _play_until(page, 3.0, speed="1")

    text = _hover(page, "error", 0.1)
    lines = text.splitlines()
    assert lines[0].startswith("t = ") and lines[0].endswith(" s"), text
    # One readout per curve: 2 runs x 2 joints, each a number with the signal's unit.
    for name in ("PD: joint 1", "PD: joint 2", "augmented NN: joint 1", "augmented NN: joint 2"):
        assert name in text, f"{name!r} missing from the readout {text!r}"
    values = [line for line in lines if line.endswith(" rad")]
    assert len(values) == 4, text
    for line in values:
        float(line.removesuffix(" rad"))  # a number, not "NaN" or ""

    # Drag across 5-40 % of the 10 s axis (0.5-4 s): the time axis zooms on it. The run
    # must be past that first, or the zoom would reach beyond the data (a slow machine).
    page.wait_for_function("() => window.adaptlab.lastFrame.t >= 5", timeout=60_000)
    over = _plot(page, "error").locator(".u-over")
    box = over.bounding_box()
    y = box["y"] + box["height"] / 2
    page.mouse.move(box["x"] + box["width"] * 0.05, y)
    page.mouse.down()
    page.mouse.move(box["x"] + box["width"] * 0.4, y, steps=6)
    page.mouse.up()
    zoomed = _view(page, "error")
    assert zoomed["zoom"] is not None, zoomed
    assert 0 <= zoomed["xMin"] < zoomed["xMax"] < zoomed["lastT"], zoomed
    assert _plot(page, "error").locator("[data-role=unzoom]").is_visible()

    # The run goes on; the zoom does not move.
    frames = page.evaluate("() => window.adaptlab.framesReceived")
    page.wait_for_function(f"() => window.adaptlab.framesReceived > {frames} + 15")
    later = _view(page, "error")
    assert later["lastT"] > zoomed["lastT"]
    assert (later["xMin"], later["xMax"]) == (zoomed["xMin"], zoomed["xMax"]), (zoomed, later)

    # A double click returns to the live view (the whole run, growing).
    page.mouse.dblclick(box["x"] + box["width"] * 0.5, y)
    live = _view(page, "error")
    assert live["zoom"] is None and live["xMin"] == 0, live
    assert live["xMax"] >= later["lastT"], live
    watched.assert_clean()


def _reference(lessons_dir: Path, until: float) -> dict[str, dict[str, float]]:
    """The server's own run of the test lesson to ``until`` [s]: each metric per run,
    in the metric's unit, from every 1 kHz step (the page sees 100 Hz samples)."""
    from adaptlab.server.headless import run_headless
    from adaptlab.server.lesson import load_lesson

    lesson = load_lesson(lessons_dir / f"{LESSON_ID}.yaml")
    dt = lesson.experiment.dt
    results = run_headless(lesson.experiment, duration=until + dt)
    out: dict[str, dict[str, float]] = {}
    for run, result in results.items():
        keep = result.t <= until + dt / 2
        t, e = result.t[keep], result.signals["e"][keep]
        last2 = t >= t[-1] - 2.0 - 1e-9
        out[run] = {
            "RMS e2, whole run": 1e3 * float(np.sqrt(np.mean(e[:, 1] ** 2))),
            "RMS e2, last 2 s": 1e3 * float(np.sqrt(np.mean(e[last2, 1] ** 2))),
            "max |e1|": float(np.max(np.abs(e[:, 0]))),
            "e2 now": 1e3 * float(e[-1, 1]),
        }
    return out


def test_the_numbers_table_shows_the_servers_values_per_run(
    watched: Watched, base_url: str, lessons_dir: Path
) -> None:
    page = watched.page
    hello = _open(watched, base_url, LESSON_ID)
    table = page.locator("[data-testid=numbers-table]")
    assert table.is_visible()
    headers = table.locator("thead th[data-run]")
    assert [headers.nth(i).inner_text() for i in range(headers.count())] == [
        r["label"] for r in hello["runs"]
    ]
    _play_until(page, 6.0)
    _pause(page)
    shown = page.evaluate("() => window.adaptlab.plots.numbers.snapshot()")
    until = shown["t"]
    assert until >= 6.0 - 1e-9
    reference = _reference(lessons_dir, until)

    for i, row in enumerate(shown["rows"]):
        metric = hello["lesson"]["numbers"][i]
        assert set(row["values"]) == set(metric["runs"]), row
        for run, value in row["values"].items():
            truth = reference[run][row["label"]]
            # 100 Hz samples against every 1 kHz step: a few % at most.
            assert value == pytest.approx(truth, rel=0.03, abs=1e-3), (
                f"{row['label']} of {run} at t = {until:.2f} s: the page shows {value}, "
                f"the server's run gives {truth}"
            )
            cell = table.locator(f"td[data-metric='{i}'][data-run='{run}']")
            number, unit = cell.inner_text().split(" ")
            assert unit == metric["unit"], cell.inner_text()
            assert float(number) == pytest.approx(truth, rel=0.03, abs=1e-3), cell.inner_text()
            digits = number.lstrip("-").replace(".", "").lstrip("0")
            assert len(digits) >= 3 or "e" in number, f"3 significant digits: {number}"
    # A metric limited to one run leaves the other column empty.
    assert table.locator("td[data-metric='3'][data-run='pd']").inner_text() == ""

    # A reset starts every number again.
    page.locator("[data-testid=reset]").click()
    page.wait_for_function(
        "() => { const s = window.adaptlab.plots.numbers.snapshot();"
        " return s.t === null || s.t < 1; }"
    )
    watched.assert_clean()


def test_clicking_a_run_in_the_legend_hides_it_everywhere_and_tells_the_3d_view(
    watched: Watched, base_url: str
) -> None:
    page = watched.page
    hello = _open(watched, base_url, LESSON_ID)
    page.evaluate(
        "() => { window.__runEvents = [];"
        " window.addEventListener('adaptlab:run-visibility',"
        " (e) => window.__runEvents.push(e.detail)); }"
    )
    runs = [r["name"] for r in hello["runs"]]
    assert runs == ["pd", "augmented_nn"]
    toggle = page.locator("[data-testid=run-legend] li[data-run='pd'] button")
    toggle.click()
    assert page.evaluate("() => window.__runEvents") == [{"run": "pd", "visible": False}]
    assert toggle.get_attribute("aria-pressed") == "false"
    # Series order: run by run, column by column (pd's first).
    assert _view(page, "error")["shown"] == [False, False, True, True]
    assert _view(page, "error_window")["shown"] == [False, True]

    # The hover readout leaves the hidden run out.
    _play_until(page, 1.0)
    text = _hover(page, "error", 0.05)
    assert "PD" not in text and "augmented NN: joint 1" in text, text

    toggle.click()
    assert page.evaluate("() => window.__runEvents")[-1] == {"run": "pd", "visible": True}
    assert _view(page, "error")["shown"] == [True, True, True, True]
    watched.assert_clean()


def test_fifteen_rules_get_their_labels_a_palette_and_a_selector(
    watched: Watched, base_url: str
) -> None:
    page = watched.page
    hello = _open(watched, base_url, "p003_inside_fuzzy")
    plot = _plot(page, "xi")
    chips = plot.locator("[data-role=column]")
    labels = [chips.nth(i).inner_text() for i in range(chips.count())]
    assert labels == hello["signals"]["xi2"]["labels"] == [f"R{i}" for i in range(1, 16)]
    strokes = page.evaluate("() => window.adaptlab.plots.plot('xi').series.map((s) => s.stroke)")
    assert len(strokes) == 15 and len(set(strokes)) == 15, strokes

    # No numbers in this copy of the lesson: no table.
    assert page.locator("[data-testid=numbers]").is_hidden()

    # "none", then one rule: only that curve is drawn and read out.
    plot.locator("[data-role=columns-none]").click()
    assert _view(page, "xi")["shown"] == [False] * 15
    chips.nth(1).click()
    assert _view(page, "xi")["shown"] == [i == 1 for i in range(15)]
    _play_until(page, 1.0, speed="5")
    text = _hover(page, "xi", 0.5)
    assert "R2" in text and "R1\n" not in text and "R3" not in text, text
    plot.locator("[data-role=columns-all]").click()
    assert all(_view(page, "xi")["shown"])
    watched.assert_clean()


def test_small_values_get_tick_labels_that_differ(watched: Watched, base_url: str) -> None:
    page = watched.page
    _open(watched, base_url, "p002_pd_pid_nn")
    labels = page.evaluate(
        """async () => {
          const m = await import("/static/js/plot_format.js");
          return [m.tickValues(null, [-2e-5, -1e-5, -1e-21, 1e-5, 2e-5], 1, 0, 1e-5),
                  m.tickValues(null, [-0.0005, 0, 0.0005, 0.001], 1, 0, 0.0005),
                  m.tickValues(null, [0, 2.5, 5, 7.5], 1, 0, 2.5),
                  [0.0123456, 2.5e-5, -1234.5, 0.5].map((v) => m.formatSig(v))];
        }"""
    )
    assert labels[0] == ["-2e-5", "-1e-5", "0", "1e-5", "2e-5"]
    assert labels[1] == ["-0.0005", "0", "0.0005", "0.0010"]
    assert labels[2] == ["0", "2.5", "5.0", "7.5"]
    assert labels[3] == ["0.0123", "2.50e-5", "-1235", "0.500"]

    # On the live page: every plot's y ticks differ from each other, the bending mode too.
    _play_until(page, 2.0, speed="5")
    page.wait_for_timeout(300)
    ticks = page.evaluate(
        "() => Object.fromEntries(window.adaptlab.plots.plots"
        ".map((p) => [p.spec.id, p.chart.axes[1]._values]))"
    )
    assert "mode2" in ticks
    for plot_id, values in ticks.items():
        assert values and len(set(values)) == len(values), f"{plot_id}: tick labels {values}"
        assert "-0" not in values, f"{plot_id}: {values}"
    watched.assert_clean()


def test_a_long_run_stays_within_the_row_budget(watched: Watched, base_url: str) -> None:
    """An hour at 100 Hz cannot be kept whole: the buffer thins its old part (evenly),
    keeps t = 0 and keeps the recent window at full resolution."""
    page = watched.page
    _open(watched, base_url, LESSON_ID)
    out = page.evaluate(
        """async () => {
          const { PlotBuffer } = await import("/static/js/plot_buffer.js");
          const b = new PlotBuffer(2, 10, 2000);
          let peak = 0;
          for (let k = 0; k < 30000; k += 10) {  // 300 s at 100 Hz, in frames of 10 rows
            const ts = Array.from({ length: 10 }, (_, j) => (k + j) / 100);
            b.append(ts, [ts.map((t) => Math.sin(t)), ts.map((t) => 2 * t)]);
            peak = Math.max(peak, b.length);
          }
          const t = b.t, n = t.length;
          const recent = t.filter((x) => x >= t[n - 1] - 10);
          const oldSteps = new Set();
          for (let j = 1; j < n && t[j] < t[n - 1] - 40; j++) {
            oldSteps.add((t[j] - t[j - 1]).toFixed(4));
          }
          return { peak, n, first: t[0], last: t[n - 1], recent: recent.length,
                   oldSteps: [...oldSteps], y1ok: b.ys[1].every((y, j) => y === 2 * t[j]) };
        }"""
    )
    assert out["peak"] <= 2000 + 10, out
    assert out["first"] == 0 and out["last"] == pytest.approx(299.99), out
    assert out["recent"] >= 1000, f"the last 10 s lost resolution: {out}"
    assert len(out["oldSteps"]) == 1, f"the old part is not evenly spaced: {out}"
    assert out["y1ok"], "rows of different series were thinned differently"
    watched.assert_clean()
