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
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

SCHEMA_PATH = Path(__file__).resolve().parents[1] / "lessons" / "lesson.schema.json"

NonNeg = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
Finite = Annotated[float, Field(allow_inf_nan=False)]
Vec2 = Annotated[list[Finite], Field(min_length=2, max_length=2)]
Name = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$", max_length=40)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=False)


# ---------------------------------------------------------------------------------------
# Paper 000: two-link arm with friction
# ---------------------------------------------------------------------------------------
class ArmPlant(Strict):
    """The true two-link arm (paper 000, Sec. 7). Lengths [m], masses [kg]."""

    a1: float = Field(1.1, gt=0, le=10, description="length of link 1 [m]")
    a2: float = Field(1.0, gt=0, le=10, description="length of link 2 [m]")
    m1: float = Field(3.0, gt=0, le=100, description="point mass at the tip of link 1 [kg]")
    m2: float = Field(2.3, gt=0, le=100, description="point mass at the tip of link 2 [kg]")
    g: float = Field(9.8, ge=0, le=30, description="gravity [m/s^2] (9.8 as in the Lewis book)")
    q0: Vec2 | None = Field(None, description="initial angles [rad]; default 0, or on the reference")
    qdot0: Vec2 | None = Field(None, description="initial velocities [rad/s]")


class JointFriction(Strict):
    """Friction parameters of one joint, eq. (3.1)."""

    alpha0: NonNeg = Field(description="Coulomb level [N m]")
    alpha1: NonNeg = Field(description="static minus Coulomb level [N m] (Stribeck peak)")
    alpha2: NonNeg = Field(description="viscous term [N m] in (3.1), [N m s/rad] in the viscous models")
    beta1: NonNeg = Field(description="Stribeck decay [s/rad]")
    beta2: NonNeg = Field(description="viscous saturation rate [s/rad]")


class ArmFriction(Strict):
    """Per-joint friction model and parameters (paper 000, Sec. 3.1; sim/friction.py)."""

    model: Literal["coulomb", "coulomb_viscous", "static_coulomb_viscous", "stribeck",
                   "stribeck_viscous"] = "stribeck"
    joint1: JointFriction = JointFriction(alpha0=35, alpha1=1.1, alpha2=0.9, beta1=50, beta2=65)
    joint2: JointFriction = JointFriction(alpha0=38, alpha1=1.0, alpha2=0.95, beta1=55, beta2=60)


class PDController(Strict):
    """PD on the filtered error, tau = Kv r, r = e_dot + Lambda e."""

    kind: Literal["pd"]
    Lambda: Vec2 = Field([5.0, 5.0], description="filtered-error gain [1/s]")
    Kv: Vec2 = Field([20.0, 20.0], description="gain [N m s/rad]")


class NNController(Strict):
    """Standard (jump_nodes: 0) or augmented NN controller of paper 000, (6.18)-(6.29)."""

    kind: Literal["nn"]
    Lambda: Vec2 = Field([5.0, 5.0], description="filtered-error gain [1/s]")
    Kv: Vec2 = Field([20.0, 20.0], description="gain [N m s/rad]")
    hidden: int = Field(10, ge=1, le=100, description="sigmoid hidden units L")
    S: NonNeg = Field(10.0, description="learning rate of W1 (6.27)")
    T: NonNeg = Field(10.0, description="learning rate of V1 (6.28)")
    E: NonNeg = Field(35.0, description="learning rate of W2 (6.29)")
    k: NonNeg = Field(0.01, description="e-modification gain")
    jump_nodes: int = Field(3, ge=0, le=6, description="jump nodes per joint; 0 = standard NN")
    two_sided: bool = Field(False, description="nodes phi_k(qdot) and phi_k(-qdot)")
    jump_basis: Literal["polynomial", "sigmoid_jump", "sigmoid_ratio", "tanh"] = "sigmoid_jump"
    left_continuous: bool = False
    robust: bool = Field(False, description="robustifying term (6.25)")
    Kz: NonNeg = 0.1
    Zb: NonNeg = 10.0


ArmController = Annotated[PDController | NNController, Field(discriminator="kind")]


class StepReference(Strict):
    """q_d = amplitude for t >= t0 (paper 000: 1 rad from rest)."""

    kind: Literal["step"]
    amplitude: Vec2 = [1.0, 1.0]
    initial: Vec2 = [0.0, 0.0]
    t0: NonNeg = 0.0


class SinusoidReference(Strict):
    """q_d = offset + amplitude sin(omega t + phase); the arm starts on it."""

    kind: Literal["sinusoid"]
    amplitude: Vec2 = [1.0, 1.0]
    omega: Vec2 = [1.0, 1.0]
    phase: Vec2 = [0.0, math.pi / 2]
    offset: Vec2 = [0.0, 0.0]


class WaypointsReference(Strict):
    """Point-to-point moves reaching points[k] at times[k], cubic blends."""

    kind: Literal["waypoints"]
    times: list[NonNeg] = Field(min_length=2)
    points: list[Vec2] = Field(min_length=2)

    @model_validator(mode="after")
    def _consistent(self):
        if len(self.times) != len(self.points):
            raise ValueError("times and points must have the same length")
        if any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)):
            raise ValueError("times must increase")
        return self


ArmReference = Annotated[
    StepReference | SinusoidReference | WaypointsReference, Field(discriminator="kind")
]


class TorquePulse(Strict):
    """A disturbance torque tau_d [N m] acting for t_on <= t < t_off."""

    kind: Literal["torque_pulse"]
    magnitude: Vec2
    t_on: NonNeg = 0.0
    t_off: float = Field(math.inf, gt=0)


class ArmExperiment(Strict):
    """Paper 000 experiment: two-link arm with friction (SPEC.md section 1)."""

    system: Literal["two_link_arm"]
    plant: ArmPlant = ArmPlant()
    friction: ArmFriction = ArmFriction()
    reference: ArmReference = StepReference(kind="step")
    disturbance: TorquePulse | None = None
    controllers: dict[Name, ArmController] = Field(min_length=1, description="name -> controller")
    dt: float = Field(1e-3, gt=0, le=0.01, description="fixed step [s]")
    duration: float = Field(10.0, gt=0, le=600, description="batch run length [s]")
    seed: int = Field(0, ge=0, le=2**31 - 1)


Experiment = ArmExperiment  # a discriminated union on `system` as papers are added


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
    path: str = Field(pattern=r"^[a-z][A-Za-z0-9_]*(\.[A-Za-z0-9_]+)+$",
                      description="parameter path, e.g. controller.jump_nodes")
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
        min_length=1)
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
                raise ValueError(f"compare: {n!r} is not a controller of the experiment "
                                 f"({', '.join(sorted(names))})")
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
                    issues.append(LessonIssue(file, k.start_mark.line + 1, ".".join(path + [str(key)]),
                                              f"duplicate key (first on line {seen[key]})"))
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


_UNION_TAGS = {"two_link_arm", "pd", "nn", "step", "sinusoid", "waypoints", "torque_pulse"}


def _clean_loc(loc: tuple, data: Any) -> str:
    """Key path as the instructor wrote it: drop pydantic's union-tag segments."""
    parts: list[str] = []
    cur = data
    for part in loc:
        if isinstance(cur, dict) and part in cur:
            parts.append(str(part))
            cur = cur[part]
        elif isinstance(cur, list) and isinstance(part, int) and part < len(cur):
            parts.append(str(part))
            cur = cur[part]
        elif isinstance(part, str) and (part in _UNION_TAGS or part.startswith("function-")):
            continue
        else:
            parts.append(str(part))
            cur = None
    return ".".join(parts)


def _message(err: dict) -> str:
    msg = err["msg"]
    if err["type"] == "extra_forbidden":
        return "unknown key (not part of the lesson schema)"
    if err["type"] == "missing":
        return "required key is missing"
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if "input" in err and err["type"] not in ("missing",) and not isinstance(err["input"], dict):
        return f"{msg} (got {err['input']!r})"
    return msg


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
            LessonIssue(file, _line_of(node, tuple(err["loc"])), _clean_loc(tuple(err["loc"]), data),
                        _message(err))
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


def lesson_id(path: str | Path) -> str:
    """The id of a lesson file: its stem (lessons/p000_jump_nodes.yaml -> p000_jump_nodes)."""
    stem = Path(path).stem
    if not re.fullmatch(r"[A-Za-z0-9_-]+", stem):
        raise ValueError(f"lesson file name {stem!r} must be letters, digits, _ or -")
    return stem


def json_schema() -> dict:
    """The lesson JSON Schema for editors (draft 2020-12)."""
    schema = Lesson.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "Adaptive Control Lab lesson"
    return schema


def write_schema(path: Path = SCHEMA_PATH) -> None:
    path.write_text(json.dumps(json_schema(), indent=2, sort_keys=True) + "\n", encoding="utf-8")


if __name__ == "__main__":
    write_schema()
    print(f"wrote {SCHEMA_PATH}")
