"""Lesson files: the YAML an instructor writes, validated with pydantic.

A lesson is the experiment (what ``sim`` runs) plus what the page shows: title,
summary, narrative steps (Markdown with $math$), the controls a student may touch,
the plots and the controllers run side by side.  The loader never executes anything
from the file (``yaml.SafeLoader``), refuses unknown keys and duplicate keys, and
reports *every* error at once as ``file:line: key.path: message``.

The JSON Schema published for editors (lessons/lesson.schema.json) is generated from
these models by ``python -m server.lesson --schema`` and checked by a test.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import Field, ValidationError, field_validator, model_validator

from server.schema_types import Finite, Name, Strict

SCHEMA_PATH = Path(__file__).resolve().parents[1] / "lessons" / "lesson.schema.json"

from server.systems import Experiment  # noqa: E402  (the union of every system)


# ---------------------------------------------------------------------------------------
# The page
# ---------------------------------------------------------------------------------------
class Option(Strict):
    value: str | float | bool
    label: str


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
        if self.widget == "select" and not self.options:
            raise ValueError("a select needs options")
        return self


class Plot(Strict):
    """A live plot: signals by name ("e") or column ("e[0]")."""

    id: Name
    title: str
    signals: list[Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*(\[\d+\])?$")]] = Field(
        min_length=1
    )
    unit: str = ""
    runs: list[Name] | None = None


class NarrativeStep(Strict):
    title: str
    text: str = Field(description="Markdown; $...$ and $$...$$ for math")


class Lesson(Strict):
    """A lesson file (lessons/*.yaml)."""

    title: str = Field(min_length=1, max_length=120)
    summary: str = ""
    paper: str = Field("", description="seed paper id, e.g. 000")
    steps: list[NarrativeStep] = []
    experiment: Experiment
    compare: list[Name] | None = Field(None, description="controllers run side by side")
    controls: list[Control] = []
    plots: list[Plot] = []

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
# Loading with locations
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LessonIssue:
    file: str
    line: int
    path: str
    message: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: {self.path or '(top)'}: {self.message}"


class LessonError(Exception):
    """Every problem found in one lesson file."""

    def __init__(self, issues: list[LessonIssue]):
        self.issues = issues
        super().__init__("\n".join(str(i) for i in issues))


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys (a silent overwrite loses the first)."""


def _compose_checked(text: str, file: str) -> yaml.Node | None:
    node = yaml.compose(text, Loader=_UniqueKeyLoader)
    issues = []

    def walk(n, path):
        if isinstance(n, yaml.MappingNode):
            seen = {}
            for k, v in n.value:
                key = k.value
                if key in seen:
                    issues.append(
                        LessonIssue(
                            file,
                            k.start_mark.line + 1,
                            ".".join(path + [str(key)]),
                            f"duplicate key (first on line {seen[key]})",
                        )
                    )
                seen[key] = k.start_mark.line + 1
                walk(v, path + [str(key)])
        elif isinstance(n, yaml.SequenceNode):
            for i, v in enumerate(n.value):
                walk(v, path + [str(i)])

    if node is not None:
        walk(node, [])
    if issues:
        raise LessonError(issues)
    return node


def _line_of(node: yaml.Node | None, loc: tuple) -> int:
    """Line (1-based) of the deepest YAML node on the pydantic error location."""
    line = 1 if node is None else node.start_mark.line + 1
    for part in loc:
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                if k.value == part:
                    node, line = v, k.start_mark.line + 1
                    break
            else:
                continue  # a union tag or a missing key: stay on the parent
        elif isinstance(node, yaml.SequenceNode) and isinstance(part, int):
            if part < len(node.value):
                node = node.value[part]
                line = node.start_mark.line + 1
        else:
            continue
    return line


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
    if "input" in err and err["type"] not in ("missing",) and not isinstance(err["input"], dict):
        return f"{msg} (got {err['input']!r})"
    return msg


def line_finder(file: str):
    """A function mapping a key path (e.g. ("controls", 2, "path")) to its line in
    ``file``; 0 for every path when the file cannot be read or parsed."""
    try:
        node = _compose_checked(Path(file).read_text(encoding="utf-8"), file)
    except (OSError, UnicodeDecodeError, yaml.YAMLError, LessonError):
        node = None
    return lambda loc: 0 if node is None else _line_of(node, tuple(loc))


def parse_lesson(text: str, file: str = "<lesson>", data_override: Any = None) -> Lesson:
    """Validate lesson text; raises LessonError listing every problem with its line."""
    try:
        node = _compose_checked(text, file)
        data = yaml.load(text, Loader=_UniqueKeyLoader) if data_override is None else data_override
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else 1
        raise LessonError([LessonIssue(file, line, "", f"YAML syntax: {exc.problem}")]) from None
    if not isinstance(data, dict):
        raise LessonError([LessonIssue(file, 1, "", "a lesson must be a mapping of keys")])
    try:
        return Lesson.model_validate(data)
    except ValidationError as exc:
        issues = [
            LessonIssue(
                file,
                _line_of(node, tuple(err["loc"])),
                _clean_loc(tuple(err["loc"]), data),
                _message(err),
            )
            for err in exc.errors()
        ]
        raise LessonError(issues) from None


def load_lesson(path: str | Path, overrides: list[str] | None = None) -> Lesson:
    """Read and validate a lesson file; ``overrides`` are ``key.path=value`` strings."""
    path = Path(path)
    file = str(path)
    if not path.is_file():
        raise LessonError([LessonIssue(file, 0, "", "no such lesson file")])
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise LessonError([LessonIssue(file, 0, "", f"cannot read the file: {exc}")]) from None
    data = None
    if overrides:
        data = yaml.load(text, Loader=_UniqueKeyLoader)
        for item in overrides:
            apply_override(data, item, file)
    return parse_lesson(text, file, data)


def apply_override(data: Any, item: str, file: str = "--set") -> None:
    """Apply ``key.path=value`` (value parsed as a YAML scalar or list) to raw lesson data."""
    if "=" not in item:
        raise LessonError([LessonIssue(file, 0, item, "expected key.path=value")])
    key, raw = item.split("=", 1)
    value = yaml.safe_load(raw)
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
