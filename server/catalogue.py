"""The lesson catalogue: the lesson files of a directory, loaded and kept up to date.

Instructors edit lessons while the server runs, so every lookup re-reads the files
whose modification time changed (a stat per file, cheap next to a page load). A file
that does not load is listed as broken with the loader's message and issues; it never
takes the other lessons or the server down. Served as ``GET /api/lessons`` (file-name
order) and ``GET /api/papers`` (the catalogue's order: papers by id, lessons by their
``order`` key, then title) and used by every lesson route of server/app.py.
"""

from __future__ import annotations

import hashlib
import logging
import re
import threading
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from adaptlab.server.papers import paper
from adaptlab.server.tasks import lesson_tasks

if TYPE_CHECKING:
    from adaptlab.server.lesson import Lesson

log = logging.getLogger("adaptlab.catalogue")

DEFAULT_ORDER = 100  # a lesson's ``order`` when it has none (server/lesson.py's default)
_PAPER_IN_NAME = re.compile(r"p(\d{3})_")  # lessons/pNNN_*.yaml (docs/architecture.md §4)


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

    @property
    def title(self) -> str:
        return self.lesson.title if self.lesson is not None else self.id

    @property
    def paper(self) -> str:
        """The seed paper's id; for a file that does not load, the one its name gives
        (``p001_race.yaml``: "001"), so a broken lesson is still listed under its paper."""
        if self.lesson is not None:
            return self.lesson.paper
        match = _PAPER_IN_NAME.match(self.id)
        return match.group(1) if match else ""

    @property
    def order(self) -> int:
        return self.lesson.order if self.lesson is not None else DEFAULT_ORDER

    def problems(self) -> list[str]:
        """Why the file does not load, one ``file:line: key: message`` per issue as
        ``adaptlab check`` prints them, with the file's name only (a page has no use for
        the server's directories). Empty for a lesson that loads."""
        if self.lesson is not None:
            return []
        lines = [
            f"{Path(str(i['file'])).name}:{i['line']}: {i['path'] or '(top)'}: {i['message']}"
            for i in self.issues
        ]
        return lines or [self.error or f"{self.path.name}: the lesson file does not load"]

    def summary(self) -> dict[str, Any]:
        """The catalogue entry."""
        if self.lesson is None:
            return {
                "id": self.id,
                "title": self.id,
                "summary": "",
                "paper": self.paper,
                "order": self.order,
                "broken": True,
                "error": self.error,
                "first_error": self.problems()[0],
            }
        return {
            "id": self.id,
            "title": self.lesson.title,
            "summary": self.lesson.summary,
            "paper": self.lesson.paper,
            "order": self.lesson.order,
            "broken": False,
            "tasks": len(lesson_tasks(self.lesson)),
        }


def catalogue_key(entry: LessonEntry) -> tuple[int, str, str]:
    """Where a lesson stands among its paper's: by ``order`` (low first), then title."""
    return (entry.order, entry.title.casefold(), entry.id)


def papers_with_lessons(entries: Iterable[LessonEntry]) -> list[dict[str, Any]]:
    """The catalogue by paper (``GET /api/papers``): every paper that has a lesson, in id
    order, lessons without a paper last, each with ``lessons``, its lesson ids in
    catalogue order. The paper's facts are server/papers.py's."""
    groups: dict[str, list[LessonEntry]] = {}
    for entry in entries:
        groups.setdefault(entry.paper, []).append(entry)
    return [
        {**paper(paper_id).to_json(), "lessons": [e.id for e in sorted(group, key=catalogue_key)]}
        for paper_id, group in sorted(groups.items(), key=lambda kv: (kv[0] == "", kv[0]))
    ]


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
        from adaptlab.server.lesson import LessonError, load_lesson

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
