"""A live session: the simulations of one websocket and their playback state machine.

States are ``playing`` and ``paused``; the browser's ``play``, ``pause``, ``reset``,
``speed`` and ``set`` (docs/architecture.md §3) move between them, and a diverged run
pauses the session until a reset. The run also pauses once at the lesson's duration, at
exactly ``round(duration / dt)`` steps (frames say ``ended``): the steps, tasks and plots
are written for that run, and a student who looks away for a minute must not come back
to plots that have moved on past it; ``play`` runs on past it, a reset stops there
again. A reset plays again unless the student had paused: a run that stopped by itself
(at its end, or diverged) is not one the student chose to hold at t = 0.

A session never runs by itself: the scheduler (:mod:`adaptlab.server.scheduler`) calls
:meth:`Session.service` on the session's worker at every tick, and as soon as a command
arrives; the messages it returns go to the session's :class:`~server.outbox.Outbox`.
What the page shows (``hello``, ``scene``) and which control values are accepted is
:mod:`adaptlab.server.page`.

Two sides, two threads (see :mod:`adaptlab.server.scheduler` for why):

* *event loop*: :meth:`Session.receive` parses and validates a client message and
  queues a command; it never touches a simulation, so a flood costs no stepping.
* *worker*: :meth:`Session.service` applies the queued commands, so a control change
  always lands *between* two ``sim.step`` calls, steps a playing session by
  ``speed * elapsed / dt`` steps (elapsed capped at ``max_catchup_s``, the fraction
  carried to the next tick) and builds the frame: the poses that changed and the plot
  samples, decimated to ``plot_hz`` in simulated time.

Runs on the page (server/runs.py): after a reset and after applied control changes
the session sends its ``run_log`` (at most one per ``RUN_LOG_PERIOD_S``), from which
the page can store the run. A ``restore`` of a stored run resets the session to the
run's start (every parameter back to the session's own start, then the run's initial
control values) and re-runs its timed changes on the worker, a slice of the tick budget
per tick, so the other sessions on the worker keep their frames; meanwhile its other
commands wait. Then it pauses at the run's end and sends the scene, the whole run's
plot samples (``run_samples``, in pieces the size a frame may hold), an ``ack`` per
control, ``restored`` and a frame.
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from collections.abc import Callable, Mapping
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from adaptlab.server import scene
from adaptlab.server.outbox import Outbox
from adaptlab.server.page import ControlValue, Page
from adaptlab.server.protocol import (
    AckMessage,
    Answer,
    CheckTask,
    ClientMessage,
    DivergedMessage,
    ErrorMessage,
    FrameMessage,
    HelloMessage,
    OpenHint,
    Pause,
    Play,
    PlaybackState,
    ProtocolError,
    RateLimiter,
    Reset,
    Restore,
    RestoredMessage,
    RunLogMessage,
    RunSamplesMessage,
    Samples,
    SceneMessage,
    ServerMessage,
    SetControl,
    SetSpeed,
    parse_client_message,
)
from adaptlab.server.settings import Settings

if TYPE_CHECKING:
    from adaptlab.server.exercise import Exercise
    from adaptlab.server.lesson import Control, Lesson
    from adaptlab.server.metrics import Metrics
    from adaptlab.server.runfile import RunFile
    from adaptlab.sim.simulate import Simulation

log = logging.getLogger("adaptlab.session")

POSE_DECIMALS = 5
"""Pose entries are rounded to 1e-5 (m, or a rotation-matrix entry) before sending."""

NON_FINITE_MESSAGE = "the simulation produced a non-finite value"
NON_FINITE_ADVICE = "reset, then lower the gain or learning rate you raised"
"""What a ``diverged`` says when a run produced a non-finite row without a report."""

RUN_LOG_PERIOD_S = 0.25
"""[s] wall time between two ``run_log`` messages: a slider drag changes a control every
frame, and the log (every change since the reset) need not follow each one."""

RESTORE_SHARE = 0.5
"""Share of one tick's budget (Settings.tick_budget / frame_hz) a restore may step in."""

RESTORE_CHUNK = 250
"""Steps per kernel call while restoring (as grading.HEADLESS_CHUNK)."""

RESTORE_MAX_SAMPLES = 12_000
"""Plot rows a restored run sends at most (120 s at 100 Hz); a longer run is sent at a
coarser, whole multiple of the frames' decimation."""


@dataclass
class _Command:
    """A validated client message waiting for the worker."""

    kind: Literal["play", "pause", "reset", "speed", "set", "check", "hint", "answer", "restore"]
    value: Any = None  # the speed [x real time], the checked value of a control, a task
    control: Control | None = None


@dataclass
class _Restoring:
    """A restore in progress: the stored run, its changes still to apply, and the plot
    samples collected so far (rows whose number is a multiple of ``every``)."""

    run_id: str
    run: RunFile
    changes: list[dict[str, Any]]
    end_row: int
    every: int
    t: list[np.ndarray]
    columns: dict[str, dict[str, list[np.ndarray]]]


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
        lesson: Lesson,
        sims: Mapping[str, Simulation],
        settings: Settings,
        worker: Executor,
        exercise: Callable[[Page], Exercise] | None = None,
        metrics: Metrics | None = None,
    ) -> None:
        if not sims:
            raise ValueError(f"lesson {lesson_id!r} has no run to simulate")
        self.id = session_id
        self.lesson = lesson
        self.sims = dict(sims)
        self.settings = settings
        self.worker = worker
        self.outbox = Outbox(0)  # Hub.open gives it the real one once hello is built
        self.limiter = RateLimiter(settings.max_messages_per_second)
        # A reset rebuilds the scene: its own, lower rate (e.g. 2/s: limit 2 per 1 s).
        resets = max(1, round(settings.max_resets_per_second))
        self.reset_limiter = RateLimiter(resets, resets / settings.max_resets_per_second)
        self.client = ""  # the client address (Hub.open), for the per-client limits
        self.prompted_at = -math.inf  # [s] monotonic: when a message was last answered early
        self.scale = 1.0  # the share of real time the last tick granted
        self.closed = False
        # Refused messages are counted by their error code (server/metrics.py).
        self._refused: Callable[[str], None] = (
            metrics.message_refused if metrics is not None else _not_counted
        )

        first = next(iter(self.sims.values()))
        self.dt: float = float(first.dt)
        for name, sim in self.sims.items():
            if not math.isclose(sim.dt, self.dt, rel_tol=1e-12):
                raise ValueError(f"run {name!r} has dt={sim.dt}, the others {self.dt}")
        # Decimation: one plot sample every `decimation` steps, so plot_hz is honoured
        # exactly in simulated time whatever the playback speed.
        self.decimation = max(1, round(1.0 / (settings.plot_hz * self.dt)))
        self.page = Page(lesson_id, lesson, self.sims)
        self.runs = self.page.runs
        self.paths = {run: scene.pose_paths(run, sim.bodies) for run, sim in self.sims.items()}

        # Playback state, owned by the worker after construction.
        self.state: PlaybackState = "playing" if settings.start_playing else "paused"
        self.speed = 1.0
        self.seq = 0
        self.rows_done = 0  # steps since the last reset (the same for every run)
        self.carry = 0.0  # fractional step left over from the last tick
        self.last_wall: float | None = None
        self.cost_per_step = 0.0  # EMA of wall seconds per step of *all* runs
        self._timed_once = False
        self.divergence: DivergedMessage | None = None
        # The stop at the lesson's duration: `end_rows` steps from the reset, armed by a
        # reset, disarmed once reached (a `play` then runs on past it).
        self.end_rows = max(1, round(float(lesson.experiment.duration) / self.dt))
        self.end_armed = True
        self.ended = False  # paused at the duration, until play or reset
        # Paused by the student (or by settings.start_playing = False): a reset keeps it.
        self.held = self.state == "paused"
        self.pending: deque[_Command] = deque()
        self._sent_poses: dict[str, np.ndarray] = {}
        self._sent_visible: dict[str, np.ndarray] = {}
        self.max_rows = max(1, int(settings.max_pending_samples_s * settings.plot_hz))
        # The controls as the lesson (and the student's variant) set them: a divergence's
        # advice names the ones moved away from here first.
        self.lesson_values = {
            cid: self.page.control_value(c) for cid, c in self.page.controls.items()
        }
        # The lesson's tasks (server/exercise.py): built on the page, graded here.
        self.exercise = exercise(self.page) if exercise is not None else None
        self.deferred: list[_Command] = []  # answers waiting for a predict's truth
        # Every parameter as the session starts (the lesson's, the variant's): a restore
        # starts from here, as a headless replay starts from a fresh build.
        self.start_values = {
            run: {path: _copy(p.get()) for path, p in sim.parameters().items()}
            for run, sim in self.sims.items()
        }
        self.restoring: _Restoring | None = None
        self.log_due = False  # the first run's log goes with hello
        self.log_sent_at = -math.inf

    # -- description -------------------------------------------------------------------
    def hello(self) -> HelloMessage:
        """*worker* The first message: the lesson, runs, signal layout, rates, state, and
        the student's standing in the lesson's tasks."""
        hello = self.page.hello(
            session=self.id,
            dt=self.dt,
            frame_hz=self.settings.frame_hz,
            plot_hz=1.0 / (self.decimation * self.dt),
            state=self.state,
            speed=self.speed,
        )
        if self.exercise is not None:
            hello["exercise"] = self.exercise.describe(time.monotonic())
        log = self.run_log()
        if log is not None:
            hello["run_log"] = log
        return hello

    def scene(self) -> SceneMessage:
        """*worker* The viewer commands that build this session's 3D scene."""
        return self.page.scene()

    # -- event loop side ------------------------------------------------------------------
    def receive(self, raw: str | bytes, now: float) -> ErrorMessage | None:
        """Parse and validate one client message; returns an ``error`` to send, or None.

        A valid message is queued for the worker; nothing here touches a simulation.
        """
        if not self.limiter.allow(now):
            self._refused("rate_limited")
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
            if isinstance(message, Reset | Restore) and not self.reset_limiter.allow(now):
                raise ProtocolError(
                    "rate_limited",
                    f"at most {self.settings.max_resets_per_second:g} resets per second; "
                    "this one was dropped",
                )
            if len(self.pending) >= 4 * self.settings.max_messages_per_second:
                raise ProtocolError("rate_limited", "too many commands waiting; dropped")
            self.pending.append(self._command(message))
        except ProtocolError as exc:
            self._refused(exc.code)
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
        if isinstance(message, CheckTask):
            return _Command("check", message)
        if isinstance(message, OpenHint):
            return _Command("hint", message)
        if isinstance(message, Answer):
            return _Command("answer", message)
        if isinstance(message, Restore):
            return _Command("restore", message.run)
        assert isinstance(message, SetControl)
        control, value = self.page.control(message.id, message.value)
        return _Command("set", value, control)

    # -- worker side ----------------------------------------------------------------------
    def service(self, now: float, *, tick: bool, scale: float = 1.0) -> list[ServerMessage]:
        """*worker* Apply pending commands, step if playing and ``tick``, build messages.

        now : monotonic wall time [s]; scale : share of the asked steps the worker can
        afford this tick (0 < scale <= 1).
        """
        out: list[ServerMessage] = []
        if self.restoring is not None:
            self._restore_slice(now, out)
            if self.restoring is not None:  # still at it: the commands wait
                return out
        # A paused session sends a frame only when what a frame shows changed (state,
        # speed, a reset): a control change or a task request alone changes neither the
        # poses nor the samples, and its ack or result says all there is to say.
        changed = any(c.kind in ("play", "pause", "speed", "reset") for c in self.pending)
        queued = list(self.pending)
        if any(c.kind == "restore" for c in queued):
            # A restore replaces the run: what was asked before it is moot, what comes
            # after it waits for it (kept in order).
            at = next(i for i, c in enumerate(queued) if c.kind == "restore")
            self.pending = deque(queued[at + 1 :])
            self._start_restore(queued[at].value, now, out)
            if self.restoring is not None:
                self._restore_slice(now, out)
            return self._with_log(now, out)
        if self.deferred:  # answers whose truth was being computed: try again
            self.pending.extendleft(reversed(self.deferred))
            self.deferred = []
        commands = merged(list(self.pending))
        self.pending.clear()
        for command in commands:
            self._apply(command, now, out)
        if tick and self.state == "playing":
            out.extend(self._advance(now, scale))
        elif changed:
            out.append(self.frame(None, 0))
        return self._with_log(now, out)

    def _with_log(self, now: float, out: list[ServerMessage]) -> list[ServerMessage]:
        """``out`` and, if the run log changed and the last went out long enough ago, the
        run log."""
        if self.log_due and self.restoring is None and now - self.log_sent_at >= RUN_LOG_PERIOD_S:
            message = self.run_log()
            if message is not None:
                out.append(message)
            self.log_due, self.log_sent_at = False, now
        return out

    def run_log(self) -> RunLogMessage | None:
        """*worker* The run since the reset, as the exercise keeps it (None: no exercise)."""
        if self.exercise is None:
            return None
        context = self.exercise.context
        message = RunLogMessage(
            type="run_log",
            lesson_id=self.page.lesson_id,
            lesson_sha256=context.lesson_hash,
            initial=dict(self.exercise.initial),
            events=[{k: v for k, v in e.items() if k != "t"} for e in self.exercise.log],
            dt=self.dt,
        )
        if context.variant_seed is not None:
            message["variant_seed"] = context.variant_seed
        return message

    def _apply(self, command: _Command, now: float, out: list[ServerMessage]) -> None:
        if command.kind == "play":
            if self.divergence is None and self.state != "playing":
                self.state = "playing"
                self.last_wall = now
                self.carry = 0.0
                self.held = False
                self.ended = False
        elif command.kind == "pause":
            self.state = "paused"
            self.held = True
        elif command.kind == "speed":
            self.speed = float(command.value)
        elif command.kind == "reset":
            for sim in self.sims.values():
                sim.reset()
            self._sent_poses.clear()
            self._sent_visible.clear()
            self.rows_done = 0
            self.carry = 0.0
            self.last_wall = now
            self.divergence = None
            self.end_armed = True
            self.ended = False
            if not self.held:
                self.state = "playing"
            if self.exercise is not None:
                self.exercise.reset()
            self.log_due = True
            out.append(self.scene())
        elif command.kind == "set":
            assert command.control is not None
            reply = self._set(command.control, command.value)
            if reply["type"] == "ack" and self.exercise is not None:
                self.exercise.control_changed(command.control.id, command.value, self.rows_done)
                self.log_due = True
            out.append(reply)
        else:
            self._task_command(command, now, out)

    def _task_command(self, command: _Command, now: float, out: list[ServerMessage]) -> None:
        """*worker* check / hint / answer: graded by the exercise, never by the page."""
        message = command.value
        try:
            if self.exercise is None:
                raise ProtocolError("unknown_task", "this lesson has no tasks", "task")
            if command.kind == "check":
                out.append(self.exercise.check(message.task, self.rows_done, now))
            elif command.kind == "hint":
                out.append(self.exercise.hint(message.task, now))
            else:
                result = self.exercise.answer(message.task, message.value, message.choice, now)
                if result is None:
                    self.deferred.append(command)
                else:
                    out.append(result)
        except ProtocolError as exc:
            out.append(exc.to_message())

    def _set(self, control: Control, value: ControlValue) -> AckMessage | ErrorMessage:
        runs = self.page.control_runs(control)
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
        return AckMessage(
            type="ack",
            id=control.id,
            value=self.page.control_value(control),
            t=self.rows_done * self.dt,
        )

    def _advance(self, now: float, scale: float) -> list[ServerMessage]:
        elapsed = 0.0 if self.last_wall is None else now - self.last_wall
        self.last_wall = now
        elapsed = min(max(elapsed, 0.0), self.settings.max_catchup_s)
        wanted = self.speed * elapsed / self.dt * scale + self.carry
        n = int(wanted)
        self.carry = wanted - n
        if self.end_armed and self.rows_done + n >= self.end_rows:
            # Stop on the duration's step, never past it within a chunk.
            n = self.end_rows - self.rows_done
            self.carry = 0.0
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
        k = n
        diverged_run: str | None = None
        for run, block in blocks.items():
            finite_rows = finite_prefix(block)
            if finite_rows < k:
                k = finite_rows
            if diverged_run is None and (self.sims[run].diverged is not None or finite_rows < n):
                diverged_run = run
        frame = self.frame(blocks, k)
        results: list[ServerMessage] = []
        if self.exercise is not None:
            self.exercise.record(blocks, self.rows_done, k)
            results.extend(self.exercise.due(self.rows_done + k, now))
        self.rows_done += k
        if diverged_run is None:
            if self.end_armed and self.rows_done >= self.end_rows:
                self.state = "paused"
                self.end_armed = False
                self.ended = True
                frame["state"] = "paused"
                frame["ended"] = True
            return [frame, *results]
        self.state = "paused"
        self.divergence = self._divergence(diverged_run)
        frame["state"] = "paused"
        return [frame, self.divergence.copy(), *results]

    def _divergence(self, run: str) -> DivergedMessage:
        """The ``diverged`` report of ``run``: the simulation's own, or a generic one for a
        non-finite row it did not report."""
        why = self.sims[run].diverged
        t = self.rows_done * self.dt
        if why is None:
            return DivergedMessage(
                type="diverged", run=run, t=t, message=NON_FINITE_MESSAGE, advice=NON_FINITE_ADVICE
            )
        sim = self.sims[run]
        advice = self.page.divergence_advice(run, sim.culprits(), self.lesson_values)
        return DivergedMessage(
            type="diverged",
            run=run,
            t=float(why.t) if math.isfinite(why.t) else t,
            message=str(why.message),
            advice=advice if advice is not None else str(why.advice),
        )

    # -- restoring a stored run (server/runs.py) ---------------------------------------
    def _loadable(self, run_id: str) -> RunFile | str:
        """*worker* The stored run ``run_id``, or why it cannot be restored here."""
        from adaptlab.server.runfile import RunFileError
        from adaptlab.server.runs import MAX_RESTORE_S, load_run

        try:
            run = load_run(self.settings, run_id)
        except RunFileError as exc:
            where, message = exc.problems[0] if exc.problems else ("(file)", str(exc))
            return f"the stored run {run_id} does not load ({where}: {message[:200]})"
        if run is None:
            return f"there is no stored run {run_id} on this server"
        if run.lesson_id != self.page.lesson_id:
            return (f"run {run_id} is a run of the lesson {run.lesson_id!r}, not of this "
                    f"one: open /runs/{run_id}")  # fmt: skip
        known = self.exercise.context.lesson_hash if self.exercise is not None else ""
        if (run.lesson_sha256 != known) if known else (run.lesson != self.lesson):
            return ("the lesson has changed since this run was made, so this page cannot "
                    "re-run it; the command line can still replay it from its file "
                    "(adaptlab replay RUN.json)")  # fmt: skip
        variant = self.exercise.context.variant if self.exercise is not None else {}
        if run.variant != variant:
            return ("this run was made with another variant of the lesson's numbers (another "
                    "student's): it cannot continue here; adaptlab replay RUN.json replays it")
        if run.end_row * self.dt > MAX_RESTORE_S + 1e-9:
            return (f"the run is {run.end_row * self.dt:g} s long; a page restores at most "
                    f"{MAX_RESTORE_S:g} s (adaptlab replay RUN.json replays it all)")  # fmt: skip
        return run

    def _start_restore(self, run_id: str, now: float, out: list[ServerMessage]) -> None:
        """*worker* Back to the start of the stored run, ready to re-run it."""
        run = self._loadable(run_id)
        if isinstance(run, str):
            out.append(ProtocolError("run_refused", run, "run").to_message())
            return
        try:
            for name, sim in self.sims.items():  # the session's own start, parameters first
                for path, value in self.start_values[name].items():
                    if not _same(sim.get(path), value):
                        sim.set(path, value)
            for control_id, value in run.initial.items():
                control, checked = self.page.control(control_id, value)
                reply = self._set(control, checked)
                if reply["type"] == "error":
                    raise ValueError(reply["message"])
            for sim in self.sims.values():
                sim.reset()
        except (ProtocolError, ValueError) as exc:
            message = exc.message if isinstance(exc, ProtocolError) else str(exc)
            out.append(ProtocolError("run_refused", f"run {run_id}: {message}", "run").to_message())
            return
        self._sent_poses.clear()
        self._sent_visible.clear()
        self.rows_done = 0
        self.carry = 0.0
        self.state = "paused"
        self.divergence = None
        if self.exercise is not None:
            self.exercise.reset()
        coarser = math.ceil(run.end_row / self.decimation / RESTORE_MAX_SAMPLES)
        every = self.decimation * max(1, coarser)
        self.restoring = _Restoring(
            run_id, run, list(run.changes), run.end_row, every, [],
            {info.name: {name: [] for name in info.signals} for info in self.runs},
        )  # fmt: skip

    def _restore_slice(self, now: float, out: list[ServerMessage]) -> None:
        """*worker* Re-run the restore for at most its share of one tick; finish it when
        the run's end (or a divergence) is reached."""
        from adaptlab.server.grading import set_parameter

        job = self.restoring
        assert job is not None
        share = RESTORE_SHARE * self.settings.tick_budget / self.settings.frame_hz
        deadline = time.perf_counter() + share
        diverged_run: str | None = None
        while self.rows_done < job.end_row and diverged_run is None:
            row = self.rows_done
            while job.changes and job.changes[0]["row"] <= row:
                change = job.changes.pop(0)
                try:
                    if "control" in change:
                        control, checked = self.page.control(change["control"], change["value"])
                        reply = self._set(control, checked)
                        if reply["type"] == "error":
                            raise ValueError(reply["message"])
                    else:
                        set_parameter(self.sims, change["path"], change["value"])
                except (ProtocolError, ValueError) as exc:
                    text = exc.message if isinstance(exc, ProtocolError) else str(exc)
                    self.restoring = None
                    out.append(ProtocolError("run_refused", f"run {job.run_id} at t = "
                                             f"{row * self.dt:.3f} s: {text}", "run").to_message())
                    return  # fmt: skip
            stop = min(job.end_row, row + RESTORE_CHUNK,
                       job.changes[0]["row"] if job.changes else job.end_row)  # fmt: skip
            n = max(1, stop - row)
            blocks = {name: sim.step(n) for name, sim in self.sims.items()}
            k = min(finite_prefix(block) for block in blocks.values())
            if k < n:
                diverged_run = next(
                    (name for name, b in blocks.items() if finite_prefix(b) < n), self.runs[0].name
                )
            if self.exercise is not None:
                self.exercise.record(blocks, row, k)
            start = (-row) % job.every
            if k > start:
                first = blocks[self.runs[0].name]
                job.t.append(first[start:k:job.every, 0].copy())
                for info in self.runs:
                    rows = blocks[info.name][start:k:job.every]
                    signals = self.sims[info.name].signals
                    for name in info.signals:
                        begin, width = signals[name].start, signals[name].width
                        job.columns[info.name][name].append(rows[:, begin : begin + width].T)
            self.rows_done = row + k
            if time.perf_counter() > deadline:
                break
        if self.rows_done < job.end_row and diverged_run is None:
            return
        self._finish_restore(job, diverged_run, now, out)

    def _finish_restore(
        self, job: _Restoring, diverged_run: str | None, now: float, out: list[ServerMessage]
    ) -> None:
        """*worker* Paused at the restored run's end: scene, samples, acks, frame."""
        self.restoring = None
        t = self.rows_done * self.dt
        self.state = "paused"
        self.held = False  # the restore paused it, not the student: a reset plays again
        self.last_wall = now
        self.end_armed = self.rows_done < self.end_rows
        self.ended = self.rows_done == self.end_rows
        if self.exercise is not None:
            self.exercise.restored(job.run.initial, job.run.changes, self.rows_done)
        out.append(self.scene())
        ts = np.concatenate(job.t) if job.t else np.empty(0)
        columns = {
            run: {
                name: np.concatenate(parts, axis=1) if parts
                else np.empty((self.sims[run].signals[name].width, 0))
                for name, parts in signals.items()
            }
            for run, signals in job.columns.items()
        }  # fmt: skip
        for first in range(0, len(ts), self.max_rows):
            last = first + self.max_rows
            samples: Samples = {"t": np.ascontiguousarray(ts[first:last])}
            for run, signals in columns.items():
                samples[run] = {name: np.ascontiguousarray(data[:, first:last])
                                for name, data in signals.items()}  # fmt: skip
            out.append(RunSamplesMessage(type="run_samples", samples=samples))
        for control in self.page.controls.values():
            if self.page.control_runs(control):
                out.append(AckMessage(type="ack", id=control.id,
                                      value=self.page.control_value(control), t=t))  # fmt: skip
        out.append(RestoredMessage(type="restored", run=job.run_id, t=t))
        out.append(self.frame(None, 0))
        if diverged_run is not None:
            self.divergence = self._divergence(diverged_run)
            out.append(self.divergence.copy())
        self.log_due, self.log_sent_at = True, -math.inf

    def frame(self, blocks: Mapping[str, np.ndarray] | None, k: int) -> FrameMessage:
        """*worker* A frame with the poses now and the decimated samples of ``blocks[:k]``."""
        self.seq += 1
        start = (-self.rows_done) % self.decimation
        samples: Samples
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
        visible: dict[str, bool] = {}
        for run_name, sim in self.sims.items():
            paths = self.paths[run_name]
            shown = sim.body_visibility()
            before = self._sent_visible.get(run_name)
            changed = range(len(shown)) if before is None else np.flatnonzero(shown != before)
            for index in changed:
                visible[paths[index]] = bool(shown[index])
            self._sent_visible[run_name] = shown
            # 10 um / 1e-5 rad is far below a pixel; the rounding halves the JSON and lets
            # a body at rest compare equal to its last pose.
            world = scene.meshcat_poses(sim.bodies, sim.body_poses())
            matrices = np.round(scene.column_major(world), POSE_DECIMALS)
            if not np.isfinite(matrices).all():  # a diverged arm keeps its last drawn pose
                continue
            last = self._sent_poses.get(run_name)
            moved: list[int] = (
                list(range(len(matrices)))
                if last is None
                else np.flatnonzero((matrices != last).any(axis=1)).tolist()
            )
            for index in moved:
                poses[paths[index]] = matrices[index]
            self._sent_poses[run_name] = matrices
        return FrameMessage(
            type="frame",
            seq=self.seq,
            t=(self.rows_done + k) * self.dt,
            state=self.state,
            ended=self.ended,
            speed=self.speed,
            poses=poses,
            visible=visible,
            samples=samples,
        )


def merged(commands: list[_Command]) -> list[_Command]:
    """The commands of one tick, merged: what the student meant, at a bounded cost.

    Task requests made before the last reset apply to the run they were made on, so they
    come first; then that one reset (parameters survive a reset, so a change made just
    before it may as well come after); then the last value of each control, the last
    speed and the last play/pause; then the task requests made after the reset.
    """
    last_reset = max((i for i, c in enumerate(commands) if c.kind == "reset"), default=-1)
    tasks = [c for c in commands if c.kind in ("check", "hint", "answer")]
    before = [c for c in tasks if commands.index(c) < last_reset]
    after = [c for c in tasks if commands.index(c) > last_reset]
    controls: dict[str, _Command] = {}
    speed = playback = None
    for command in commands:
        if command.kind == "set":
            assert command.control is not None
            controls.pop(command.control.id, None)  # keep the order of the last changes
            controls[command.control.id] = command
        elif command.kind == "speed":
            speed = command
        elif command.kind in ("play", "pause"):
            playback = command
    reset = [commands[last_reset]] if last_reset >= 0 else []
    rest = [c for c in (speed, playback) if c is not None]
    return before + reset + list(controls.values()) + rest + after


def _not_counted(code: str) -> None:
    """A session built without metrics (tests, benchmarks) counts nothing."""


def _copy(value: Any) -> Any:
    return value.copy() if isinstance(value, np.ndarray) else value


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.array_equal(np.asarray(a), np.asarray(b)))
    return bool(a == b)


def finite_prefix(block: np.ndarray) -> int:
    """Number of leading rows of ``block`` with only finite numbers."""
    if block.size == 0:
        return block.shape[0]
    bad = ~np.isfinite(block).all(axis=1)
    return int(np.argmax(bad)) if bad.any() else block.shape[0]
