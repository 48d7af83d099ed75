"""Runs on the page: the store of run files and its routes (``Save run``, ``Open run``,
a short link).

A run file (server/runfile.py) is a few kB from which a run is regenerated exactly, so
a page can keep a student's run by storing one: ``POST /api/runs`` takes a run file, or
the page's latest ``run_log`` message (docs/architecture.md §3) plus the row it has
reached, which the server completes with the catalogue's lesson text, but only when
that text is still the one the run was made on (its sha256); otherwise 409, since the
same controls on another text are another run.

Stored files live in ``<data_dir>/runs/<id>.json``, ``id`` being the first 16 hex
digits of the sha256 of the stored (canonical) text, so storing the same run twice
gives the same id and one file. What a class can cost the disk is bounded: every file
is at most ``runfile.MAX_FILE_BYTES``; one client address may store
``RunLimits.per_client_per_minute`` runs a minute (429 beyond); the store keeps at most
``max_files`` files and ``max_bytes`` bytes, dropping the oldest (by last save) first.

Routes::

    POST /api/runs              body: a run file, or a run log + "end_row" -> {id, url, lesson}
                                413 too large, 422 located problems, 409 lesson changed,
                                429 too many, 404 no such lesson
    GET  /api/runs/{id}         the run file (?download=1: as <lesson>-run.json)
    GET  /runs/{id}             303 to /lessons/<lesson>?run=<id>

A session restores a stored run with the websocket message ``{"type": "restore",
"run": id}`` (server/session.py), from the same store (:func:`load_run`).
"""

from __future__ import annotations

import asyncio
import hashlib
import logging
import os
import re
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import orjson
from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import JSONResponse, RedirectResponse, Response

from adaptlab.server.protocol import RateLimiter
from adaptlab.server.runfile import MAX_FILE_BYTES, RunFile, RunFileError, parse_run_file
from adaptlab.server.security import client_address

if TYPE_CHECKING:
    from adaptlab.server.catalogue import LessonCatalog, LessonEntry
    from adaptlab.server.settings import Settings

log = logging.getLogger("adaptlab.runs")

RUN_ID = re.compile(r"[0-9a-f]{16}")
"""A stored run's id: the first 16 hex digits of the sha256 of its file."""

MAX_RESTORE_S = 600.0
"""Simulated seconds a live session re-runs to restore a run (on its worker, in chunks);
a longer run is refused there and replays with ``adaptlab replay``."""

_LOG_KEYS = {"type", "lesson_id", "lesson_sha256", "variant_seed", "initial", "events", "dt",
             "end_row"}  # fmt: skip


@dataclass(frozen=True)
class RunLimits:
    """What the run store may cost (server/settings.py: ``max_stored_runs``,
    ``max_stored_run_bytes``, ``runs_per_minute``)."""

    max_files: int
    max_bytes: int  # [bytes] a typical run file is 10-30 kB
    per_client_per_minute: int


def limits_from(settings: Settings) -> RunLimits:
    return RunLimits(settings.max_stored_runs, settings.max_stored_run_bytes,
                     settings.runs_per_minute)  # fmt: skip


def runs_dir(settings: Settings) -> Path:
    return Path(settings.data_dir) / "runs"


class RunStore:
    """Run files on disk, at most ``limits.max_files`` files and ``max_bytes`` bytes
    (oldest last-saved first out). Thread-safe: the routes run on a thread pool."""

    def __init__(self, directory: Path, limits: RunLimits) -> None:
        self.directory = directory
        self.limits = limits
        self._lock = threading.Lock()

    def path(self, run_id: str) -> Path | None:
        """Where run ``run_id`` lives, or None for a string that is not an id."""
        return self.directory / f"{run_id}.json" if RUN_ID.fullmatch(run_id) else None

    def save(self, run: RunFile) -> str:
        """Store ``run`` (validated) and return its id; the same run gives the same id."""
        data = run.dumps().encode("utf-8")
        run_id = hashlib.sha256(data).hexdigest()[:16]
        path = self.directory / f"{run_id}.json"
        with self._lock:
            self.directory.mkdir(parents=True, exist_ok=True)
            if path.is_file():
                os.utime(path)  # saved again: the newest, the last to be dropped
            else:
                partial = path.with_suffix(f".{os.getpid()}.part")
                partial.write_bytes(data)
                os.replace(partial, path)
            self._prune(keep=path)
        return run_id

    def _prune(self, keep: Path) -> None:
        files = []
        for entry in os.scandir(self.directory):
            if entry.name.endswith(".json") and entry.is_file():
                stat = entry.stat()
                files.append((stat.st_mtime_ns, stat.st_size, Path(entry.path)))
        files.sort()
        count, size = len(files), sum(f[1] for f in files)
        for _, bytes_, path in files:
            if count <= self.limits.max_files and size <= self.limits.max_bytes:
                break
            if path == keep:
                continue
            path.unlink(missing_ok=True)
            count, size = count - 1, size - bytes_

    def read_bytes(self, run_id: str) -> bytes | None:
        path = self.path(run_id)
        if path is None or not path.is_file():
            return None
        try:
            return path.read_bytes()
        except OSError:
            return None


def load_run(settings: Settings, run_id: str) -> RunFile | None:
    """The stored run ``run_id`` parsed and validated again (the disk is not trusted
    more than a client), or None when there is no such run. RunFileError if broken."""
    raw = RunStore(runs_dir(settings), limits_from(settings)).read_bytes(run_id)
    return None if raw is None else parse_run_file(raw, f"run {run_id}")


class LessonChangedError(Exception):
    """A run log of a lesson text the catalogue no longer has."""


def run_from_log(body: dict[str, Any], entry: LessonEntry) -> RunFile:
    """A page's ``run_log`` plus ``end_row``, completed with ``entry``'s text into a
    validated run file. LessonChangedError if the text is no longer the log's;
    RunFileError (located) for anything else wrong."""
    from adaptlab.server.classroom import package_version
    from adaptlab.server.runfile import FORMAT
    from adaptlab.server.tasks import draw_variant

    unknown = sorted(str(k)[:40] for k in body if k not in _LOG_KEYS)
    if unknown:
        raise RunFileError("<run log>", [(k, f"unknown key (known: {', '.join(sorted(_LOG_KEYS))})")
                                         for k in unknown])  # fmt: skip
    raw_text = entry.path.read_bytes()
    if body.get("lesson_sha256") != hashlib.sha256(raw_text).hexdigest():
        raise LessonChangedError(entry.id)
    seed = body.get("variant_seed")
    assert entry.lesson is not None
    values: dict[str, float] = {}
    if isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0:
        values = draw_variant(entry.lesson.variants, seed)
    end_row = body.get("end_row")
    dt = float(entry.lesson.experiment.dt)
    events = body.get("events", [])
    if isinstance(events, list):  # the reader's t; parse_run_file checks the rest
        events = [{**e, "t": e["row"] * dt} if isinstance(e, dict) and isinstance(e.get("row"), int)
                  else e for e in events]  # fmt: skip
    document = {
        "format": FORMAT,
        "version": package_version(),
        "lesson": {"id": entry.id, "sha256": hashlib.sha256(raw_text).hexdigest(),
                   "text": raw_text.decode("utf-8")},
        "variant": {"seed": seed, "values": values},
        "initial": body.get("initial", {}),
        "events": events,
        "end": {"row": end_row, "t": end_row * dt if isinstance(end_row, int | float) else None},
    }  # fmt: skip
    return parse_run_file(orjson.dumps(document), "<run log>")


def _problems(exc: RunFileError) -> dict[str, Any]:
    return {"message": "the run file has problems",
            "problems": [{"where": where, "message": message}
                         for where, message in exc.problems[:50]]}  # fmt: skip


def _lesson_of(data: bytes) -> str:
    """The lesson id of a stored (trusted, our own) run file, safe for a file name."""
    lesson_id = str(orjson.loads(data).get("lesson", {}).get("id", "run"))
    return re.sub(r"[^A-Za-z0-9_.-]", "_", lesson_id)[:100] or "run"


def runs_router(settings: Settings, catalog: LessonCatalog) -> APIRouter:
    """The routes of the module docstring, on the store under ``<data_dir>/runs``."""
    router = APIRouter()
    limits = limits_from(settings)
    store = RunStore(runs_dir(settings), limits)
    limiters: dict[str, RateLimiter] = {}

    def allowed(request: Request) -> bool:
        client = client_address(request.client.host if request.client else None,
                                request.headers.get("x-forwarded-for"),
                                settings.trusted_proxies)  # fmt: skip
        if len(limiters) > 10_000:  # a bounded memory of who stored what
            limiters.clear()
        limiter = limiters.setdefault(client, RateLimiter(limits.per_client_per_minute, 60.0))
        return limiter.allow()

    async def body_of(request: Request) -> bytes:
        declared = request.headers.get("content-length")
        if declared is not None and declared.isdigit() and int(declared) > MAX_FILE_BYTES:
            raise HTTPException(413, f"a run file is at most {MAX_FILE_BYTES // 1024} kB")
        chunks, size = [], 0
        async for chunk in request.stream():
            size += len(chunk)
            if size > MAX_FILE_BYTES:
                raise HTTPException(413, f"a run file is at most {MAX_FILE_BYTES // 1024} kB")
            chunks.append(chunk)
        return b"".join(chunks)

    def parse(raw: bytes) -> RunFile:
        try:
            body = orjson.loads(raw)
        except orjson.JSONDecodeError as exc:
            raise RunFileError("<run>", [("(file)", f"not JSON ({exc})")]) from None
        if isinstance(body, dict) and "format" not in body and "lesson_id" in body:
            lesson_id = body.get("lesson_id")
            entry = catalog.get(lesson_id) if isinstance(lesson_id, str) else None
            if entry is None or entry.lesson is None:
                raise HTTPException(404, f"no lesson {str(lesson_id)[:60]!r} that loads here")
            return run_from_log(body, entry)
        return parse_run_file(raw, "<run>")

    @router.post("/api/runs", status_code=201)
    async def store_run(request: Request) -> Response:
        """Store a run file, or a page's run log plus ``end_row``: {id, url, lesson}."""
        if not allowed(request):
            raise HTTPException(429, f"at most {limits.per_client_per_minute} runs a minute "
                                "from one computer; try again in a minute",
                                headers={"Retry-After": "60"})  # fmt: skip
        raw = await body_of(request)
        try:
            # Validating builds the lesson's runs: off the event loop.
            run = await asyncio.to_thread(parse, raw)
            run_id = await asyncio.to_thread(store.save, run)
        except LessonChangedError:
            raise HTTPException(409, "the lesson has changed since this run; the run file "
                                "of it cannot be made here any more") from None  # fmt: skip
        except RunFileError as exc:
            return JSONResponse(_problems(exc), status_code=422)
        return JSONResponse({"id": run_id, "url": f"/runs/{run_id}", "lesson": run.lesson_id},
                            status_code=201)  # fmt: skip

    @router.get("/api/runs/{run_id}")
    def get_run(run_id: str, download: bool = False) -> Response:
        """The stored run file (``?download=1``: as an attachment ``<lesson>-run.json``)."""
        data = store.read_bytes(run_id)
        if data is None:
            raise HTTPException(404, f"no run {run_id[:40]!r}")
        headers = {}
        if download:
            headers["Content-Disposition"] = f'attachment; filename="{_lesson_of(data)}-run.json"'
        return Response(data, media_type="application/json", headers=headers)

    @router.get("/runs/{run_id}", include_in_schema=False)
    def run_link(run_id: str) -> Response:
        """The short link of a run: its lesson's page, which restores it."""
        data = store.read_bytes(run_id)
        if data is None:
            raise HTTPException(404, f"no run {run_id[:40]!r}")
        lesson_id = str(orjson.loads(data).get("lesson", {}).get("id", ""))
        from urllib.parse import quote

        return RedirectResponse(f"/lessons/{quote(lesson_id, safe='')}?run={run_id}", 303)

    return router
