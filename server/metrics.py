"""What a process tells its operator: liveness, readiness and Prometheus metrics.

Routes (wired in server/app.py)
-------------------------------
``GET /healthz``   200 ``{"status": "alive"}`` whenever the event loop answers; no work
                   (a liveness probe: a loop stuck in a simulation step fails it).
``GET /readyz``    200 ``{"status": "ready"}``, or 503 ``{"status": "not ready",
                   "waiting_for": ["database: <error>", ...]}`` (see :class:`Readiness`).
``GET /metrics``   Prometheus text format (``prometheus_client``), the table below.

Ready means (:meth:`Readiness.waiting_for`):

* the simulation core is loaded: the start-up warm-up (``Hub.warm_up``: every lesson of
  the catalogue built and stepped, system by system on a thread of its own, which
  compiles or loads the numba kernels: server/warmup.py) has finished. A lesson whose
  warm-up fails is logged and does not hold the process back: every replica would fail
  it alike, and the others still serve. With
  ``ADAPTLAB_WARM_UP=false`` nothing is warmed and the core counts as ready at once (the
  first student of each system then waits for the compile);
* the classroom database is migrated (a failed migration at start is retried every few
  seconds, so a replica started before its database comes up joins by itself) and
  answers ``SELECT 1`` through the server's own engine within :data:`DATABASE_TIMEOUT_S`.
  At most one probe is in flight: a database that hangs costs one thread, not one per
  probe.

Metrics (counted where the events happen; the per-frame ones are bound ``inc`` methods
of children bound once, so the hot path has no label lookup):

======================================== ========= ================================
``adaptlab_sessions{lesson}``            gauge     open sessions (server/scheduler.py)
``adaptlab_tick_seconds``                histogram wall time of a scheduler tick with at
                                                   least one session [s]
``adaptlab_realtime_share``              gauge     least share of real time granted over
                                                   the last 600 ticks, as /api/status's
                                                   ``realtime_share_min`` (1: real time)
``adaptlab_frames_sent_total``           counter   frames written to a websocket
``adaptlab_frames_merged_total``         counter   frames merged into an unsent one (a
                                                   client slower than the frame rate)
``adaptlab_frames_dropped_total``        counter   unsent frames discarded: a reset's new
                                                   scene replaced them, or not finite
``adaptlab_client_messages_refused_total{reason}``  counter  client messages answered with
                                                   an error or dropped; ``reason`` is the
                                                   protocol's error code (server/protocol.py)
``adaptlab_connections_refused_total{reason}``  counter  requests and websockets refused
                                                   before a session: :data:`REFUSED_CONNECTIONS`
``adaptlab_websocket_sessions_opened_total``  counter  sessions opened
``adaptlab_websocket_sessions_closed_total``  counter  sessions closed
======================================== ========= ================================

Several worker processes (``ADAPTLAB_WORKERS`` > 1)
---------------------------------------------------
The workers share one port, so a scrape reaches any one of them; it must answer for
all. ``run_server`` gives every start a fresh directory in ``PROMETHEUS_MULTIPROC_DIR``
(removed when the server stops) before the workers are spawned, so each worker's
``prometheus_client`` writes its values to its own memory-mapped files there, and
``/metrics`` merges every file (``MultiProcessCollector``): counters and the histogram
are summed over the workers, dead ones included (a restarted worker does not make a
counter go back); ``adaptlab_sessions`` is summed over the live workers (``livesum``) and
``adaptlab_realtime_share`` is the least over them (``livemin``: the worst-served
worker is the one to act on). A worker uvicorn restarted leaves gauge files behind;
every scrape forgets those of processes that no longer exist. The alternative, each
worker reporting itself labelled by pid, would make every scrape a random worker's
partial count; the merged view is what a dashboard can sum across replicas.

One :class:`Metrics` per process in multi-process mode (the files are per process and
per metric name); with one process each app has its own registry, so tests that build
several apps do not add up.
"""

from __future__ import annotations

import asyncio
import os
import re
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Final, get_args

from prometheus_client import (
    CollectorRegistry,
    Counter,
    Gauge,
    Histogram,
    generate_latest,
)
from prometheus_client import multiprocess as prometheus_multiprocess

from adaptlab.server.protocol import ErrorCode

if TYPE_CHECKING:
    from adaptlab.server.database import Database
    from adaptlab.server.scheduler import Hub

MULTIPROC_ENV: Final = "PROMETHEUS_MULTIPROC_DIR"
"""prometheus_client reads it once, when it is first imported: it must be set before a
worker process starts (server/app.py ``run_server``)."""

CONTENT_TYPE: Final = "text/plain; version=0.0.4; charset=utf-8"
"""What ``generate_latest`` writes: the classic text format every Prometheus (2.x and 3.x)
reads, and what prometheus_client's own server sends to a scraper that asks for nothing
else (its CONTENT_TYPE_LATEST names a newer variant that older servers do not know)."""

TICK_BUCKETS_S: Final = (
    0.0005, 0.001, 0.002, 0.005, 0.01, 0.015, 0.02, 0.025, 0.033, 0.05, 0.1, 0.25, 1.0,
)  # fmt: skip
"""Histogram bounds [s]: a 30 Hz frame period is 33 ms and the default stepping budget
0.6 of it (20 ms), so the buckets are fine below 33 ms and coarse above."""

REFUSED_CONNECTIONS: Final = (
    "bad_path",  # a control character in the URL path (server/security.py)
    "origin",  # a websocket from another site's page
    "unknown_lesson",
    "broken_lesson",
    "server_full",
    "lab_full",
    "too_many_sessions",
    "cannot_start",  # building the lesson's runs failed
)
"""The ``reason`` label of ``adaptlab_connections_refused_total``."""

DATABASE_TIMEOUT_S: Final = 2.0
"""[s] how long /readyz waits for ``SELECT 1``."""

_LIVE_GAUGE_FILE: Final = re.compile(r"gauge_live\w+?_(\d+)\.db")


def _uncounted(amount: float = 1) -> None:
    """The ``inc`` of a part built without metrics (a test, a benchmark)."""


class Metrics:
    """The Prometheus metrics of one server process (module docstring)."""

    def __init__(self) -> None:
        directory = os.environ.get(MULTIPROC_ENV)
        self.multiprocess_dir: Path | None = Path(directory) if directory else None
        self.registry = CollectorRegistry(auto_describe=True)
        r = self.registry
        self.sessions = Gauge(
            "adaptlab_sessions", "Open live sessions, by lesson.", ["lesson"],
            registry=r, multiprocess_mode="livesum",
        )  # fmt: skip
        self.tick_seconds = Histogram(
            "adaptlab_tick_seconds",
            "Wall time of one scheduler tick with at least one session [s].",
            buckets=TICK_BUCKETS_S, registry=r,
        )  # fmt: skip
        self.realtime_share = Gauge(
            "adaptlab_realtime_share",
            "Least share of real time granted to a session over the last 600 ticks "
            "(1: every session in real time), as /api/status realtime_share_min.",
            registry=r, multiprocess_mode="livemin",
        )  # fmt: skip
        self.realtime_share.set(1.0)
        self.frames_sent = Counter(
            "adaptlab_frames_sent", "Frames written to a websocket.", registry=r
        )
        self.frames_merged = Counter(
            "adaptlab_frames_merged",
            "Frames merged into an unsent one (the client reads slower than the frame rate).",
            registry=r,
        )
        self.frames_dropped = Counter(
            "adaptlab_frames_dropped",
            "Unsent frames discarded: replaced by a reset's new scene, or not finite.",
            registry=r,
        )
        refused = Counter(
            "adaptlab_client_messages_refused",
            "Client messages refused (an error sent, or dropped by a rate limit), by the "
            "protocol's error code.",
            ["reason"], registry=r,
        )  # fmt: skip
        self.messages_refused = {code: refused.labels(code) for code in get_args(ErrorCode)}
        connections = Counter(
            "adaptlab_connections_refused",
            "Requests and websockets refused before a session started, by reason.",
            ["reason"], registry=r,
        )  # fmt: skip
        self.connections_refused = {reason: connections.labels(reason)
                                    for reason in REFUSED_CONNECTIONS}  # fmt: skip
        self.sessions_opened = Counter(
            "adaptlab_websocket_sessions_opened", "Live sessions opened.", registry=r
        )
        self.sessions_closed = Counter(
            "adaptlab_websocket_sessions_closed", "Live sessions closed.", registry=r
        )

    # -- events -------------------------------------------------------------------------
    def show_lessons(self, lesson_ids: list[str]) -> None:
        """Report 0 sessions for each of ``lesson_ids`` before anyone opens one."""
        for lesson_id in lesson_ids:
            self.sessions.labels(lesson_id)

    def session_opened(self, lesson_id: str) -> None:
        self.sessions_opened.inc()
        self.sessions.labels(lesson_id).inc()

    def session_closed(self, lesson_id: str) -> None:
        self.sessions_closed.inc()
        self.sessions.labels(lesson_id).dec()

    def message_refused(self, code: str) -> None:
        child = self.messages_refused.get(code)
        if child is not None:
            child.inc()

    def connection_refused(self, reason: str) -> None:
        self.connections_refused[reason].inc()

    def counter(self, name: str) -> Callable[[], None]:
        """The bound ``inc`` of the counter attribute ``name`` (for a hot path)."""
        return getattr(self, name).inc

    # -- exposition ---------------------------------------------------------------------
    def exposition(self) -> bytes:
        """The Prometheus text of this process, or of every worker in multi-process mode.
        Reads files in multi-process mode: call it off the event loop."""
        if self.multiprocess_dir is None:
            return generate_latest(self.registry)
        forget_dead_processes(self.multiprocess_dir)
        merged = CollectorRegistry()
        prometheus_multiprocess.MultiProcessCollector(merged, path=str(self.multiprocess_dir))
        return generate_latest(merged)


def counted(metrics: Metrics | None, name: str) -> Callable[..., None]:
    """``metrics.<name>.inc``, or a no-op without metrics."""
    return _uncounted if metrics is None else metrics.counter(name)


def forget_dead_processes(directory: Path) -> None:
    """Drop the live-gauge files of worker processes that have exited (a worker uvicorn
    restarted), so ``livesum``/``livemin`` gauges count only the living."""
    try:
        names = os.listdir(directory)
    except OSError:
        return
    dead: set[int] = set()
    for name in names:
        match = _LIVE_GAUGE_FILE.fullmatch(name)
        if match is None:
            continue
        pid = int(match.group(1))
        if pid in dead or pid == os.getpid():
            continue
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            dead.add(pid)
        except PermissionError:  # alive, another user's
            pass
    for pid in dead:
        prometheus_multiprocess.mark_process_dead(pid, str(directory))


def one_line(exc: BaseException) -> str:
    """An exception in one line (SQLAlchemy's own text adds the SQL and a web link)."""
    cause = getattr(exc, "orig", None) or exc
    text = str(cause).strip().splitlines()
    return f"{type(cause).__name__}: {text[0] if text else ''}"[:300]


class Readiness:
    """What /readyz waits for: the simulation core and the classroom database."""

    def __init__(self, hub: Hub, database: Database, timeout_s: float = DATABASE_TIMEOUT_S):
        self.hub = hub
        self.database = database
        self.timeout_s = timeout_s
        self.migration_error: str | None = "not migrated yet"
        """None once the database is migrated (server/app.py's lifespan); else why not."""
        self._probe: asyncio.Future[None] | None = None

    def _select_one(self) -> None:
        from sqlalchemy import text

        with self.database.engine.connect() as connection:
            connection.execute(text("SELECT 1")).scalar_one()

    async def database_problem(self) -> str | None:
        """None if the database answers ``SELECT 1`` in time; else what is wrong."""
        if self.migration_error is not None:
            return f"database: {self.migration_error}"
        if self._probe is None or self._probe.done():
            self._probe = asyncio.ensure_future(asyncio.to_thread(self._select_one))
        try:
            await asyncio.wait_for(asyncio.shield(self._probe), self.timeout_s)
        except TimeoutError:
            return f"database: no answer to SELECT 1 within {self.timeout_s:g} s"
        except Exception as exc:
            return f"database: {one_line(exc)}"
        return None

    async def waiting_for(self) -> list[str]:
        """What is not ready yet, each item naming its part; empty when ready."""
        waiting: list[str] = []
        warming = self.hub.warming_up()
        if warming:
            waiting.append(f"simulation core: compiling {', '.join(warming)}")
        problem = await self.database_problem()
        if problem is not None:
            waiting.append(problem)
        return waiting
