"""The classroom database: classes, students, their attempts at lesson tasks, hints.

Four tables (SQLAlchemy 2 typed declarative models below; the schema itself is the
Alembic migration in ``server/migrations/versions``, and a test checks the two agree):

* ``classes`` (:class:`SchoolClass`): a class an instructor opened, identified by the
  short code students type to join it (``CTL-2025``).
* ``students`` (:class:`Student`): a random, unguessable id (the student's only
  credential, kept by their browser), a display name, and the class they joined.
* ``attempts`` (:class:`Attempt`): one check of one task of one lesson, with what was
  measured, what the student answered, the points awarded and the *evidence*: enough to
  replay the run that earned them (lesson hash, seed, the variant of the parameters and
  the log of the student's changes), so a grade can be explained and disputed.
* ``hint_uses`` (:class:`HintUse`): which hints a student opened, once per hint.

:class:`Database` is the only way in. Every method opens its own short session and
returns frozen dataclasses (:class:`ClassRecord`, :class:`StudentRecord`,
:class:`AttemptRecord`), never ORM objects, so it is safe to call from the server's
worker threads and nothing outlives its transaction. Times are UTC and timezone-aware
on both back ends (SQLite stores them naive, in UTC).

A task's score is the best ``points`` of its *passed* attempts: an attempt that did not
pass counts 0, whatever partial points it carries. :meth:`Database.progress`,
:meth:`Database.scores` and the gradebook (:mod:`adaptlab.server.gradebook`) all use it.

URLs: ``sqlite:///path/file.sqlite3`` (foreign keys on, write-ahead log, so the
server's readers do not wait for a writer) and ``postgresql+psycopg://user@host/db``
(``postgresql://`` and ``postgres://`` are read as psycopg 3).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import secrets
import threading
import unicodedata
from collections.abc import Iterable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final, Literal, get_args

from sqlalchemy import (
    JSON,
    CheckConstraint,
    DateTime,
    Dialect,
    Float,
    ForeignKey,
    Integer,
    MetaData,
    String,
    TypeDecorator,
    UniqueConstraint,
    case,
    create_engine,
    event,
    func,
    select,
    text,
)
from sqlalchemy.dialects.postgresql import insert as postgresql_insert
from sqlalchemy.dialects.sqlite import insert as sqlite_insert
from sqlalchemy.engine import URL, Connection, Engine, make_url
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, sessionmaker

if TYPE_CHECKING:
    from alembic.config import Config

MIGRATIONS_DIR: Final = Path(__file__).resolve().parent / "migrations"
"""The Alembic environment (``env.py``, ``script.py.mako``, ``versions/``)."""

DATABASE_FILE: Final = "adaptlab.sqlite3"
"""The SQLite file's name in the data directory."""

AttemptKind = Literal["goal", "predict", "choice"]
"""``goal``: reach a target with the controls; ``predict``: a number the student
predicts, then measures; ``choice``: one of the options offered."""
ATTEMPT_KINDS: Final[tuple[str, ...]] = get_args(AttemptKind)

CLASS_CODE: Final = re.compile(r"[A-Za-z0-9-]{3,32}")
NAME_MAX: Final = 60
CLASS_NAME_MAX: Final = 120
ID_MAX: Final = 128
"""Longest lesson or task id [characters]."""
STUDENT_ID_MAX: Final = 32
LESSON_HASH: Final = re.compile(r"[0-9a-f]{64}")

_BIDI_CONTROLS: Final = frozenset("\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069")
"""Bidirectional overrides: they would make a name display as something else in the
gradebook. Other format characters (the zero-width joiners of emoji and of Persian)
are allowed."""

_ALEMBIC_LOCK: Final = threading.Lock()
"""Held while migrating: Alembic's ``context`` is one global per process."""

_MIGRATION_LOCK: Final = 0x61646C62
"""PostgreSQL advisory lock key held while migrating ("adlb"): the server's worker
processes may all start at once, and only one of them may create the tables."""


# ---------------------------------------------------------------------------------------
# Models
# ---------------------------------------------------------------------------------------


class UTCDateTime(TypeDecorator[datetime]):
    """A timezone-aware UTC ``datetime``, stored naive on SQLite (which has no zone)."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError(f"a naive datetime ({value}) is ambiguous: give it a timezone")
        value = value.astimezone(UTC)
        return value.replace(tzinfo=None) if dialect.name == "sqlite" else value

    def process_result_value(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


NAMING_CONVENTION: Final = {
    "ix": "ix_%(table_name)s_%(column_0_N_name)s",
    "uq": "uq_%(table_name)s_%(column_0_N_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}
"""Constraint names, spelled out the same in the migrations (PostgreSQL needs a name to
drop or alter a constraint later)."""


def _utcnow() -> datetime:
    return datetime.now(UTC)


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING_CONVENTION)


class SchoolClass(Base):
    """A class students join with its code."""

    __tablename__ = "classes"

    code: Mapped[str] = mapped_column(String(32), primary_key=True)
    name: Mapped[str] = mapped_column(String(CLASS_NAME_MAX))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=_utcnow)


class Student(Base):
    """A student: the id is their credential, the display name what the instructor sees."""

    __tablename__ = "students"

    id: Mapped[str] = mapped_column(String(STUDENT_ID_MAX), primary_key=True)
    display_name: Mapped[str] = mapped_column(String(NAME_MAX))
    class_code: Mapped[str | None] = mapped_column(ForeignKey("classes.code"), index=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=_utcnow)


class Attempt(Base):
    """One check of one task; see :class:`AttemptRecord` for the fields."""

    __tablename__ = "attempts"
    __table_args__ = (
        CheckConstraint("kind IN ('goal', 'predict', 'choice')", name="kind"),
        CheckConstraint("points >= 0 AND points <= max_points", name="points"),
        CheckConstraint("hints_used >= 0", name="hints_used"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    student_id: Mapped[str] = mapped_column(
        ForeignKey("students.id", ondelete="CASCADE"), index=True
    )
    lesson_id: Mapped[str] = mapped_column(String(ID_MAX))
    lesson_hash: Mapped[str] = mapped_column(String(64))
    task_id: Mapped[str] = mapped_column(String(ID_MAX))
    kind: Mapped[str] = mapped_column(String(16))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=_utcnow)
    passed: Mapped[bool]
    points: Mapped[float] = mapped_column(Float)
    max_points: Mapped[float] = mapped_column(Float)
    measured: Mapped[Any | None] = mapped_column(JSON, nullable=True)
    answer: Mapped[Any | None] = mapped_column(JSON, nullable=True)
    hints_used: Mapped[int] = mapped_column(Integer)
    auto: Mapped[bool]
    evidence: Mapped[Any] = mapped_column(JSON, nullable=False)


class HintUse(Base):
    """A hint a student opened; recorded once however often it is opened."""

    __tablename__ = "hint_uses"
    __table_args__ = (
        UniqueConstraint("student_id", "lesson_id", "task_id", "hint_index"),
        CheckConstraint("hint_index >= 0", name="hint_index"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    student_id: Mapped[str] = mapped_column(ForeignKey("students.id", ondelete="CASCADE"))
    lesson_id: Mapped[str] = mapped_column(String(ID_MAX))
    task_id: Mapped[str] = mapped_column(String(ID_MAX))
    hint_index: Mapped[int] = mapped_column(Integer)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=_utcnow)


# ---------------------------------------------------------------------------------------
# Records
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ClassRecord:
    code: str
    name: str
    created_at: datetime


@dataclass(frozen=True)
class StudentRecord:
    id: str
    display_name: str
    class_code: str | None
    created_at: datetime


@dataclass(frozen=True)
class AttemptRecord:
    """One check of a task, as the server records it.

    ``measured`` is ``{"value": float | None, "unit": str, "text": str}`` (what the
    check read off the run, ``text`` as shown to the student) or None; ``answer`` is
    what the student entered (any JSON value) or None; ``evidence`` is ``{"lesson_id",
    "lesson_hash", "version", "seed", "variant": {path: value}, "log": [...]}``.
    ``lesson_hash`` is :func:`lesson_hash` of the lesson file's text. ``auto``: the
    server checked on its own when the task's time window passed. ``id`` and
    ``created_at`` (UTC now) are filled in by :meth:`Database.record_attempt`.
    """

    student_id: str
    lesson_id: str
    lesson_hash: str
    task_id: str
    kind: AttemptKind
    passed: bool
    points: float
    max_points: float
    measured: dict[str, Any] | None = None
    answer: Any = None
    hints_used: int = 0
    auto: bool = False
    evidence: dict[str, Any] = field(default_factory=dict)
    id: int | None = None
    created_at: datetime | None = None


def lesson_hash(lesson_text: str) -> str:
    """The sha256 hex digest of a lesson file's text (UTF-8), as attempts record it."""
    return hashlib.sha256(lesson_text.encode("utf-8")).hexdigest()


# ---------------------------------------------------------------------------------------
# Validation (every message is one a student or instructor may read)
# ---------------------------------------------------------------------------------------


def _check_class_code(code: object) -> str:
    if not isinstance(code, str) or not CLASS_CODE.fullmatch(code.strip()):
        raise ValueError(f"class code {code!r}: use 3 to 32 letters, digits or '-' (e.g. CTL-2025)")
    return code.strip()


def _check_text(value: object, what: str, longest: int, *, empty: bool) -> str:
    if not isinstance(value, str):
        raise ValueError(f"{what} must be text, not {type(value).__name__}")
    value = unicodedata.normalize("NFC", value).strip()
    if not value and not empty:
        raise ValueError(f"{what} is empty")
    if len(value) > longest:
        raise ValueError(f"{what} is {len(value)} characters long; at most {longest}")
    for char in value:
        if unicodedata.category(char) in ("Cc", "Cs", "Zl", "Zp") or char in _BIDI_CONTROLS:
            raise ValueError(f"{what} contains the control character U+{ord(char):04X}")
    return value


def _check_id(value: object, what: str) -> str:
    if not isinstance(value, str) or not value or len(value) > ID_MAX:
        raise ValueError(f"{what} must be 1 to {ID_MAX} characters, not {value!r}")
    return value


def _json(value: Any, what: str) -> Any:
    # NaN and Infinity are not JSON: PostgreSQL refuses them, and they would come back
    # from SQLite as values no browser can parse.
    try:
        json.dumps(value, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} is not JSON-serialisable: {exc}") from exc
    return value


def _is_finite_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _check_attempt(record: AttemptRecord) -> None:
    if record.id is not None:
        raise ValueError("record_attempt assigns the attempt's id; leave it None")
    _check_id(record.lesson_id, "lesson_id")
    _check_id(record.task_id, "task_id")
    if not isinstance(record.lesson_hash, str) or not LESSON_HASH.fullmatch(record.lesson_hash):
        raise ValueError(f"lesson_hash must be a sha256 hex digest, not {record.lesson_hash!r}")
    if record.kind not in ATTEMPT_KINDS:
        raise ValueError(f"kind must be one of {', '.join(ATTEMPT_KINDS)}, not {record.kind!r}")
    for name in ("points", "max_points"):
        value = getattr(record, name)
        if not _is_finite_number(value):
            raise ValueError(f"{name} must be a finite number, not {value!r}")
    if not 0 <= record.points <= record.max_points:
        raise ValueError(
            f"points must be within 0..max_points = {record.max_points}, not {record.points}"
        )
    if isinstance(record.hints_used, bool) or not isinstance(record.hints_used, int):
        raise ValueError(f"hints_used must be an integer, not {record.hints_used!r}")
    if record.hints_used < 0:
        raise ValueError(f"hints_used must be >= 0, not {record.hints_used}")
    if record.measured is not None:
        if not isinstance(record.measured, dict):
            raise ValueError("measured must be {'value', 'unit', 'text'} or None")
        value = record.measured.get("value")
        if value is not None and not _is_finite_number(value):
            raise ValueError(f"measured value must be a finite number or None, not {value!r}")
    if not isinstance(record.evidence, dict):
        raise ValueError("evidence must be a JSON object")
    _json(record.measured, "measured")
    _json(record.answer, "answer")
    _json(record.evidence, "evidence")
    if record.created_at is not None and record.created_at.tzinfo is None:
        raise ValueError("created_at must be timezone-aware (UTC)")


def _new_student_id() -> str:
    # 128 random bits. An id starting with '-' would read as an option on a command
    # line and as a formula in a spreadsheet (the gradebook's ID column), so draw again.
    while True:
        student_id = secrets.token_urlsafe(16)
        if student_id[0].isalnum():
            return student_id


def student_sort_key(record: StudentRecord) -> tuple[str, str, str]:
    """Sort order of students: class, then display name (case-blind), then id."""
    return (record.class_code or "", record.display_name.casefold(), record.id)


# ---------------------------------------------------------------------------------------
# The database
# ---------------------------------------------------------------------------------------


def normalize_url(url: str | URL) -> URL:
    """``url`` as SQLAlchemy reads it, with PostgreSQL on psycopg 3; ValueError otherwise."""
    parsed = make_url(url) if isinstance(url, str) else url
    backend = parsed.drivername.split("+", 1)[0]
    if backend in ("postgres", "postgresql"):
        return parsed.set(drivername="postgresql+psycopg")
    if backend == "sqlite" and parsed.drivername in ("sqlite", "sqlite+pysqlite"):
        return parsed
    raise ValueError(
        f"database URL {parsed.render_as_string(hide_password=True)!r}: expected "
        "sqlite:///path/file.sqlite3 or postgresql+psycopg://user@host/database"
    )


def default_url(data_dir: Path) -> str:
    """``sqlite:///<data_dir>/adaptlab.sqlite3``."""
    return f"sqlite:///{Path(data_dir).expanduser().as_posix()}/{DATABASE_FILE}"


def default_data_dir() -> Path:
    """``$ADAPTLAB_DATA_DIR``, else ``~/.local/share/adaptlab``."""
    return Path(os.environ.get("ADAPTLAB_DATA_DIR") or "~/.local/share/adaptlab").expanduser()


def database_from_env(url: str | None = None) -> Database:
    """The database at ``url``, else ``$ADAPTLAB_DATABASE_URL``, else the SQLite file in
    :func:`default_data_dir`; migrated to the newest schema."""
    database = Database(
        url or os.environ.get("ADAPTLAB_DATABASE_URL") or default_url(default_data_dir())
    )
    try:
        database.upgrade()
    except BaseException:
        database.close()
        raise
    return database


def alembic_config(connection: Connection | None = None) -> Config:
    """An Alembic config of :data:`MIGRATIONS_DIR` (no ``alembic.ini``), migrating on
    ``connection`` (and in its transaction) when given: env.py then opens none itself."""
    from alembic.config import Config

    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS_DIR))
    if connection is not None:
        config.attributes["connection"] = connection
    return config


def _sqlite_on_connect(dbapi_connection: Any, connection_record: Any) -> None:
    cursor = dbapi_connection.cursor()
    try:
        # SQLite checks foreign keys only when asked, on every connection.
        cursor.execute("PRAGMA foreign_keys = ON")
        # The write-ahead log lets the server read while one worker writes.
        cursor.execute("PRAGMA journal_mode = WAL")
    finally:
        cursor.close()


class Database:
    """The classroom database at ``url`` (see the module docstring for the URLs).

    Nothing connects until the first call; :meth:`upgrade` creates or migrates the
    tables. Safe to share between threads: every method is one short transaction.
    """

    def __init__(self, url: str | URL) -> None:
        self.url = normalize_url(url)
        self.engine: Engine = create_engine(
            self.url, json_serializer=lambda value: json.dumps(value, allow_nan=False)
        )
        if self.engine.dialect.name == "sqlite":
            event.listen(self.engine, "connect", _sqlite_on_connect)
        self._session = sessionmaker(self.engine, expire_on_commit=False)

    def __repr__(self) -> str:
        return f"Database({self.url.render_as_string(hide_password=True)!r})"

    def close(self) -> None:
        """Close the pooled connections (a later call opens new ones)."""
        self.engine.dispose()

    # -- schema -------------------------------------------------------------------------

    def upgrade(self) -> None:
        """Create or migrate the tables to the newest revision (Alembic ``head``).

        For a SQLite file, its directory is created first.
        """
        from alembic import command

        database = self.url.database
        if (
            self.engine.dialect.name == "sqlite"
            and database
            and database != ":memory:"
            and not database.startswith("file:")
        ):
            Path(database).expanduser().parent.mkdir(parents=True, exist_ok=True)
        # One migration at a time, in this process (_ALEMBIC_LOCK) and across the
        # server's worker processes, which may all start at once on one database.
        with _ALEMBIC_LOCK, self.engine.begin() as connection:
            if connection.dialect.name == "postgresql":
                connection.execute(
                    text("SELECT pg_advisory_xact_lock(:key)"), {"key": _MIGRATION_LOCK}
                )
            else:
                # Take SQLite's write lock now, not at the first CREATE: the others then
                # wait (busy timeout) and find the tables made, instead of racing.
                connection.exec_driver_sql("BEGIN IMMEDIATE")
            command.upgrade(alembic_config(connection), "head")

    # -- classes ------------------------------------------------------------------------

    def add_class(self, code: str, name: str = "") -> None:
        """Open a class; ValueError if ``code`` is malformed or taken."""
        code = _check_class_code(code)
        name = _check_text(name, "class name", CLASS_NAME_MAX, empty=True)
        with self._session.begin() as session:
            if session.get(SchoolClass, code) is not None:
                raise ValueError(f"class {code!r} already exists")
            session.add(SchoolClass(code=code, name=name, created_at=_utcnow()))

    def classes(self) -> list[ClassRecord]:
        """Every class, by code."""
        with self._session() as session:
            rows = session.scalars(select(SchoolClass).order_by(SchoolClass.code))
            return [ClassRecord(r.code, r.name, r.created_at) for r in rows]

    def class_exists(self, code: str) -> bool:
        if not isinstance(code, str) or not CLASS_CODE.fullmatch(code.strip()):
            return False
        with self._session() as session:
            return session.get(SchoolClass, code.strip()) is not None

    # -- students -----------------------------------------------------------------------

    def add_student(self, display_name: str, class_code: str | None = None) -> StudentRecord:
        """A new student with a fresh random id, in class ``class_code`` if given.

        ValueError for a bad display name (1 to 60 characters once stripped, no control
        characters) or a class code that no class has.
        """
        display_name = _check_text(display_name, "display name", NAME_MAX, empty=False)
        if class_code is not None:
            class_code = class_code.strip() if isinstance(class_code, str) else class_code
        with self._session.begin() as session:
            if class_code is not None and (
                not isinstance(class_code, str)
                or not CLASS_CODE.fullmatch(class_code)
                or session.get(SchoolClass, class_code) is None
            ):
                raise ValueError(f"no class {class_code!r} (ask your instructor for the code)")
            student = Student(
                id=_new_student_id(),
                display_name=display_name,
                class_code=class_code,
                created_at=_utcnow(),
            )
            session.add(student)
            return StudentRecord(student.id, display_name, class_code, student.created_at)

    def student(self, student_id: str) -> StudentRecord | None:
        """The student with this id, or None."""
        if not isinstance(student_id, str) or not 0 < len(student_id) <= STUDENT_ID_MAX:
            return None
        with self._session() as session:
            row = session.get(Student, student_id)
            return None if row is None else _student_record(row)

    # -- attempts and hints -------------------------------------------------------------

    def record_attempt(self, record: AttemptRecord) -> int:
        """Store one attempt; returns its id. ValueError for an unknown student or a
        malformed record (non-finite numbers, points outside 0..max_points, ...)."""
        _check_attempt(record)
        with self._session.begin() as session:
            if session.get(Student, record.student_id) is None:
                raise ValueError(f"no student {record.student_id!r}")
            row = Attempt(
                student_id=record.student_id,
                lesson_id=record.lesson_id,
                lesson_hash=record.lesson_hash,
                task_id=record.task_id,
                kind=record.kind,
                created_at=record.created_at or _utcnow(),
                passed=bool(record.passed),
                points=float(record.points),
                max_points=float(record.max_points),
                measured=record.measured,
                answer=record.answer,
                hints_used=record.hints_used,
                auto=bool(record.auto),
                evidence=record.evidence,
            )
            session.add(row)
            session.flush()
            return row.id

    def attempts(
        self, student_id: str, lesson_id: str | None = None, task_id: str | None = None
    ) -> list[AttemptRecord]:
        """A student's attempts, oldest first, optionally of one lesson and task."""
        query = select(Attempt).where(Attempt.student_id == student_id)
        if lesson_id is not None:
            query = query.where(Attempt.lesson_id == lesson_id)
        if task_id is not None:
            query = query.where(Attempt.task_id == task_id)
        with self._session() as session:
            rows = session.scalars(query.order_by(Attempt.created_at, Attempt.id))
            return [_attempt_record(row) for row in rows]

    def attempt(self, attempt_id: int) -> AttemptRecord | None:
        """One attempt by its id, or None."""
        with self._session() as session:
            row = session.get(Attempt, attempt_id)
            return _attempt_record(row) if row is not None else None

    def record_hint(self, student_id: str, lesson_id: str, task_id: str, hint_index: int) -> None:
        """Note that the student opened hint ``hint_index`` (0-based); opening it again
        changes nothing. ValueError for an unknown student."""
        _check_id(lesson_id, "lesson_id")
        _check_id(task_id, "task_id")
        if isinstance(hint_index, bool) or not isinstance(hint_index, int) or hint_index < 0:
            raise ValueError(f"hint_index must be an integer >= 0, not {hint_index!r}")
        values = {
            "student_id": student_id,
            "lesson_id": lesson_id,
            "task_id": task_id,
            "hint_index": hint_index,
            "created_at": _utcnow(),
        }
        insert = postgresql_insert if self.engine.dialect.name == "postgresql" else sqlite_insert
        # ON CONFLICT DO NOTHING: two clicks racing on two threads both succeed, once.
        statement = insert(HintUse).values(**values).on_conflict_do_nothing()
        with self._session.begin() as session:
            if session.get(Student, student_id) is None:
                raise ValueError(f"no student {student_id!r}")
            session.execute(statement)

    def hints_used(self, student_id: str, lesson_id: str, task_id: str) -> int:
        """How many distinct hints of the task the student opened."""
        query = select(func.count(HintUse.id)).where(
            HintUse.student_id == student_id,
            HintUse.lesson_id == lesson_id,
            HintUse.task_id == task_id,
        )
        with self._session() as session:
            return int(session.scalar(query) or 0)

    # -- scores -------------------------------------------------------------------------

    def progress(self, student_id: str) -> dict[str, dict[str, float]]:
        """``{lesson_id: {task_id: best points}}`` over the tasks the student attempted
        (0.0 for a task attempted but never passed)."""
        result: dict[str, dict[str, float]] = {}
        for _, lesson_id, task_id, best in self._best(Attempt.student_id == student_id):
            result.setdefault(lesson_id, {})[task_id] = best
        return result

    def scores(
        self, class_code: str | None = None
    ) -> list[tuple[StudentRecord, dict[tuple[str, str], float]]]:
        """Every student (of class ``class_code``, or all), sorted by class then display
        name, with ``{(lesson_id, task_id): best points}`` of the tasks they attempted.
        ValueError for a class code that no class has."""
        students = select(Student)
        if class_code is not None:
            if not self.class_exists(class_code):
                raise ValueError(f"no class {class_code!r}")
            students = students.where(Student.class_code == class_code.strip())
        with self._session() as session:
            records = [_student_record(row) for row in session.scalars(students)]
        best: dict[str, dict[tuple[str, str], float]] = {r.id: {} for r in records}
        condition = None
        if class_code is not None:
            members = select(Student.id).where(Student.class_code == class_code.strip())
            condition = Attempt.student_id.in_(members)
        for student_id, lesson_id, task_id, points in self._best(condition):
            if student_id in best:
                best[student_id][(lesson_id, task_id)] = points
        records.sort(key=student_sort_key)
        return [(record, best[record.id]) for record in records]

    def _best(self, condition: Any) -> Iterable[tuple[str, str, str, float]]:
        """``(student_id, lesson_id, task_id, best points of the passed attempts)``."""
        best = func.max(case((Attempt.passed, Attempt.points), else_=0.0))
        query = select(Attempt.student_id, Attempt.lesson_id, Attempt.task_id, best).group_by(
            Attempt.student_id, Attempt.lesson_id, Attempt.task_id
        )
        if condition is not None:
            query = query.where(condition)
        with self._session() as session:
            rows = session.execute(query).all()
        return [(s, lesson, task, float(points)) for s, lesson, task, points in rows]


def _student_record(row: Student) -> StudentRecord:
    return StudentRecord(row.id, row.display_name, row.class_code, row.created_at)


def _attempt_record(row: Attempt) -> AttemptRecord:
    return AttemptRecord(
        id=row.id,
        student_id=row.student_id,
        lesson_id=row.lesson_id,
        lesson_hash=row.lesson_hash,
        task_id=row.task_id,
        kind=row.kind,  # type: ignore[arg-type]  # the CHECK constraint keeps it a kind
        created_at=row.created_at,
        passed=row.passed,
        points=row.points,
        max_points=row.max_points,
        measured=row.measured,
        answer=row.answer,
        hints_used=row.hints_used,
        auto=row.auto,
        evidence=row.evidence,
    )
