"""A curious class against a real server: one student can never disturb another.

The server runs as its own process (``python -m adaptlab.server.cli serve``, one worker), so the
probes in this process cost it nothing; each probe client binds its own loopback address
(127.0.0.0/8), so the per-client limits see distinct computers. A *bystander* session
plays the test lesson meanwhile, and must keep >= 29 frames/s and >= 0.95x real time.

Probes (one at a time): 40 clients sending valid messages at 45/s; 3 clients spamming
resets at 45/s; one client opening 50 sessions; a client that never reads, sent 10,000
resets (the server's memory must stay put, and the client must be closed).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import multiprocessing
import os
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import orjson
import pytest
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from tests.conftest import ROOT
from tests.server.support import FIXTURE_LESSON, LESSON_ID

FPS_MIN = 29.0
SPEED_MIN = 0.95


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def server(tmp_path_factory) -> Iterator[tuple[str, int]]:
    """The lab on a free loopback port: (ws base URL, server pid)."""
    lessons = tmp_path_factory.mktemp("lessons")
    (lessons / FIXTURE_LESSON.name).write_bytes(FIXTURE_LESSON.read_bytes())
    port = _free_port()
    env = {
        **os.environ,
        "ADAPTLAB_LESSONS_DIR": str(lessons),
        "ADAPTLAB_DATA_DIR": str(tmp_path_factory.mktemp("data")),
        "ADAPTLAB_WORKERS": "1",
        "ADAPTLAB_MAX_SEND_STALL_S": "3",
        "ADAPTLAB_MAX_SESSIONS": "300",
        # Per-client limits under floods: the server's total load (a flood of 40 clients
        # fills a 2-core machine) is admission's, tested in test_capacity.py.
        "ADAPTLAB_ADMISSION": "false",
    }
    log = tmp_path_factory.mktemp("log") / "server.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "adaptlab.server.cli", "serve", "--port", str(port)],
            cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT,
        )  # fmt: skip
    deadline = time.monotonic() + 120
    while True:
        assert proc.poll() is None, log.read_text()[-3000:]
        try:
            # Up, with its simulation core loaded (server/warmup.py).
            status = urllib.request.urlopen(f"http://127.0.0.1:{port}/api/status", timeout=2)
            if not json.loads(status.read())["compiling"]:
                break
        except OSError:
            pass
        assert time.monotonic() < deadline, "the server did not start"
        time.sleep(0.2)
    try:
        yield f"ws://127.0.0.1:{port}/ws/{LESSON_ID}", proc.pid
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
        assert "Traceback" not in log.read_text(), log.read_text()[-3000:]


def rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


def address(n: int) -> tuple[str, int]:
    """The n-th probe client's own loopback address (the bystander is 127.0.0.1)."""
    return (f"127.0.{n // 250}.{2 + n % 250}", 0)


async def bystander(url: str, seconds: float) -> tuple[float, float]:
    """Play the lesson for ``seconds``: (frames per wall second, simulated s per wall s),
    measured from its first second of simulated time on."""
    async with connect(url, compression=None) as ws:
        frames, t0, sim0, sim = 0, None, 0.0, 0.0
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            message = orjson.loads(await asyncio.wait_for(ws.recv(), 5))
            if message["type"] != "frame":
                continue
            sim = message["t"]
            if t0 is None and sim > 1.0:
                t0, sim0 = time.monotonic(), sim
            elif t0 is not None:
                frames += 1
        wall = time.monotonic() - t0 if t0 else 0.0
        assert wall > 2.0, "the bystander never got going"
        return frames / wall, (sim - sim0) / wall


def _bystander_process(url: str, seconds: float, results) -> None:
    results.put(asyncio.run(bystander(url, seconds)))


def under(url: str, probe, seconds: float) -> tuple[float, float]:
    """The bystander's (fps, speed) while ``probe(ready, go, stop)`` attacks for
    ``seconds``. The probe sets ``ready`` once its clients are set up (connecting is not
    the attack) and attacks from ``go`` to ``stop``. The bystander is a process of its
    own: the probe's clients must not slow its reading."""
    context = multiprocessing.get_context("spawn")
    results = context.Queue()
    watcher = context.Process(target=_bystander_process, args=(url, seconds + 3.0, results))

    async def attack() -> None:
        ready, go, stop = asyncio.Event(), asyncio.Event(), asyncio.Event()
        task = asyncio.create_task(probe(ready, go, stop))
        await asyncio.wait_for(ready.wait(), 60)
        watcher.start()
        await asyncio.sleep(2.0)  # the bystander is playing
        go.set()
        await asyncio.sleep(seconds)
        stop.set()
        await task

    asyncio.run(attack())
    watcher.join(timeout=seconds + 30)
    assert watcher.exitcode == 0, "the bystander failed"
    return results.get(timeout=5)


async def senders(url: str, first: int, count: int, setup, make, rate: float,
                  ready: asyncio.Event, go: asyncio.Event, stop: asyncio.Event) -> None:
    """``count`` clients (addresses from ``first``): each sends ``setup`` once connected,
    then ``make(i)`` at ``rate`` per second from ``go`` to ``stop``, reading everything."""
    connected = 0

    async def one(n: int) -> None:
        nonlocal connected
        async with connect(url, compression=None, local_addr=address(n)) as ws:

            async def drain() -> None:
                with contextlib.suppress(ConnectionClosed):
                    async for _ in ws:
                        pass

            reader = asyncio.create_task(drain())
            if setup is not None:
                await ws.send(orjson.dumps(setup).decode())
            connected += 1
            if connected == count:
                ready.set()
            await go.wait()
            i = 0
            while not stop.is_set():
                await ws.send(orjson.dumps(make(i)).decode())
                i += 1
                await asyncio.sleep(1.0 / rate)
            reader.cancel()

    await asyncio.gather(*(one(first + n) for n in range(count)))  # fmt: skip


def test_forty_clients_sending_valid_messages_at_the_limit(server) -> None:
    url, _ = server

    async def probe(ready, go, stop) -> None:
        # Paused, so what is measured is the cost of the messages themselves (a playing
        # session's stepping is the capacity question of bench/load.py, not a lever).
        def make(i: int) -> dict:
            return {"type": "set", "id": "kv", "value": float(10 + i % 40)}

        await senders(url, 0, 40, {"type": "pause"}, make, 45.0, ready, go, stop)

    fps, speed = under(url, probe, 6.0)
    assert fps >= FPS_MIN and speed >= SPEED_MIN, (fps, speed)


def test_three_clients_spamming_resets(server) -> None:
    url, pid = server
    before = rss_mib(pid)

    async def probe(ready, go, stop) -> None:
        await senders(url, 100, 3, None, lambda i: {"type": "reset"}, 45.0, ready, go, stop)

    fps, speed = under(url, probe, 6.0)
    assert fps >= FPS_MIN and speed >= SPEED_MIN, (fps, speed)
    assert rss_mib(pid) - before < 50, (before, rss_mib(pid))


def test_one_client_cannot_take_the_class_capacity(server) -> None:
    url, _ = server
    outcomes: list[str] = []

    async def probe(ready, go, stop) -> None:
        ready.set()
        await go.wait()
        sockets = []
        for _ in range(50):
            ws = await connect(url, compression=None, local_addr=address(200))
            first = orjson.loads(await ws.recv())
            outcomes.append(first["type"] if first["type"] != "error" else first["code"])
            sockets.append(ws)
        await stop.wait()
        for ws in sockets:
            await ws.close()

    fps, speed = under(url, probe, 6.0)
    assert fps >= FPS_MIN and speed >= SPEED_MIN, (fps, speed)
    assert outcomes.count("hello") == 6  # Settings.max_sessions_per_client
    assert outcomes.count("too_many_sessions") == 44


def test_a_client_that_never_reads_costs_no_memory_and_is_closed(server) -> None:
    url, pid = server

    async def probe() -> float:
        raw = socket.socket()
        raw.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        raw.bind(address(300))
        raw.connect(("127.0.0.1", int(url.split(":")[2].split("/")[0])))
        raw.setblocking(False)
        ws = await connect(url, compression=None, sock=raw, max_queue=1)
        before = rss_mib(pid)
        started = time.monotonic()
        for _ in range(10_000):
            await ws.send('{"type": "reset"}')
        grown = rss_mib(pid) - before
        # Never read: the server must notice and close the connection.
        while time.monotonic() - started < 60:
            await asyncio.sleep(0.5)
            if ws.state.name in ("CLOSING", "CLOSED"):
                break
            with contextlib.suppress(ConnectionClosed):
                await ws.ping()
        assert ws.state.name in ("CLOSING", "CLOSED"), "a non-reading client was kept"
        await ws.close()
        return grown

    grown = asyncio.run(probe())
    assert grown < 20, f"the server grew by {grown:.1f} MiB on 10,000 resets"
