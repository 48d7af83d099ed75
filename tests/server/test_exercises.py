"""Exercises end to end on a real app: the server grades, the page only asks.

The lesson is the bundled "Is it the jump, or the learning rate?" (p000_jump_or_rate):
its goal ``slow_transient`` is checked at t = 3 s, so a session at 10x speed reaches it
in a third of a second of wall time. Nothing of ours is mocked; the database is a real
SQLite file in the test's own data directory.
"""

from __future__ import annotations

import csv
import io
import shutil
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from adaptlab.server.app import create_app
from adaptlab.server.database import Database, default_url
from adaptlab.server.grading import replay_goal
from adaptlab.server.lesson import load_lesson
from adaptlab.server.tasks import GoalTask, lesson_tasks
from tests.conftest import LESSONS
from tests.server.support import make_settings

LESSON_ID = "p000_jump_or_rate"
TOKEN = "instructor-token-for-the-tests"


@pytest.fixture
def lessons_dir(tmp_path: Path) -> Path:
    directory = tmp_path / "lessons"
    directory.mkdir()
    shutil.copy(LESSONS / f"{LESSON_ID}.yaml", directory)
    return directory


@pytest.fixture
def client(lessons_dir: Path, tmp_path: Path):
    settings = make_settings(
        lessons_dir,
        data_dir=tmp_path / "data",
        start_playing=False,
        instructor_token=TOKEN,
    )
    with TestClient(create_app(settings)) as c:
        yield c


def join(client: TestClient, name: str, class_code: str | None = None) -> None:
    response = client.post("/api/me", json={"display_name": name, "class_code": class_code})
    assert response.status_code == 200, response.text


def database(tmp_path: Path) -> Database:
    return Database(default_url(tmp_path / "data"))


def stored(db: Database, lesson_id: str, task_id: str | None = None, count: int = 1) -> list:
    """The only student's attempts, once ``count`` have been written (the server writes
    them on a thread, a moment after the result went out)."""
    deadline = time.monotonic() + 10
    while True:
        students = [s for s, _ in db.scores()]
        attempts = db.attempts(students[0].id, lesson_id, task_id) if students else []
        if len(attempts) >= count or time.monotonic() > deadline:
            return attempts
        time.sleep(0.05)


def run_to_auto_check(socket, task: str) -> dict:
    """Play at 10x until the server checks ``task`` by itself."""
    socket.send({"type": "speed", "value": 10})
    socket.send({"type": "play"})
    while True:
        message = socket.recv_until("result", timeout=20)
        if message["task"] == task:
            return message


def test_the_defaults_fail_a_goal_with_the_measured_value_in_words(client, connect):
    join(client, "Ada")
    socket = connect(client, LESSON_ID)
    hello = socket.recv_until("hello")
    assert hello["exercise"]["student"] == "Ada"
    assert hello["exercise"]["tasks"]["slow_transient"]["passed"] is False
    result = run_to_auto_check(socket, "slow_transient")
    assert result["auto"] is True and result["passed"] is False and result["points"] == 0
    assert "RMS of e[0] over 1.00–3.00 s" in result["text"]
    assert "goal > 0.4 rad" in result["text"]
    # A failed check unlocks the first hint (the rule: one failed attempt).
    assert result["hints_available"] == 1
    socket.send({"type": "hint", "task": "slow_transient"})
    hint = socket.recv_until("hint")
    assert hint["index"] == 0 and "setting" in hint["text"] and hint["left"] == 1
    socket.send({"type": "hint", "task": "slow_transient"})
    refused = socket.recv_until("error")
    assert refused["code"] == "task_refused" and "failed check" in refused["message"]


def test_a_pass_is_stored_with_evidence_that_replays_to_the_same_value(client, connect, tmp_path):
    join(client, "Grace")
    socket = connect(client, LESSON_ID)
    socket.recv_until("hello")
    socket.send({"type": "set", "id": "learning_rate_e", "value": 1})
    socket.recv_until("ack")
    result = run_to_auto_check(socket, "slow_transient")
    assert result["passed"] is True and result["points"] == 1 and result["saved"] is True
    socket.send({"type": "pause"})
    # The database has it, with the evidence; a headless replay gives the same verdict
    # and the same measured number, bit for bit.
    (attempt,) = stored(database(tmp_path), LESSON_ID, "slow_transient")
    assert attempt.passed and attempt.auto and attempt.evidence["initial"]["learning_rate_e"] == 1
    lesson = load_lesson(LESSONS / f"{LESSON_ID}.yaml")
    task = next(t for t in lesson_tasks(lesson) if t.id == "slow_transient")
    assert isinstance(task, GoalTask)
    replayed = replay_goal(lesson, task, attempt.evidence)
    assert replayed.passed
    assert replayed.value == attempt.measured["value"]
    # Reloading keeps the pass, and the catalogue counts it.
    socket.ws.close()
    again = connect(client, LESSON_ID)
    assert again.recv_until("hello")["exercise"]["tasks"]["slow_transient"]["passed"] is True
    progress = client.get("/api/me").json()["progress"][LESSON_ID]
    assert progress == {"passed": 1, "total": 5}


def test_the_page_cannot_declare_a_pass(client, connect, tmp_path):
    join(client, "Mallory")
    socket = connect(client, LESSON_ID)
    socket.recv_until("hello")
    socket.send({"type": "result", "task": "slow_transient", "passed": True})
    assert socket.recv_until("error")["code"] == "unknown_type"
    # Before its window has passed a goal is not graded at all (and costs no attempt).
    socket.send({"type": "check", "task": "slow_transient"})
    early = socket.recv_until("result")
    assert early["measured"] is False and early["passed"] is False
    assert "the run is at 0.00 s" in early["text"]
    assert run_to_auto_check(socket, "slow_transient")["passed"] is False
    # Extra keys on a real request change nothing: the server measures the run.
    socket.send({"type": "check", "task": "slow_transient", "passed": True, "points": 99})
    result = socket.recv_until("result")
    assert result["passed"] is False and result["measured"] is True
    socket.send({"type": "check", "task": "no_such_task"})
    assert socket.recv_until("error")["code"] == "unknown_task"
    attempts = stored(database(tmp_path), LESSON_ID, count=2)
    assert len(attempts) == 2 and not any(a.passed for a in attempts)


def test_a_control_the_goal_names_must_hold_since_the_reset(client, connect):
    socket = connect(client, LESSON_ID)  # anonymous: graded the same, nothing stored
    socket.recv_until("hello")
    socket.send({"type": "speed", "value": 10})
    socket.send({"type": "set", "id": "learning_rate_e", "value": 1})
    socket.send({"type": "play"})
    while socket.recv_until("frame")["t"] < 0.1:  # changes from now on are mid-run
        pass
    socket.send({"type": "set", "id": "jump_nodes", "value": 2})
    while socket.recv_until("ack")["id"] != "jump_nodes":
        pass
    socket.send({"type": "set", "id": "jump_nodes", "value": 3})
    result = next(
        m for m in iter(lambda: socket.recv_until("result", timeout=20), None)
        if m["task"] == "slow_transient"
    )  # fmt: skip
    assert result["passed"] is False and result["saved"] is False
    assert "you changed jump_nodes at t =" in result["text"]


def test_a_prediction_is_graded_against_the_students_own_variant(client, connect, tmp_path):
    join(client, "Emmy")
    socket = connect(client, LESSON_ID)
    hello = socket.recv_until("hello")
    shown = hello["exercise"]["variant"]
    assert [v["label"] for v in shown] == [
        "Coulomb friction α0 of joint 1",
        "Coulomb friction α0 of joint 2",
    ]
    assert 30 <= shown[0]["value"] <= 40
    socket.send({"type": "answer", "task": "predict_slow_e", "value": 1e6})
    result = socket.recv_until("result", timeout=20)
    assert result["passed"] is False and result["answers_left"] == 0
    assert "you predicted" in result["text"] and "the run gives" in result["text"]
    socket.send({"type": "answer", "task": "predict_slow_e", "value": 5})
    assert socket.recv_until("error")["code"] == "task_refused"
    # The answer was for this variant: the stored truth is the headless run's value.
    (attempt,) = stored(database(tmp_path), LESSON_ID, "predict_slow_e")
    assert attempt.answer == {"value": 1e6, "unit": "mrad"}
    assert 0 < attempt.measured["value"] < 0.1


def test_a_choice_is_graded_on_the_server(client, connect):
    socket = connect(client, LESSON_ID)
    socket.recv_until("hello")
    socket.send({"type": "answer", "task": "what_carries", "choice": ["fast_rate"]})
    assert socket.recv_until("result")["passed"] is True
    socket.send({"type": "answer", "task": "without_coulomb", "choice": ["nope"]})
    assert socket.recv_until("error")["code"] == "bad_value"


def test_nothing_of_the_grading_reaches_the_page(client, connect):
    lesson = client.get(f"/api/lessons/{LESSON_ID}").json()
    socket = connect(client, LESSON_ID)
    hello_text = socket.ws.receive_text()
    for text in (str(lesson), hello_text):
        for secret in ("rms(e[0]", "learning_rate_e: 1", "'correct'", '"correct"', "solution"):
            assert secret not in text


def test_the_gradebook_needs_the_instructor_token(client, tmp_path):
    assert client.get("/api/instructor/grades.csv").status_code == 401
    assert client.get("/api/instructor/grades.csv?token=wrong").status_code == 403
    assert client.get("/api/instructor/grades.csv?class=NOPE&token=" + TOKEN).status_code == 404
    join(client, "Ada")
    response = client.get(
        "/api/instructor/grades.csv", headers={"Authorization": f"Bearer {TOKEN}"}
    )
    assert response.status_code == 200
    rows = list(csv.reader(io.StringIO(response.text)))
    assert rows[0][:5] == ["Student", "ID", "SIS User ID", "SIS Login ID", "Section"]
    assert f"{LESSON_ID}: slow_transient (1 pts)" in rows[0]
    assert rows[1][0] == "Ada"


def test_a_forged_cookie_is_anonymous(client, connect):
    client.cookies.set("adaptlab_student", "someone.0123456789abcdef")
    socket = connect(client, LESSON_ID)
    assert socket.recv_until("hello")["exercise"]["saved"] is False
    assert client.get("/api/me").json()["student"] is None


def test_a_bad_name_or_class_is_refused_with_a_message(client):
    response = client.post("/api/me", json={"display_name": "", "class_code": None})
    assert response.status_code == 422
    response = client.post("/api/me", json={"display_name": "Ada", "class_code": "NOPE"})
    assert response.status_code == 422 and "NOPE" in response.json()["detail"]


def test_an_instructor_opens_a_goal_attempt_as_a_run(client, connect, tmp_path, lessons_dir):
    from adaptlab.server.runfile import parse_run_file

    join(client, "Ada")
    socket = connect(client, LESSON_ID)
    socket.recv_until("hello")
    socket.send({"type": "set", "id": "learning_rate_e", "value": 1})
    socket.recv_until("ack")
    assert run_to_auto_check(socket, "slow_transient")["passed"] is True
    socket.send({"type": "pause"})
    (attempt,) = stored(database(tmp_path), LESSON_ID, "slow_transient")
    student = attempt.student_id
    listing = f"/api/instructor/students/{student}/attempts"
    assert client.get(listing).status_code == 401
    assert client.get(listing, params={"token": "wrong"}).status_code == 403
    auth = {"Authorization": f"Bearer {TOKEN}"}
    (entry,) = client.get(listing, headers=auth).json()
    assert entry["task"] == "slow_transient" and entry["passed"] is True
    # The run file carries the student's run: graded again, the same number bit for bit.
    response = client.get(entry["run"], headers=auth)
    assert response.status_code == 200, response.text
    run = parse_run_file(response.content, "attempt.json")
    lesson = load_lesson(LESSONS / f"{LESSON_ID}.yaml")
    task = next(t for t in lesson_tasks(lesson) if t.id == "slow_transient")
    assert isinstance(task, GoalTask)
    again = replay_goal(lesson, task, {"variant": run.variant, "initial": run.initial,
                                       "log": run.changes, "row": run.end_row})  # fmt: skip
    assert again.passed and again.value == attempt.measured["value"]
    page = client.get(entry["replay"], headers=auth)
    assert page.status_code == 200 and lesson.title in page.text
    # Once the lesson file changes, its old attempts cannot be re-simulated here.
    path = lessons_dir / f"{LESSON_ID}.yaml"
    path.write_text(path.read_text() + "\n# edited\n")
    assert client.get(entry["run"], headers=auth).status_code == 409
