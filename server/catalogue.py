"""The lesson catalogue: the lesson files of a directory, loaded and kept up to date.

Instructors edit lessons while the server runs, so every lookup re-reads the files
whose modification time changed (a stat per file, cheap next to a page load). A file
that does not load is listed as broken with the loader's message and issues; it never
takes the other lessons or the server down. Served as ``GET /api/lessons`` and used by
every lesson route of server/app.py.
"""

from __future__ import annotations

import hashlib
import logging
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from server.tasks import lesson_tasks

if TYPE_CHECKING:
    from server.lesson import Lesson

log = logging.getLogger("adaptlab.catalogue")


@dataclass
class LessonEntry:
    """One lesson file: the loaded Lesson, or why it does not load."""

    id: str
    path: Path
    mtime_ns: int
    lesson: Lesson | None = None
    sha256: str = ""  # of the file's bytes: which text of the lesson an attempt was made on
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
            "paper": self.lesson.paper,
            "broken": False,
            "tasks": len(lesson_tasks(self.lesson)),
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
            entry.sha256 = hashlib.sha256(path.read_bytes()).hexdigest()
            entry.lesson = load_lesson(path)
        except LessonError as exc:
            entry.error = str(exc)
            entry.issues = [
                {"file": i.file, "line": i.line, "path": i.path, "message": i.message}
                for i in exc.issues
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
