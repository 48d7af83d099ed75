"""The classroom database and the gradebook, on SQLite and on a real PostgreSQL.

Every test runs twice: on a temporary SQLite file and on its own empty database of a
PostgreSQL server this module starts (tests/server/postgres.py; without Debian's
``postgresql`` package the PostgreSQL half fails, it does not skip).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import re
import sys
import threading
import types
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import inspect

from adaptlab.server import gradebook
from adaptlab.server.database import (
    MIGRATIONS_DIR,
    AttemptRecord,
    Base,
    Database,
    StudentRecord,
    alembic_config,
    database_from_env,
    default_url,
    lesson_hash,
)
from adaptlab.server.gradebook import GradeColumn, add_classroom_commands, grades_csv, run_grades
from tests.server.postgres import create_database, postgres_url  # noqa: F401 (a fixture)

HASH = lesson_hash("title: Step response\n")
TABLES = {"classes", "students", "attempts", "hint_uses"}


@pytest.fixture(params=["sqlite", "postgresql"])
def db_url(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """A URL of an empty database: a SQLite file (in a directory not yet created), or a
    new database on the module's PostgreSQL server."""
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path}/data/adaptlab.sqlite3"
    return create_database(request.getfixturevalue("postgres_url"))


@pytest.fixture
def db(db_url: str) -> Iterator[Database]:
    database = Database(db_url)
    database.upgrade()
    yield database
    database.close()


def attempt(student_id: str, task_id: str = "t1", **fields: object) -> AttemptRecord:
    """A passed goal attempt of lesson ``step`` worth 1 point; ``fields`` override."""
    values: dict[str, object] = {
        "student_id": student_id,
        "lesson_id": "step",
        "lesson_hash": HASH,
        "task_id": task_id,
        "kind": "goal",
        "passed": True,
        "points": 1.0,
        "max_points": 1.0,
    }
    values.update(fields)
    return AttemptRecord(**values)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------
# Schema
# ---------------------------------------------------------------------------------------


def test_migrations_create_every_table_and_match_the_models(db_url: str) -> None:
    database = Database(db_url)
    try:
        database.upgrade()
        database.upgrade()  # a second upgrade is a no-op
        head = ScriptDirectory(str(MIGRATIONS_DIR)).get_current_head()
        with database.engine.connect() as connection:
            assert TABLES | {"alembic_version"} <= set(inspect(connection).get_table_names())
            context = MigrationContext.configure(connection)
            assert context.get_current_revision() == head == "0001"
            differences = compare_metadata(context, Base.metadata)
        assert differences == [], f"models and migrations disagree: {differences}"
    finally:
        database.close()


def test_downgrade_to_empty_and_up_again(db: Database) -> None:
    from alembic import command

    db.add_class("CTL-A")
    with db.engine.begin() as connection:
        command.downgrade(alembic_config(connection), "base")
    with db.engine.connect() as connection:
        assert not TABLES & set(inspect(connection).get_table_names())
    db.upgrade()
    assert db.classes() == []


def test_servers_starting_together_migrate_once(db_url: str) -> None:
    # The server's workers may all call upgrade() at once on a new database.
    databases = [Database(db_url) for _ in range(6)]
    barrier = threading.Barrier(len(databases))
    errors: list[BaseException] = []

    def start(database: Database) -> None:
        barrier.wait()
        try:
            database.upgrade()
        except BaseException as exc:  # reported below, with the others
            errors.append(exc)

    threads = [threading.Thread(target=start, args=(d,)) for d in databases]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for database in databases:
        database.close()
    assert errors == []


def test_sqlite_upgrade_creates_the_directory_with_foreign_keys_and_wal(tmp_path: Path) -> None:
    url = default_url(tmp_path / "a" / "b")
    assert url == f"sqlite:///{tmp_path}/a/b/adaptlab.sqlite3"
    database = Database(url)
    try:
        database.upgrade()
        assert (tmp_path / "a" / "b" / "adaptlab.sqlite3").is_file()
        with database.engine.connect() as connection:
            assert connection.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
            assert connection.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
    finally:
        database.close()


def test_database_url_schemes() -> None:
    assert Database("postgresql://u@h/d").url.drivername == "postgresql+psycopg"
    assert Database("postgres://u@h/d").url.drivername == "postgresql+psycopg"
    with pytest.raises(ValueError, match="expected sqlite:///"):
        Database("mysql://u@h/d")
    assert "secret" not in repr(Database("postgresql+psycopg://u:secret@h/d"))


# ---------------------------------------------------------------------------------------
# Classes and students
# ---------------------------------------------------------------------------------------


def test_classes_and_students(db: Database) -> None:
    db.add_class("CTL-2025", "Control, autumn")
    db.add_class("abc")
    assert [(c.code, c.name) for c in db.classes()] == [
        ("CTL-2025", "Control, autumn"),
        ("abc", ""),
    ]
    assert db.class_exists("CTL-2025") and not db.class_exists("CTL-2026")
    with pytest.raises(ValueError, match="class 'CTL-2025' already exists"):
        db.add_class("CTL-2025")

    ada = db.add_student("  Ada Lovelace ", "CTL-2025")
    assert ada.display_name == "Ada Lovelace" and ada.class_code == "CTL-2025"
    assert len(ada.id) == 22 and ada.id[0].isalnum()
    assert ada.created_at.tzinfo is not None and ada.created_at.utcoffset() == timedelta(0)
    assert abs(datetime.now(UTC) - ada.created_at) < timedelta(minutes=1)
    assert db.student(ada.id) == ada
    loner = db.add_student("Grace")
    assert loner.class_code is None and db.student(loner.id) == loner
    assert loner.id != ada.id
    assert db.student("no-such-student") is None


@pytest.mark.parametrize("code", ["ab", "x" * 33, "has space", "under_score", "é-12", ""])
def test_malformed_class_codes_are_refused(db: Database, code: str) -> None:
    with pytest.raises(ValueError, match="use 3 to 32 letters, digits or '-'"):
        db.add_class(code)


def test_unknown_class_code_is_refused(db: Database) -> None:
    with pytest.raises(ValueError) as caught:
        db.add_student("Ada", "NOPE")
    assert str(caught.value) == "no class 'NOPE' (ask your instructor for the code)"
    assert db.scores() == []


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("", "display name is empty"),
        ("   ", "display name is empty"),
        ("x" * 61, "display name is 61 characters long; at most 60"),
        ("Ada\x00", "control character U+0000"),
        ("Ada\tLovelace", "control character U+0009"),
        ("Ada\nLovelace", "control character U+000A"),
        ("\u202eecalevol", "control character U+202E"),
        (42, "display name must be text, not int"),
    ],
)
def test_bad_display_names_are_refused(db: Database, name: object, message: str) -> None:
    with pytest.raises(ValueError, match=re.escape(message)):
        db.add_student(name)  # type: ignore[arg-type]


def test_display_names_keep_letters_of_every_script(db: Database) -> None:
    for name in ["José Núñez", "李雷", "x" * 60, "Ana-María O'Neil", "👩\u200d🔬 Marie"]:
        assert db.add_student(name).display_name == name


# ---------------------------------------------------------------------------------------
# Attempts and hints
# ---------------------------------------------------------------------------------------


def test_attempts_round_trip_with_json_evidence(db: Database) -> None:
    student = db.add_student("Ada")
    evidence = {
        "lesson_id": "step",
        "lesson_hash": HASH,
        "version": 3,
        "seed": 12345,
        "variant": {"controller.Kv": 30.0, "plant.load_mass": 1.5, "view.trails": True},
        "log": [{"t": 0.0, "set": "controller.Kv", "value": 30}, {"t": 2.5, "play": None}],
    }
    first = attempt(
        student.id,
        kind="predict",
        passed=False,
        points=0.0,
        max_points=2.0,
        measured={"value": 0.125, "unit": "rad", "text": "0.125 rad"},
        answer={"value": 0.2},
        hints_used=1,
        auto=True,
        evidence=evidence,
        created_at=datetime(2025, 3, 1, 9, 30, tzinfo=UTC),
    )
    second = attempt(
        student.id, kind="choice", answer="b", measured={"value": None, "unit": "", "text": "b"}
    )
    other_task = attempt(student.id, task_id="t2")
    ids = [db.record_attempt(first), db.record_attempt(second), db.record_attempt(other_task)]
    assert len(set(ids)) == 3

    stored = db.attempts(student.id)
    assert [a.id for a in stored] == ids  # oldest first
    assert stored[0] == AttemptRecord(**{**first.__dict__, "id": ids[0]})
    assert stored[0].evidence == evidence and stored[0].created_at.tzinfo is not None
    assert stored[1].answer == "b" and stored[1].measured == second.measured
    assert stored[1].created_at is not None and stored[1].created_at.utcoffset() == timedelta(0)
    assert [a.id for a in db.attempts(student.id, "step", "t1")] == ids[:2]
    assert db.attempts(student.id, "other-lesson") == []
    assert db.attempts("nobody") == []


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"student_id": "nobody"}, "no student 'nobody'"),
        ({"kind": "essay"}, "kind must be one of goal, predict, choice"),
        ({"points": float("nan")}, "points must be a finite number"),
        ({"points": 2.0}, "points must be within 0..max_points"),
        ({"lesson_hash": "abc"}, "lesson_hash must be a sha256 hex digest"),
        ({"measured": {"value": float("inf"), "unit": "m", "text": "inf"}}, "measured value"),
        ({"evidence": {"log": [float("nan")]}}, "evidence is not JSON-serialisable"),
        ({"answer": {1, 2}}, "answer is not JSON-serialisable"),
        ({"hints_used": -1}, "hints_used must be >= 0"),
        ({"id": 7}, "assigns the attempt's id"),
        ({"created_at": datetime(2025, 1, 1)}, "timezone-aware"),
    ],
)
def test_malformed_attempts_are_refused(db: Database, fields: dict, message: str) -> None:
    student = db.add_student("Ada")
    record = dataclasses.replace(attempt(student.id), **fields)
    with pytest.raises(ValueError, match=message):
        db.record_attempt(record)
    assert db.attempts(student.id) == []


def test_hints_are_recorded_once(db: Database) -> None:
    student = db.add_student("Ada")
    assert db.hints_used(student.id, "step", "t1") == 0
    db.record_hint(student.id, "step", "t1", 0)
    db.record_hint(student.id, "step", "t1", 0)
    assert db.hints_used(student.id, "step", "t1") == 1
    db.record_hint(student.id, "step", "t1", 1)
    assert db.hints_used(student.id, "step", "t1") == 2
    assert db.hints_used(student.id, "step", "t2") == 0

    # The same click from several server threads at once: still one use.
    threads = [
        threading.Thread(target=db.record_hint, args=(student.id, "step", "t2", 0))
        for _ in range(8)
    ]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert db.hints_used(student.id, "step", "t2") == 1

    with pytest.raises(ValueError, match="no student 'nobody'"):
        db.record_hint("nobody", "step", "t1", 0)
    with pytest.raises(ValueError, match="hint_index must be an integer >= 0"):
        db.record_hint(student.id, "step", "t1", -1)


def test_progress_is_the_best_points_of_passed_attempts(db: Database) -> None:
    student = db.add_student("Ada")
    assert db.progress(student.id) == {}
    db.record_attempt(attempt(student.id, points=0.5, hints_used=2))
    db.record_attempt(attempt(student.id, points=1.0))
    db.record_attempt(attempt(student.id, passed=False, points=0.0))
    # Partial points on an attempt that did not pass count nothing.
    db.record_attempt(attempt(student.id, task_id="t2", passed=False, points=0.5))
    db.record_attempt(attempt(student.id, task_id="t3", points=0.25, lesson_id="other"))
    assert db.progress(student.id) == {"step": {"t1": 1.0, "t2": 0.0}, "other": {"t3": 0.25}}


def test_scores_per_class(db: Database) -> None:
    db.add_class("A-1")
    db.add_class("B-1")
    bob = db.add_student("bob", "A-1")
    ada = db.add_student("Ada", "A-1")
    cy = db.add_student("Cy", "B-1")
    db.record_attempt(attempt(ada.id, points=0.5))
    db.record_attempt(attempt(cy.id, task_id="t2"))
    assert db.scores("A-1") == [(ada, {("step", "t1"): 0.5}), (bob, {})]
    assert db.scores("B-1") == [(cy, {("step", "t2"): 1.0})]
    assert [s.display_name for s, _ in db.scores()] == ["Ada", "bob", "Cy"]
    with pytest.raises(ValueError, match="no class 'C-1'"):
        db.scores("C-1")


# ---------------------------------------------------------------------------------------
# Gradebook
# ---------------------------------------------------------------------------------------

COLUMNS = [
    GradeColumn("step", "t1", "Step response", 1.0),
    GradeColumn("step", "t2", "Overshoot, predicted", 2.0),
    GradeColumn("pid", "t1", "PID offset", 0.5),
]
HEADER = [
    "Student",
    "ID",
    "SIS User ID",
    "SIS Login ID",
    "Section",
    "Step response (1 pts)",
    "Overshoot, predicted (2 pts)",
    "PID offset (0.5 pts)",
    "Total",
]


def three_students(db: Database) -> tuple[StudentRecord, StudentRecord, StudentRecord]:
    """Zed and Ada in CTL-A, Bea in CTL-B; known attempts (see the expected rows)."""
    db.add_class("CTL-A")
    db.add_class("CTL-B")
    zed = db.add_student("Zed", "CTL-A")
    ada = db.add_student("ada", "CTL-A")
    bea = db.add_student("=Bea", "CTL-B")
    db.record_attempt(attempt(ada.id, points=0.5, hints_used=2))
    db.record_attempt(attempt(ada.id, points=1.0))
    db.record_attempt(attempt(ada.id, task_id="t2", kind="predict", points=1.5, max_points=2.0))
    db.record_attempt(attempt(ada.id, lesson_id="pid", points=0.5, max_points=0.5))
    db.record_attempt(attempt(zed.id, task_id="t2", passed=False, points=0.0, max_points=2.0))
    db.record_attempt(attempt(zed.id, lesson_id="pid", points=0.25, max_points=0.5))
    db.record_attempt(attempt(bea.id, points=1.0))
    db.record_attempt(attempt(bea.id, lesson_id="unlisted"))  # not a column: not counted
    return zed, ada, bea


def test_gradebook_csv(db: Database) -> None:
    zed, ada, bea = three_students(db)
    text = grades_csv(db, COLUMNS)
    rows = list(csv.reader(io.StringIO(text)))
    assert rows == [
        HEADER,
        ["ada", ada.id, ada.id, ada.id, "CTL-A", "1", "1.5", "0.5", "3"],
        ["Zed", zed.id, zed.id, zed.id, "CTL-A", "0", "0", "0.25", "0.25"],
        ["'=Bea", bea.id, bea.id, bea.id, "CTL-B", "1", "0", "0", "1"],
    ]
    assert text.splitlines()[0] == (
        "Student,ID,SIS User ID,SIS Login ID,Section,Step response (1 pts),"
        '"Overshoot, predicted (2 pts)",PID offset (0.5 pts),Total'
    )
    only_b = list(csv.reader(io.StringIO(grades_csv(db, COLUMNS, "CTL-B"))))
    assert only_b == [HEADER, rows[3]]
    assert list(csv.reader(io.StringIO(grades_csv(db, [])))) == [
        [*HEADER[:5], "Total"],
        *([*row[:5], "0"] for row in rows[1:]),
    ]


@pytest.mark.parametrize(
    ("value", "text"),
    [(1.0, "1"), (0.5, "0.5"), (0.0, "0"), (-0.0, "0"), (1 / 3, "0.3333"), (12.25, "12.25"),
     (1e-7, "0"), (123456789.0, "123456789")],
)  # fmt: skip
def test_points_are_written_plainly(value: float, text: str) -> None:
    assert gradebook.format_points(value) == text


# ---------------------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------------------


def parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="adaptlab")
    sub = parser.add_subparsers(dest="command", required=True)
    add_classroom_commands(sub)
    return parser.parse_args(argv)


def run(argv: list[str]) -> int:
    args = parse(argv)
    return int(args.func(args))


def test_cli_class_add_and_list(db_url: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(["class", "add", "CTL-A", "--name", "Control A", "--database", db_url]) == 0
    assert capsys.readouterr().out == "added class CTL-A\n"
    assert run(["class", "add", "CTL-A", "--database", db_url]) == 1
    assert "class 'CTL-A' already exists" in capsys.readouterr().err
    assert run(["class", "add", "no", "--database", db_url]) == 1
    assert "use 3 to 32 letters" in capsys.readouterr().err
    assert run(["class", "add", "CTL-B", "--database", db_url]) == 0
    capsys.readouterr()
    assert run(["class", "list", "--database", "mysql://nowhere/db"]) == 1
    assert "cannot open the database: database URL 'mysql://nowhere/db'" in capsys.readouterr().err

    database = Database(db_url)
    try:
        database.add_student("Ada", "CTL-B")
    finally:
        database.close()
    assert run(["class", "list", "--database", db_url]) == 0
    assert capsys.readouterr().out == "CTL-A\tControl A\t0 students\nCTL-B\t\t1 students\n"


def test_cli_grades(
    db: Database,
    db_url: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    zed, ada, bea = three_students(db)
    out = tmp_path / "grades.csv"
    args = parse(["grades", "--class", "CTL-A", "--out", str(out), "--database", db_url])
    assert run_grades(args, COLUMNS) == 0
    assert capsys.readouterr().out == f"wrote {out} (2 students, 3 tasks)\n"
    assert out.read_bytes().startswith(b"Student,ID,SIS User ID")
    assert b"\r\n" in out.read_bytes() and b"\r\r\n" not in out.read_bytes()
    rows = list(csv.reader(io.StringIO(out.read_text(encoding="utf-8"))))
    assert [row[0] for row in rows] == ["Student", "ada", "Zed"]
    assert rows == list(csv.reader(io.StringIO(grades_csv(db, COLUMNS, "CTL-A"))))

    assert run_grades(parse(["grades", "--class", "NOPE", "--database", db_url]), COLUMNS) == 1
    assert "no class 'NOPE'" in capsys.readouterr().err

    # The command takes its columns from server.tasks.lesson_columns(--lessons).
    seen: list[Path] = []

    def lesson_columns(lessons_dir: Path) -> list[GradeColumn]:
        seen.append(lessons_dir)
        return COLUMNS[:1]

    tasks = types.ModuleType("adaptlab.server.tasks")
    tasks.lesson_columns = lesson_columns  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "adaptlab.server.tasks", tasks)
    assert run(["grades", "--lessons", str(tmp_path), "--database", db_url]) == 0
    assert seen == [tmp_path]
    printed = list(csv.reader(io.StringIO(capsys.readouterr().out)))
    assert printed[0] == [*HEADER[:6], "Total"]
    assert [row[0] for row in printed[1:]] == ["ada", "Zed", "'=Bea"]


def test_database_from_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("ADAPTLAB_DATABASE_URL", raising=False)
    monkeypatch.setenv("ADAPTLAB_DATA_DIR", str(tmp_path / "data"))
    database = database_from_env(None)
    try:
        assert database.url.database == f"{tmp_path}/data/adaptlab.sqlite3"
        assert database.classes() == []  # upgraded
    finally:
        database.close()
    elsewhere = tmp_path / "elsewhere.sqlite3"
    monkeypatch.setenv("ADAPTLAB_DATABASE_URL", f"sqlite:///{elsewhere}")
    database_from_env(None).close()
    assert elsewhere.is_file()
    explicit = tmp_path / "explicit.sqlite3"
    database_from_env(f"sqlite:///{explicit}").close()
    assert explicit.is_file()
