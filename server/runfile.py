"""Run files: a few kB of JSON from which a run is regenerated exactly.

Every run of the lab is deterministic given the lesson, its seed, the student's variant
and the timed control changes, so a run file stores those and never the simulation's
state::

    {"format": "adaptlab-run/1",
     "version": "0.9.0",                         # the package that recorded it
     "lesson": {"id": "p000_jump_nodes", "sha256": "...", "text": "<the whole YAML>"},
     "variant": {"seed": 1234, "values": {"controller.K": 66.0}},   # seed null: none
     "initial": {"jump_nodes": 2},               # control values at the reset
     "events": [                                 # since the reset, in order
       {"row": 5000, "t": 5.0, "control": "jump_nodes", "value": 0},
       {"row": 7500, "t": 7.5, "path": "friction.joint1.alpha0", "value": 20.0},
       {"row": 8000, "t": 8.0, "action": "pause"}],        # play | pause | speed
     "end": {"row": 10000, "t": 10.0}}

``row`` is the step before which an event applies (``t = row * dt``, written for the
reader; ``row`` is what replays). A ``control`` event is one of the lesson's controls
with a value in its declared range; a ``path`` event sets a parameter of every run that
has it (``adaptlab run --at``), within the parameter's range. ``action`` events (play,
pause, speed) are kept for the reader and a page's timeline; they do not change the
simulated numbers.

:func:`parse_run_file` trusts nothing: every problem is a :class:`RunFileError` naming
where (``events.3.value``) and what, found before anything runs; the embedded lesson
text is validated as a lesson file is (its errors keep their line numbers). The replay
(:func:`replay`) always uses the embedded text, so editing the lesson file later does
not change a kept run; :func:`replay_notes` says when the file on disk or the package
version differ.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from adaptlab.server.lesson_file import MAX_BYTES, LessonError

if TYPE_CHECKING:
    from adaptlab.server.lesson import Lesson
    from adaptlab.server.page import Page
    from adaptlab.sim.simulate import Result

FORMAT = "adaptlab-run/1"
MAX_FILE_BYTES = MAX_BYTES + 1024 * 1024
"""A run file holds one lesson text (at most MAX_BYTES) and its events."""
MAX_EVENTS = 10_000
"""Events since a reset: a student moving a slider for an hour sends fewer (the page
coalesces a drag to one change per frame)."""
MAX_SECONDS = 3600.0
"""Simulated seconds a run file may span."""
ACTIONS = ("play", "pause", "speed")


class RunFileError(ValueError):
    """What is wrong with a run file, and where: ``where: message`` per problem."""

    def __init__(self, file: str, problems: list[tuple[str, str]]):
        self.file = file
        self.problems = problems
        super().__init__("\n".join(f"{file}: {where}: {message}" for where, message in problems))


@dataclass
class RunFile:
    """A parsed, validated run file (see the module docstring)."""

    lesson_id: str
    lesson_text: str
    version: str
    variant_seed: int | None = None
    variant: dict[str, float] = field(default_factory=dict)
    initial: dict[str, Any] = field(default_factory=dict)
    events: list[dict[str, Any]] = field(default_factory=list)
    end_row: int = 0
    lesson: Lesson | None = None  # parsed from lesson_text

    @property
    def lesson_sha256(self) -> str:
        return hashlib.sha256(self.lesson_text.encode("utf-8")).hexdigest()

    @property
    def dt(self) -> float:
        assert self.lesson is not None
        return float(self.lesson.experiment.dt)

    @property
    def changes(self) -> list[dict[str, Any]]:
        """The events that change the simulation (``control`` or ``path``), in order."""
        return [e for e in self.events if "action" not in e]

    def to_json(self) -> dict[str, Any]:
        dt = self.dt
        return {
            "format": FORMAT,
            "version": self.version,
            "lesson": {"id": self.lesson_id, "sha256": self.lesson_sha256,
                       "text": self.lesson_text},
            "variant": {"seed": self.variant_seed, "values": dict(self.variant)},
            "initial": dict(self.initial),
            "events": [{"row": e["row"], "t": e["row"] * dt,
                        **{k: v for k, v in e.items() if k not in ("row", "t")}}
                       for e in self.events],
            "end": {"row": self.end_row, "t": self.end_row * dt},
        }  # fmt: skip

    def dumps(self) -> str:
        return json.dumps(self.to_json(), indent=1, allow_nan=False) + "\n"


# ---------------------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------------------
def read_run_file(path: Path) -> RunFile:
    """Read and validate ``path`` (RunFileError on any problem)."""
    file = str(path)
    try:
        with path.open("rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise RunFileError(file, [("(file)", f"cannot read it ({exc.strerror})")]) from None
    return parse_run_file(raw, file)


def parse_run_file(raw: bytes | str, file: str = "<run>") -> RunFile:
    """A run file's bytes, validated against the schema of the module docstring and
    against its own embedded lesson (controls, ranges, paths)."""
    if len(raw) > MAX_FILE_BYTES:
        raise RunFileError(file, [("(file)", f"larger than {MAX_FILE_BYTES // 1024} kB")])
    try:
        data = json.loads(raw, parse_constant=_no_constant)
    except (ValueError, UnicodeDecodeError) as exc:
        raise RunFileError(file, [("(file)", f"not JSON ({exc})")]) from None
    problems: list[tuple[str, str]] = []
    top = _mapping(data, "(top)", problems, {"format", "version", "lesson", "variant",
                                             "initial", "events", "end"})  # fmt: skip
    if top is None:
        raise RunFileError(file, problems)
    if top.get("format") != FORMAT:
        problems.append(("format", f"expected {FORMAT!r}, got {_short(top.get('format'))}"))
    version = top.get("version", "")
    if not isinstance(version, str) or len(version) > 64:
        problems.append(("version", "expected the package version as text"))
    lesson_block = _mapping(top.get("lesson"), "lesson", problems, {"id", "sha256", "text"})
    if problems or lesson_block is None:
        raise RunFileError(file, problems)
    lesson_id, text = lesson_block.get("id"), lesson_block.get("text")
    if not isinstance(lesson_id, str) or not 0 < len(lesson_id) <= 120:
        problems.append(("lesson.id", "expected the lesson's id as text"))
    if not isinstance(text, str):
        raise RunFileError(file, problems + [("lesson.text", "expected the lesson's YAML text")])
    from adaptlab.server.lesson import parse_lesson

    try:
        lesson = parse_lesson(text, f"{file}: lesson.text")
    except LessonError as exc:
        problems += [("lesson.text", str(issue)) for issue in exc.issues]
        raise RunFileError(file, problems) from None
    run = RunFile(str(lesson_id), text, str(version), lesson=lesson)
    sha = lesson_block.get("sha256")
    if sha is not None and sha != run.lesson_sha256:
        problems.append(("lesson.sha256", "does not match the embedded text (edited by hand?)"))
    page = _page(lesson)
    _read_variant(top.get("variant"), lesson, run, problems)
    _read_initial(top.get("initial", {}), page, run, problems)
    _read_events(top.get("events", []), page, run, problems)
    _read_end(top.get("end"), lesson, run, problems)
    if problems:
        raise RunFileError(file, problems)
    return run


def _no_constant(name: str) -> None:
    raise ValueError(f"{name} is not a number JSON allows")


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _mapping(value: Any, where: str, problems: list, keys: set[str]) -> dict | None:
    if not isinstance(value, dict):
        problems.append((where, f"expected a mapping, got {type(value).__name__}"))
        return None
    for key in value:
        if key not in keys:
            problems.append((f"{where}.{key}" if where != "(top)" else str(key)[:40],
                             f"unknown key (known: {', '.join(sorted(keys))})"))  # fmt: skip
    return value


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _read_variant(value: Any, lesson: Lesson, run: RunFile, problems: list) -> None:
    if value is None:
        return
    block = _mapping(value, "variant", problems, {"seed", "values"})
    if block is None:
        return
    seed = block.get("seed")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool) or seed < 0):
        problems.append(("variant.seed", "expected a non-negative integer or null"))
    else:
        run.variant_seed = seed
    values = block.get("values", {})
    if not isinstance(values, dict):
        problems.append(("variant.values", "expected a mapping of parameter path -> number"))
        return
    declared = {v.path: v for v in lesson.variants}
    for path, number in values.items():
        where = f"variant.values.{str(path)[:60]}"
        variant = declared.get(path)
        if variant is None:
            problems.append((where, "not a variant of this lesson"))
        elif not _number(number):
            problems.append((where, f"expected a number, got {_short(number)}"))
        elif variant.min is not None and variant.max is not None and not (
            variant.min <= number <= variant.max
        ):
            problems.append((where, f"{number} is outside [{variant.min:g}, {variant.max:g}]"))
        elif variant.values is not None and number not in variant.values:
            problems.append((where, f"{number} is not one of {variant.values}"))
        else:
            run.variant[path] = float(number)


def _page(lesson: Lesson) -> Page:
    from adaptlab.server.page import Page
    from adaptlab.server.simulations import build_simulations

    sims = build_simulations(lesson.experiment, lesson.runs)
    return Page("", lesson, {name: sims[name] for name in lesson.runs})


def _read_initial(value: Any, page: Page, run: RunFile, problems: list) -> None:
    """``initial``: control id -> value, each checked as the page checks a student's."""
    from adaptlab.server.protocol import ProtocolError

    if not isinstance(value, dict):
        problems.append(("initial", "expected a mapping of control id -> value"))
        return
    if len(value) > len(page.controls):
        problems.append(("initial", f"{len(value)} entries; the lesson has "
                         f"{len(page.controls)} controls"))  # fmt: skip
        return
    from adaptlab.server.grading import set_control
    from adaptlab.sim.simulate import ParameterError

    for control_id, v in value.items():
        try:  # as the page checks it, then as the simulation takes it (a whole number...)
            run.initial[control_id] = set_control(page, page.sims, str(control_id), v)
        except ProtocolError as exc:
            problems.append((f"initial.{str(control_id)[:40]}", exc.message))
        except ParameterError as exc:
            problems.append((f"initial.{str(control_id)[:40]}", str(exc)))


def _read_events(value: Any, page: Page, run: RunFile, problems: list) -> None:
    from adaptlab.server.grading import set_control
    from adaptlab.server.protocol import ProtocolError
    from adaptlab.sim.simulate import ParameterError

    if not isinstance(value, list):
        problems.append(("events", "expected a list"))
        return
    if len(value) > MAX_EVENTS:
        problems.append(("events", f"{len(value)} events; at most {MAX_EVENTS}"))
        return
    last_row = 0
    max_row = round(MAX_SECONDS / float(page.lesson.experiment.dt))
    for i, event in enumerate(value):
        where = f"events.{i}"
        if len(problems) >= 20:
            problems.append(("events", "more problems not listed"))
            return
        block = _mapping(event, where, problems, {"row", "t", "control", "path", "value",
                                                  "action"})  # fmt: skip
        if block is None:
            continue
        row = block.get("row")
        if not isinstance(row, int) or isinstance(row, bool) or not 0 <= row <= max_row:
            problems.append((f"{where}.row", f"expected a step number in 0..{max_row}, "
                             f"got {_short(row)}"))  # fmt: skip
            continue
        if row < last_row:
            problems.append((f"{where}.row", f"step {row} is before the previous event's "
                             f"({last_row}): events must be in order"))  # fmt: skip
            continue
        last_row = row
        kinds = [k for k in ("control", "path", "action") if k in block]
        if len(kinds) != 1:
            problems.append((where, "expected exactly one of control, path or action"))
            continue
        kind = kinds[0]
        entry: dict[str, Any] = {"row": row}
        if kind == "action":
            action = block["action"]
            if action not in ACTIONS:
                problems.append((f"{where}.action", f"expected one of {', '.join(ACTIONS)}"))
                continue
            entry["action"] = action
            if "value" in block:
                if not _number(block["value"]):
                    problems.append((f"{where}.value", "expected a number"))
                    continue
                entry["value"] = block["value"]
        elif kind == "control":
            given: Any = block.get("value")  # any JSON: set_control checks it
            try:  # as the page checks it, then as the simulation takes it (a probe run)
                entry["value"] = set_control(page, page.sims, str(block["control"]), given)
            except ProtocolError as exc:
                problems.append((f"{where}.{'value' if exc.where == 'value' else 'control'}",
                                 exc.message))  # fmt: skip
                continue
            except ParameterError as exc:
                problems.append((f"{where}.value", str(exc)))
                continue
            entry["control"] = str(block["control"])
        else:
            path = block["path"]
            having = [s for s in page.sims.values()
                      if isinstance(path, str) and path in s.parameters()]  # fmt: skip
            if not having:
                problems.append((f"{where}.path", f"no run of this lesson has a live "
                                 f"parameter {_short(path)}"))  # fmt: skip
                continue
            try:
                for sim in having:  # a probe: the real runs are built at replay
                    sim.set(path, block.get("value"))
            except (ParameterError, TypeError, ValueError) as exc:
                problems.append((f"{where}.value", str(exc)))
                continue
            entry["path"], entry["value"] = path, _plain(block.get("value"))
        run.events.append(entry)


def _plain(value: Any) -> Any:
    return value.tolist() if isinstance(value, np.ndarray) else value


def _read_end(value: Any, lesson: Lesson, run: RunFile, problems: list) -> None:
    block = _mapping(value, "end", problems, {"row", "t"})
    if block is None:
        return
    row = block.get("row")
    max_row = round(MAX_SECONDS / float(lesson.experiment.dt))
    if not isinstance(row, int) or isinstance(row, bool) or not 0 < row <= max_row:
        problems.append(("end.row", f"expected a step number in 1..{max_row}"))
        return
    if run.events and row < run.events[-1]["row"]:
        problems.append(("end.row", "before the last event"))
        return
    run.end_row = row


# ---------------------------------------------------------------------------------------
# Recording and replaying
# ---------------------------------------------------------------------------------------
def record(
    lesson_id: str,
    lesson_text: str,
    lesson: Lesson,
    *,
    until: float,
    events: list[dict[str, Any]],
    initial: Mapping[str, Any] | None = None,
    variant_seed: int | None = None,
    variant: Mapping[str, float] | None = None,
) -> RunFile:
    """A run file for a run of ``lesson`` (its text ``lesson_text``) to ``until`` [s]."""
    from adaptlab.server.classroom import package_version

    run = RunFile(
        lesson_id, lesson_text, package_version(), variant_seed, dict(variant or {}),
        dict(initial or {}), list(events), round(until / float(lesson.experiment.dt)), lesson,
    )  # fmt: skip
    return parse_run_file(run.dumps(), f"<{lesson_id}>")  # the same checks as a read


def from_evidence(lesson_text: str, evidence: Mapping[str, Any]) -> RunFile:
    """The run file of a graded attempt's evidence (server/grading.py ``Evidence``): the
    run from its reset to the step it was checked at. ``lesson_text`` must be the text
    the attempt was made on (its sha256 is the evidence's ``lesson_hash``)."""
    from adaptlab.server.lesson import parse_lesson

    lesson_id = str(evidence.get("lesson_id", ""))
    if hashlib.sha256(lesson_text.encode("utf-8")).hexdigest() != evidence.get("lesson_hash"):
        why = "the lesson file has changed since this attempt; its run needs the text it was on"
        raise RunFileError(lesson_id, [("lesson", why)])
    lesson = parse_lesson(lesson_text, lesson_id)
    events = [{k: v for k, v in e.items() if k != "t"} for e in evidence.get("log", [])]
    run = record(
        lesson_id, lesson_text, lesson,
        until=max(1, int(evidence.get("row", 0))) * float(lesson.experiment.dt),
        events=events, initial=evidence.get("initial", {}),
        variant_seed=evidence.get("variant_seed"), variant=evidence.get("variant", {}),
    )  # fmt: skip
    run.version = str(evidence.get("version", run.version))
    return run


def replay(run: RunFile, until: float | None = None) -> dict[str, Result]:
    """Every signal of every live run, regenerated from the run file to its end (or to
    ``until`` [s], if earlier): the numbers of the recorded run, bit for bit on the same
    machine and version."""
    from adaptlab.server.grading import advance, prepare
    from adaptlab.sim.simulate import Result

    assert run.lesson is not None
    lesson = run.lesson
    sims, page = prepare(lesson, run.variant, run.initial)
    end = run.end_row * run.dt if until is None else min(until, run.end_row * run.dt)
    rows = round(end / run.dt)
    data = {name: np.empty((rows, sim.n_columns)) for name, sim in sims.items()}

    def keep(blocks: Mapping[str, np.ndarray], first: int, finite: int) -> None:
        for name, block in blocks.items():
            data[name][first : first + finite] = block[:finite]

    stepped, _ = advance(sims, page, end, run.changes, keep)
    results = {}
    for name, sim in sims.items():
        rows_of = data[name][:stepped]
        results[name] = Result(
            name=name,
            t=rows_of[:, 0].copy(),
            signals={s.name: rows_of[:, s.start : s.start + s.width] for s in sim.signals.values()},
            diverged=sim.diverged,
            units={s.name: s.unit for s in sim.signals.values()},
        )
    return results


def replay_notes(run: RunFile, lessons_dir: Path | None) -> list[str]:
    """What the reader of a replay should know: another package version recorded it, or
    the lesson file on disk is no longer the text the run was made with."""
    from adaptlab.server.classroom import package_version

    notes = []
    here = package_version()
    if run.version != here:
        notes.append(f"recorded with adaptlab {run.version or '(unknown)'}, replayed with "
                     f"{here}: the numbers may differ from the recorded run")  # fmt: skip
    if lessons_dir is not None:
        on_disk = lessons_dir / f"{run.lesson_id}.yaml"
        digest = hashlib.sha256(on_disk.read_bytes()).hexdigest() if on_disk.is_file() else None
        if digest is not None and digest != run.lesson_sha256:
            notes.append(f"{on_disk} has changed since this run was recorded; the replay "
                         "uses the lesson text embedded in the run file")  # fmt: skip
    return notes
