"""The lab server: one port for the pages, the REST API and one websocket per student.

``create_app(settings)`` builds everything (nothing happens at import time, so tests
can vary the configuration); ``run_server`` is what ``adaptlab serve`` calls.

Routes
------
``/``                         static/index.html, the lesson catalogue
``/lessons/{id}``             static/lesson.html (the page asks the API for the lesson); a
                              lesson that does not load gets a page with its errors instead
``/<anything else>``          404 page linking to the catalogue (``/api/...``: JSON errors)
``/static/...``               static/
``/vendor/meshcat/main.min.js``  the viewer bundle inside the installed meshcat package
``/vendor/{uplot,katex,marked}/...``  node_modules/<lib>/{dist,dist,lib}
``GET /api/lessons``          [{id, title, summary, paper, order, broken}] in file-name order
                              (+ error, first_error when broken)
``GET /api/papers``           [{id, authors, short_authors, title, venue, year, note,
                              lessons: [ids in catalogue order]}], papers in id order
``GET /api/lessons/{id}``     the lesson as JSON (422 with the loader's issues if broken)
``GET /api/lessons/{id}/run`` headless run, every signal as CSV or JSON
``GET /api/schema``           the lesson JSON Schema (lessons/lesson.schema.json)
``GET /api/status``           sessions and scheduler load
``POST /api/export``          a run file -> one offline HTML page of the run (server/export.py)
``POST /api/runs``            store a run file (or a run log) -> {id} (server/runs.py)
``GET /api/runs/{id}``        a stored run file (``?download=1``); ``/runs/{id}`` opens it
``/api/me``, ``/api/instructor/grades.csv``  students and the gradebook (server/classroom.py)
``WS  /ws/{id}``              a live session (docs/architecture.md §3)
``GET /openapi.json``         only with ``ADAPTLAB_API_DOCS=true`` (no Swagger/ReDoc pages)
``GET /healthz``, ``/readyz``, ``/metrics``  liveness, readiness (the simulation core loaded,
                              the database answering) and Prometheus metrics (server/metrics.py)

Every HTTP response carries the security headers of server/security.py (a strict
Content-Security-Policy, nosniff, no framing, no referrer); a path with a control
character is answered 400; a websocket whose Origin is another site's is refused.

The pieces live in their own modules: the catalogue (server/catalogue.py), the static
files (server/assets.py), headless runs and their CSV/JSON (server/headless.py), the
live sessions and their scheduler (server/scheduler.py); here they are wired to routes.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import orjson
from fastapi import FastAPI, HTTPException, Request, WebSocket, WebSocketDisconnect
from fastapi.exception_handlers import http_exception_handler
from fastapi.responses import JSONResponse, Response
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.middleware.gzip import GZipMiddleware

from adaptlab.server.assets import Assets
from adaptlab.server.capacity import LabFullError
from adaptlab.server.catalogue import LessonCatalog, LessonEntry, papers_with_lessons
from adaptlab.server.classroom import Classroom
from adaptlab.server.classroom import add_routes as add_classroom_routes
from adaptlab.server.downloads import downloads_router
from adaptlab.server.error_pages import broken_lesson_page, not_found_page
from adaptlab.server.export import export_router
from adaptlab.server.metrics import CONTENT_TYPE, MULTIPROC_ENV, Metrics, Readiness, one_line
from adaptlab.server.outbox import pump
from adaptlab.server.protocol import ErrorCode, PreparingMessage, ProtocolError, encode
from adaptlab.server.runs import runs_router
from adaptlab.server.scheduler import Hub, ServerFullError, TooManySessionsError
from adaptlab.server.security import SecurityMiddleware, client_address, origin_allowed
from adaptlab.server.settings import Settings
from adaptlab.server.tasks import public_task

if TYPE_CHECKING:
    from adaptlab.server.lesson import Lesson
    from adaptlab.server.systems import Experiment
    from adaptlab.sim.simulate import Simulation

log = logging.getLogger("adaptlab.app")

PREPARING_UPDATE_S = 3.0
"""[s] between two ``preparing`` messages to a page waiting for its system's compile."""

MIGRATION_RETRY_S = 5.0
"""[s] between two attempts to open (migrate) a classroom database that did not answer at
start: the lessons run meanwhile, /readyz says what is missing."""


def create_app(settings: Settings | None = None) -> FastAPI:
    """A fresh lab server for ``settings`` (default: from the ADAPTLAB_* environment)."""
    settings = settings if settings is not None else Settings()
    catalog = LessonCatalog(settings.lessons_dir)

    def build(experiment: Experiment, names: list[str] | None) -> dict[str, Simulation]:
        from adaptlab.server.simulations import build_simulations

        return build_simulations(experiment, names)

    metrics = Metrics()
    hub = Hub(settings, build, metrics)
    classroom = Classroom(settings)
    hub.store = classroom.store
    readiness = Readiness(hub, classroom.database)

    async def migrate() -> bool:
        try:
            await asyncio.to_thread(classroom.start)
        except Exception as exc:
            readiness.migration_error = one_line(exc)
            return False
        readiness.migration_error = None
        return True

    async def keep_migrating() -> None:
        while not await migrate():
            await asyncio.sleep(MIGRATION_RETRY_S)
        log.info("the classroom database %r answers now: students can join", classroom.database)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        retry: asyncio.Task[None] | None = None
        if not await migrate():
            # Serve anyway: the lessons need no database, and a replica started before its
            # database must join by itself once it answers (/readyz says 503 until then).
            log.error(
                "the classroom database %r cannot be opened (%s): lessons run, but students "
                "cannot join or be graded until it answers; retrying every %g s",
                classroom.database, readiness.migration_error, MIGRATION_RETRY_S,
            )  # fmt: skip
            retry = asyncio.create_task(keep_migrating(), name="adaptlab-migrate")
        hub.start()
        lessons = catalog.refresh()
        metrics.show_lessons([i for i, e in lessons.items() if e.lesson is not None])
        if settings.warm_up:
            hub.warm_up({i: e.lesson for i, e in lessons.items() if e.lesson is not None})
            if not settings.warm_up_in_background:
                await asyncio.to_thread(hub.warmup.join)
        try:
            yield
        finally:
            if retry is not None:
                retry.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await retry
            await hub.stop()

    app = FastAPI(
        title="Adaptive Control Lab",
        summary="Watch neural networks learn to control robots, live in the browser",
        lifespan=lifespan,
        # The Swagger and ReDoc pages load from a CDN (classrooms are offline) and a
        # class has no use for them; the OpenAPI description itself only on request.
        docs_url=None,
        redoc_url=None,
        openapi_url="/openapi.json" if settings.api_docs else None,
    )
    app.state.settings = settings
    app.state.catalog = catalog
    app.state.hub = hub
    app.state.classroom = classroom
    app.state.metrics = metrics
    app.state.readiness = readiness
    # Level 5, not Starlette's 9: a large download's CSV compresses 5-7x faster for 7% more
    # bytes, and this runs beside the live sessions.
    app.add_middleware(GZipMiddleware, minimum_size=settings.gzip_min_bytes, compresslevel=5)
    # Added last: the outermost, sees every request.
    app.add_middleware(
        SecurityMiddleware, on_refused=metrics.connections_refused["bad_path"].inc
    )
    refused_origins: set[str] = set()

    assets = Assets.from_settings(settings)
    static = assets.static

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException) -> Response:
        # A person who mistypes an address gets a page with a way back; a program asking
        # the API gets JSON, as before.
        if exc.status_code == 404 and not request.url.path.startswith("/api/"):
            return not_found_page(request.url.path)
        return await http_exception_handler(request, exc)

    def entry_or_404(lesson_id: str) -> LessonEntry:
        entry = catalog.get(lesson_id)
        if entry is None:
            raise HTTPException(404, f"no lesson {lesson_id!r}")
        return entry

    def lesson_or_error(lesson_id: str) -> Lesson:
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
        entry = catalog.get(lesson_id)
        if entry is None:
            return not_found_page(request.url.path)
        if entry.lesson is None:
            # Its websocket would refuse the page, which would retry for ever: say why here.
            return broken_lesson_page(entry)
        return static.response("lesson.html", request)

    @app.get("/static/{path:path}", include_in_schema=False)
    def static_file(path: str, request: Request) -> Response:
        return static.response(path, request)

    @app.get("/vendor/meshcat/main.min.js", include_in_schema=False)
    def meshcat_bundle(request: Request) -> Response:
        return assets.meshcat.response("main.min.js", request)

    @app.get("/vendor/{library}/{path:path}", include_in_schema=False)
    def vendor_file(library: str, path: str, request: Request) -> Response:
        return assets.vendor_file(library, path, request)

    @app.get("/favicon.ico", include_in_schema=False)
    def favicon(request: Request) -> Response:
        return static.response("favicon.svg", request)

    # -- API ----------------------------------------------------------------------------
    @app.get("/api/lessons")
    def list_lessons() -> list[dict[str, Any]]:
        """Every lesson file, in file-name order: {id, title, summary, paper, order,
        broken[, error, first_error]}."""
        return [entry.summary() for entry in catalog.refresh().values()]

    @app.get("/api/papers")
    def list_papers() -> list[dict[str, Any]]:
        """The catalogue by paper: each paper with a lesson (authors, title, venue, year;
        server/papers.py) in id order, with its lesson ids in catalogue order (the
        lessons' ``order`` key, then title)."""
        return papers_with_lessons(catalog.refresh().values())

    @app.get("/api/lessons/{lesson_id}")
    def get_lesson(lesson_id: str) -> Response:
        """The validated lesson as JSON (the YAML's content with defaults filled in)."""
        lesson = lesson_or_error(lesson_id)
        data = lesson.model_dump(mode="json")
        # A task's check, answer, correct options and solution never leave the server,
        # nor the step's claims (they name the numbers a predict asks for).
        for step, model in zip(data["steps"], lesson.steps, strict=True):
            step["tasks"] = [public_task(task) for task in model.tasks]
            step.pop("expect", None)
        data["variants"] = [
            {"path": v.path, "label": v.label, "unit": v.unit} for v in lesson.variants if v.show
        ]
        data["id"] = lesson_id
        data["runs"] = lesson.runs
        return Response(orjson.dumps(data), media_type="application/json")

    @app.get("/api/schema")
    def get_schema() -> Response:
        """The lesson JSON Schema, for editors and validators."""
        path = settings.schema_file
        if path is None or not path.is_file():
            raise HTTPException(404, f"no lesson schema at {path}; `adaptlab schema` writes it")
        return Response(path.read_bytes(), media_type="application/schema+json")

    app.include_router(downloads_router(settings, catalog))

    app.include_router(export_router(settings))
    app.include_router(runs_router(settings, catalog))
    add_classroom_routes(app, classroom, catalog, hub)

    @app.get("/api/status")
    def status() -> dict[str, Any]:
        """How loaded the server is: sessions, tick time, share of real time granted."""
        return hub.status()

    # -- operations (server/metrics.py) -------------------------------------------------
    @app.get("/healthz", include_in_schema=False)
    async def healthz() -> dict[str, str]:
        # On the event loop, doing nothing: it fails exactly when the loop is stuck.
        return {"status": "alive"}

    @app.get("/readyz", include_in_schema=False)
    async def readyz() -> Response:
        waiting = await readiness.waiting_for()
        if waiting:
            return JSONResponse({"status": "not ready", "waiting_for": waiting}, 503)
        return JSONResponse({"status": "ready"})

    @app.get("/metrics", include_in_schema=False)
    async def prometheus_metrics() -> Response:
        return Response(await asyncio.to_thread(metrics.exposition), media_type=CONTENT_TYPE)

    # -- websocket ----------------------------------------------------------------------
    @app.websocket("/ws/{lesson_id}")
    async def lesson_socket(websocket: WebSocket, lesson_id: str) -> None:
        origin = websocket.headers.get("origin")
        if not origin_allowed(origin, websocket.headers.get("host"), settings.allowed_origins):
            # Accepted only to say why: a close before accept reaches a browser as a bare
            # 403 (code 1006). No session is created and nothing else is sent.
            metrics.connection_refused("origin")
            if origin not in refused_origins and len(refused_origins) < 100:
                refused_origins.add(str(origin))
                log.warning(
                    "refused a websocket from origin %.100r for host %.100r (further "
                    "refusals of this origin are not logged; ADAPTLAB_ALLOWED_ORIGINS "
                    "admits more origins)",
                    origin,
                    websocket.headers.get("host"),
                )
            await websocket.accept()
            await websocket.close(1008, "origin not allowed: open the lesson from this server")
            return
        await websocket.accept()

        async def refuse(code: ErrorCode, message: str, close_code: int, reason: str) -> None:
            # The error message says it all to a page that reads it; the close reason (at
            # most 123 bytes) says what to do to one that only sees the close.
            await websocket.send_text(
                encode(ProtocolError(code, message, "lesson").to_message()).decode()
            )
            await websocket.close(close_code, reason)

        entry = await asyncio.to_thread(catalog.get, lesson_id)
        if entry is None:
            metrics.connection_refused("unknown_lesson")
            await refuse("unknown_lesson", f"no lesson {lesson_id!r}", 4404,
                         "no such lesson: open the catalogue")  # fmt: skip
            return
        if entry.lesson is None:
            metrics.connection_refused("broken_lesson")
            await refuse("broken_lesson", entry.error or "the lesson file does not load", 4422,
                         "the lesson file has errors: reload the page to see them")  # fmt: skip
            return
        system = entry.lesson.experiment.system
        if not hub.warmup.is_ready(system):
            # A first start compiles the core: say so (the page shows "preparing"), and
            # start the session once this system is ready (a client that left meanwhile
            # makes the next send fail, and nothing was created for it).
            hub.warmup.request(system)
            while not hub.warmup.is_ready(system):
                seconds = round(hub.warmup.seconds_left(system))
                preparing: PreparingMessage = {"type": "preparing", "system": system,
                                               "seconds": seconds}  # fmt: skip
                await websocket.send_text(encode(preparing).decode())
                await hub.warmup.wait(system, timeout=PREPARING_UPDATE_S)
        client = client_address(
            websocket.client.host if websocket.client else None,
            websocket.headers.get("x-forwarded-for"),
            settings.trusted_proxies,
        )
        try:
            student = await classroom.context(websocket, entry)
            session = await hub.open(lesson_id, entry.lesson, student, client)
        except LabFullError as exc:
            metrics.connection_refused("lab_full")
            await refuse("lab_full", str(exc), 1013, "the lab is full: try again in a minute")
            return
        except ServerFullError as exc:
            metrics.connection_refused("server_full")
            await refuse("server_full", f"{exc}; try again in a minute", 1013,
                         "the server is full: try again in a minute")  # fmt: skip
            return
        except TooManySessionsError as exc:
            metrics.connection_refused("too_many_sessions")
            await refuse("too_many_sessions", str(exc), 1013,
                         "too many sessions from this computer: close a lesson tab")  # fmt: skip
            return
        except Exception as exc:
            log.exception("cannot start lesson %s", lesson_id)
            metrics.connection_refused("cannot_start")
            await refuse("broken_lesson", f"the lesson cannot start: {exc}", 4422,
                         "the lesson cannot start: the server log says why")  # fmt: skip
            return
        sender = asyncio.create_task(pump(session.outbox, websocket.send_text))
        receiver = asyncio.create_task(_receive_into(websocket, hub, session))
        try:
            # Wait for the client to leave, the sender to fail, or the client to stop
            # reading: a socket that has not taken a message for max_send_stall_s, or
            # an outbox it let overflow, is closed (its memory and CPU go back to the class).
            while not receiver.done() and not sender.done():
                await asyncio.wait({receiver, sender}, timeout=1.0,
                                   return_when=asyncio.FIRST_COMPLETED)  # fmt: skip
                stalled = session.outbox.stalled_for(asyncio.get_running_loop().time())
                if session.outbox.overflowed or stalled > settings.max_send_stall_s:
                    log.warning("closing session %s of %s: the client does not read "
                                "(%.0f s on one message)", session.id, client, stalled)  # fmt: skip
                    sender.cancel()
                    with contextlib.suppress(Exception):
                        await asyncio.wait_for(
                            websocket.close(1008, "the page stopped reading; reload it"), 5.0
                        )
                    break
        finally:
            hub.close(session)
            for task in (sender, receiver):
                task.cancel()
            # The tasks end by cancellation or by the socket having gone away.
            for task in (sender, receiver):
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await task

    return app


async def _receive_into(websocket: WebSocket, hub: Hub, session: Any) -> None:
    """Hand every message of ``websocket`` to the hub until the client leaves."""
    with contextlib.suppress(WebSocketDisconnect):
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                return
            raw = message.get("text")
            if raw is None:
                raw = message.get("bytes") or b""
            hub.receive(session, raw)


def run_server(
    host: str | None = None, port: int | None = None, lessons_dir: Path | str | None = None
) -> None:
    """Serve the lab with uvicorn until interrupted (``adaptlab serve``).

    Arguments left None come from the ADAPTLAB_* environment or the defaults. With
    ``ADAPTLAB_WORKERS`` > 1, that many processes share the port (the kernel spreads the
    connections); each builds its app from the environment, so the arguments are passed
    on as ADAPTLAB_* variables, and they share a fresh ``PROMETHEUS_MULTIPROC_DIR`` for
    /metrics (server/metrics.py). Before serving it prints the lessons found (and the
    broken ones) and the address to open (server/startup.py).

    Raises PortUnavailableError, before any lesson is loaded, when the port is taken
    (its message says how to pick another), MissingAssetsError when the pages or browser
    libraries are not installed (it names them), and pydantic's ValidationError for
    invalid settings.
    """
    import os
    import secrets

    import uvicorn

    from adaptlab.server.startup import check_assets, check_port, startup_lines

    overrides: dict[str, Any] = {}
    if host is not None:
        overrides["host"] = host
    if port is not None:
        overrides["port"] = port
    if lessons_dir is not None:
        overrides["lessons_dir"] = Path(lessons_dir)
    if not os.environ.get("ADAPTLAB_INSTRUCTOR_TOKEN"):
        # One token for every worker process; printed for the instructor only.
        os.environ["ADAPTLAB_INSTRUCTOR_TOKEN"] = secrets.token_urlsafe(24)
    settings = Settings(**overrides)  # validates before anything starts
    check_port(settings.host, settings.port)
    check_assets(settings)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    # One worker: the app's own catalogue is counted (and keeps the loaded lessons).
    app = create_app(settings) if settings.workers == 1 else None
    catalog = app.state.catalog if app is not None else LessonCatalog(settings.lessons_dir)
    print("\n".join(startup_lines(settings, catalog.refresh())), flush=True)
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
    if app is not None:
        uvicorn.run(app, **options)
    else:
        import shutil
        import tempfile

        for key, value in overrides.items():
            os.environ[f"ADAPTLAB_{key.upper()}"] = str(value)
        # Prometheus's multi-process mode (server/metrics.py): the workers write their
        # values to files here and /metrics merges them. A fresh directory per start, so no
        # count of an earlier run survives; removed when the server stops.
        metrics_dir = tempfile.mkdtemp(prefix="adaptlab-metrics-")
        os.environ[MULTIPROC_ENV] = metrics_dir
        try:
            uvicorn.run(
                "adaptlab.server.app:create_app", factory=True, workers=settings.workers,
                **options,
            )  # fmt: skip
        finally:
            os.environ.pop(MULTIPROC_ENV, None)
            shutil.rmtree(metrics_dir, ignore_errors=True)
