"""One declaration per parameter: the table a system's kernel, live controls and lesson
schema are all made from.

A ``Spec`` names a parameter once: its *path* (the lesson's key path relative to one run,
``controller.Kv``, ``friction.joint1.alpha0``, ``plant.m2``), the paper's *default*, its
*unit*, its physical range ``[lo, hi]``, its *kind* and a docstring with the equation
number. A system's ``Table`` is the ordered set of its specs. From it come

* the layout of the compiled kernel's float parameter vector (``VectorLayout``): slot
  offsets, packing of the initial values, and the live ``Parameter`` bound to each slot;
* every live ``Parameter`` of the ``Simulation`` (``Simulation.bind``), with the spec's
  range, so ``sim.set`` refuses exactly what the lesson loader refuses;
* the lesson models' defaults and range checks (``server/schema_types.py``: ``table_field``
  and ``TableModel``), so a lesson that ``adaptlab check`` accepts is one the live
  simulation accepts.

Each system's model page lists its table again with the source of every default (paper,
reconstruction or assumption): docs/models/<page>.md (d), index docs/models/README.md.

Kinds and how a value is stored in a kernel vector:
  float  one slot;  int  one slot (whole number);  bool  one slot, 1.0 / 0.0;
  choice one slot, the index into ``choices``;   vector ``width`` slots (a scalar
  broadcasts to every component).

``controllers`` restricts a spec to some controller kinds of the system (the lesson's
``controller.kind``); empty means every controller. ``live=False`` marks a parameter fixed
for a run (a link length the meshes are built from): it is in the lesson, not a control.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

KINDS = ("float", "int", "bool", "choice", "vector")


@dataclass(frozen=True)
class Spec:
    """One parameter of a system; see the module docstring for the fields."""

    path: str
    default: Any
    kind: str = "float"
    lo: float = -math.inf
    hi: float = math.inf
    unit: str = ""
    doc: str = ""
    width: int = 1
    choices: tuple[str, ...] = ()
    controllers: tuple[str, ...] = ()
    live: bool = True

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"{self.path}: kind {self.kind!r} is not one of {KINDS}")
        if self.kind == "choice" and self.default not in self.choices:
            raise ValueError(f"{self.path}: default {self.default!r} not in {self.choices}")
        if self.kind == "vector" and np.shape(self.default) not in ((), (self.width,)):
            raise ValueError(f"{self.path}: default must be a number or {self.width} numbers")

    @property
    def key(self) -> str:
        """The last part of the path: the key inside its lesson mapping."""
        return self.path.rsplit(".", 1)[-1]

    def applies_to(self, controller_kind: str) -> bool:
        return not self.controllers or controller_kind in self.controllers

    def default_value(self) -> Any:
        """The default as the lesson holds it (a vector as a list of ``width`` floats)."""
        if self.kind == "vector":
            return [float(v) for v in np.broadcast_to(self.default, (self.width,))]
        return self.default

    def describe(self) -> str:
        """The docstring with unit and range, as the lesson schema shows it."""
        unit = f" [{self.unit}]" if self.unit else ""
        rng = ""
        if self.kind in ("float", "int", "vector") and (math.isfinite(self.lo) or
                                                        math.isfinite(self.hi)):  # fmt: skip
            rng = f", {self.lo:g} .. {self.hi:g}"
        return f"{self.doc}{unit}{rng}"


class Table:
    """The ordered, unique specs of one system (``system`` is the lesson's key)."""

    def __init__(self, system: str, specs: Iterable[Spec]) -> None:
        self.system = system
        self._specs: dict[str, Spec] = {}
        for s in specs:
            if s.path in self._specs:
                raise ValueError(f"{system}: parameter {s.path!r} declared twice")
            self._specs[s.path] = s

    def __getitem__(self, path: str) -> Spec:
        return self._specs[path]

    def __contains__(self, path: object) -> bool:
        return path in self._specs

    def __iter__(self) -> Iterator[Spec]:
        return iter(self._specs.values())

    def __len__(self) -> int:
        return len(self._specs)

    def default(self, path: str) -> Any:
        return self._specs[path].default_value()

    def resolve(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """Every path's default, replaced by ``values`` where given (unknown paths refused)."""
        unknown = sorted(set(values) - set(self._specs))
        if unknown:
            raise KeyError(f"{self.system}: no parameter {', '.join(unknown)}")
        return {p: values.get(p, s.default_value()) for p, s in self._specs.items()}


def encode(spec: Spec, value: Any) -> np.ndarray | float:
    """A clean value as kernel floats: a (width,) array for vectors, else one float."""
    if spec.kind == "vector":
        return np.broadcast_to(np.asarray(value, dtype=np.float64), (spec.width,)).copy()
    if spec.kind == "choice":
        return float(spec.choices.index(value))
    return float(value)


def decode(spec: Spec, stored: np.ndarray) -> Any:
    """The value of a spec from its slots ``stored`` (a view of ``width`` floats)."""
    if spec.kind == "vector":
        return stored.copy()
    x = float(stored[0])
    if spec.kind == "bool":
        return x > 0.5
    if spec.kind == "int":
        return int(round(x))
    if spec.kind == "choice":
        return spec.choices[int(round(x))]
    return x


class VectorLayout:
    """Slots of a compiled kernel's float parameter vector for ``paths`` of ``table``,
    in that order. ``offset[path]`` is a spec's first slot; ``size`` the vector length.

    A system module computes its layout at import time and reads the offsets into
    module constants, which numba compiles in as literals (the kernel and the layout live
    in the same file, so numba's cache is invalidated whenever either changes).
    """

    def __init__(self, table: Table, paths: Iterable[str]) -> None:
        self.table = table
        self.offset: dict[str, int] = {}
        at = 0
        for path in paths:
            self.offset[path] = at
            at += table[path].width
        self.size = at

    def pack(self, values: Mapping[str, Any]) -> np.ndarray:
        """The (size,) vector holding ``values`` (path -> clean value) in their slots."""
        vec = np.zeros(self.size)
        for path, at in self.offset.items():
            spec = self.table[path]
            vec[at : at + spec.width] = encode(spec, values[path])
        return vec

    def slots(self, vec: np.ndarray, path: str) -> np.ndarray:
        """The view of ``vec`` holding ``path``: writes reach the kernel's array."""
        at = self.offset[path]
        return vec[at : at + self.table[path].width]
