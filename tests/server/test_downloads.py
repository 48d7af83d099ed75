"""The bounded download route (server/downloads.py): its limits, its content, its wire
format, and that a live session beside it keeps its pace.

Nothing of ours is mocked: the runs go through the real worker process, and the
tests that need a real socket (a client that stops reading, gzip on the wire, the
bystander) run the app under uvicorn on loopback.
"""

from __future__ import annotations

import contextlib
import gzip
import os
import shutil
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import orjson
import pytest
from fastapi.testclient import TestClient
from websockets.sync.client import connect

from adaptlab.server.app import create_app
from adaptlab.server.headless import SampledRun
from adaptlab.server.lesson import load_lesson
from adaptlab.server.protocol import finite_json
from adaptlab.server.settings import Settings
from tests.conftest import LESSONS
from tests.server.support import FIXTURE_LESSON, LESSON_ID, make_settings, serve_on_loopback

RUN_URL = f"/api/lessons/{LESSON_ID}/run"


def download_settings(lessons_dir: Path, **values: Any) -> Settings:
    """``make_settings`` with the ``download_*`` limits set."""
    return make_settings(lessons_dir, **values)


@contextlib.contextmanager
def started(settings: Settings) -> Iterator[TestClient]:
    with TestClient(create_app(settings)) as client:
        yield client


@contextlib.contextmanager
def served(settings: Settings, send_buffer: int | None = None) -> Iterator[tuple[str, Any]]:
    """(http base url, app) of the app under uvicorn on loopback."""
    app = create_app(settings)
    with serve_on_loopback(app, send_buffer=send_buffer) as port:
        yield f"http://127.0.0.1:{port}", app


def wait_for(condition: Any, what: str, timeout: float = 20.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def reference(controller: str, duration: float, hz: float) -> SampledRun:
    """The same download computed in this process by server.headless."""
    lesson = load_lesson(FIXTURE_LESSON)
    return SampledRun.run(LESSON_ID, lesson.experiment, controller, duration, hz)


# -- content -------------------------------------------------------------------------


@pytest.mark.parametrize("hz", [1000.0, 300.0])
def test_the_streamed_csv_and_json_are_byte_for_byte_server_headless(
    lessons_dir: Path, hz: float
) -> None:
    # 2 s at 1 ms is 2000 rows of 24 columns: several pieces from the worker, so the
    # joins between pieces are checked too.
    expected = reference("augmented_nn", 2.0, hz)
    with started(make_settings(lessons_dir)) as client:
        params: dict[str, Any] = {"controller": "augmented_nn", "duration": 2.0, "hz": hz}
        as_csv = client.get(RUN_URL, params={**params, "format": "csv"})
        as_json = client.get(RUN_URL, params={**params, "format": "json"})
    assert as_csv.status_code == 200, as_csv.text
    assert as_csv.headers["content-type"] == "text/csv; charset=utf-8"
    assert as_csv.headers["content-disposition"] == (
        f'attachment; filename="{LESSON_ID}-augmented_nn-2s.csv"'
    )
    assert as_csv.content == expected.to_csv().encode()
    assert as_json.status_code == 200, as_json.text
    assert as_json.headers["content-type"] == "application/json"
    assert as_json.content == finite_json(expected.to_json(), "run")


def test_a_diverged_run_downloads_up_to_its_last_finite_row(lessons_dir: Path) -> None:
    # Learning rates far too high (test_websocket.py): the network's weights blow up, the
    # run stops early, and the download says why.
    text = FIXTURE_LESSON.read_text(encoding="utf-8")
    fast = "augmented_nn: {kind: nn, jump_nodes: 3, k: 0.0, S: 10000, T: 10000, E: 10000}"
    unstable = text.replace("augmented_nn: {kind: nn, jump_nodes: 3, k: 0.0}", fast)
    assert unstable != text
    path = lessons_dir / "unstable.yaml"
    path.write_text(unstable, encoding="utf-8")
    expected = SampledRun.run("unstable", load_lesson(path).experiment, "augmented_nn", 20.0, 1e3)
    assert expected.result.diverged is not None
    with started(make_settings(lessons_dir)) as client:
        url = "/api/lessons/unstable/run"
        params = {"controller": "augmented_nn", "duration": 20}
        as_json = client.get(url, params={**params, "format": "json"})
        as_csv = client.get(url, params={**params, "format": "csv"})
    assert as_json.content == finite_json(expected.to_json(), "run")
    assert orjson.loads(as_json.content)["diverged"]["message"]
    assert as_csv.content == expected.to_csv().encode()


# -- limits --------------------------------------------------------------------------


def test_more_rows_than_allowed_is_413_saying_how_to_ask_for_less(lessons_dir: Path) -> None:
    settings = download_settings(lessons_dir, download_max_rows=1000)
    with started(settings) as client:
        response = client.get(RUN_URL, params={"duration": 2.0, "hz": 1000, "format": "csv"})
        assert response.status_code == 413
        assert response.json()["detail"] == (
            "2 s x 1000 Hz is 2,000 rows, more than the 1,000 one download may hold on this "
            "server; ask for less: a lower hz (at most 500 Hz for 2 s) or a shorter duration "
            "(at most 1 s at 1000 Hz)"
        )
        # A rate above the step rate (1 kHz here) keeps every step: 2 s is still 2000 rows.
        too_fast = client.get(RUN_URL, params={"duration": 2.0, "hz": 5000})
        assert too_fast.status_code == 413
        assert too_fast.json()["detail"].startswith("2 s x 1000 Hz is 2,000 rows")
        # Either piece of advice is then accepted.
        for params in ({"duration": 2.0, "hz": 500}, {"duration": 1.0, "hz": 1000}):
            fitting = client.get(RUN_URL, params={**params, "format": "csv"})
            assert fitting.status_code == 200, fitting.text
            assert len(fitting.text.splitlines()) == 1 + 1000


def test_the_old_parameter_checks_still_answer_422_and_404(lessons_dir: Path) -> None:
    # They come before the row limit: a bad request is told what is wrong with it.
    settings = download_settings(lessons_dir, download_max_rows=10, max_run_duration_s=5.0)
    with started(settings) as client:
        assert client.get(RUN_URL, params={"duration": 6}).status_code == 422
        assert client.get(RUN_URL, params={"hz": "inf"}).status_code == 422
        assert client.get(RUN_URL, params={"controller": "nope"}).status_code == 422
        assert client.get("/api/lessons/nope/run").status_code == 404


def test_a_third_download_while_one_runs_and_one_waits_is_429(lessons_dir: Path) -> None:
    settings = download_settings(lessons_dir, download_running=1, download_waiting=1)
    # A small send buffer: a client that does not read stalls the server within kB.
    with served(settings, send_buffer=8192) as (base, app), httpx.Client(timeout=60) as http:
        big = {"controller": "pd", "duration": 120, "hz": 1000, "format": "csv"}
        identity = {"Accept-Encoding": "identity"}
        # 1: a 40 MB download whose client reads its headers and then nothing more.
        with http.stream("GET", base + RUN_URL, params=big, headers=identity) as held:
            assert held.status_code == 200
            gate = app.state.downloads
            assert gate.admitted == 1
            # 2: waits in line behind it (its answer comes once the first is over).
            second: dict[str, httpx.Response] = {}

            def wait_in_line() -> None:
                with httpx.Client(timeout=60) as other:
                    second["response"] = other.get(
                        base + RUN_URL, params={"duration": 0.1, "format": "csv"}
                    )

            waiter = threading.Thread(target=wait_in_line)
            waiter.start()
            wait_for(lambda: gate.admitted == 2, "the second download to wait in line")
            # 3: no place left.
            refused = http.get(base + RUN_URL, params={"duration": 0.1})
            assert refused.status_code == 429
            retry_after = int(refused.headers["retry-after"])
            assert 1 <= retry_after <= 3600
            assert refused.json()["detail"] == (
                "the server is already preparing 2 downloads (it runs 1 at a time and lets 1 "
                f"wait, so that the live lessons keep their speed); try again in {retry_after} s"
            )
            assert not second, "the second download did not wait for the first"
        # The first client went away: its place goes to the second.
        waiter.join(timeout=60)
        assert second["response"].status_code == 200
        assert len(second["response"].text.splitlines()) == 1 + 100
        wait_for(lambda: gate.admitted == 0, "every place to be free again")


def test_a_run_over_the_time_limit_is_503_and_its_worker_is_replaced(lessons_dir: Path) -> None:
    # Paper 003's fuzzy controller: 240 s take ~4.5 s on the reference machine, the
    # test arm's 0.01 s ~0.5 s in a fresh worker (loading the compiled core).
    shutil.copy(LESSONS / "p003_load_arrives.yaml", lessons_dir)
    settings = download_settings(lessons_dir, download_time_limit_s=1.5, max_run_duration_s=240.0)
    with started(settings) as client:
        gate = client.app.state.downloads  # type: ignore[attr-defined]
        slow = client.get(
            "/api/lessons/p003_load_arrives/run",
            params={"controller": "fls", "duration": 240, "hz": 1},
        )
        assert slow.status_code == 503
        assert slow.json()["detail"] == (
            "the run of 'fls' for 240 s took longer than the 1.5 s a download may take on "
            "this server (downloads run beside the live lessons, at low priority) and was "
            "stopped; ask for less: a shorter duration"
        )
        assert gate.workers[0].pid is None  # killed, not yet replaced
        fast = client.get(RUN_URL, params={"duration": 0.01, "format": "csv"})
        assert fast.status_code == 200, fast.text
        assert len(fast.text.splitlines()) == 1 + 10
        assert gate.admitted == 0


def test_the_worker_is_one_process_at_nice_10_started_on_first_use(lessons_dir: Path) -> None:
    with started(make_settings(lessons_dir)) as client:
        gate = client.app.state.downloads  # type: ignore[attr-defined]
        assert [worker.pid for worker in gate.workers] == [None]  # nothing spawned yet
        assert client.get(RUN_URL, params={"duration": 0.01}).status_code == 200
        pid = gate.workers[0].pid
        assert pid is not None and pid != os.getpid()
        assert os.getpriority(os.PRIO_PROCESS, pid) - os.getpriority(os.PRIO_PROCESS, 0) == 10
        assert client.get(RUN_URL, params={"duration": 0.01}).status_code == 200
        assert gate.workers[0].pid == pid  # the same worker serves the next download


def test_a_client_that_stops_reading_is_cut_off_and_frees_its_place(lessons_dir: Path) -> None:
    settings = download_settings(lessons_dir, download_stream_limit_s=1.0)
    with served(settings, send_buffer=8192) as (base, app), httpx.Client(timeout=60) as http:
        big = {"controller": "pd", "duration": 120, "hz": 1000, "format": "csv"}
        with http.stream(
            "GET", base + RUN_URL, params=big, headers={"Accept-Encoding": "identity"}
        ) as held:
            assert held.status_code == 200
            wait_for(lambda: app.state.downloads.admitted == 0, "the stalled download's end")
            # What had been sent stops short of the end of the chunked body.
            with pytest.raises(httpx.HTTPError):
                for _ in held.iter_raw():
                    pass
        assert http.get(base + RUN_URL, params={"duration": 0.01}).status_code == 200


# -- the wire ------------------------------------------------------------------------


def test_a_large_csv_streams_gzipped(lessons_dir: Path) -> None:
    with served(make_settings(lessons_dir)) as (base, _app), httpx.Client(timeout=60) as http:
        params = {"controller": "augmented_nn", "duration": 30, "hz": 1000, "format": "csv"}
        with http.stream(
            "GET", base + RUN_URL, params=params, headers={"Accept-Encoding": "gzip"}
        ) as response:
            assert response.status_code == 200
            assert response.headers["content-encoding"] == "gzip"
            assert response.headers.get("transfer-encoding") == "chunked"
            assert "content-length" not in response.headers  # streamed, never whole
            wire = b"".join(response.iter_raw())
    text = gzip.decompress(wire)
    assert text == reference("augmented_nn", 30.0, 1000.0).to_csv().encode()
    # Streaming costs no compression: the middleware's sync flush after each 256 KiB
    # piece keeps its window, so the wire is what gzip of the whole text (at the
    # middleware's level, 9) would be. Measured: 13.0 MB of CSV as 5.7 MB (0.44).
    whole = gzip.compress(text, compresslevel=9)
    assert len(wire) <= 1.01 * len(whole), f"{len(wire)} bytes on the wire, {len(whole)} whole"
    assert len(wire) < 0.5 * len(text), f"{len(wire)} bytes on the wire for {len(text)}"


# -- the bystander -------------------------------------------------------------------


def test_a_live_session_keeps_its_pace_while_six_downloads_arrive(lessons_dir: Path) -> None:
    settings = make_settings(lessons_dir, frame_hz=30.0)  # the production frame rate
    frames: list[tuple[float, float]] = []  # (wall [s], simulated t [s]) of each frame
    stop = threading.Event()
    with (
        served(settings) as (base, _app),
        connect(
            base.replace("http", "ws") + f"/ws/{LESSON_ID}", max_size=None, close_timeout=1
        ) as live,
    ):

        def watch() -> None:
            while not stop.is_set():
                message = live.recv(timeout=5.0)
                if isinstance(message, str) and message.startswith('{"type":"frame"'):
                    frames.append((time.monotonic(), orjson.loads(message)["t"]))

        watcher = threading.Thread(target=watch)
        watcher.start()
        time.sleep(1.5)  # the session's first frames and scene are out of the way
        statuses: list[int] = []

        def download() -> None:
            with httpx.Client(timeout=120) as http:
                params = {"controller": "augmented_nn", "duration": 60, "format": "csv"}
                with http.stream(
                    "GET", base + RUN_URL, params=params, headers={"Accept-Encoding": "gzip"}
                ) as response:
                    for _ in response.iter_raw():
                        pass
                    statuses.append(response.status_code)

        begin = time.monotonic()
        downloads = [threading.Thread(target=download) for _ in range(6)]
        for thread in downloads:
            thread.start()
        for thread in downloads:
            thread.join(timeout=120)
        end = time.monotonic()
        stop.set()
        watcher.join(timeout=10)
    # One runs, two wait, three are told to come back later.
    assert sorted(statuses) == [200, 200, 200, 429, 429, 429]
    window = [(wall, t) for wall, t in frames if begin <= wall <= end]
    assert end - begin > 2.0 and len(window) > 30, f"{len(window)} frames in {end - begin:.1f} s"
    (wall0, t0), (wall1, t1) = window[0], window[-1]
    fps = (len(window) - 1) / (wall1 - wall0)
    realtime = (t1 - t0) / (wall1 - wall0)
    gap = max(b[0] - a[0] for a, b in zip(window, window[1:], strict=False))
    assert fps >= 29, f"{fps:.1f} frames/s at 30 Hz while downloads ran (longest gap {gap:.3f} s)"
    assert realtime >= 0.95, f"the live session ran at {realtime:.2f}x real time"
