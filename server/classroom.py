"""The classroom side of the server: students, their progress, the instructor's gradebook.

Routes (added to the app by :func:`add_routes`)
-----------------------------------------------
``GET  /api/me``                  the student of this browser and their progress per lesson
``POST /api/me``                  {display_name, class_code?}: join (sets the signed cookie)
``DELETE /api/me``                forget this browser's student (the record stays)
``GET  /api/instructor/grades.csv``  the gradebook (server/gradebook.py), ``?class=CODE``;
                                  needs the instructor token: ``Authorization: Bearer
                                  TOKEN`` or ``?token=TOKEN``; 401 without, 403 wrong
``GET  /api/instructor/students/{id}/attempts``  a student's attempts (token as above)
``GET  /api/instructor/attempts/{id}/run.json``  an attempt's run file (a goal's evidence)
``GET  /api/instructor/attempts/{id}/replay.html``  the same run as the offline page

Everything about a student is read and written through :class:`~server.database.Database`
on a thread (``asyncio.to_thread``), never on the event loop that steps the class.
"""

from __future__ import annotations

import asyncio
import logging
import secrets
from importlib import metadata
from typing import TYPE_CHECKING, Any

from fastapi import FastAPI, HTTPException, Query, Request, WebSocket
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel, ConfigDict, Field

from adaptlab.server import students
from adaptlab.server.database import AttemptRecord, Database, default_url
from adaptlab.server.exercise import OpenedHint, StudentContext
from adaptlab.server.gradebook import grades_csv
from adaptlab.server.tasks import draw_variant, grade_columns, lesson_tasks, variant_seed

if TYPE_CHECKING:
    from adaptlab.server.catalogue import LessonCatalog, LessonEntry
    from adaptlab.server.scheduler import Hub
    from adaptlab.server.settings import Settings

log = logging.getLogger("adaptlab.classroom")


def package_version() -> str:
    try:
        return metadata.version("adaptlab")
    except metadata.PackageNotFoundError:  # a checkout run without installing
        return "0+unknown"


class Classroom:
    """The database, the cookie key and the instructor token of one server."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.database = Database(settings.database_url or default_url(settings.data_dir))
        # Replicas behind one load balancer share the key from the environment
        # (docs/deploy.md); otherwise each data directory keeps its own.
        self.key = (
            settings.secret_key.get_secret_value().encode()
            if settings.secret_key is not None
            else students.load_secret(settings.data_dir)
        )
        self.token = settings.instructor_token or secrets.token_urlsafe(24)
        self.version = package_version()

    def start(self) -> None:
        """Create or migrate the database (Alembic); run once at start-up."""
        self.database.upgrade()

    # -- a session's student --------------------------------------------------------------
    def student_id(self, cookie: str | None) -> str | None:
        return students.verify(cookie, self.key)

    async def context(self, websocket: WebSocket, entry: LessonEntry) -> StudentContext:
        """Who opens ``entry``'s lesson on ``websocket``, their variant and what they did
        before; anonymous (nothing stored, the lesson's own values) without a cookie."""
        assert entry.lesson is not None
        lesson = entry.lesson
        context = StudentContext(lesson_hash=entry.sha256, version=self.version)
        student_id = self.student_id(websocket.cookies.get(students.COOKIE))
        if student_id is None:
            return context
        record = await asyncio.to_thread(self.database.student, student_id)
        if record is None:  # a cookie of another data directory's student
            return context
        context.student_id = record.id
        context.display_name = record.display_name
        context.variant_seed = variant_seed(record.id, entry.id)
        context.variant = draw_variant(lesson.variants, context.variant_seed)

        def history() -> None:
            progress = self.database.progress(record.id).get(entry.id, {})
            context.best = {task: points for task, points in progress.items() if points > 0}
            for attempt in self.database.attempts(record.id, entry.id):
                if attempt.kind in ("predict", "choice"):
                    context.answers[attempt.task_id] = context.answers.get(attempt.task_id, 0) + 1
            for task in lesson_tasks(lesson):
                used = self.database.hints_used(record.id, entry.id, task.id)
                if used:
                    context.hints_open[task.id] = used

        await asyncio.to_thread(history)
        return context

    def store(self, records: list[AttemptRecord | OpenedHint]) -> None:
        """Write a session's attempts and opened hints (from the event loop: on a thread)."""

        def write() -> None:
            for record in records:
                try:
                    if isinstance(record, OpenedHint):
                        self.database.record_hint(
                            record.student_id, record.lesson_id, record.task_id, record.index
                        )
                    else:
                        self.database.record_attempt(record)
                except Exception:  # a lost record must not take the session down
                    log.exception("could not store %s", record)

        asyncio.get_running_loop().run_in_executor(None, write)


class JoinRequest(BaseModel):
    """``POST /api/me``: the name a student is shown under, and their class's code."""

    model_config = ConfigDict(extra="forbid")
    display_name: str = Field(max_length=200)
    class_code: str | None = Field(None, max_length=64)


def add_routes(app: FastAPI, classroom: Classroom, catalog: LessonCatalog, hub: Hub) -> None:
    """The routes of the module docstring."""
    database = classroom.database

    def current(request: Request) -> str | None:
        return classroom.student_id(request.cookies.get(students.COOKIE))

    @app.get("/api/me")
    async def me(request: Request) -> dict[str, Any]:
        """This browser's student (or null) and, per lesson, tasks passed / total."""
        student_id = current(request)
        record = (
            None if student_id is None else await asyncio.to_thread(database.student, student_id)
        )
        entries = catalog.refresh()
        totals = {
            lesson_id: len(lesson_tasks(e.lesson))
            for lesson_id, e in entries.items()
            if e.lesson is not None
        }
        progress: dict[str, dict[str, float]] = {}
        if record is not None:
            progress = await asyncio.to_thread(database.progress, record.id)
        return {
            "student": None
            if record is None
            else {"name": record.display_name, "class_code": record.class_code},
            "progress": {
                lesson_id: {
                    "passed": sum(1 for p in progress.get(lesson_id, {}).values() if p > 0),
                    "total": total,
                }
                for lesson_id, total in totals.items()
            },
        }

    @app.post("/api/me")
    async def join(payload: JoinRequest) -> Response:
        """Join with a display name (and a class code): the cookie keeps the student."""
        try:
            record = await asyncio.to_thread(
                database.add_student, payload.display_name, payload.class_code or None
            )
        except ValueError as exc:
            raise HTTPException(422, str(exc)) from None
        response = JSONResponse({"name": record.display_name, "class_code": record.class_code})
        response.set_cookie(
            students.COOKIE,
            students.sign(record.id, classroom.key),
            max_age=students.COOKIE_MAX_AGE_S,
            httponly=True,
            samesite="strict",
            path="/",
        )
        return response

    @app.delete("/api/me")
    def leave() -> Response:
        response = JSONResponse({"student": None})
        response.delete_cookie(students.COOKIE, path="/")
        return response

    def instructor(request: Request, token: str | None) -> None:
        """401 without the instructor token, 403 with a wrong one."""
        given = token
        auth = request.headers.get("authorization", "")
        if auth.lower().startswith("bearer "):
            given = auth[7:].strip()
        if not given:
            raise HTTPException(
                401, "this needs the instructor token (printed at start)",
                headers={"WWW-Authenticate": "Bearer"},
            )  # fmt: skip
        if not students.token_matches(given, classroom.token):
            raise HTTPException(403, "wrong instructor token")

    @app.get("/api/instructor/grades.csv")
    async def grades(
        request: Request,
        class_code: str | None = Query(None, alias="class"),
        token: str | None = Query(None),
    ) -> Response:
        """One row per student, one column per task (points): Canvas and Moodle import it."""
        instructor(request, token)
        columns = grade_columns(catalog.refresh().values())
        try:
            text = await asyncio.to_thread(grades_csv, database, columns, class_code)
        except ValueError as exc:  # no such class
            raise HTTPException(404, str(exc)) from None
        name = f"adaptlab-grades-{class_code or 'all'}.csv"
        return Response(
            text,
            media_type="text/csv; charset=utf-8",
            headers={"Content-Disposition": f'attachment; filename="{name}"'},
        )

    @app.get("/api/instructor/students/{student_id}/attempts")
    async def attempts(request: Request, student_id: str, token: str | None = Query(None)):
        """A student's attempts, oldest first (the ID column of the gradebook), each with
        the addresses of its run when it has one (a goal's evidence)."""
        instructor(request, token)
        if len(student_id) > 64:  # ids are 22 characters (database.py)
            raise HTTPException(404, "no such student")
        records = await asyncio.to_thread(database.attempts, student_id)
        return [
            {"id": r.id, "lesson": r.lesson_id, "task": r.task_id, "kind": r.kind,
             "passed": r.passed, "points": r.points, "auto": r.auto,
             "measured": (r.measured or {}).get("text"),
             "created_at": r.created_at.isoformat() if r.created_at else None,
             "run": f"/api/instructor/attempts/{r.id}/run.json" if r.evidence else None,
             "replay": f"/api/instructor/attempts/{r.id}/replay.html" if r.evidence else None}
            for r in records
        ]  # fmt: skip

    async def attempt_run(attempt_id: int):
        """The run file of an attempt's evidence (404: none; 409: the lesson changed)."""
        from adaptlab.server.runfile import RunFileError, from_evidence

        record = await asyncio.to_thread(database.attempt, attempt_id)
        if record is None or not record.evidence:
            raise HTTPException(404, "no such attempt, or it has no run (predicts and "
                                "choices have none)")  # fmt: skip
        entry = catalog.refresh().get(record.lesson_id)
        if entry is None:
            raise HTTPException(409, f"the lesson {record.lesson_id!r} is no longer served")
        try:
            text = entry.path.read_text(encoding="utf-8")
            return record, await asyncio.to_thread(from_evidence, text, record.evidence)
        except (OSError, RunFileError) as exc:
            raise HTTPException(409, str(exc)) from None

    @app.get("/api/instructor/attempts/{attempt_id}/run.json")
    async def attempt_run_file(request: Request, attempt_id: int, token: str | None = Query(None)):
        """The attempt as a run file (``adaptlab replay``, ``adaptlab export``)."""
        instructor(request, token)
        record, run = await attempt_run(attempt_id)
        name = f"{record.lesson_id}-{record.task_id}-attempt{record.id}.json"
        disposition = f'attachment; filename="{name}"'
        return Response(run.dumps(), media_type="application/json",
                        headers={"Content-Disposition": disposition})  # fmt: skip

    @app.get("/api/instructor/attempts/{attempt_id}/replay.html")
    async def attempt_replay(request: Request, attempt_id: int, token: str | None = Query(None)):
        """The attempt's run as the offline page of server/export.py, to watch or keep."""
        from adaptlab.server.export import export_html

        instructor(request, token)
        _, run = await attempt_run(attempt_id)
        page = await asyncio.to_thread(export_html, run)
        return Response(page, media_type="text/html; charset=utf-8")
