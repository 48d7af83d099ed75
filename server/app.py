"""The lab server: one port for the pages, the REST API and one websocket per student.

``create_app(settings)`` builds everything (nothing happens at import time, so tests
can vary the configuration); ``run_server`` is what ``adaptlab serve`` calls.

Routes
------
``/``                         static/index.html, the lesson catalogue
``/lessons/{id}``             static/lesson.html (the page asks the API for the lesson)
``/static/...``               static/
``/vendor/meshcat/main.min.js``  the viewer bundle inside the installed meshcat package
``/vendor/{uplot,katex,marked}/...``  node_modules/<lib>/{dist,dist,lib}
``GET /api/lessons``          [{id, title, summary, paper, broken}] (+ error when broken)
``GET /api/lessons/{id}``     the lesson as JSON (422 with the loader's issues if broken)
``GET /api/lessons/{id}/run`` headless run, every signal as CSV or JSON
``GET /api/schema``           the lesson JSON Schema (lessons/lesson.schema.json)
``GET /api/status``           sessions and scheduler load
``WS  /ws/{id}``              a live session (docs/architecture.md §3)
"""

from __future__ import annotations

import asyncio
import contextlib
import csv
import gzip
import hashlib
import io
import logging
import math
import mimetypes
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import orjson
from fastapi import FastAPI, HTTPException, Query, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import Response
from starlette.middleware.gzip import GZipMiddleware

from server.protocol import ProtocolError, encode
from server.session import Hub, ServerFullError, pump
from server.settings import Settings

log = logging.getLogger("adaptlab.app")

VENDOR_DIRS = {"uplot": "uplot/dist", "katex": "katex/dist", "marked": "marked/lib"}
"""/vendor/<name>/ -> node_modules/<path>: only the built files, never a package's sources."""

_COMPRESSIBLE = ("text/", "application/javascript", "application/json", "image/svg+xml")
mimetypes.add_type("text/javascript", ".js")
mimetypes.add_type("text/javascript", ".mjs")
mimetypes.add_type("font/woff2", ".woff2")
mimetypes.add_type("image/svg+xml", ".svg")


# ---------------------------------------------------------------------------------------
# Lessons on disk
# ---------------------------------------------------------------------------------------


@dataclass
class LessonEntry:
    """One lesson file: the loaded Lesson, or why it does not load."""

    id: str
    path: Path
    mtime_ns: int
    lesson: Any = None
    error: str | None = None
    issues: list[dict[str, Any]] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        """The catalogue entry."""
        if self.lesson is None:
            return {
                "id": self.id,
                "title": self.id,
                "summary": "",
                "paper": "",
                "broken": True,
                "error": self.error,
            }
        return {
            "id": self.id,
            "title": self.lesson.title,
            "summary": self.lesson.summary,
            "paper": getattr(self.lesson, "paper", ""),
            "broken": False,
        }


class LessonCatalog:
    """The lessons of a directory, reloaded when a file changes (instructors edit live).

    A file that does not load is listed as broken with the loader's message; it never
    takes the others or the server down.
    """

    def __init__(self, directory: Path) -> None:
        self.directory = directory
        self._entries: dict[str, LessonEntry] = {}
        self._lock = threading.Lock()

    def _load(self, lesson_id: str, path: Path, mtime_ns: int) -> LessonEntry:
        from server.lesson import LessonError, load_lesson

        entry = LessonEntry(lesson_id, path, mtime_ns)
        try:
            entry.lesson = load_lesson(path)
        except LessonError as exc:
            entry.error = str(exc)
            entry.issues = [
                {"file": i.file, "line": i.line, "path": i.path, "message": i.message}
                for i in getattr(exc, "issues", [])
            ]
        except Exception as exc:  # a loader bug must not take the catalogue down
            log.exception("lesson %s failed to load", path)
            entry.error = f"{path.name}: {type(exc).__name__}: {exc}"
        return entry

    def refresh(self) -> dict[str, LessonEntry]:
        """Re-read changed, new and removed files; returns {id: entry} in name order."""
        with self._lock:
            found: dict[str, LessonEntry] = {}
            for path in sorted(self.directory.glob("*.yaml")):
                lesson_id = path.stem
                try:
                    mtime_ns = path.stat().st_mtime_ns
                except OSError:
                    continue
                old = self._entries.get(lesson_id)
                if old is not None and old.mtime_ns == mtime_ns and old.path == path:
                    found[lesson_id] = old
                else:
                    found[lesson_id] = self._load(lesson_id, path, mtime_ns)
            self._entries = found
            return dict(found)

    def get(self, lesson_id: str) -> LessonEntry | None:
        """The entry of ``lesson_id`` (re-read if its file changed), or None."""
        return self.refresh().get(lesson_id)


# ---------------------------------------------------------------------------------------
# Static files with a cached gzip body
# ---------------------------------------------------------------------------------------


class AssetFiles:
    """Files under one directory, served with ETag and a gzip body compressed once.

    The viewer bundle alone is ~1 MB; gzipping it per request for a class of thirty
    would cost seconds of CPU at the start of every lesson.
    """

    MAX_CACHED_BYTES = 8 * 1024 * 1024

    def __init__(self, directory: Path | None, cache_control: str) -> None:
        self.directory = None if directory is None else directory.resolve()
        self.cache_control = cache_control
        self._gzip: dict[tuple[Path, int], bytes] = {}
        self._lock = threading.Lock()

    def _resolve(self, relative: str) -> Path:
        if self.directory is None or not self.directory.is_dir():
            raise HTTPException(404, "this asset directory is not installed (run `npm ci`)")
        target = (self.directory / relative).resolve()
        if not target.is_relative_to(self.directory) or not target.is_file():
            raise HTTPException(404, f"no file {relative!r}")
        return target

    def response(self, relative: str, request: Request) -> Response:
        """The file at ``relative`` (404 outside the directory or if missing)."""
        path = self._resolve(relative)
        stat = path.stat()
        etag = (
            '"'
            + hashlib.blake2s(
                f"{path}:{stat.st_mtime_ns}:{stat.st_size}".encode(), digest_size=8
            ).hexdigest()
            + '"'
        )
        headers = {"ETag": etag, "Cache-Control": self.cache_control, "Vary": "Accept-Encoding"}
        if request.headers.get("if-none-match") == etag:
            return Response(status_code=304, headers=headers)
        media_type = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
        if media_type.startswith("text/"):
            media_type += "; charset=utf-8"
        wants_gzip = "gzip" in request.headers.get("accept-encoding", "")
        compressible = (
            media_type.startswith(_COMPRESSIBLE) and 1024 < stat.st_size <= self.MAX_CACHED_BYTES
        )
        if wants_gzip and compressible:
            key = (path, stat.st_mtime_ns)
            with self._lock:
                body = self._gzip.get(key)
            if body is None:
                body = gzip.compress(path.read_bytes(), compresslevel=6, mtime=0)
                with self._lock:
                    self._gzip = {k: v for k, v in self._gzip.items() if k[0] != path}
                    self._gzip[key] = body
            headers["Content-Encoding"] = "gzip"
            return Response(body, media_type=media_type, headers=headers)
        return Response(path.read_bytes(), media_type=media_type, headers=headers)


# ---------------------------------------------------------------------------------------
# Headless runs
# ---------------------------------------------------------------------------------------


def _headless(lesson: Any, controller: str, duration: float, sample_hz: float) -> dict[str, Any]:
    """Run one controller of ``lesson`` from t = 0 for ``duration`` [s]; signals every
    ``1/sample_hz`` [s] (at most every step). Non-finite rows (a divergence) are cut."""
    from server.experiment import build_simulations
    from sim.simulate import run

    sim = build_simulations(lesson.experiment, [controller])[controller]
    result = run(sim, duration)
    every = max(1, round(1.0 / (sample_hz * sim.dt)))
    blocks = {name: np.asarray(v)[::every] for name, v in result.signals.items()}
    t = np.asarray(result.t)[::every]
    finite = np.ones(t.shape[0], dtype=bool)
    for block in blocks.values():
        finite &= np.isfinite(block).all(axis=1)
    keep = int(np.argmin(finite)) if not finite.all() else t.shape[0]
    diverged = result.diverged
    return {
        "lesson": None,
        "controller": controller,
        "dt": sim.dt,
        "sample_dt": every * sim.dt,
        "duration": duration,
        "t": np.ascontiguousarray(t[:keep]),
        "signals": {
            name: {
                "unit": sim.signals[name].unit,
                "labels": list(sim.signals[name].labels),
                "values": np.ascontiguousarray(block[:keep]),
            }
            for name, block in blocks.items()
            if name != "t"
        },
        "diverged": None
        if diverged is None
        else {"t": float(diverged.t), "message": diverged.message, "advice": diverged.advice},
    }


def _csv(run: dict[str, Any]) -> str:
    out = io.StringIO()
    writer = csv.writer(out)
    header = ["t [s]"]
    columns = [run["t"]]
    for name, signal in run["signals"].items():
        values = signal["values"]
        unit = f" [{signal['unit']}]" if signal["unit"] else ""
        for i in range(values.shape[1]):
            header.append(f"{name}[{i}]{unit}" if values.shape[1] > 1 else f"{name}{unit}")
            columns.append(values[:, i])
    writer.writerow(header)
    table = np.column_stack(columns) if columns[0].size else np.empty((0, len(columns)))
    for row in table:
        writer.writerow([repr(float(x)) for x in row])
    return out.getvalue()


# ---------------------------------------------------------------------------------------
# The app
# ---------------------------------------------------------------------------------------


def create_app(settings: Settings | None = None) -> FastAPI:
    """A fresh lab server for ``settings`` (default: from the ADAPTLAB_* environment)."""
    settings = settings if settings is not None else Settings()
    catalog = LessonCatalog(settings.lessons_dir)

    def build(experiment: Any, names: list[str] | None) -> Any:
        from server.experiment import build_simulations

        return build_simulations(experiment, names)

    hub = Hub(settings, build)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        hub.start()
        if settings.warm_up:
            hub.warm_up(e.lesson for e in catalog.refresh().values() if e.lesson is not None)
        try:
            yield
        finally:
            await hub.stop()

    app = FastAPI(
        title="Adaptive Control Lab",
        summary="Watch neural networks learn to control robots, live in the browser",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.catalog = catalog
    app.state.hub = hub
    app.add_middleware(GZipMiddleware, minimum_size=settings.gzip_min_bytes)

    static = AssetFiles(settings.static_dir, "no-cache")
    # npm and pip pin these versions, so a browser may keep them for a day.
    vendor = {
        name: AssetFiles(
            None if settings.node_modules_dir is None else settings.node_modules_dir / sub,
            "public, max-age=86400",
        )
        for name, sub in VENDOR_DIRS.items()
    }
    meshcat_files = AssetFiles(settings.meshcat_dist_dir, "public, max-age=86400")

    def entry_or_404(lesson_id: str) -> LessonEntry:
        entry = catalog.get(lesson_id)
        if entry is None:
            raise HTTPException(404, f"no lesson {lesson_id!r}")
        return entry

    def lesson_or_error(lesson_id: str) -> Any:
        entry = entry_or_404(lesson_id)
        if entry.lesson is None:
            raise HTTPException(
                422, {"id": lesson_id, "broken": True, "error": entry.error, "issues": entry.issues}
            )
        return entry.lesson

    # -- pages --------------------------------------------------------------------------
    @app.get("/", include_in_schema=False)
    def catalogue_page(request: Request) -> Response:
        return static.response("index.html", request)

    @app.get("/lessons/{lesson_id}", include_in_schema=False)
    def lesson_page(lesson_id: str, request: Request) -> Response:
        entry_or_404(lesson_id)  # a broken lesson still gets its page, which shows why
        return static.response("lesson.html", request)

    @app.get("/static/{path:path}", include_in_schema=False)
    def static_file(path: str, request: Request) -> Response:
        return static.response(path, request)

    @app.get("/vendor/meshcat/main.min.js", include_in_schema=False)
    def meshcat_bundle(request: Request) -> Response:
        return meshcat_files.response("main.min.js", request)

    @app.get("/vendor/{library}/{path:path}", include_in_schema=False)
    def vendor_file(library: str, path: str, request: Request) -> Response:
        files = vendor.get(library)
        if files is None:
            raise HTTPException(404, f"no vendored library {library!r}")
        return files.response(path, request)

    @app.get("/favicon.ico", include_in_schema=False)
    def favicon(request: Request) -> Response:
        return static.response("favicon.svg", request)

    # -- API ----------------------------------------------------------------------------
    @app.get("/api/lessons")
    def list_lessons() -> list[dict[str, Any]]:
        """Every lesson file: {id, title, summary, paper, broken[, error]}."""
        return [entry.summary() for entry in catalog.refresh().values()]

    @app.get("/api/lessons/{lesson_id}")
    def get_lesson(lesson_id: str) -> Response:
        """The validated lesson as JSON (the YAML's content with defaults filled in)."""
        lesson = lesson_or_error(lesson_id)
        data = lesson.model_dump(mode="json")
        data["id"] = lesson_id
        data["runs"] = list(getattr(lesson, "runs", None) or data.get("compare") or [])
        return Response(orjson.dumps(data), media_type="application/json")

    @app.get("/api/schema")
    def get_schema() -> Response:
        """The lesson JSON Schema, for editors and validators."""
        path = settings.schema_file
        if path is None or not path.is_file():
            raise HTTPException(404, f"no lesson schema at {path}; `adaptlab schema` writes it")
        return Response(path.read_bytes(), media_type="application/schema+json")

    @app.get("/api/lessons/{lesson_id}/run")
    def headless_run(
        lesson_id: str,
        controller: str | None = Query(None, description="run name; default the first"),
        duration: float | None = Query(None, description="[s]; default the lesson's"),
        format: Literal["csv", "json"] = Query("json"),
        hz: float | None = Query(None, description="sample rate [Hz]; default 1000"),
    ) -> Response:
        """Run one controller headless from t = 0 and download every signal."""
        lesson = lesson_or_error(lesson_id)
        runs = list(getattr(lesson, "runs", None) or lesson.experiment.controllers)
        name = controller or runs[0]
        if name not in lesson.experiment.controllers:
            raise HTTPException(
                422,
                f"no controller {name!r} in {lesson_id} "
                f"(it has {', '.join(lesson.experiment.controllers)})",
            )
        seconds = float(
            getattr(lesson.experiment, "duration", 10.0) if duration is None else duration
        )
        if not (math.isfinite(seconds) and 0 < seconds <= settings.max_run_duration_s):
            raise HTTPException(
                422,
                f"duration must be within (0, {settings.max_run_duration_s:g}] s, not {duration}",
            )
        rate = settings.run_sample_hz if hz is None else hz
        if not (math.isfinite(rate) and 0 < rate <= 1e6):
            raise HTTPException(422, f"hz must be within (0, 1e6], not {hz}")
        result = _headless(lesson, name, seconds, rate)
        result["lesson"] = lesson_id
        filename = f"{lesson_id}-{name}-{seconds:g}s.{format}"
        headers = {"Content-Disposition": f'attachment; filename="{filename}"'}
        if format == "csv":
            return Response(_csv(result), media_type="text/csv; charset=utf-8", headers=headers)
        return Response(encode(result), media_type="application/json", headers=headers)

    @app.get("/api/status")
    def status() -> dict[str, Any]:
        """How loaded the server is: sessions, tick time, share of real time granted."""
        return hub.status()

    # -- websocket ----------------------------------------------------------------------
    @app.websocket("/ws/{lesson_id}")
    async def lesson_socket(websocket: WebSocket, lesson_id: str) -> None:
        await websocket.accept()

        async def refuse(code: Any, message: str, close_code: int) -> None:
            await websocket.send_text(
                encode(ProtocolError(code, message, "lesson").to_message()).decode()
            )
            await websocket.close(close_code)

        entry = await asyncio.to_thread(catalog.get, lesson_id)
        if entry is None:
            await refuse("unknown_lesson", f"no lesson {lesson_id!r}", 4404)
            return
        if entry.lesson is None:
            await refuse("broken_lesson", entry.error or "the lesson file does not load", 4422)
            return
        try:
            session = await hub.open(lesson_id, entry.lesson)
        except ServerFullError as exc:
            await refuse("server_full", f"{exc}; try again in a minute", 1013)
            return
        except Exception as exc:
            log.exception("cannot start lesson %s", lesson_id)
            await refuse("broken_lesson", f"the lesson cannot start: {exc}", 4422)
            return
        sender = asyncio.create_task(pump(session, websocket.send_text, encode))
        try:
            while True:
                message = await websocket.receive()
                if message["type"] == "websocket.disconnect":
                    break
                raw = message.get("text")
                if raw is None:
                    raw = message.get("bytes") or b""
                hub.receive(session, raw)
                if sender.done():
                    break
        except WebSocketDisconnect:
            pass
        finally:
            hub.close(session)
            sender.cancel()
            # The sender ends by cancellation or by the socket having gone away.
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await sender

    return app


def run_server(
    host: str | None = None, port: int | None = None, lessons_dir: Path | str | None = None
) -> None:
    """Serve the lab with uvicorn until interrupted (``adaptlab serve``).

    Arguments left None come from the ADAPTLAB_* environment or the defaults. With
    ``ADAPTLAB_WORKERS`` > 1, that many processes share the port (the kernel spreads the
    connections); each builds its app from the environment, so the arguments are passed
    on as ADAPTLAB_* variables.
    """
    import os

    import uvicorn

    overrides: dict[str, Any] = {}
    if host is not None:
        overrides["host"] = host
    if port is not None:
        overrides["port"] = port
    if lessons_dir is not None:
        overrides["lessons_dir"] = Path(lessons_dir)
    settings = Settings(**overrides)  # validates before anything starts
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    options: dict[str, Any] = {
        "host": settings.host,
        "port": settings.port,
        # Anything much bigger than the protocol's own limit is hostile: close the socket
        # at the framing level instead of buffering it. Between the two limits the session
        # answers with a `too_large` error and carries on.
        "ws_max_size": max(65536, 16 * settings.max_message_bytes),
        "ws": settings.ws_impl,
        "ws_per_message_deflate": settings.ws_deflate,
        "ws_ping_interval": 20.0,
        "ws_ping_timeout": 20.0,
        "log_level": "info",
        "access_log": False,
    }
    if settings.workers > 1:
        for key, value in overrides.items():
            os.environ[f"ADAPTLAB_{key.upper()}"] = str(value)
        uvicorn.run("server.app:create_app", factory=True, workers=settings.workers, **options)
    else:
        uvicorn.run(create_app(settings), **options)
