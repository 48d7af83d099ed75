"""Liveness, readiness and the Prometheus metrics of one server process, in process.

The app is the real one (server/app.py) on the test lesson; sessions step the real
simulation core. The scheduler is stepped by hand (``autostart_scheduler=False``) where
a test counts ticks, so the counts are exact. The metrics text is read back with
``prometheus_client``'s own parser, as Prometheus would.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient
from prometheus_client.parser import text_string_to_metric_families
from starlette.websockets import WebSocketDisconnect

from adaptlab.server import app as app_module
from adaptlab.server.database import Database
from adaptlab.server.metrics import Metrics, Readiness, forget_dead_processes
from adaptlab.server.outbox import Outbox, pump
from adaptlab.server.scheduler import Hub
from adaptlab.server.settings import Settings
from adaptlab.server.simulations import build_simulations
from adaptlab.server.students import COOKIE
from tests.server.support import FIXTURE_LESSON, LESSON_ID, make_settings


def samples(client: TestClient) -> dict[tuple[str, tuple[tuple[str, str], ...]], float]:
    """Every sample of ``/metrics``: (name, sorted labels) -> value."""
    response = client.get("/metrics")
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/plain; version=0.0.4")
    out = {}
    for family in text_string_to_metric_families(response.text):
        for sample in family.samples:
            out[(sample.name, tuple(sorted(sample.labels.items())))] = sample.value
    return out


def value(metrics: dict, name: str, **labels: str) -> float:
    return metrics[(name, tuple(sorted(labels.items())))]


def closed_port() -> int:
    """A loopback port nothing listens on (bound, then released)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


# --------------------------------------------------------------------------- healthz


def test_healthz_says_alive(make_client, tmp_path: Path) -> None:
    client = make_client(data_dir=tmp_path / "data")
    response = client.get("/healthz")
    assert response.status_code == 200
    assert response.json() == {"status": "alive"}


# --------------------------------------------------------------------------- readyz


def test_readyz_is_ready_once_warmed_up_with_the_database_answering(
    make_client, tmp_path: Path
) -> None:
    client = make_client(data_dir=tmp_path / "data")  # warm-up on: inline, before serving
    response = client.get("/readyz")
    assert response.status_code == 200, response.text
    assert response.json() == {"status": "ready"}


def test_readyz_names_an_unreachable_database_and_the_lessons_still_run(
    make_client, connect, tmp_path: Path
) -> None:
    url = f"postgresql+psycopg://lab@127.0.0.1:{closed_port()}/lab"
    client = make_client(data_dir=tmp_path / "data", database_url=url)
    response = client.get("/readyz")
    assert response.status_code == 503
    body = response.json()
    assert body["status"] == "not ready"
    assert len(body["waiting_for"]) == 1, body
    assert body["waiting_for"][0].startswith("database: "), body
    assert "refused" in body["waiting_for"][0].lower(), body
    assert client.get("/healthz").status_code == 200
    # No database is needed to watch a lesson: a visitor's session still runs.
    assert connect(client).recv_until("frame")["type"] == "frame"


def test_a_database_that_comes_up_later_is_migrated_and_the_server_gets_ready(
    make_client, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(app_module, "MIGRATION_RETRY_S", 0.1)
    blocker = tmp_path / "db"
    blocker.write_text("a file where the database's directory must go")
    client = make_client(
        data_dir=tmp_path / "data", database_url=f"sqlite:///{blocker}/adaptlab.sqlite3"
    )
    first = client.get("/readyz")
    assert first.status_code == 503
    assert first.json()["waiting_for"][0].startswith("database: ")
    blocker.unlink()  # the "database" comes up
    deadline = time.monotonic() + 10
    while client.get("/readyz").status_code != 200:
        assert time.monotonic() < deadline, client.get("/readyz").json()
        time.sleep(0.05)
    # Migrated: a student can join now.
    response = client.post("/api/me", json={"display_name": "Ada", "class_code": None})
    assert response.status_code == 200, response.text


def test_readyz_waits_for_the_warm_up_of_every_worker(tmp_path: Path) -> None:
    gate = threading.Event()

    def slow_build(experiment, names):
        gate.wait(10)  # a cold compile, held until the test lets it finish
        return build_simulations(experiment, names)

    from adaptlab.server.lesson import load_lesson

    settings = make_settings(FIXTURE_LESSON.parent, sim_threads=1, data_dir=tmp_path)
    database = Database(f"sqlite:///{tmp_path}/db.sqlite3")
    database.upgrade()

    async def scenario() -> tuple[list[str], list[str]]:
        hub = Hub(settings, slow_build)
        readiness = Readiness(hub, database)
        readiness.migration_error = None
        hub.start()
        hub.warm_up({LESSON_ID: load_lesson(FIXTURE_LESSON)})
        before = await readiness.waiting_for()
        gate.set()
        deadline = time.monotonic() + 30
        while hub.warming_up() and time.monotonic() < deadline:
            await asyncio.sleep(0.02)
        after = await readiness.waiting_for()
        await hub.stop()
        return before, after

    try:
        before, after = asyncio.run(scenario())
    finally:
        gate.set()
        database.close()
    assert before == ["simulation core: compiling two_link_arm"]
    assert after == []


# --------------------------------------------------------------------------- metrics


def test_metrics_after_a_session_ran_some_ticks(make_client, connect, tmp_path: Path) -> None:
    client = make_client(data_dir=tmp_path / "data", autostart_scheduler=False)
    before = samples(client)
    assert value(before, "adaptlab_sessions", lesson=LESSON_ID) == 0  # listed before use
    assert value(before, "adaptlab_tick_seconds_count") == 0

    sock = connect(client)
    sock.recv_until("hello")
    hub = client.app.state.hub
    ticks = 6
    for _ in range(ticks):
        time.sleep(0.02)
        client.portal.call(hub.tick)
    sock.send({"type": "set", "id": "no_such_control", "value": 1})
    assert sock.recv_until("error")["code"] == "unknown_control"
    sock.send_text("not json")
    assert sock.recv_until("error")["code"] == "bad_json"
    frames_received = sum(1 for raw in sock.raw if raw.startswith('{"type":"frame"'))

    during = samples(client)
    assert value(during, "adaptlab_sessions", lesson=LESSON_ID) == 1
    assert value(during, "adaptlab_websocket_sessions_opened_total") == 1
    assert value(during, "adaptlab_websocket_sessions_closed_total") == 0
    assert value(during, "adaptlab_tick_seconds_count") == ticks
    assert 0 < value(during, "adaptlab_tick_seconds_sum") < ticks * 1.0
    assert value(during, "adaptlab_tick_seconds_bucket", le="+Inf") == ticks
    assert value(during, "adaptlab_realtime_share") == hub.status()["realtime_share_min"]
    assert 0 < value(during, "adaptlab_realtime_share") <= 1
    # The first frame (with hello) and one per tick, each sent or merged into an unsent
    # one; the last may still wait behind the errors (control messages go first).
    sent = value(during, "adaptlab_frames_sent_total")
    merged = value(during, "adaptlab_frames_merged_total")
    assert sent >= frames_received > 0
    assert ticks <= sent + merged <= 1 + ticks, (sent, merged)
    assert value(during, "adaptlab_frames_dropped_total") == 0
    refused = {
        labels[0][1]: v
        for (name, labels), v in during.items()
        if name == "adaptlab_client_messages_refused_total"
    }
    assert refused["unknown_control"] == 1 and refused["bad_json"] == 1
    assert sum(refused.values()) == 2, refused

    sock.ws.close()
    deadline = time.monotonic() + 5
    while value(samples(client), "adaptlab_sessions", lesson=LESSON_ID) != 0:
        assert time.monotonic() < deadline, "the closed session is still counted"
        time.sleep(0.02)
    after = samples(client)
    assert value(after, "adaptlab_websocket_sessions_closed_total") == 1


def test_refused_connections_are_counted_by_reason(make_client, tmp_path: Path) -> None:
    client = make_client(data_dir=tmp_path / "data")
    assert client.get("/static/index.html%00.js").status_code == 400
    with (
        client.websocket_connect(f"/ws/{LESSON_ID}", headers={"origin": "http://evil.example"})
        as ws,
        pytest.raises(WebSocketDisconnect),
    ):
        ws.receive_text()
    with client.websocket_connect("/ws/no_such_lesson") as ws:
        assert ws.receive_json()["code"] == "unknown_lesson"
    metrics = samples(client)
    counts = {
        labels[0][1]: v
        for (name, labels), v in metrics.items()
        if name == "adaptlab_connections_refused_total"
    }
    assert counts["bad_path"] == 1 and counts["origin"] == 1 and counts["unknown_lesson"] == 1
    assert sum(counts.values()) == 3, counts
    assert value(metrics, "adaptlab_websocket_sessions_opened_total") == 0


def _frame(t: float) -> dict:
    return {"type": "frame", "seq": 1, "t": t, "state": "playing", "ended": False,
            "speed": 1.0, "poses": {}, "visible": {},
            "samples": {"t": np.array([t]), "run": {"e": np.array([[t]])}}}  # fmt: skip


def test_the_outbox_counts_frames_sent_merged_and_dropped() -> None:
    metrics = Metrics()

    def count(name: str) -> float:
        return metrics.registry.get_sample_value(f"adaptlab_frames_{name}_total") or 0.0

    outbox = Outbox(100, metrics=metrics)
    sent: list[str] = []

    async def send(text: str) -> None:
        sent.append(text)

    async def scenario() -> None:
        task = asyncio.create_task(pump(outbox, send))
        outbox.put(_frame(0.1))
        outbox.put(_frame(0.2))  # merged into the unsent one
        outbox.put({"type": "scene", "commands": []})  # a reset: the unsent frame is stale
        await asyncio.sleep(0.05)  # the scene goes out; nothing else waits
        outbox.put(_frame(0.3))
        await asyncio.sleep(0.05)  # sent
        outbox.put(_frame(0.4))
        outbox.put(_frame(float("nan")))  # merged, and the merged frame is not finite
        await asyncio.sleep(0.05)  # refused by the finite check: dropped
        outbox.close()
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task

    asyncio.run(scenario())
    assert count("merged") == 2
    assert count("dropped") == 2  # the first frame (stale scene) and the non-finite one
    assert count("sent") == 1
    assert [text[:15] for text in sent] == ['{"type":"scene"', '{"type":"frame"']


def test_live_gauges_of_dead_workers_are_forgotten(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    dead = int(done.stdout)
    alive = os.getppid()  # the test runner's parent: alive while the test runs
    names = [f"gauge_livesum_{dead}.db", f"gauge_livemin_{dead}.db", f"counter_{dead}.db",
             f"gauge_livesum_{alive}.db"]  # fmt: skip
    for name in names:
        (tmp_path / name).write_bytes(b"")
    forget_dead_processes(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [f"counter_{dead}.db", f"gauge_livesum_{alive}.db"]
    )


# --------------------------------------------------------------------------- cookie key


def test_replicas_sharing_the_secret_key_accept_each_others_cookies(
    lessons_dir: Path, tmp_path: Path
) -> None:
    shared_db = f"sqlite:///{tmp_path}/shared.sqlite3"
    key = "k" * 16 + "3" * 16 + "x" * 8

    def replica(name: str, **extra) -> TestClient:
        settings = make_settings(lessons_dir, data_dir=tmp_path / name, database_url=shared_db,
                                 warm_up=False, **extra)  # fmt: skip
        return TestClient(app_module.create_app(settings))

    with replica("a", secret_key=key) as a, replica("b", secret_key=key) as b:
        joined = a.post("/api/me", json={"display_name": "Ada", "class_code": None})
        assert joined.status_code == 200
        cookie = joined.cookies[COOKIE]
        b.cookies.set(COOKIE, cookie)
        assert b.get("/api/me").json()["student"] == {"name": "Ada", "class_code": None}
    # Each with the key of its own data directory: the other replica's cookie is forged.
    with replica("c") as c:
        c.cookies.set(COOKIE, cookie)
        assert c.get("/api/me").json()["student"] is None


def test_a_short_secret_key_is_refused_without_starting(lessons_dir: Path) -> None:
    with pytest.raises(ValueError, match="secret_key must be at least 32 characters"):
        Settings(lessons_dir=lessons_dir, secret_key="too-short-to-sign-cookies")
    assert Settings(lessons_dir=lessons_dir, secret_key="x" * 32).secret_key is not None
