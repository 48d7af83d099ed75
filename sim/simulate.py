"""The closed loop: a fixed-step simulation of [plant state; controller state].

``Simulation`` is what every closed loop of the lab is (docs/architecture.md, sec. 1):
a subclass owns the states and one compiled stepping kernel and implements
``_advance``; this base class keeps time, the signal layout, the table of live
parameters, divergence reports and the batch entry point ``run``.

Two ways in:
  * batch: ``run(sim, duration) -> Result`` with time-major arrays;
  * live: ``sim.step(n)`` advances n steps and returns their signal rows, and
    ``sim.set(path, value)`` changes any parameter between two calls.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from adaptlab.sim.parameters import Spec, Table, VectorLayout, decode, encode


class ParameterError(ValueError):
    """A parameter path that does not exist, or a value of the wrong kind or range."""


@dataclass(frozen=True)
class Signal:
    """One named signal: columns start:start+width of a step() block."""

    name: str
    width: int
    unit: str
    labels: tuple[str, ...]
    start: int
    doc: str = ""


@dataclass
class Parameter:
    """A live-settable parameter. kind: float | int | bool | choice | vector."""

    path: str
    kind: str
    get: Callable[[], Any]
    put: Callable[[Any], None]
    lo: float = -math.inf
    hi: float = math.inf
    unit: str = ""
    doc: str = ""
    choices: tuple[str, ...] = ()
    width: int = 1

    @property
    def value(self) -> Any:
        return self.get()


# Why a kernel stopped: the second value every ``_advance`` returns. Plain ints, so the
# numba kernels compare against them as literals; each system says in plain words what a
# code means for its robot in its ``STOPS`` table (``Explanation``).
OK = 0  # ran every step asked for
NONFINITE = 1  # a state or signal became inf or nan
TOO_FAST = 2  # a joint or wheel spun faster than the system's physical bound
WEIGHTS = 3  # adaptive weights grew past the system's bound
BENDING = 4  # a flexible link bent far outside the small-deflection model
LOST = 5  # the robot left the path far behind
SINGULAR = 6  # the arm reached a singular pose


@dataclass(frozen=True)
class Divergence:
    """Why a run stopped: at time t [s], in plain words, and which setting to lower;
    ``reason`` is the kernel's stop code (``NONFINITE`` ... ``SINGULAR``), the key of
    ``Simulation.STOPS`` and of ``Simulation.culprits``."""

    t: float
    message: str
    advice: str
    reason: int = NONFINITE


@dataclass(frozen=True)
class Explanation:
    """A stop reason in plain words, and the settings it implicates. ``message`` and
    ``advice`` are format strings with ``{t}`` (time [s], 3 decimals) and ``{lower}``
    (the settings the system names for the controller that ran, ``Simulation.to_lower()``).

    ``culprits``: the parameters whose departure from the lesson's values drives this
    stop, most likely first, separated by spaces; a bare name is ``controller.<name>``
    (its key in a run's controller), any other a path of the system's ``TABLE``. No
    direction is implied (PID's integral action runs away with Ki too high *or* Kv too
    low): a setting is brought back towards its lesson value.
    """

    message: str
    advice: str = "Reset, then lower {lower}."
    culprits: str = ""

    @property
    def culprit_paths(self) -> tuple[str, ...]:
        """``culprits`` as parameter paths, in order."""
        return tuple(n if "." in n else f"controller.{n}" for n in self.culprits.split())


SignalSpec = tuple[str, int, str, tuple[str, ...], str]  # name, width, unit, labels, doc


def signal_columns(spec: list[SignalSpec]) -> dict[str, int]:
    """First column of each signal of a step() block ("t" is column 0): a kernel writes
    ``row[C["tau"] + j]``, never a literal offset."""
    cols, at = {"t": 0}, 1
    for name, width, *_ in spec:
        cols[name] = at
        at += width
    cols["_width"] = at
    return cols


@dataclass(frozen=True)
class Body:
    """A rigid body of the 3D view, in the physical convention of URDF, pinocchio and
    viser: shape box (size = lx, ly, lz) | cylinder (radius, length along the body's z
    axis) | sphere (radius,) | line (a polyline through ``points`` (N, 3) in the body
    frame, e.g. a reference path on the floor); colour 0xRRGGBB; sizes [m]; opacity in
    (0, 1]; ``trail``: the view draws the path its origin leaves behind. Whether a body
    is shown is ``Simulation.body_visibility()``; a viewer's own conventions (meshcat's
    cylinders along y) are the server's business (server/scene.py)."""

    name: str
    shape: str
    size: tuple[float, ...]
    color: int
    points: tuple[tuple[float, float, float], ...] = ()
    opacity: float = 1.0
    trail: bool = False


@dataclass
class Result:
    """A batch run: t (T,) [s] and signals name -> (T, width), time-major, SI units."""

    name: str
    t: np.ndarray
    signals: dict[str, np.ndarray]
    diverged: Divergence | None = None
    units: dict[str, str] = field(default_factory=dict)


class Simulation:
    """Base of every closed loop. Subclasses set ``TABLE`` (their parameters, sim/parameters.py)
    and ``STOPS`` (their stop reasons in words), call ``_define_signals`` and ``bind`` /
    ``bind_slots``, and implement ``_advance``, ``_restart``, ``body_poses``."""

    bodies: list[Body]
    TABLE: Table
    STOPS: dict[int, Explanation] = {}

    def __init__(self, name: str, dt: float, seed: int) -> None:
        if not (dt > 0 and math.isfinite(dt)):
            raise ParameterError(f"dt must be a positive number of seconds, got {dt!r}")
        self.name = name
        self.dt = float(dt)
        self.seed = int(seed)
        self.steps_done = 0
        self.diverged: Divergence | None = None
        self.signals: dict[str, Signal] = {}
        self.n_columns = 0
        self._params: dict[str, Parameter] = {}
        self.bodies = []

    # -- layout ---------------------------------------------------------------------
    def _define_signals(self, spec: list[tuple[str, int, str, tuple[str, ...], str]]) -> None:
        """spec: (name, width, unit, labels, doc) in column order; "t" comes first."""
        col = 0
        for name, width, unit, labels, doc in [("t", 1, "s", ("t",), "time")] + spec:
            self.signals[name] = Signal(name, width, unit, labels, col, doc)
            col += width
        self.n_columns = col

    def _add_parameter(self, p: Parameter) -> None:
        self._params[p.path] = p

    def bind(self, path: str, get: Callable[[], Any], put: Callable[[Any], None]) -> None:
        """Make ``path`` of ``TABLE`` live: range, unit and doc come from its spec."""
        s: Spec = self.TABLE[path]
        self._params[path] = Parameter(path, s.kind, get, put, s.lo, s.hi, s.unit, s.doc,
                                       s.choices, s.width)  # fmt: skip

    def bind_slot(self, path: str, arr: np.ndarray, at: int,
                  put: Callable[[Any], None] | None = None) -> None:
        """Make ``path`` live, stored in ``arr[at : at + width]`` (any float array the
        kernel reads: a parameter vector, a plant's or friction's array). ``put``, if
        given, runs instead of the plain slot write (it must write the slot itself)."""
        spec = self.TABLE[path]
        view = arr[at : at + spec.width]

        def get() -> Any:
            return decode(spec, view)

        def write(value: Any) -> None:
            view[:] = encode(spec, value)

        self.bind(path, get, put or write)  # fmt: skip

    def bind_attribute(self, path: str, obj: Any, name: str) -> None:
        """Make ``path`` live, stored as the attribute ``name`` of ``obj`` (a reference, a
        force) and held as its spec's kind: a float, int, bool, choice or (width,) array."""
        cast = {"float": float, "int": int, "bool": bool, "choice": str}.get(self.TABLE[path].kind)

        def held(x: Any) -> Any:
            return np.array(x, dtype=float) if cast is None else cast(x)

        self.bind(path, lambda: held(getattr(obj, name)),
                  lambda value: setattr(obj, name, held(value)))  # fmt: skip

    def bind_slots(
        self,
        layout: VectorLayout,
        vec: np.ndarray,
        paths: list[str] | None = None,
        setters: dict[str, Callable[[Any], None]] | None = None,
    ) -> None:
        """``bind_slot`` every spec of ``layout`` (or ``paths``) stored in ``vec``."""
        for path in layout.offset if paths is None else paths:
            self.bind_slot(path, vec, layout.offset[path], (setters or {}).get(path))

    # -- time -----------------------------------------------------------------------
    @property
    def t(self) -> float:
        """Time of the current state [s] (an integer count of steps times dt)."""
        return self.steps_done * self.dt

    def step(self, n: int) -> np.ndarray:
        """Advance n >= 0 steps; returns (k, n_columns) rows, k < n only on divergence."""
        n = int(n)
        if n < 0:
            raise ParameterError(f"step count must be >= 0, got {n}")
        out = np.empty((n, self.n_columns))
        return out[: self.step_into(out)]

    def step_into(self, out: np.ndarray) -> int:
        """Advance len(out) steps writing the rows into ``out`` (n, n_columns) in place;
        returns the number of rows written (fewer only on divergence)."""
        n = out.shape[0]
        if self.diverged is not None or n == 0:
            return 0
        k, reason = self._advance(n, out)
        self.steps_done += k
        if k < n:
            self.diverged = self._explain(reason, self.t)
        return k

    def reset(self) -> None:
        """Back to t = 0 and the initial state with the same seed; parameters are kept."""
        self.steps_done = 0
        self.diverged = None
        self._restart()

    # -- parameters -----------------------------------------------------------------
    def parameters(self) -> dict[str, Parameter]:
        return dict(self._params)

    def get(self, path: str) -> Any:
        return self._lookup(path).get()

    def set(self, path: str, value: Any) -> None:
        """Validate ``value`` for ``path`` and apply it before the next step."""
        p = self._lookup(path)
        p.put(coerce(p, value))

    def _lookup(self, path: str) -> Parameter:
        try:
            return self._params[path]
        except KeyError:
            near = ", ".join(
                sorted(k for k in self._params if k.split(".")[0] == path.split(".")[0])
            )
            raise ParameterError(
                f"{self.name}: no parameter {path!r}" + (f" (known here: {near})" if near else "")
            ) from None

    # -- to implement ---------------------------------------------------------------
    def _advance(self, n: int, out: np.ndarray) -> tuple[int, int]:
        """Advance up to n steps writing rows of ``out``; return (steps done, reason)."""
        raise NotImplementedError

    def _restart(self) -> None:
        raise NotImplementedError

    def _explain(self, reason: int, t: float) -> Divergence:
        """The stop ``reason`` of ``STOPS`` (non-finite when the system has no entry)."""
        how = self.STOPS.get(reason) or self.STOPS.get(NONFINITE) or Explanation(
            "The simulation produced a non-finite number at t = {t} s."
        )
        words = {"t": f"{t:.3f}", "lower": self.to_lower()}
        return Divergence(t, how.message.format(**words), how.advice.format(**words), reason)

    def to_lower(self) -> str:
        """The settings to lower after a divergence, in words (e.g. "the gain Kv")."""
        return "the gains"

    def culprits(self, reason: int | None = None) -> list[str]:
        """The parameter paths a stop implicates, most likely first: what a student may
        bring back towards its lesson value (the server words the advice from the
        lesson's controls bound to these paths; ``to_lower`` stays the headless words).

        ``reason``: a stop code (``NONFINITE`` ... ``SINGULAR``); by default the one this
        run stopped for, [] while it has not. Every path is a spec of ``TABLE`` and a live
        parameter of this run (``parameters()``), at most once.
        """
        if reason is None:
            if self.diverged is None:
                return []
            reason = self.diverged.reason
        out: list[str] = []
        for path in self._culprits(int(reason)):
            if path in self.TABLE and path in self._params and path not in out:
                out.append(path)
        return out

    def _culprits(self, reason: int) -> list[str]:
        """The suspects of stop ``reason`` for the controller that ran: its ``STOPS``
        entry's (``Explanation.culprits``; an entry naming none, or a code without an
        entry, has the non-finite entry's); a system whose suspects depend on its state
        narrows them here."""
        how = self.STOPS.get(reason)
        if how is None or not how.culprits:
            how = self.STOPS.get(NONFINITE)
        return list(how.culprit_paths) if how is not None else []

    def _times(self, n: int) -> np.ndarray:
        """(n,) times [s] of the next n steps."""
        return (self.steps_done + np.arange(n)) * self.dt

    def body_poses(self) -> np.ndarray:
        """(n_bodies, 4, 4) world transforms of ``bodies`` for the current state."""
        raise NotImplementedError

    def body_visibility(self) -> np.ndarray:
        """(n_bodies,) bool: which bodies are in play now (a released load, a force
        arrow while no force acts are not). All of them unless a system says otherwise."""
        return np.ones(len(self.bodies), dtype=bool)


def attribute_parameter(
    obj: Any, name: str, path: str, kind: str, lo: float, hi: float,
    unit: str = "", doc: str = "", width: int = 1,
) -> Parameter:
    """A parameter stored as attribute ``name`` of ``obj`` (a reference, a force, ...):
    kind "float" reads it as a float, "vector" as a (width,) array."""

    def get() -> Any:
        value = getattr(obj, name)
        return float(value) if kind == "float" else np.array(value, dtype=float)

    def put(value: Any) -> None:
        setattr(obj, name, value)

    return Parameter(path, kind, get, put, lo, hi, unit, doc, width=width)


def coerce(p: Parameter | Spec, value: Any) -> Any:
    """Check a value against a parameter's kind and range; returns the clean value."""
    where = p.path
    if p.kind == "bool":
        if isinstance(value, bool):
            return value
        if isinstance(value, (int, float)) and value in (0, 1):
            return bool(value)
        raise ParameterError(f"{where}: expected true or false, got {value!r}")
    if p.kind == "choice":
        if not isinstance(value, str) or value not in p.choices:
            raise ParameterError(f"{where}: expected one of {', '.join(p.choices)}, got {value!r}")
        return value
    if p.kind == "vector":
        arr = np.asarray(value, dtype=np.float64) if _numeric(value) else None
        if arr is None or arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] != p.width):
            raise ParameterError(f"{where}: expected a number or {p.width} numbers, got {value!r}")
        arr = np.broadcast_to(arr, (p.width,)).copy()
        _check_range(p, arr)
        return arr
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{where}: expected a number, got {value!r}")
    if not math.isfinite(value):
        raise ParameterError(f"{where}: value must be finite, got {value!r}")
    if p.kind == "int":
        if float(value) != int(value):
            raise ParameterError(f"{where}: expected a whole number, got {value!r}")
        value = int(value)
    else:
        value = float(value)
    _check_range(p, np.asarray([value], dtype=float))
    return value


def _numeric(value: Any) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, (int, float)):
        return True
    return isinstance(value, (list, tuple, np.ndarray)) and all(
        isinstance(v, (int, float, np.floating)) and not isinstance(v, bool) for v in value
    )


def _check_range(p: Parameter | Spec, arr: np.ndarray) -> None:
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{p.path}: value must be finite, got {arr.tolist()}")
    if np.any(arr < p.lo) or np.any(arr > p.hi):
        unit = f" {p.unit}" if p.unit else ""
        shown = ", ".join(f"{x:g}" for x in arr.tolist())
        raise ParameterError(
            f"{p.path}: {f'[{shown}]' if arr.size > 1 else shown} is outside "
            f"[{p.lo:g}, {p.hi:g}]{unit}"
        )


def run(sim: Simulation, duration: float, chunk: int = 100_000) -> Result:
    """Run ``sim`` from its current state for ``duration`` seconds (batch mode)."""
    if not (duration >= 0 and math.isfinite(duration)):
        raise ParameterError(f"duration must be >= 0 seconds, got {duration!r}")
    n_total = int(round(duration / sim.dt))
    data = np.empty((n_total, sim.n_columns))
    done = 0
    while done < n_total and sim.diverged is None:
        done += sim.step_into(data[done : min(done + chunk, n_total)])
    data = data[:done]
    signals = {s.name: data[:, s.start : s.start + s.width] for s in sim.signals.values()}
    return Result(
        name=sim.name,
        t=data[:, 0].copy(),
        signals=signals,
        diverged=sim.diverged,
        units={s.name: s.unit for s in sim.signals.values()},
    )
