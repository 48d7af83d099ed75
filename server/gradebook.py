"""The gradebook: every student's best points per task, as a CSV an LMS imports.

``adaptlab grades [--class CODE] [--out FILE.csv]`` writes it; ``adaptlab class add
CODE`` and ``adaptlab class list`` manage the classes students join
(:func:`add_classroom_commands`).

CSV layout
----------
A header row, then one row per student, sorted by class, then display name::

    Student,ID,SIS User ID,SIS Login ID,Section,Step response (1 pts),...,Total
    Ada Lovelace,q3Zk...,q3Zk...,q3Zk...,CTL-2025,0.5,...,3.5

The first five columns are the ones Canvas writes in its own gradebook export, and so
the ones its import recognises as *who* a row is, not a grade:

* ``Student``: the display name the student chose. For the instructor's eyes: the
  LMS matches rows on an id column, not on a name.
* ``ID``: the lab's student id (random, 128 bits; the student's only credential).
* ``SIS User ID`` and ``SIS Login ID``: the same id again. Moodle's import asks which
  column identifies the user and maps it to one of its user fields (e.g. an ID number
  the instructor set to the lab id); Canvas matches on any of the three, so whichever
  identifier an LMS administrator mapped the lab ids to, one column carries it.
* ``Section``: the class code (empty for a student who joined no class), so one file
  can cover several sections.

Then one column per graded task, in the order given, headed ``<title> (<points> pts)``:
the points possible are in the header, because a new column creates a new assignment
on import and the instructor needs its maximum. A cell is the student's best points
over their *passed* attempts (:mod:`adaptlab.server.database`), ``0`` if they never passed it:
an empty cell would mean "not graded" to Canvas and be left out of its totals.
``Total`` is the sum of the row's task cells. Numbers are written plainly (``1``,
``0.5``, at most 4 decimals), never in exponent form.

A display name starting with ``=``, ``+``, ``-`` or ``@`` is written with a leading
``'``: spreadsheets would run it as a formula (CSV injection), and instructors open this
file in one before importing it. Ids never start with those characters.
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Final

from adaptlab.server.database import Database, database_from_env, student_sort_key
from adaptlab.server.settings import BUNDLED_LESSONS

IDENTITY_COLUMNS: Final = ("Student", "ID", "SIS User ID", "SIS Login ID", "Section")
_FORMULA_STARTS: Final = ("=", "+", "-", "@")


@dataclass(frozen=True)
class GradeColumn:
    """One graded task: the lesson and task it scores, its title and points possible."""

    lesson_id: str
    task_id: str
    title: str
    points: float


def format_points(value: float) -> str:
    """``1``, ``0.5``, ``0.3333``: at most 4 decimals, no trailing zeros, no ``-0``."""
    text = f"{round(value, 4):.4f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _safe_cell(text: str) -> str:
    return f"'{text}" if text.startswith(_FORMULA_STARTS) else text


def grades_csv(db: Database, columns: Sequence[GradeColumn], class_code: str | None = None) -> str:
    """The gradebook of every student (of class ``class_code``, or all), as CSV text.

    ValueError for a class code that no class has. Layout: the module docstring.
    """
    header = [
        *IDENTITY_COLUMNS,
        *(f"{c.title} ({format_points(c.points)} pts)" for c in columns),
        "Total",
    ]
    out = io.StringIO()
    writer = csv.writer(out)
    writer.writerow(header)
    rows = db.scores(class_code)
    rows.sort(key=lambda row: student_sort_key(row[0]))
    for student, best in rows:
        cells = [best.get((c.lesson_id, c.task_id), 0.0) for c in columns]
        writer.writerow(
            [
                _safe_cell(student.display_name),
                student.id,
                student.id,
                student.id,
                student.class_code or "",
                *(format_points(cell) for cell in cells),
                format_points(sum(cells)),
            ]
        )
    return out.getvalue()


# ---------------------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------------------


def add_classroom_commands(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``class add``, ``class list`` and ``grades`` to the ``adaptlab`` subparsers."""
    p = sub.add_parser("class", help="the classes students join with a code")
    class_sub = p.add_subparsers(dest="class_command", required=True)

    q = class_sub.add_parser("add", help="open a class")
    q.add_argument("code", help="3-32 letters, digits or '-', e.g. CTL-2025")
    q.add_argument("--name", default="", help="the class's name, for the instructor")
    _database_argument(q)
    q.set_defaults(func=_class_add)

    q = class_sub.add_parser("list", help="every class: code, name, students")
    _database_argument(q)
    q.set_defaults(func=_class_list)

    p = sub.add_parser("grades", help="the gradebook as CSV (Canvas/Moodle import)")
    p.add_argument("--class", dest="class_code", default=None, help="only this class")
    p.add_argument("--out", type=Path, default=None, help="write FILE.csv (default: stdout)")
    p.add_argument("--lessons", type=Path, default=BUNDLED_LESSONS, help="lessons directory")
    _database_argument(p)
    p.set_defaults(func=_grades)


def _database_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--database",
        default=None,
        metavar="URL",
        help="sqlite:///FILE or postgresql+psycopg://... (default: $ADAPTLAB_DATABASE_URL, "
        "else adaptlab.sqlite3 in $ADAPTLAB_DATA_DIR or ~/.local/share/adaptlab)",
    )


def _open(args: argparse.Namespace) -> Database | None:
    """The ``--database`` (migrated), or None after saying on stderr why it did not open."""
    from sqlalchemy.exc import OperationalError

    try:
        return database_from_env(args.database)
    except (ValueError, OperationalError) as exc:
        print(f"cannot open the database: {exc}", file=sys.stderr)
        return None


def _class_add(args: argparse.Namespace) -> int:
    db = _open(args)
    if db is None:
        return 1
    try:
        db.add_class(args.code, args.name)
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 1
    finally:
        db.close()
    print(f"added class {args.code.strip()}")
    return 0


def _class_list(args: argparse.Namespace) -> int:
    db = _open(args)
    if db is None:
        return 1
    try:
        counts: dict[str | None, int] = {}
        for student, _ in db.scores():
            counts[student.class_code] = counts.get(student.class_code, 0) + 1
        for record in db.classes():
            print(f"{record.code}\t{record.name}\t{counts.get(record.code, 0)} students")
    finally:
        db.close()
    return 0


def run_grades(args: argparse.Namespace, columns: list[GradeColumn]) -> int:
    """``adaptlab grades`` with the graded ``columns`` already known."""
    db = _open(args)
    if db is None:
        return 1
    try:
        table = grades_csv(db, columns, args.class_code)
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 1
    finally:
        db.close()
    if not columns:
        print(f"{args.lessons}: no graded tasks; the CSV lists students only", file=sys.stderr)
    if args.out is None:
        sys.stdout.write(table)
        return 0
    # newline="": the csv module already ends rows with \r\n (RFC 4180).
    args.out.write_text(table, encoding="utf-8", newline="")
    n_students = sum(1 for _ in csv.reader(io.StringIO(table))) - 1
    print(f"wrote {args.out} ({n_students} students, {len(columns)} tasks)")
    return 0


def _grades(args: argparse.Namespace) -> int:
    from adaptlab.server.tasks import lesson_columns  # the lessons' graded tasks

    return run_grades(args, lesson_columns(args.lessons))
