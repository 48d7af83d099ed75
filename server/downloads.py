"""``GET /api/lessons/{id}/run``: a headless run of one controller, downloaded as CSV or
JSON, bounded so that it cannot hurt the live sessions of the same server process.

Why it looks like this
----------------------
A download used to run on the server process itself: one paper-003 run as JSON put
132 MB on the wire and gave a live student a 400 ms frame gap, and six CSV requests
took 55 s of server time while students were live. Most of that time is not the
simulation (a minute of paper 003 steps in ~1 s) but writing the text: ``repr`` of
every number for CSV (~3 s a minute of paper 003) and gzip (~10 MB/s at level 9).
So:

* **Rows** (duration x sample rate) are bounded before anything runs: beyond
  ``download_max_rows``, 413 with the product and how to ask for less.
* **Concurrency** per server process: ``download_running`` downloads at once,
  ``download_waiting`` more wait in line; beyond, 429 with ``Retry-After``. A download
  holds its place until its last byte is sent, since it keeps a worker busy until then.
* **Where**: every running download owns a ``ProcessPoolExecutor`` of ONE worker
  process, spawned on first use and started at ``nice 10`` so the live sessions win the
  CPU. The worker runs the simulation and writes the text; the event loop only awaits
  it and passes the bytes on. Nothing of it runs on the event loop.
* **Time**: a run longer than ``download_time_limit_s`` (wall) is answered 503 and its
  worker is killed (a compiled kernel cannot be interrupted) and replaced by a fresh
  one on the next download; so is the run of a client that disconnects meanwhile. A
  response still sending after ``download_stream_limit_s`` is cut off, so a client that
  reads slowly cannot hold the queue for ever.
* **Streaming**: the worker keeps the run's arrays and writes the response piece by
  piece on demand (``PIECE_BYTES`` at a time, one piece ahead of the socket), so no
  process ever holds the whole text. The CSV pieces are written by
  :func:`adaptlab.server.headless.signals_csv` itself over row slices (its layout, its
  formatting), the JSON pieces by orjson over row slices of the arrays of
  :meth:`adaptlab.server.headless.SampledRun.to_json`; joined, they are byte for byte what
  ``to_csv()`` and ``protocol.finite_json(to_json())`` give.
* **Spawned, not forked**: the server process has threads whose locks a forked child
  would inherit held. A spawned child imports the parent's ``__main__`` again, so a
  script that builds and serves the app must do so under ``if __name__ == "__main__"``
  (``adaptlab serve``, ``python -m adaptlab.server.cli``, uvicorn and pytest all do).
* **gzip**: the app's ``GZipMiddleware`` compresses a streamed body message by message
  (a sync flush after each) and hands any message of at least 128 KiB to a thread
  (zlib releases the GIL), so the pieces are made larger than that.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import logging
import math
import multiprocessing
import os
import signal
import time
from collections.abc import AsyncGenerator, AsyncIterator, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import asynccontextmanager
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import orjson
from fastapi import APIRouter, FastAPI, HTTPException, Query, Request
from starlette.responses import Response, StreamingResponse
from starlette.types import Receive, Scope, Send

from adaptlab.server.protocol import ORJSON_OPTIONS, NonFiniteError

if TYPE_CHECKING:
    from adaptlab.server.catalogue import LessonCatalog
    from adaptlab.server.headless import SampledRun
    from adaptlab.server.lesson import Lesson
    from adaptlab.server.settings import Settings

log = logging.getLogger("adaptlab.downloads")

PIECE_BYTES = 256 * 1024
"""Bytes of text the worker writes per request from the server (the last piece may be
less). Above Starlette's GZipMiddleware ``thread_minimum_size`` (128 KiB), so each is
compressed on a thread rather than on the event loop."""

SPAWN_LIMIT_S = 120.0
"""Longest wait [s] for a new worker process to start (import numpy, numba, the
simulations); not part of a run's time limit."""

CELL_BYTES = 20
"""About how many bytes one number takes as text; sizes a piece in rows."""

Format = Literal["csv", "json"]


# ---------------------------------------------------------------------------------------
# The worker process: runs and writes; everything here runs outside the server process.
# ---------------------------------------------------------------------------------------

_STREAMS: dict[int, Iterator[bytes]] = {}
"""In a worker: the response being written, by download key (at most one: a worker
serves one download at a time)."""


def _worker_started() -> None:
    """Initializer of a worker process: lowest priority among the server's processes, and
    the simulations imported now rather than during the first run."""
    if hasattr(os, "nice"):
        os.nice(10)
    import adaptlab.server.headless  # noqa: F401


def _worker_pid() -> int:
    return os.getpid()


def _worker_run(
    key: int,
    lesson_id: str,
    experiment: Any,
    controller: str,
    duration: float,
    sample_hz: float,
    fmt: Format,
) -> int:
    """Run ``controller`` and keep its response ready to be pulled; returns the rows."""
    from adaptlab.server.headless import SampledRun

    _STREAMS.clear()  # a download whose end was never told to this worker
    run = SampledRun.run(lesson_id, experiment, controller, duration, sample_hz)
    _STREAMS[key] = csv_pieces(run) if fmt == "csv" else json_pieces(run)
    return len(run.result.t)


def _worker_pull(key: int, size: int = PIECE_BYTES) -> tuple[bytes, bool]:
    """The next ``size`` bytes or more of download ``key``'s response, and whether that
    was the last of it."""
    pieces = _STREAMS[key]
    out: list[bytes] = []
    held = 0
    for piece in pieces:
        out.append(piece)
        held += len(piece)
        if held >= size:
            return b"".join(out), False
    del _STREAMS[key]
    return b"".join(out), True


def _worker_drop(key: int) -> None:
    _STREAMS.pop(key, None)


def _rows_per_piece(run: SampledRun) -> int:
    columns = sum(v.shape[1] for v in run.result.signals.values())
    return max(1, PIECE_BYTES // (4 * CELL_BYTES * max(1, columns)))


def csv_pieces(run: SampledRun) -> Iterator[bytes]:
    """``run.to_csv()`` (server/headless.py's layout) in pieces: the header, then rows
    written by the same ``signals_csv`` over slices of the result."""
    from adaptlab.server.headless import signals_csv
    from adaptlab.sim.simulate import Result

    result = run.result

    def rows(start: int, stop: int) -> str:
        part = Result(
            name=result.name,
            t=result.t[start:stop],
            signals={name: block[start:stop] for name, block in result.signals.items()},
            diverged=result.diverged,
            units=result.units,
        )
        return signals_csv({run.controller: part})

    header = rows(0, 0)
    yield header.encode()
    step = _rows_per_piece(run)
    for start in range(0, len(result.t), step):
        text = rows(start, start + step)
        yield text[len(header) :].encode()


def json_pieces(run: SampledRun) -> Iterator[bytes]:
    """``protocol.finite_json(run.to_json())`` in pieces (the arrays in row slices);
    raises NonFiniteError, as that does, rather than write NaN or infinity."""
    yield from _json_pieces(run.to_json(), _rows_per_piece(run), "run")


def _json_pieces(value: Any, rows: int, where: str) -> Iterator[bytes]:
    # orjson writes a dict as {"key":value,...} with no spaces and an array as [a,b,...]:
    # the same bytes whether written at once or in parts joined here.
    if isinstance(value, dict):
        yield b"{"
        for i, (key, item) in enumerate(value.items()):
            yield (b"," if i else b"") + orjson.dumps(key) + b":"
            yield from _json_pieces(item, rows, f"{where}.{key}")
        yield b"}"
    elif isinstance(value, np.ndarray):
        if value.dtype.kind == "f" and not np.isfinite(value).all():
            raise NonFiniteError(f"non-finite number at {where}")
        if value.ndim == 0 or len(value) <= rows:
            yield orjson.dumps(value, option=ORJSON_OPTIONS)
            return
        yield b"["
        for start in range(0, len(value), rows):
            part = orjson.dumps(value[start : start + rows], option=ORJSON_OPTIONS)
            yield (b"," if start else b"") + part[1:-1]
        yield b"]"
    else:
        if isinstance(value, float) and not math.isfinite(value):
            raise NonFiniteError(f"non-finite number at {where}")
        yield orjson.dumps(value, option=ORJSON_OPTIONS)


# ---------------------------------------------------------------------------------------
# The server process: admission, the workers, the response.
# ---------------------------------------------------------------------------------------


class WorkerLostError(RuntimeError):
    """A worker was killed (time limit, client gone) or died while serving a download."""


class Worker:
    """One worker process (a ProcessPoolExecutor of one), started on first use and
    replaced after it was killed."""

    def __init__(self) -> None:
        self.executor: ProcessPoolExecutor | None = None
        self.pid: int | None = None

    async def ready(self) -> ProcessPoolExecutor:
        if self.executor is None:
            executor = ProcessPoolExecutor(
                max_workers=1,
                # Not fork: see the module docstring.
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_worker_started,
            )
            self.executor = executor
            try:
                self.pid = await asyncio.wait_for(
                    asyncio.wrap_future(executor.submit(_worker_pid)), SPAWN_LIMIT_S
                )
            except BaseException:
                self.kill()
                raise
        return self.executor

    async def call(self, limit: float, fn: Any, *args: Any) -> Any:
        """``fn(*args)`` in the worker within ``limit`` [s] of wall time; else the worker
        is killed and WorkerLostError raised (TimeoutError as its cause)."""
        executor = await self.ready()
        try:
            future: Future[Any] = executor.submit(fn, *args)
        except BrokenProcessPool as exc:
            self.kill()
            raise WorkerLostError("the download worker died") from exc
        try:
            return await asyncio.wait_for(asyncio.wrap_future(future), limit)
        except TimeoutError as exc:
            self.kill()
            raise WorkerLostError(f"over the time limit of {limit:g} s") from exc
        except BrokenProcessPool as exc:
            self.kill()
            raise WorkerLostError("the download worker died") from exc
        except asyncio.CancelledError:
            # The client went away or the server stops: nobody wants the result, and a
            # running kernel cannot be interrupted otherwise.
            self.kill()
            raise

    def tell(self, fn: Any, *args: Any) -> None:
        """``fn(*args)`` in the worker, not waiting for it (nothing if it is not up)."""
        if self.executor is not None:
            with contextlib.suppress(RuntimeError, BrokenProcessPool):
                self.executor.submit(fn, *args)

    def kill(self) -> None:
        """Kill the worker process at once; the next call starts a new one."""
        executor, pid = self.executor, self.pid
        self.executor = self.pid = None
        if pid is not None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        if executor is not None:
            executor.shutdown(wait=False, cancel_futures=True)

    def stop(self) -> None:
        """Let an idle worker exit (waits for it)."""
        executor, self.executor, self.pid = self.executor, None, None
        if executor is not None:
            executor.shutdown(wait=True, cancel_futures=True)


class Gate:
    """``running`` downloads at once, each with its own Worker, and ``waiting`` more in
    line, first come first served; a request beyond is refused at once."""

    def __init__(self, running: int, waiting: int, retry_guess_s: float) -> None:
        self.workers = [Worker() for _ in range(running)]
        self.free: asyncio.Queue[Worker] = asyncio.Queue()
        for worker in self.workers:
            self.free.put_nowait(worker)
        self.running, self.waiting = running, waiting
        self.admitted = 0  # running + waiting; touched on the event loop only
        self.busy: set[Worker] = set()
        self.hold_s = retry_guess_s  # moving average of how long a download holds a worker

    def full(self) -> bool:
        return self.admitted >= self.running + self.waiting

    def retry_after_s(self) -> int:
        """A guess [s] of when a place frees: the line ahead times a typical download."""
        ahead = max(1, self.admitted - self.running + 1)
        return max(1, min(3600, math.ceil(self.hold_s * ahead / self.running)))

    async def take(self) -> Worker:
        worker = await self.free.get()
        self.busy.add(worker)
        return worker

    def give_back(self, worker: Worker, held_s: float) -> None:
        self.busy.discard(worker)
        self.hold_s = 0.7 * self.hold_s + 0.3 * held_s
        self.free.put_nowait(worker)

    async def close(self) -> None:
        """At shutdown: kill the busy workers, let the idle ones exit."""
        for worker in self.workers:
            if worker in self.busy:
                worker.kill()
            else:
                await asyncio.to_thread(worker.stop)


class ClientGoneError(Exception):
    """The client disconnected while its download waited or ran."""


async def _disconnected(receive: Receive) -> None:
    """Returns when the client has gone away."""
    while (await receive())["type"] != "http.disconnect":
        pass


async def _unless_gone(awaitable: Any, gone: asyncio.Future[None]) -> Any:
    """``await awaitable``, unless the client goes away first: then it is cancelled
    (a run's worker is killed) and ClientGoneError raised."""
    task = asyncio.ensure_future(awaitable)
    await asyncio.wait({task, gone}, return_when=asyncio.FIRST_COMPLETED)
    if task.done():
        return task.result()
    task.cancel()
    with contextlib.suppress(BaseException):
        await task
    raise ClientGoneError


class DownloadResponse(StreamingResponse):
    """Streams a download's response from its worker, one piece ahead of the socket, and
    calls ``release`` however the response ends (sent, client gone, cut off, server
    stopping). Longer than ``stream_limit_s`` in all, it is cut off: the client then
    sees an incomplete transfer, not a short file."""

    def __init__(
        self,
        worker: Worker,
        key: int,
        release: Any,
        *,
        pull_limit_s: float,
        stream_limit_s: float,
        media_type: str,
        headers: dict[str, str],
    ) -> None:
        self.worker, self.key, self.release = worker, key, release
        self.pull_limit_s, self.stream_limit_s = pull_limit_s, stream_limit_s
        self.sent = 0
        self.finished = False
        super().__init__(self._chunks(), media_type=media_type, headers=headers)

    def _pull(self) -> asyncio.Future[tuple[bytes, bool]]:
        return asyncio.ensure_future(self.worker.call(self.pull_limit_s, _worker_pull, self.key))

    async def _chunks(self) -> AsyncIterator[bytes]:
        pull = self._pull()
        try:
            while True:
                chunk, last = await pull
                if not last:
                    pull = self._pull()  # written while this chunk is compressed and sent
                self.sent += len(chunk)
                yield chunk
                if last:
                    self.finished = True
                    return
        finally:
            if not pull.done():
                pull.cancel()  # kills the worker: nobody wants the rest
                with contextlib.suppress(BaseException):
                    await pull

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        try:
            async with asyncio.timeout(self.stream_limit_s):
                await super().__call__(scope, receive, send)
        except TimeoutError:
            # The connection is closed without the end of the chunked body.
            log.warning(
                "download cut off after %g s (download_stream_limit_s), %d bytes sent",
                self.stream_limit_s,
                self.sent,
            )
        finally:
            iterator = self.body_iterator
            if isinstance(iterator, AsyncGenerator):
                with contextlib.suppress(BaseException):
                    await iterator.aclose()
            if not self.finished:
                self.worker.tell(_worker_drop, self.key)
            self.release()


def downloads_router(settings: Settings, catalog: LessonCatalog) -> APIRouter:
    """The download route, ``GET /api/lessons/{lesson_id}/run``, bounded by the
    ``download_*`` settings (module docstring). Its Gate is ``app.state.downloads``."""
    max_rows = settings.download_max_rows
    running = settings.download_running
    waiting = settings.download_waiting
    time_limit = settings.download_time_limit_s
    stream_limit = settings.download_stream_limit_s
    gate = Gate(running, waiting, retry_guess_s=min(time_limit, 10.0))
    keys = itertools.count(1)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        app.state.downloads = gate
        try:
            yield
        finally:
            await gate.close()

    router = APIRouter(lifespan=lifespan)

    async def lesson_or_error(lesson_id: str) -> Lesson:
        entry = await asyncio.to_thread(catalog.get, lesson_id)  # may re-read the file
        if entry is None:
            raise HTTPException(404, f"no lesson {lesson_id!r}")
        if entry.lesson is None:
            raise HTTPException(
                422, {"id": lesson_id, "broken": True, "error": entry.error, "issues": entry.issues}
            )
        return entry.lesson

    @router.get("/api/lessons/{lesson_id}/run")
    async def headless_run(
        request: Request,
        lesson_id: str,
        controller: str | None = Query(None, description="run name; default the first"),
        duration: float | None = Query(None, description="[s]; default the lesson's"),
        format: Literal["csv", "json"] = Query("json"),
        hz: float | None = Query(None, description="sample rate [Hz]; default 1000"),
    ) -> Response:
        """Run one controller headless from t = 0 and download every signal
        (the CSV layout is in server/headless.py)."""
        lesson = await lesson_or_error(lesson_id)
        name = controller or lesson.runs[0]
        if name not in lesson.experiment.controllers:
            raise HTTPException(
                422,
                f"no controller {name!r} in {lesson_id} "
                f"(it has {', '.join(lesson.experiment.controllers)})",
            )
        seconds = float(lesson.experiment.duration if duration is None else duration)
        if not (math.isfinite(seconds) and 0 < seconds <= settings.max_run_duration_s):
            raise HTTPException(
                422,
                f"duration must be within (0, {settings.max_run_duration_s:g}] s, not {duration}",
            )
        rate = settings.run_sample_hz if hz is None else hz
        if not (math.isfinite(rate) and 0 < rate <= 1e6):
            raise HTTPException(422, f"hz must be within (0, 1e6], not {hz}")
        check_rows(seconds, rate, float(lesson.experiment.dt), max_rows)
        if gate.full():
            retry = gate.retry_after_s()
            raise HTTPException(
                429,
                f"the server is already preparing {gate.admitted} downloads (it runs "
                f"{running} at a time and lets {waiting} wait, so that the live lessons "
                f"keep their speed); try again in {retry} s",
                headers={"Retry-After": str(retry)},
            )

        gate.admitted += 1
        worker: Worker | None = None
        started = time.monotonic()
        released = False

        def release() -> None:
            nonlocal released
            if not released:
                released = True
                gate.admitted -= 1
                if worker is not None:
                    gate.give_back(worker, time.monotonic() - started)

        key = next(keys)
        gone = asyncio.ensure_future(_disconnected(request.receive))
        try:
            worker = await _unless_gone(gate.take(), gone)
            if gone.done():
                raise ClientGoneError
            started = time.monotonic()
            job = (key, lesson_id, lesson.experiment, name, seconds, rate, format)
            rows = await _unless_gone(worker.call(time_limit, _worker_run, *job), gone)
        except ClientGoneError:
            release()
            log.info("download %s/%s: the client went away before it started", lesson_id, name)
            return Response(status_code=499)  # nobody reads it
        except WorkerLostError as exc:
            release()
            log.warning("download %s/%s %g s: %s; worker replaced", lesson_id, name, seconds, exc)
            raise HTTPException(
                503,
                f"the run of {name!r} for {seconds:g} s took longer than the {time_limit:g} s "
                "a download may take on this server (downloads run beside the live lessons, "
                "at low priority) and was stopped; ask for less: a shorter duration",
            ) from exc
        except BaseException:
            release()
            raise
        finally:
            gone.cancel()
        log.info(
            "download %s/%s %g s at %g Hz: %d rows, run in %.2f s",
            *(lesson_id, name, seconds, rate, rows, time.monotonic() - started),
        )
        filename = f"{lesson_id}-{name}-{seconds:g}s.{format}"
        return DownloadResponse(
            worker,
            key,
            release,
            pull_limit_s=time_limit,
            stream_limit_s=stream_limit,
            media_type="text/csv; charset=utf-8" if format == "csv" else "application/json",
            headers={"Content-Disposition": f'attachment; filename="{filename}"'},
        )

    return router


def check_rows(seconds: float, hz: float, dt: float, max_rows: int) -> int:
    """The rows of a download of ``seconds`` at ``hz`` (server.headless.SampledRun keeps
    every ``round(1 / (hz dt))``-th, at least every one, of ``round(seconds / dt)``
    steps); beyond ``max_rows``, 413 saying how to ask for less."""
    steps = int(round(seconds / dt))
    every = max(1, round(1.0 / (hz * dt)))
    rows = -(-steps // every)
    if rows <= max_rows:
        return rows
    rate = 1.0 / (every * dt)  # what is kept: at most one row per step
    fits_every = -(-steps // max_rows)  # the smallest decimation that fits
    raise HTTPException(
        413,
        f"{seconds:g} s x {rate:g} Hz is {rows:,} rows, more than the {max_rows:,} one "
        f"download may hold on this server; ask for less: a lower hz (at most "
        f"{1.0 / (fits_every * dt):g} Hz for {seconds:g} s) or a shorter duration (at "
        f"most {max_rows * every * dt:g} s at {rate:g} Hz)",
    )
