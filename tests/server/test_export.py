"""The export of a run file (server/export.py): one HTML page holding the lesson's title,
the run's changes and its data, small, loading nothing from anywhere; the same signals
as the replay, bit for bit; ``adaptlab export --out x.csv`` equal to ``adaptlab replay
--out``; ``POST /api/export``."""

from __future__ import annotations

import json
import re
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from adaptlab.server.cli import main
from adaptlab.server.export import (
    CSP,
    MAX_ROUTE_SECONDS,
    PLOT_HZ,
    bundle_modules,
    compact_json,
    export_html,
    record_frames,
)
from adaptlab.server.lesson import load_lesson
from adaptlab.server.lesson_file import read_file
from adaptlab.server.runfile import RunFile, record, replay
from tests.conftest import LESSONS

LESSON = LESSONS / "p000_jump_nodes.yaml"
SECONDS = 2.0


def _run(seconds: float, events: list[dict] | None = None) -> RunFile:
    lesson = load_lesson(LESSON)
    default = [{"row": round(1.0 / float(lesson.experiment.dt)), "control": "jump_nodes",
                "value": 0}]  # fmt: skip
    return record(LESSON.stem, read_file(LESSON, str(LESSON)), lesson, until=seconds,
                  events=default if events is None else events)  # fmt: skip


@pytest.fixture(scope="module")
def run() -> RunFile:
    """Paper 000's jump nodes for 2 s, the jump nodes switched off at t = 1 s."""
    return _run(SECONDS)


@pytest.fixture(scope="module")
def page(run: RunFile) -> str:
    return export_html(run)


def _data(page: str) -> dict:
    found = re.search(r'<script type="application/json" id="adaptlab-run">(.*?)</script>',
                      page, re.S)  # fmt: skip
    assert found, "the page has no run data"
    return json.loads(found.group(1))


def test_page_holds_the_title_the_changes_and_the_data(run: RunFile, page: str) -> None:
    assert run.lesson is not None
    title = run.lesson.title
    assert f"<h1 data-role=\"title\" data-testid=\"title\">{title}</h1>" in page
    data = _data(page)
    assert data["changes"] == [{"t": 1.0, "label": "Jump nodes per joint", "value": 0, "unit": ""}]
    assert [r["name"] for r in data["hello"]["runs"]] == ["augmented_nn", "standard_nn"]
    samples = data["samples"]
    assert len(samples["t"]) == round(SECONDS * PLOT_HZ), "plot samples are at 100 Hz"
    for plot in data["hello"]["lesson"]["plots"]:
        for signal in plot["signals"]:
            name = signal.split("[")[0]
            assert len(samples["augmented_nn"][name][0]) == len(samples["t"]), signal
    frames = data["frames"]
    assert len(frames["t"]) == round(SECONDS * 30) + 1, "a pose every 1/30 s, t = 0 included"
    moving = [p for p in frames["poses"] if p not in frames["static"]]
    assert "/adaptlab/augmented_nn/link2" in moving
    assert "/adaptlab/augmented_nn/pedestal" in frames["static"]
    assert all(len(frames["poses"][p]) == 12 * len(frames["t"]) for p in moving)
    link = np.reshape(frames["poses"]["/adaptlab/augmented_nn/link2"], (-1, 12))
    assert np.ptp(link[:, 9:], axis=0).max() > 0.05, "the arm's second link does not move"
    assert data["scene"]["commands"] and data["scene"]["trails"]


def test_page_numbers_are_the_replay_rounded_to_float32_precision(run: RunFile, page: str) -> None:
    replayed = replay(run)
    every = round(1.0 / (PLOT_HZ * run.dt))
    data = _data(page)
    for name, result in replayed.items():
        for signal, columns in data["samples"][name].items():
            want = result.signals[signal][::every].T
            np.testing.assert_allclose(np.asarray(columns), want, rtol=1e-6, atol=1e-30,
                                       err_msg=f"{name}.{signal}: not the replay's")


def test_regenerated_signals_equal_the_replay_bit_for_bit(run: RunFile) -> None:
    """Stepped frame by frame, the runs are the replay's runs (same numbers exactly)."""
    recording, _, _ = record_frames(run, fps=30.0)
    replayed = replay(run)
    every = round(1.0 / (PLOT_HZ * run.dt))
    np.testing.assert_array_equal(recording.sample_t, replayed["augmented_nn"].t[::every])
    for name, signals in recording.samples.items():
        for signal, values in signals.items():
            np.testing.assert_array_equal(values, replayed[name].signals[signal][::every],
                                          err_msg=f"{name}.{signal}")  # fmt: skip


class _Loads(HTMLParser):
    """Every attribute that would make a browser fetch something."""

    FETCHING = {"src", "href", "action", "formaction", "poster", "data", "srcset", "background"}

    def __init__(self) -> None:
        super().__init__()
        self.loads: list[str] = []
        self.csp: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        values = dict(attrs)
        if tag == "meta" and (values.get("http-equiv") or "").lower() == "content-security-policy":
            self.csp.append(values.get("content") or "")
        for key, value in attrs:
            if key in self.FETCHING and value is not None and not value.startswith(("data:", "#")):
                self.loads.append(f"<{tag} {key}={value!r}>")


def test_page_loads_nothing_from_anywhere(page: str) -> None:
    parser = _Loads()
    parser.feed(page)
    assert parser.loads == [], f"the page would fetch: {parser.loads}"
    assert parser.csp == [CSP] and "default-src 'none'" in CSP and "connect-src 'none'" in CSP
    # http(s) URLs may appear in text (licences, XML namespaces); none may be loaded.
    loading = re.findall(r"""(?:\b(?:src|href|action)\s*=\s*["']?|url\(\s*["']?"""
                         r"""|@import\s+["']?|\bimport\s*\(\s*["']|\bfetch\(\s*["'])"""
                         r"""(?:https?:)?//""", page)  # fmt: skip
    assert loading == [], f"the page would load from the network: {loading}"
    assert "<script src" not in page and "<link" not in page


def test_a_20_s_run_of_paper_000_is_at_most_3_mb(tmp_path: Path, capsys) -> None:
    run_file = tmp_path / "run.json"
    run_file.write_text(_run(20.0).dumps())
    out = tmp_path / "run.html"
    assert main(["export", str(run_file), "--out", str(out)]) == 0
    size = out.stat().st_size
    assert size <= 3_000_000, f"{size / 1e6:.2f} MB"
    printed = capsys.readouterr().out
    wrote = rf"wrote {re.escape(str(out))} \({size / 1e6:.2f} MB\) in \d+\.\d s\n"
    assert re.fullmatch(wrote, printed), printed


@pytest.mark.parametrize("suffix", [".csv", ".json"])
def test_signals_are_what_replay_writes(run: RunFile, tmp_path: Path, suffix: str) -> None:
    run_file = tmp_path / "run.json"
    run_file.write_text(run.dumps())
    exported, replayed = tmp_path / f"export{suffix}", tmp_path / f"replay{suffix}"
    assert main(["export", str(run_file), "--out", str(exported)]) == 0
    assert main(["replay", str(run_file), "--out", str(replayed)]) == 0
    assert exported.read_bytes() == replayed.read_bytes()
    if suffix == ".csv":
        header = exported.read_text().splitlines()[0]
        assert header.startswith("t [s],augmented_nn.") and "[rad]" in header


def test_cli_refuses_an_unknown_suffix_and_a_bad_run_file(run: RunFile, tmp_path: Path,
                                                          capsys) -> None:  # fmt: skip
    run_file = tmp_path / "run.json"
    run_file.write_text(run.dumps())
    assert main(["export", str(run_file), "--out", str(tmp_path / "run.pdf")]) == 1
    assert "expected a .html, .csv or .json file name" in capsys.readouterr().err
    bad = tmp_path / "bad.json"
    bad.write_text(run.dumps().replace('"adaptlab-run/1"', '"adaptlab-run/9"'))
    assert main(["export", str(bad), "--out", str(tmp_path / "x.html")]) == 1
    assert "format: expected 'adaptlab-run/1'" in capsys.readouterr().err
    assert not (tmp_path / "x.html").exists()


def test_text_that_would_close_a_script_stays_inside_it(run: RunFile) -> None:
    """A lesson text with ``</script>`` or ``<!--`` cannot end the page's data early."""
    from adaptlab.server.export import _json_safe

    hostile = {"text": "</script><script>alert(1)</script><!--", "x": np.array([1.5, -2e-7])}
    text = _json_safe(compact_json(hostile))
    assert "<" not in text
    assert json.loads(text) == {"text": hostile["text"], "x": [1.5, -2e-7]}


def test_compact_json_refuses_non_finite_numbers() -> None:
    with pytest.raises(ValueError, match="non-finite"):
        compact_json({"samples": np.array([1.0, np.nan])})


def test_bundle_refuses_an_import_or_export_it_does_not_know() -> None:
    with pytest.raises(ValueError, match=r"a\.js:2: an import or export"):
        bundle_modules([("a.js", "const x = 1;\nexport default x;\n")])
    with pytest.raises(ValueError, match="default import 'three'"):
        bundle_modules([("a.js", 'import three from "/vendor/three.js";\n')])
    a = "export const one = 1;\nexport function two() { return 2; }\n"
    b = 'import { one, two as deux } from "./a.js";\nexport class C { v() { return 3; } }\n'
    script = bundle_modules([("js/a.js", a), ("b.js", b)])
    assert '__modules["a.js"]' in script and "return { one, two };" in script
    assert 'const { one, two: deux } = __module("a.js", "b.js");' in script


# -- POST /api/export ---------------------------------------------------------------------
def test_post_a_run_file_downloads_its_page(make_client, run: RunFile) -> None:
    client = make_client()
    res = client.post("/api/export", content=run.dumps().encode())
    assert res.status_code == 200, res.text[:500]
    assert res.headers["content-type"].startswith("text/html")
    assert res.headers["content-disposition"] == 'attachment; filename="p000_jump_nodes-run.html"'
    assert _data(res.text)["changes"][0]["label"] == "Jump nodes per joint"


def test_post_a_bad_run_file_says_where(make_client, run: RunFile) -> None:
    client = make_client()
    res = client.post("/api/export", content=b"{not json")
    assert res.status_code == 422
    assert res.json()["detail"]["problems"][0].startswith("(file): not JSON")
    body = json.loads(run.dumps())
    body["events"][0]["value"] = 99
    res = client.post("/api/export", content=json.dumps(body).encode())
    assert res.status_code == 422
    assert any(p.startswith("events.0.value: jump_nodes must be within 0.0..4.0")
               for p in res.json()["detail"]["problems"])  # fmt: skip


def test_post_refuses_a_run_too_long_for_the_server(make_client) -> None:
    client = make_client()
    long_run = _run(MAX_ROUTE_SECONDS + 1, events=[])
    res = client.post("/api/export", content=long_run.dumps().encode())
    assert res.status_code == 413
    assert "adaptlab export" in res.json()["detail"]
