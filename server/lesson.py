"""Lesson files: the YAML an instructor writes, validated with pydantic.

A lesson is the experiment (what ``sim`` runs) plus what the page shows: title,
summary, narrative steps (Markdown with $math$), the controls a student may touch,
the plots and the controllers run side by side.  The loader never executes anything
from the file (``yaml.SafeLoader``), refuses unknown keys and duplicate keys, and
reports *every* error at once as ``file:line: key.path: message``.

The JSON Schema published for editors (lessons/lesson.schema.json) is generated from
these models by ``python -m adaptlab.server.lesson --schema`` and checked by a test.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationError, field_validator, model_validator

from adaptlab.server.expectations import Expectation
from adaptlab.server.lesson_file import (
    MAX_ISSUES,
    LessonError,
    LessonIssue,
    capped,
    line_of,
    load_yaml,
    read_file,
    read_text,
    shorten,
)
from adaptlab.server.schema_types import Finite, Name, Strict
from adaptlab.server.tasks import SolutionValue, Task, Variant

SCHEMA_PATH = Path(__file__).resolve().parents[1] / "lessons" / "lesson.schema.json"

from adaptlab.server.systems import Experiment  # noqa: E402  (the union of every system)


# ---------------------------------------------------------------------------------------
# The page
# ---------------------------------------------------------------------------------------
class Option(Strict):
    value: str | float | bool
    label: str

    @field_validator("value")
    @classmethod
    def _finite(cls, v):
        if isinstance(v, float) and not math.isfinite(v):
            raise ValueError("an option's value must be a finite number")
        return v


class Control(Strict):
    """A control on the page, bound to a simulation parameter path."""

    id: Name
    label: str = Field(min_length=1, max_length=80)
    path: str = Field(
        pattern=r"^[a-z][A-Za-z0-9_]*(\.[A-Za-z0-9_]+)+$",
        description="parameter path, e.g. controller.jump_nodes",
    )
    widget: Literal["slider", "toggle", "select", "number"]
    min: Finite | None = None
    max: Finite | None = None
    step: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = None
    unit: str = ""
    options: list[Option] | None = None
    target: Name | None = Field(None, description="the run it applies to; default every run")
    help: str = ""

    @model_validator(mode="after")
    def _widget_fields(self):
        if self.widget in ("slider", "number"):
            if self.min is None or self.max is None:
                raise ValueError(f"a {self.widget} needs min and max")
            if self.min >= self.max:
                raise ValueError(f"min ({self.min}) must be below max ({self.max})")
        if self.min is not None and self.max is not None and self.min < self.max:
            span = self.max - self.min
            if not math.isfinite(span):
                raise ValueError(f"the range [{self.min:g}, {self.max:g}] is too wide")
            if self.step is not None and self.step > span:
                raise ValueError(
                    f"step ({self.step:g}) is larger than the range [{self.min:g}, {self.max:g}]"
                )
        if self.widget == "select" and not self.options:
            raise ValueError("a select needs options")
        return self


SignalName = Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*(\[\d+\])?$")]
"""A signal by name ("e") or one of its columns ("e[0]")."""


class Plot(Strict):
    """A live plot: signals by name ("e") or column ("e[0]")."""

    id: Name
    title: str
    signals: list[SignalName] = Field(min_length=1)
    unit: str = ""
    runs: list[Name] | None = None
    window: Annotated[float, Field(gt=0, le=3600, allow_inf_nan=False)] | Literal["all"] = Field(
        "all",
        description="what the plot shows at first: the whole run (all) or the last N "
        "simulated seconds; the student can switch",
    )


class Metric(Strict):
    """A row of the page's live numbers table: one statistic of one signal column, per
    run. Computed by the page from the samples it is sent, for reading, never grading."""

    label: str = Field(min_length=1, max_length=80)
    signal: SignalName = Field(description="one column, e.g. e[1]")
    reduce: Literal["rms", "mean", "max_abs", "final"] = "rms"
    last: Annotated[float, Field(gt=0, le=3600, allow_inf_nan=False)] | None = Field(
        None, description="over the last N simulated seconds (default: the whole run)"
    )
    unit: str = Field("", description="display unit, e.g. mrad or mm (default: the signal's)")
    runs: list[Name] | None = None

    @property
    def signals(self) -> list[str]:
        """The signal it reads, as a plot lists its own (the page streams both)."""
        return [self.signal]


class NarrativeStep(Strict):
    title: str
    text: str = Field(description="Markdown; $...$ and $$...$$ for math")
    settings: dict[Name, SolutionValue] = Field(
        default_factory=dict,
        description="control id -> value this step assumes on top of the lesson's values; "
        "the page offers to apply them",
    )
    expect: list[Expectation] = Field(
        default_factory=list,
        max_length=20,
        description="what the text claims, checked by `adaptlab check` (server/expectations.py)",
    )
    tasks: list[Task] = Field(
        default_factory=list, max_length=20, description="exercises (server/tasks.py)"
    )


class Lesson(Strict):
    """A lesson file (lessons/*.yaml)."""

    title: str = Field(min_length=1, max_length=120)
    summary: str = ""
    paper: str = Field("", description="seed paper id, e.g. 000")
    order: int = Field(
        100, ge=0, le=10_000, description="place in the catalogue within its paper (low first)"
    )
    steps: list[NarrativeStep] = []
    experiment: Experiment
    compare: list[Name] | None = Field(None, description="controllers run side by side")
    controls: list[Control] = []
    plots: list[Plot] = []
    numbers: list[Metric] = Field(
        default_factory=list, max_length=24, description="the page's live numbers table"
    )
    variants: list[Variant] = Field(
        default_factory=list,
        max_length=20,
        description="parameters drawn per student from their own seed (server/tasks.py)",
    )

    @model_validator(mode="after")
    def _references(self):
        names = set(self.experiment.controllers)
        for n in self.compare or []:
            if n not in names:
                raise ValueError(
                    f"compare: {n!r} is not a controller of the experiment "
                    f"({', '.join(sorted(names))})"
                )
        ids = [c.id for c in self.controls]
        if len(ids) != len(set(ids)):
            raise ValueError("controls: ids must be unique")
        for c in self.controls:
            if c.target is not None and c.target not in names:
                raise ValueError(f"controls: {c.id}: target {c.target!r} is not a controller")
        for v in self.variants:
            if v.target is not None and v.target not in names:
                raise ValueError(f"variants: {v.path}: target {v.target!r} is not a controller")
        return self

    @field_validator("compare")
    @classmethod
    def _nonempty(cls, v):
        if v is not None and not v:
            raise ValueError("compare must name at least one controller")
        return v

    @property
    def runs(self) -> list[str]:
        """The controllers that run side by side in a live session."""
        return list(self.compare or self.experiment.controllers)


# ---------------------------------------------------------------------------------------
# Validation with locations (reading the file within limits: server/lesson_file.py)
# ---------------------------------------------------------------------------------------
def _clean_loc(loc: tuple, data: Any) -> str:
    """Key path as the instructor wrote it: drop pydantic's union-tag segments (a segment
    that is not a key of the data and is not the last, e.g. the "nn" of a controller)."""
    parts: list[str] = []
    cur = data
    for i, part in enumerate(loc):
        if (
            isinstance(cur, dict)
            and part in cur
            or isinstance(cur, list)
            and isinstance(part, int)
            and part < len(cur)
        ):
            parts.append(str(part))
            cur = cur[part]
        elif isinstance(part, str) and i < len(loc) - 1:
            continue
        else:
            parts.append(str(part))
            cur = None
    return ".".join(parts)


def _message(err: Any) -> str:
    msg = err["msg"]
    if err["type"] == "extra_forbidden":
        return "unknown key (not part of the lesson schema)"
    if err["type"] == "missing":
        return "required key is missing"
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    msg = re.sub(r"'([^']{57})[^']{4,}'", r"'\1...'", msg)  # e.g. a long "Input tag '...'"
    if "input" in err and err["type"] not in ("missing",) and not isinstance(err["input"], dict):
        return f"{msg} (got {shorten(err['input'])})"
    return msg


def parse_lesson(text: str | bytes, file: str = "<lesson>", data_override: Any = None) -> Lesson:
    """Validate lesson text; raises LessonError listing every problem with its line, and
    nothing else (a file beyond the limits above is refused before it is parsed)."""
    if isinstance(text, bytes):
        text = read_text(text, file)
    node, data = load_yaml(text, file)
    if data_override is not None:
        data = data_override
    if not isinstance(data, dict):
        raise LessonError([LessonIssue(file, 1, "", "a lesson must be a mapping of keys")])
    try:
        return Lesson.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors()
        issues = [
            LessonIssue(
                file,
                line_of(node, tuple(err["loc"])),
                _clean_loc(tuple(err["loc"]), data),
                _message(err),
            )
            for err in errors[:MAX_ISSUES]
        ]
        raise LessonError(capped(issues, len(errors))) from None
    except Exception as exc:  # noqa: BLE001 - a validator's bug must not escape unlocated
        raise LessonError(
            [LessonIssue(file, 1, "", f"cannot check this lesson ({type(exc).__name__}: {exc})")]
        ) from None


def load_lesson(path: str | Path, overrides: list[str] | None = None) -> Lesson:
    """Read and validate a lesson file; ``overrides`` are ``key.path=value`` strings."""
    path = Path(path)
    file = str(path)
    if not path.is_file():
        raise LessonError([LessonIssue(file, 0, "", "no such lesson file")])
    text = read_file(path, file)
    data = None
    if overrides:
        _, data = load_yaml(text, file)
        for item in overrides:
            apply_override(data, item, file)
    return parse_lesson(text, file, data)


def apply_override(data: Any, item: str, file: str = "--set") -> None:
    """Apply ``key.path=value`` (value parsed as a YAML scalar or list) to raw lesson data."""
    if "=" not in item:
        raise LessonError([LessonIssue(file, 0, item, "expected key.path=value")])
    key, raw = item.split("=", 1)
    try:
        _, value = load_yaml(raw, file)
    except LessonError as exc:
        raise LessonError(
            [LessonIssue(file, 0, key, f"--set value: {i.message}") for i in exc.issues]
        ) from None
    parts = key.strip().split(".")
    cur = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(cur, list):
            if not part.isdigit() or int(part) >= len(cur):
                raise LessonError([LessonIssue(file, 0, key, f"{part!r} is not an index here")])
            if last:
                cur[int(part)] = value
            else:
                cur = cur[int(part)]
        elif isinstance(cur, dict):
            if last:
                cur[part] = value
            else:
                cur = cur.setdefault(part, {})
        else:
            raise LessonError([LessonIssue(file, 0, key, f"cannot descend into {part!r}")])


def json_schema() -> dict:
    """The lesson JSON Schema for editors (draft 2020-12)."""
    schema = Lesson.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "Adaptive Control Lab lesson"
    return schema


def write_schema(path: Path = SCHEMA_PATH) -> None:
    # allow_nan=False: the file must be strict JSON (a browser's JSON.parse refuses Infinity).
    text = json.dumps(json_schema(), indent=2, sort_keys=True, allow_nan=False)
    path.write_text(text + "\n", encoding="utf-8")


if __name__ == "__main__":
    write_schema()
    print(f"wrote {SCHEMA_PATH}")
