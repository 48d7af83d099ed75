"""Live sessions: one per websocket, all stepped by one scheduler.

Threading model (why it looks like this)
----------------------------------------
* ONE scheduler task per server process (:meth:`Hub.run`) ticks at ``frame_hz``. Each
  tick applies the pending commands of every session, steps every playing session by
  ``speed * elapsed / dt`` steps (elapsed capped at ``max_catchup_s``, the fraction
  carried to the next tick) and builds its frame.
* Everything that touches a ``Simulation`` runs on the session's *worker*. By default
  (``sim_threads = 0``) that is the event loop itself, between I/O: the compiled core
  is fast and most of a frame's cost is Python, so a thread would only fight the loop
  for the GIL (each hand-over can wait the 5 ms switch interval: late frames). More
  cores are used by more processes (``Settings.workers``), sessions being independent.
  With ``sim_threads > 0`` a session is pinned to one single-thread executor, so its
  commands, steps and frames stay serialised without locks either way, and a control
  change always lands *between* two ``sim.step`` calls.
* A valid client message is answered at once, not at the next tick: the command is
  applied, a playing session is stepped up to now, and an ack plus a frame go out.
* If the stepping a tick asks for exceeds the worker's time budget (``tick_budget``),
  every session on that worker is slowed by the same factor, so frames keep coming at
  ``frame_hz`` and the simulation runs slower than real time instead of stuttering.
* Each connection has an :class:`Outbox`: control messages (hello, scene, ack, error,
  diverged) are queued in order; frames are *merged*: a newer frame replaces the poses
  of an unsent one and appends its plot samples, so a slow client gets fewer, larger
  frames and never holds up the others.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import logging
import math
import os
import time
import uuid
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from server import scene
from server.protocol import (
    ClientMessage,
    Pause,
    Play,
    ProtocolError,
    RateLimiter,
    Reset,
    SetControl,
    SetSpeed,
    parse_client_message,
    to_jsonable,
)
from server.settings import Settings

log = logging.getLogger("adaptlab.session")

Message = dict[str, Any]
State = Literal["playing", "paused"]

RUN_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b")
"""Plot colour of the n-th run when the lesson gives none (matplotlib's tab10 order)."""

_SIGNAL_INDEX_SUFFIX = "["
POSE_DECIMALS = 5
"""Pose entries are rounded to 1e-5 (m, or a rotation-matrix entry) before sending."""


def plotted_signal_names(plots: Iterable[Any], runs: Sequence[str]) -> dict[str, list[str]]:
    """{run: [signal names]} that the lesson's plots draw; ``q[1]`` counts as ``q``.

    Only these (plus ``t``) are streamed: a frame carries what the page shows.
    """
    wanted: dict[str, list[str]] = {run: [] for run in runs}
    for plot in plots:
        plot_runs = getattr(plot, "runs", None) or runs
        for item in plot.signals:
            name = str(item).split(_SIGNAL_INDEX_SUFFIX, 1)[0].strip()
            for run in plot_runs:
                if run in wanted and name not in wanted[run] and name != "t":
                    wanted[run].append(name)
    return wanted


def _plain_value(value: Any) -> Any:
    """A parameter value for JSON; a vector whose entries are equal shows as one number
    (sliders set a vector parameter by broadcasting one value)."""
    if isinstance(value, np.ndarray) and value.size > 0 and np.all(value == value.flat[0]):
        return to_jsonable(value.flat[0])
    return to_jsonable(value)


def _option_values(options: Any) -> list[Any]:
    """The accepted values of a select control's ``options`` (strings or {value,...})."""
    values = []
    for option in options or ():
        if isinstance(option, Mapping):
            values.append(option.get("value", option.get("id")))
        else:
            values.append(getattr(option, "value", option))
    return values


def validate_control_value(control: Any, value: bool | int | float | str) -> Any:
    """Check ``value`` against the lesson's declared control (never trust the browser).

    Raises ProtocolError ``bad_value`` (wrong type) or ``out_of_range``.
    """
    widget = getattr(control, "widget", "slider")
    widget = getattr(widget, "value", widget)  # an Enum or a plain string
    cid = control.id
    if widget == "toggle":
        if not isinstance(value, bool):
            raise ProtocolError("bad_value", f"{cid} is a toggle: send true or false", "value")
        return value
    if widget == "select":
        allowed = _option_values(getattr(control, "options", None))
        if value not in allowed or isinstance(value, bool) != any(
            isinstance(a, bool) for a in allowed if a == value
        ):
            shown = ", ".join(map(str, allowed))
            raise ProtocolError("out_of_range", f"{cid} must be one of: {shown}", "value")
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ProtocolError("bad_value", f"{cid} takes a number, not {value!r}", "value")
    lo = getattr(control, "min", None)
    hi = getattr(control, "max", None)
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        unit = getattr(control, "unit", "") or ""
        span = f"{lo if lo is not None else '-inf'}..{hi if hi is not None else 'inf'}"
        raise ProtocolError("out_of_range", f"{cid} must be within {span} {unit}".rstrip(), "value")
    return value


# ---------------------------------------------------------------------------------------
# Outbox: per-connection send queue
# ---------------------------------------------------------------------------------------


def _merge_samples(old: Message, new: Message, max_rows: int) -> Message:
    """Samples of two consecutive frames as one; keeps at most the newest ``max_rows``."""
    merged: Message = {"t": np.concatenate([old["t"], new["t"]])[-max_rows:]}
    for run, signals in new.items():
        if run == "t":
            continue
        before = old.get(run, {})
        merged[run] = {
            name: np.ascontiguousarray(
                np.concatenate([before[name], data], axis=1)[:, -max_rows:]
                if name in before
                else data
            )
            for name, data in signals.items()
        }
    return merged


class Outbox:
    """Messages waiting for one websocket. Used on the event loop thread only.

    Control messages keep their order; at most one frame waits, newer frames being
    merged into it (poses replaced, samples appended up to ``max_rows``), so the queue
    is bounded whatever the client's speed.
    """

    def __init__(self, max_rows: int) -> None:
        self.max_rows = max(1, max_rows)
        self._control: deque[Message] = deque()
        self._frame: Message | None = None
        self._wakeup = asyncio.Event()
        self.frames_merged = 0
        self.closed = False

    def put(self, message: Message) -> None:
        """Queue ``message``; a frame merges with an unsent one."""
        if self.closed:
            return
        if message["type"] == "frame":
            if self._frame is not None:
                self.frames_merged += 1
                message = dict(message)
                message["samples"] = _merge_samples(
                    self._frame["samples"], message["samples"], self.max_rows
                )
                message["poses"] = {**self._frame["poses"], **message["poses"]}
            self._frame = message
        else:
            if message["type"] == "scene":
                # A new scene means a reset: samples of the old timeline must not be
                # glued in front of the new one.
                self._frame = None
            self._control.append(message)
        self._wakeup.set()

    async def get(self) -> Message:
        """The next message to send: queued control messages first, then the frame."""
        while True:
            if self._control:
                return self._control.popleft()
            if self._frame is not None:
                frame, self._frame = self._frame, None
                return frame
            self._wakeup.clear()
            await self._wakeup.wait()

    def close(self) -> None:
        """Drop everything; later puts are ignored."""
        self.closed = True
        self._control.clear()
        self._frame = None


# ---------------------------------------------------------------------------------------
# Session
# ---------------------------------------------------------------------------------------


@dataclass
class _Command:
    kind: Literal["play", "pause", "reset", "speed", "set"]
    value: Any = None
    control: Any = None


@dataclass
class RunInfo:
    """One run of the comparison as the page sees it."""

    name: str
    label: str
    color: str
    ghost: bool
    signals: list[str] = field(default_factory=list)


class Session:
    """The simulations of one websocket and their playback state.

    Methods marked *worker* run only on the session's sim worker thread; the others
    only on the event loop. ``lesson`` is the validated Lesson (read-only here).
    """

    def __init__(
        self,
        *,
        session_id: str,
        lesson_id: str,
        lesson: Any,
        sims: Mapping[str, Any],
        settings: Settings,
        worker: Executor,
    ) -> None:
        if not sims:
            raise ValueError(f"lesson {lesson_id!r} has no run to simulate")
        self.id = session_id
        self.lesson_id = lesson_id
        self.lesson = lesson
        self.sims = dict(sims)
        self.settings = settings
        self.worker = worker
        self.outbox = Outbox(0)  # Hub.open gives it the real one once hello is built
        self.limiter = RateLimiter(settings.max_messages_per_second)
        self.closed = False

        first = next(iter(self.sims.values()))
        self.dt: float = float(first.dt)
        for name, sim in self.sims.items():
            if not math.isclose(sim.dt, self.dt, rel_tol=1e-12):
                raise ValueError(f"run {name!r} has dt={sim.dt}, the others {self.dt}")
        # Decimation: one plot sample every `decimation` steps, so plot_hz is honoured
        # exactly in simulated time whatever the playback speed.
        self.decimation = max(1, round(1.0 / (settings.plot_hz * self.dt)))
        self.controls = {c.id: c for c in getattr(lesson, "controls", None) or ()}
        plots = getattr(lesson, "plots", None) or ()
        self.runs = self._run_infos(plotted_signal_names(plots, list(self.sims)))
        self.paths = {run: scene.pose_paths(run, sim.bodies) for run, sim in self.sims.items()}

        # Playback state, owned by the worker after construction.
        self.state: State = "playing" if settings.start_playing else "paused"
        self.speed = 1.0
        self.seq = 0
        self.rows_done = 0  # steps since the last reset (the same for every run)
        self.carry = 0.0  # fractional step left over from the last tick
        self.last_wall: float | None = None
        self.cost_per_step = 0.0  # EMA of wall seconds per step of *all* runs
        self._timed_once = False
        self.divergence: Message | None = None
        self.pending: deque[_Command] = deque()
        self._sent_poses: dict[str, np.ndarray] = {}
        self.max_rows = max(1, int(settings.max_pending_samples_s * settings.plot_hz))

    # -- description -------------------------------------------------------------------
    def _run_infos(self, wanted: dict[str, list[str]]) -> list[RunInfo]:
        described = _described_runs(self.lesson)
        infos = []
        for index, (name, sim) in enumerate(self.sims.items()):
            meta = described.get(name, {})
            infos.append(
                RunInfo(
                    name=name,
                    label=str(meta.get("label") or _run_label(name)),
                    color=str(meta.get("color") or RUN_COLORS[index % len(RUN_COLORS)]),
                    ghost=index > 0,
                    signals=[s for s in wanted.get(name, []) if s in sim.signals],
                )
            )
        return infos

    def _control_runs(self, control: Any) -> list[str]:
        target = getattr(control, "target", None)
        if target:
            return [target] if target in self.sims else []
        return [run for run, sim in self.sims.items() if control.path in sim.parameters()]

    def control_value(self, control: Any) -> Any:
        """*worker* Current value of a control (from the first run it applies to)."""
        for run in self._control_runs(control):
            return _plain_value(self.sims[run].get(control.path))
        return None

    def hello(self) -> Message:
        """*worker* The first message: the lesson, runs, signal layout, rates, state."""
        lesson = self.lesson
        controls = []
        for control in self.controls.values():
            entry = _dump(control)
            entry["value"] = self.control_value(control)
            controls.append(entry)
        signals: dict[str, Any] = {}
        for run in self.runs:
            for name, sig in self.sims[run.name].signals.items():
                entry = signals.setdefault(
                    name,
                    {"width": sig.width, "unit": sig.unit, "labels": list(sig.labels), "runs": []},
                )
                entry["runs"].append(run.name)
        return {
            "type": "hello",
            "session": self.id,
            "lesson": {
                "id": self.lesson_id,
                "title": getattr(lesson, "title", self.lesson_id),
                "summary": getattr(lesson, "summary", ""),
                "steps": _dump(getattr(lesson, "steps", [])),
                "controls": controls,
                "plots": _dump(getattr(lesson, "plots", [])),
            },
            "runs": [
                {"name": r.name, "label": r.label, "color": r.color, "ghost": r.ghost}
                for r in self.runs
            ],
            "signals": signals,
            "dt": self.dt,
            "frame_hz": self.settings.frame_hz,
            "plot_hz": 1.0 / (self.decimation * self.dt),
            "state": self.state,
            "speed": self.speed,
        }

    def scene(self) -> Message:
        """*worker* The viewer commands that build this session's 3D scene."""
        bodies = {run: sim.bodies for run, sim in self.sims.items()}
        return {
            "type": "scene",
            "commands": scene.scene_commands(bodies),
            "trails": scene.trails(bodies),
        }

    # -- event loop side ------------------------------------------------------------------
    def receive(self, raw: str | bytes, now: float) -> Message | None:
        """Parse and validate one client message; returns an ``error`` to send, or None.

        A valid message is queued for the worker; nothing here touches a simulation.
        """
        if not self.limiter.allow(now):
            if self.limiter.should_report(now):
                limit = self.settings.max_messages_per_second
                return ProtocolError(
                    "rate_limited", f"more than {limit} messages per second; some were dropped"
                ).to_message()
            return None
        try:
            message = parse_client_message(
                raw,
                max_bytes=self.settings.max_message_bytes,
                min_speed=self.settings.min_speed,
                max_speed=self.settings.max_speed,
            )
            self.pending.append(self._command(message))
        except ProtocolError as exc:
            return exc.to_message()
        return None

    def _command(self, message: ClientMessage) -> _Command:
        if isinstance(message, Play):
            if self.divergence is not None:
                raise ProtocolError(
                    "diverged",
                    f"run {self.divergence['run']} diverged at t = {self.divergence['t']:.3f} s; "
                    "press reset to start again",
                )
            return _Command("play")
        if isinstance(message, Pause):
            return _Command("pause")
        if isinstance(message, Reset):
            return _Command("reset")
        if isinstance(message, SetSpeed):
            return _Command("speed", message.value)
        assert isinstance(message, SetControl)
        control = self.controls.get(message.id)
        if control is None:
            known = ", ".join(self.controls) or "none"
            raise ProtocolError(
                "unknown_control",
                f"no control {message.id[:40]!r} in this lesson (known: {known})",
                "id",
            )
        value = validate_control_value(control, message.value)
        return _Command("set", value, control)

    @property
    def needs_immediate_service(self) -> bool:
        """True when a paused session has work: it must not wait for a tick to answer."""
        return self.state != "playing" and bool(self.pending)

    # -- worker side ----------------------------------------------------------------------
    def service(self, now: float, *, tick: bool, scale: float = 1.0) -> list[Message]:
        """*worker* Apply pending commands, step if playing and ``tick``, build messages.

        now : monotonic wall time [s]; scale : share of the asked steps the worker can
        afford this tick (0 < scale <= 1).
        """
        out: list[Message] = []
        changed = False
        while self.pending:
            changed = True
            self._apply(self.pending.popleft(), now, out)
        if tick and self.state == "playing":
            out.extend(self._advance(now, scale))
        elif changed:
            out.append(self._frame(None, 0))
        return out

    def _apply(self, command: _Command, now: float, out: list[Message]) -> None:
        if command.kind == "play":
            if self.divergence is None and self.state != "playing":
                self.state = "playing"
                self.last_wall = now
                self.carry = 0.0
        elif command.kind == "pause":
            self.state = "paused"
        elif command.kind == "speed":
            self.speed = float(command.value)
        elif command.kind == "reset":
            for sim in self.sims.values():
                sim.reset()
            self._sent_poses.clear()
            self.rows_done = 0
            self.carry = 0.0
            self.last_wall = now
            self.divergence = None
            out.append(self.scene())
        elif command.kind == "set":
            out.append(self._set(command.control, command.value))

    def _set(self, control: Any, value: Any) -> Message:
        runs = self._control_runs(control)
        if not runs:
            return ProtocolError(
                "rejected", f"{control.id}: no run of this lesson has {control.path}", "id"
            ).to_message()
        previous = [(run, self.sims[run].get(control.path)) for run in runs]
        try:
            for run in runs:
                self.sims[run].set(control.path, value)
        except ValueError as exc:  # sim.simulate.ParameterError
            # All runs or none: a comparison with one run changed would mislead.
            for run, old in previous:
                try:
                    self.sims[run].set(control.path, old)
                except ValueError:
                    log.exception("could not restore %s on run %s", control.path, run)
            return ProtocolError("rejected", str(exc), "value").to_message()
        return {
            "type": "ack",
            "id": control.id,
            "value": self.control_value(control),
            "t": self.rows_done * self.dt,
        }

    def _advance(self, now: float, scale: float) -> list[Message]:
        elapsed = 0.0 if self.last_wall is None else now - self.last_wall
        self.last_wall = now
        elapsed = min(max(elapsed, 0.0), self.settings.max_catchup_s)
        wanted = self.speed * elapsed / self.dt * scale + self.carry
        n = int(wanted)
        self.carry = wanted - n
        started = time.perf_counter()
        blocks = {run: sim.step(n) for run, sim in self.sims.items()}
        if n > 0:
            cost = (time.perf_counter() - started) / n
            if not self._timed_once:
                # The first call may load or compile the numba kernel: not a step cost.
                self._timed_once = True
            elif self.cost_per_step == 0.0:
                self.cost_per_step = cost
            else:
                # The EMA smooths GC pauses; the hub uses it to share the worker's budget.
                self.cost_per_step = 0.8 * self.cost_per_step + 0.2 * cost
        out: list[Message] = []
        k = n
        reason: tuple[str, Any] | None = None
        for run, block in blocks.items():
            finite_rows = _finite_prefix(block)
            if finite_rows < k:
                k = finite_rows
            sim = self.sims[run]
            if reason is None and (sim.diverged is not None or finite_rows < n):
                reason = (run, sim.diverged)
        frame = self._frame(blocks, k)
        self.rows_done += k
        if reason is not None:
            run, why = reason
            self.state = "paused"
            self.divergence = {
                "type": "diverged",
                "run": run,
                "t": float(why.t)
                if why is not None and math.isfinite(why.t)
                else self.rows_done * self.dt,
                "message": str(
                    getattr(why, "message", "the simulation produced a non-finite value")
                ),
                "advice": str(
                    getattr(why, "advice", "reset, then lower the gain or learning rate you raised")
                ),
            }
            frame["state"] = "paused"
            out.append(frame)
            out.append(dict(self.divergence))
        else:
            out.append(frame)
        return out

    def _frame(self, blocks: Mapping[str, np.ndarray] | None, k: int) -> Message:
        """*worker* A frame with the poses now and the decimated samples of ``blocks[:k]``."""
        self.seq += 1
        start = (-self.rows_done) % self.decimation
        samples: Message
        if blocks is None or k <= start:
            samples = {"t": np.empty(0)}
            for run in self.runs:
                samples[run.name] = {
                    name: np.empty((self.sims[run.name].signals[name].width, 0))
                    for name in run.signals
                }
        else:
            first = blocks[self.runs[0].name]
            samples = {"t": np.ascontiguousarray(first[start : k : self.decimation, 0])}
            for run in self.runs:
                rows = blocks[run.name][start : k : self.decimation]
                signals = self.sims[run.name].signals
                samples[run.name] = {
                    name: np.ascontiguousarray(
                        rows[:, signals[name].start : signals[name].start + signals[name].width].T
                    )
                    for name in run.signals
                }
        # Only the poses that changed since the last frame: the viewer keeps the others
        # (a pedestal never moves, a paused arm neither), and a reset clears the memory.
        poses: dict[str, np.ndarray] = {}
        for run_name, sim in self.sims.items():
            # 10 um / 1e-5 rad is far below a pixel; the rounding halves the JSON and lets
            # a body at rest compare equal to its last pose.
            matrices = np.round(scene.column_major(sim.body_poses()), POSE_DECIMALS)
            if not np.isfinite(matrices).all():  # a diverged arm keeps its last drawn pose
                continue
            last = self._sent_poses.get(run_name)
            moved: list[int] = (
                list(range(len(matrices)))
                if last is None
                else np.flatnonzero((matrices != last).any(axis=1)).tolist()
            )
            paths = self.paths[run_name]
            for index in moved:
                poses[paths[index]] = matrices[index]
            self._sent_poses[run_name] = matrices
        return {
            "type": "frame",
            "seq": self.seq,
            "t": (self.rows_done + k) * self.dt,
            "state": self.state,
            "speed": self.speed,
            "poses": poses,
            "samples": samples,
        }


def _finite_prefix(block: np.ndarray) -> int:
    """Number of leading rows of ``block`` with only finite numbers."""
    if block.size == 0:
        return block.shape[0]
    bad = ~np.isfinite(block).all(axis=1)
    return int(np.argmax(bad)) if bad.any() else block.shape[0]


def _run_label(name: str) -> str:
    """``augmented_nn`` -> ``augmented NN``: a readable legend when the lesson has none."""
    acronyms = {"nn", "pd", "pid", "ct", "rbf", "fls", "sm", "flc", "annc", "ansmc"}
    return " ".join(w.upper() if w in acronyms else w for w in name.split("_"))


def _dump(value: Any) -> Any:
    """A pydantic model (or list of them) as JSON-ready data."""
    if hasattr(value, "model_dump"):
        return value.model_dump(mode="json", exclude_none=True)
    if isinstance(value, list | tuple):
        return [_dump(v) for v in value]
    return value


def _described_runs(lesson: Any) -> dict[str, dict[str, Any]]:
    """{controller name: {label, color}} as far as the lesson's experiment says."""
    experiment = getattr(lesson, "experiment", None)
    controllers = getattr(experiment, "controllers", None)
    found: dict[str, dict[str, Any]] = {}
    if isinstance(controllers, Mapping):
        items: Iterable[tuple[str, Any]] = controllers.items()
    elif isinstance(controllers, list | tuple):
        items = ((str(getattr(c, "name", "")), c) for c in controllers)
    else:
        return found
    for name, spec in items:
        if not name:
            continue
        found[str(name)] = {
            "label": getattr(spec, "label", None),
            "color": getattr(spec, "color", None),
        }
    return found


# ---------------------------------------------------------------------------------------
# Hub: all sessions, the scheduler, the sim workers
# ---------------------------------------------------------------------------------------


class InlineExecutor(Executor):
    """Runs each job at once on the calling (event loop) thread.

    The default: the compiled core holds the GIL, so a sim thread would only fight the
    event loop for it (every hand-over waits up to the 5 ms switch interval, which showed
    as late frames under load). One process then steps on its loop between I/O; more
    cores are used by more server processes (Settings.workers).
    """

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        future: Future[Any] = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            future.set_exception(exc)
        return future


class ServerFullError(RuntimeError):
    """Settings.max_sessions sessions are open."""


class Hub:
    """Owns every session of the server and the one scheduler that steps them."""

    def __init__(
        self,
        settings: Settings,
        build: Callable[[Any, list[str] | None], Mapping[str, Any]],
    ) -> None:
        self.settings = settings
        self._build = build
        self.sessions: dict[str, Session] = {}
        self.workers: list[Executor] = (
            [
                ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"adaptlab-sim-{i}")
                for i in range(settings.sim_threads)
            ]
            if settings.sim_threads > 0
            else [InlineExecutor()]
        )
        self._next_worker = itertools.cycle(range(len(self.workers)))
        self._loop: asyncio.AbstractEventLoop | None = None
        self._task: asyncio.Task[None] | None = None
        self.ticks = 0
        self.last_tick_s = 0.0  # wall time the last tick took [s]
        self.recent_scale: deque[float] = deque(maxlen=600)  # share of real time granted
        self.recent_ticks_s: deque[float] = deque(maxlen=600)  # busy ticks only
        self._scale: dict[int, float] = {}  # id(worker) -> share granted in its last tick

    # -- lifecycle --------------------------------------------------------------------------
    def start(self) -> None:
        """Start the scheduler on the running loop (idempotent)."""
        self._loop = asyncio.get_running_loop()
        if self.settings.autostart_scheduler and self._task is None:
            self._task = self._loop.create_task(self.run(), name="adaptlab-scheduler")

    def warm_up(self, lessons: Iterable[Any]) -> None:
        """Load the compiled kernels and kinematics on every worker in the background, so
        the first student does not wait for numba; failures only get logged."""
        lessons = list(lessons)

        def job() -> None:
            for lesson in lessons:
                try:
                    for sim in self._build(lesson.experiment, None).values():
                        sim.step(2)
                        sim.body_poses()
                except Exception:
                    log.exception("warm-up of a lesson failed")

        for worker in self.workers:
            worker.submit(job)

    async def stop(self) -> None:
        """Stop the scheduler and the workers; sessions are dropped."""
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
            self._task = None
        for session in list(self.sessions.values()):
            self.close(session)
        for worker in self.workers:
            worker.shutdown(wait=False, cancel_futures=True)

    async def open(self, lesson_id: str, lesson: Any) -> Session:
        """Create a session for ``lesson``: builds its runs on a worker, queues hello,
        scene and a first frame. Raises ServerFullError, or what building the runs raises."""
        if len(self.sessions) >= self.settings.max_sessions:
            raise ServerFullError(f"the server has {len(self.sessions)} sessions, its limit")
        if self._loop is None:
            self.start()
        worker = self.workers[next(self._next_worker)]
        names = (
            list(getattr(lesson, "runs", None) or getattr(lesson, "compare", None) or []) or None
        )
        session_id = uuid.uuid4().hex[:12]

        def create() -> tuple[Session, list[Message]]:
            sims = self._build(lesson.experiment, names)
            if names is not None:  # keep the lesson's order: the first run is the solid one
                sims = {name: sims[name] for name in names}
            session = Session(
                session_id=session_id,
                lesson_id=lesson_id,
                lesson=lesson,
                sims=sims,
                settings=self.settings,
                worker=worker,
            )
            return session, [session.hello(), session.scene(), session._frame(None, 0)]

        session, first = await asyncio.wrap_future(worker.submit(create))
        session.outbox = Outbox(session.max_rows)
        for message in first:
            session.outbox.put(message)
        self.sessions[session.id] = session
        return session

    def close(self, session: Session) -> None:
        """Forget ``session``: its simulations are freed once the worker lets go."""
        session.closed = True
        session.outbox.close()
        session.pending.clear()
        self.sessions.pop(session.id, None)

    # -- messages ---------------------------------------------------------------------------
    def receive(self, session: Session, raw: str | bytes) -> None:
        """A client message (event loop): error now, or queue it for the worker."""
        error = session.receive(raw, time.monotonic())
        if error is not None:
            session.outbox.put(error)
        if session.pending:
            # Answer at once instead of at the next tick: a playing session is stepped up
            # to now (real time is kept) and its frame, the first to show the change,
            # leaves right after the ack. This halves the click-to-visible latency.
            self._submit(session.worker, [session], tick=session.state == "playing", single=True)

    def _deliver(self, results: list[tuple[Session, list[Message]]]) -> None:
        for session, messages in results:
            if session.closed:
                continue
            for message in messages:
                session.outbox.put(message)

    def _submit(
        self, worker: Executor, batch: list[Session], *, tick: bool, single: bool = False
    ) -> Future[None]:
        loop = self._loop
        assert loop is not None, "Hub.start() was not called"
        budget = self.settings.tick_budget / self.settings.frame_hz

        def job() -> None:
            now = time.monotonic()
            scale = self._scale.get(id(worker), 1.0)
            if tick and not single:
                # Share the worker's time budget equally: every session slows by the same
                # factor rather than the last ones in the batch starving.
                demand = sum(
                    s.speed / self.settings.frame_hz / s.dt * s.cost_per_step
                    for s in batch
                    if s.state == "playing"
                )
                scale = budget / demand if demand > budget else 1.0
                self._scale[id(worker)] = scale
                self.recent_scale.append(scale)
            results = []
            for session in batch:
                if session.closed:
                    continue
                try:
                    messages = session.service(now, tick=tick, scale=scale)
                except Exception as exc:  # a bug in one run must not stop the class
                    log.exception("session %s failed", session.id)
                    session.state = "paused"
                    messages = [
                        {
                            "type": "error",
                            "code": "internal",
                            "message": f"the simulation stopped: {type(exc).__name__}: {exc}",
                            "where": "server",
                        }
                    ]
                results.append((session, messages))
            if results:
                loop.call_soon_threadsafe(self._deliver, results)

        return worker.submit(job)

    # -- scheduler --------------------------------------------------------------------------
    async def tick(self) -> None:
        """Step every playing session once, on its worker, and queue the frames."""
        if self._loop is None:
            self.start()
        started = time.perf_counter()
        batches: dict[int, list[Session]] = {}
        for session in self.sessions.values():
            batches.setdefault(id(session.worker), []).append(session)
        futures = [
            asyncio.wrap_future(self._submit(batch[0].worker, batch, tick=True))
            for batch in batches.values()
        ]
        if futures:
            await asyncio.gather(*futures)
        # Let the call_soon_threadsafe deliveries run before the caller looks at outboxes.
        await asyncio.sleep(0)
        self.ticks += 1
        self.last_tick_s = time.perf_counter() - started
        if self.sessions:
            self.recent_ticks_s.append(self.last_tick_s)

    async def run(self) -> None:
        """The scheduler: tick at ``frame_hz`` until cancelled; never bursts to catch up."""
        period = 1.0 / self.settings.frame_hz
        deadline = time.monotonic()
        while True:
            deadline += period
            try:
                await self.tick()
            except Exception:
                log.exception("scheduler tick failed")
            delay = deadline - time.monotonic()
            if delay < -period:
                deadline = time.monotonic()  # fell behind: skip ticks, do not burst
            await asyncio.sleep(max(0.0, delay))

    def status(self) -> dict[str, Any]:
        """Load figures for /api/status."""
        return {
            "pid": os.getpid(),
            "sessions": len(self.sessions),
            "playing": sum(s.state == "playing" for s in self.sessions.values()),
            "ticks": self.ticks,
            "last_tick_ms": 1000.0 * self.last_tick_s,
            "busy_tick_ms_p50": 1000.0 * _quantile(self.recent_ticks_s, 0.5),
            "busy_tick_ms_max": 1000.0 * max(self.recent_ticks_s, default=0.0),
            "realtime_share_min": min(self.recent_scale, default=1.0),
            "frame_hz": self.settings.frame_hz,
        }


def _quantile(values: Iterable[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else 0.0


async def pump(
    session: Session, send_text: Callable[[str], Any], encode: Callable[[Message], bytes]
) -> None:
    """Send ``session``'s outbox over the websocket until cancelled.

    A message that fails the finite check is logged and skipped, never sent.
    """
    while not session.closed:
        message = await session.outbox.get()
        try:
            data = encode(message)
        except ValueError:
            log.error("not sending a %s with a non-finite number", message.get("type"))
            continue
        await send_text(data.decode())
