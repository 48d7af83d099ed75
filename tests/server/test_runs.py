"""Runs on the page (server/runs.py, the session's ``run_log`` and ``restore``): storing
a run file or a page's run log, reading it back, its short link; hostile bodies; and a
restored session whose plot samples are a headless replay's, bit for bit."""

from __future__ import annotations

import hashlib
import json
import re
import time
from pathlib import Path

import numpy as np
import pytest

from adaptlab.server import runs
from adaptlab.server.lesson import load_lesson
from adaptlab.server.runfile import MAX_FILE_BYTES, record, replay
from tests.server.support import FIXTURE_LESSON, LESSON_ID

TEXT = FIXTURE_LESSON.read_text(encoding="utf-8")
LESSON = load_lesson(FIXTURE_LESSON)
DT = float(LESSON.experiment.dt)
EVENTS = [{"row": 300, "control": "kv", "value": 60},
          {"row": 700, "control": "learning_rate", "value": 50}]  # fmt: skip
UNTIL = 1.2  # [s] the recorded runs' end


def run_text(text: str = TEXT, lesson_id: str = LESSON_ID, until: float = UNTIL) -> str:
    return record(lesson_id, text, load_lesson_text(text), until=until, events=EVENTS).dumps()


def load_lesson_text(text: str):
    from adaptlab.server.lesson import parse_lesson

    return parse_lesson(text, "<test>")


@pytest.fixture
def client(make_client, tmp_path: Path):
    return make_client(data_dir=tmp_path / "data")


def post(client, body: str | bytes | dict):
    data = json.dumps(body) if isinstance(body, dict) else body
    return client.post("/api/runs", content=data, headers={"content-type": "application/json"})


# -- the routes ----------------------------------------------------------------------------
def test_a_stored_run_file_reads_back_and_its_link_opens_its_lesson(client, tmp_path) -> None:
    answer = post(client, run_text())
    assert answer.status_code == 201, answer.text
    run_id = answer.json()["id"]
    assert re.fullmatch(r"[0-9a-f]{16}", run_id) and answer.json()["lesson"] == LESSON_ID
    stored = tmp_path / "data" / "runs" / f"{run_id}.json"
    assert hashlib.sha256(stored.read_bytes()).hexdigest()[:16] == run_id

    again = post(client, run_text())
    assert again.json()["id"] == run_id  # the same run, the same id, one file
    assert len(list((tmp_path / "data" / "runs").glob("*.json"))) == 1

    got = client.get(f"/api/runs/{run_id}")
    assert got.status_code == 200 and "content-disposition" not in got.headers
    assert got.json()["events"][0]["control"] == "kv" and got.json()["end"]["row"] == 1200
    download = client.get(f"/api/runs/{run_id}?download=1")
    assert download.headers["content-disposition"] == f'attachment; filename="{LESSON_ID}-run.json"'

    link = client.get(f"/runs/{run_id}", follow_redirects=False)
    assert link.status_code == 303
    assert link.headers["location"] == f"/lessons/{LESSON_ID}?run={run_id}"


def test_unknown_runs_are_404(client) -> None:
    for path in ("/api/runs/0123456789abcdef", "/api/runs/..%2F..%2Fetc", "/runs/0123456789abcdef",
                 "/api/runs/NOTANID"):  # fmt: skip
        assert client.get(path, follow_redirects=False).status_code == 404, path


def test_a_run_log_is_completed_with_the_lesson_text_while_it_is_the_same(client) -> None:
    log = {"type": "run_log", "lesson_id": LESSON_ID,
           "lesson_sha256": hashlib.sha256(FIXTURE_LESSON.read_bytes()).hexdigest(),
           "variant_seed": None, "initial": {"kv": 30}, "events": EVENTS, "dt": DT,
           "end_row": 1200}  # fmt: skip
    answer = post(client, log)
    assert answer.status_code == 201, answer.text
    stored = client.get(f"/api/runs/{answer.json()['id']}").json()
    assert stored["lesson"]["text"] == TEXT and stored["initial"]["kv"] == 30
    assert [e["row"] for e in stored["events"]] == [300, 700]

    changed = post(client, {**log, "lesson_sha256": "0" * 64})
    assert changed.status_code == 409 and "the lesson has changed" in changed.json()["detail"]
    assert post(client, {**log, "lesson_id": "no_such_lesson"}).status_code == 404
    bad = post(client, {**log, "events": [{"row": 5, "control": "kv", "value": 900}]})
    assert bad.status_code == 422
    assert [p["where"] for p in bad.json()["problems"]] == ["events.0.value"]


@pytest.mark.parametrize(
    ("body", "where"),
    [
        (b"{not json", "(file)"),
        (b"[1, 2]", "(top)"),
        (json.dumps({**json.loads(run_text()), "end": {"row": 10}}).encode(), "end.row"),
        (json.dumps({**json.loads(run_text()), "initial": {"kv": "lots"}}).encode(), "initial.kv"),
    ],
)
def test_a_hostile_run_file_is_422_with_located_problems(client, body, where) -> None:
    answer = post(client, body)
    assert answer.status_code == 422, answer.text
    assert where in [p["where"] for p in answer.json()["problems"]]


def test_a_body_over_the_limit_is_413_before_it_is_read(client) -> None:
    answer = post(client, b" " * (MAX_FILE_BYTES + 1))
    assert answer.status_code == 413


def test_a_flood_is_429_and_the_store_keeps_the_newest(client, tmp_path) -> None:
    from adaptlab.server.app import create_app

    settings = client.app.state.settings.model_copy(
        update={"max_stored_runs": 2, "runs_per_minute": 4})
    app = create_app(settings)
    from fastapi.testclient import TestClient

    with TestClient(app) as mine:
        ids = [post(mine, run_text(until=0.8 + 0.1 * i)).json()["id"] for i in range(4)]
        assert post(mine, run_text(until=1.5)).status_code == 429
    kept = {p.stem for p in (tmp_path / "data" / "runs").glob("*.json")}
    assert kept == set(ids[-2:])  # the oldest dropped first


# -- the session ---------------------------------------------------------------------------
def restore(socket, run_id: str) -> tuple[list[dict], dict, dict, list[dict]]:
    """Send restore; (the run_samples messages, restored, the frame after it, every
    message up to that frame: the outbox sends its frame after the other messages)."""
    socket.send({"type": "restore", "run": run_id})
    pieces, seen, restored = [], [], None
    while True:
        message = socket.recv(timeout=20)
        seen.append(message)
        if message["type"] == "error":
            raise AssertionError(message)
        if message["type"] == "run_samples":
            pieces.append(message)
        if message["type"] == "restored":
            restored = message
        if message["type"] == "frame" and restored is not None:
            return pieces, restored, message, seen


def test_the_restored_runs_samples_are_a_headless_replays_bit_for_bit(client, connect) -> None:
    run_id = post(client, run_text()).json()["id"]
    socket = connect(client)
    hello = socket.recv_until("hello")
    socket.send({"type": "speed", "value": 10})
    socket.send({"type": "set", "id": "kv", "value": 150})  # moved away: restore undoes it
    socket.collect("frame", 5)
    pieces, restored, frame, seen = restore(socket, run_id)
    assert restored["t"] == pytest.approx(UNTIL, abs=1e-12)
    assert frame["t"] == pytest.approx(UNTIL, abs=1e-12) and frame["state"] == "paused"

    replayed = replay(runs.parse_run_file(run_text(), "run.json"))
    every = round(1.0 / (100.0 * DT))  # plot_hz 100
    ts = np.concatenate([p["samples"]["t"] for p in pieces])
    assert np.array_equal(ts, replayed["pd"].t[::every])
    for run in hello["runs"]:
        name = run["name"]
        for signal in pieces[0]["samples"][name]:
            sent = np.concatenate([np.asarray(p["samples"][name][signal]) for p in pieces], axis=1)
            assert np.array_equal(sent, replayed[name].signals[signal][::every].T), (name, signal)

    # The exercise goes on with the restored run: its log is the file's, its initial
    # values the lesson's (the student's kv = 150 before the restore is undone).
    log = next(m for m in seen[seen.index(restored):] if m["type"] == "run_log")
    assert log["events"] == EVENTS
    assert log["initial"]["kv"] == next(c["value"] for c in hello["lesson"]["controls"]
                                        if c["id"] == "kv")  # fmt: skip
    # A play continues from the restored t.
    socket.send({"type": "play"})
    later = socket.recv_until("frame")
    assert later["t"] >= UNTIL and later["state"] == "playing"


def test_the_session_sends_its_run_log_after_a_reset_and_a_change(client, connect) -> None:
    socket = connect(client)
    first = socket.recv_until("hello")["run_log"]  # the first run's log comes with hello
    assert first["lesson_id"] == LESSON_ID and first["events"] == [] and first["dt"] == DT
    assert "variant_seed" not in first  # anonymous: no variant (and no null on the wire)
    assert first["lesson_sha256"] == hashlib.sha256(FIXTURE_LESSON.read_bytes()).hexdigest()
    socket.collect("frame", 3)
    socket.send({"type": "set", "id": "kv", "value": 77})
    log = socket.recv_until("run_log")
    assert [(e["control"], e["value"]) for e in log["events"]] == [("kv", 77)]
    assert log["events"][0]["row"] > 0
    socket.send({"type": "reset"})
    after_reset = socket.recv_until("run_log")
    assert after_reset["events"] == [] and after_reset["initial"]["kv"] == 77
    # What the page posts back is a run the server stores.
    answer = post(client, {**log, "end_row": log["events"][0]["row"] + 10})
    assert answer.status_code == 201, answer.text


def test_restores_that_cannot_run_here_are_refused_with_a_reason(client, connect, lessons_dir):
    other = lessons_dir / "other_lesson.yaml"
    other.write_text(TEXT, encoding="utf-8")
    of_other = post(client, run_text(lesson_id="other_lesson")).json()["id"]
    edited = TEXT + "\n# an edit of a comment is another text\n"
    assert edited != TEXT
    of_old_text = post(client, run_text(text=edited)).json()["id"]
    socket = connect(client)
    socket.recv_until("hello")
    cases = [("0123456789abcdef", "no stored run"), (of_other, f"/runs/{of_other}"),
             (of_old_text, "adaptlab replay")]  # fmt: skip
    for run_id, words in cases:
        time.sleep(0.5)  # a restore is rate-limited as a reset (2/s)
        socket.send({"type": "restore", "run": run_id})
        error = socket.recv_until("error")
        assert error["code"] == "run_refused" and words in error["message"], error
    socket.send({"type": "restore", "run": "../../etc/passwd"})
    error = socket.recv_until("error")
    assert error["code"] == "bad_value" and error["where"] == "run"
    # The session carries on.
    assert socket.recv_until("frame")["type"] == "frame"
