"""Field types shared by every lesson schema module."""

from __future__ import annotations

import math
from typing import Annotated, Any, ClassVar

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from adaptlab.sim.parameters import Table
from adaptlab.sim.simulate import ParameterError, coerce

NonNeg = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
Finite = Annotated[float, Field(allow_inf_nan=False)]
Vec2 = Annotated[list[Finite], Field(min_length=2, max_length=2)]
Name = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$", max_length=40)]


class Strict(BaseModel):
    """A lesson mapping: unknown keys are refused."""

    model_config = ConfigDict(extra="forbid")


def table_field(table: Table, path: str, **extra: Any) -> Any:
    """A pydantic ``Field`` for parameter ``path`` of ``table``: the spec's default, its
    description (doc, unit, range) and its range in the JSON schema. ``TableModel`` checks
    the value with the live check itself."""
    spec = table[path]
    schema: dict[str, Any] = {"x-path": path}
    if spec.unit:
        schema["x-unit"] = spec.unit
    if spec.kind in ("float", "int") and math.isfinite(spec.lo):
        schema["minimum"] = spec.lo
    if spec.kind in ("float", "int") and math.isfinite(spec.hi):
        schema["maximum"] = spec.hi
    default = spec.default_value()
    kwargs: dict[str, Any] = (
        {"default_factory": lambda: list(default)} if isinstance(default, list)
        else {"default": default}
    )  # fmt: skip
    return Field(**kwargs, description=spec.describe(), json_schema_extra=schema, **extra)


class TableModel(Strict):
    """A lesson mapping whose keys are parameters ``PREFIX.key`` of a system's ``TABLE``
    (just ``key`` when PREFIX is empty: the experiment's own keys such as ``Ts``).

    Every such value is checked with the live simulation's own check
    (``sim.simulate.coerce``), so a lesson accepts exactly what ``sim.set`` accepts; as
    there, a single number for a vector parameter means that number for every component.
    """

    TABLE: ClassVar[Table]
    PREFIX: ClassVar[str]

    @model_validator(mode="before")
    @classmethod
    def _broadcast_scalars(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        out = dict(data)
        for key, value in data.items():
            path = f"{cls.PREFIX}.{key}" if cls.PREFIX else str(key)
            vector = path in cls.TABLE and cls.TABLE[path].kind == "vector"
            if vector and isinstance(value, int | float) and not isinstance(value, bool):
                out[key] = [value] * cls.TABLE[path].width
        return out

    @field_validator("*", mode="after")
    @classmethod
    def _in_table_range(cls, value: Any, info: ValidationInfo) -> Any:
        path = f"{cls.PREFIX}.{info.field_name}" if cls.PREFIX else str(info.field_name)
        if value is None or path not in cls.TABLE:
            return value
        try:
            coerce(cls.TABLE[path], value)
        except ParameterError as exc:
            raise ValueError(str(exc).removeprefix(f"{path}: ")) from None
        except OverflowError:  # an integer too large for a float, e.g. 10**400
            raise ValueError("value is far outside the range") from None
        return value


def run_values(experiment: BaseModel, run: str, table: Table) -> dict[str, Any]:
    """Parameter path -> the lesson's value for controller ``run`` of ``experiment``, for
    every path of ``table`` that applies to that controller and that the lesson holds.

    ``controller.X`` is ``experiment.controllers[run].X``; any other ``a.b.c`` is
    ``experiment.a.b.c`` (the mapping docs/architecture.md and the studio use).
    """
    controller = experiment.controllers[run]  # type: ignore[attr-defined]
    out: dict[str, Any] = {}
    for spec in table:
        if not spec.applies_to(controller.kind):
            continue
        head, *rest = spec.path.split(".")
        node: Any = controller if head == "controller" else getattr(experiment, head, None)
        for key in rest:
            node = getattr(node, key, None)
        if node is not None:
            out[spec.path] = node
    return out
