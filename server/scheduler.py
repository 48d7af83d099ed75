"""All live sessions of a server process, the one scheduler that steps them, the workers.

Threading model (why it looks like this)
----------------------------------------
* ONE scheduler task per server process (:meth:`Hub.run`) ticks at ``frame_hz``. Each
  tick applies the pending commands of every session, steps every playing session by
  ``speed * elapsed / dt`` steps (elapsed capped at ``max_catchup_s``, the fraction
  carried to the next tick) and builds its frame (:meth:`adaptlab.server.session.Session.service`).
* Everything that touches a ``Simulation`` runs on the session's *worker*. By default
  (``sim_threads = 0``) that is the event loop itself, between I/O: the compiled core
  is fast and most of a frame's cost is Python, so a thread would only fight the loop
  for the GIL (each hand-over can wait the 5 ms switch interval: late frames). More
  cores are used by more processes (``Settings.workers``), sessions being independent.
  With ``sim_threads > 0`` a session is pinned to one single-thread executor, so its
  commands, steps and frames stay serialised without locks either way, and a control
  change always lands *between* two ``sim.step`` calls.
* A valid client message is answered at once (a playing session is stepped up to now,
  and the ack and a frame go out), but at most once per frame period per session; the
  others wait for the next tick, where the commands are merged (the last value of each
  control, one reset). A flood of valid messages thus costs its parsing and at most one
  extra frame per period.
* If the stepping a tick asks for exceeds the worker's time budget (``tick_budget``),
  the budget is shared *fairly* (max-min): a session that asks for less than an equal
  share gets all it asks for, and only the most expensive sessions slow down, each to
  the same share; frames keep coming at ``frame_hz`` and an expensive session runs
  slower than real time instead of slowing its neighbours.
* One client address may hold ``max_sessions_per_client`` sessions and send
  ``max_client_messages_per_second`` messages over all of them; a session may reset
  ``max_resets_per_second`` times a second (each rebuilds its scene).
* The results are handed back to the event loop and queued in each session's
  :class:`~server.outbox.Outbox`, which merges frames a slow client has not taken yet,
  so no socket ever holds up a tick.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import logging
import os
import time
import uuid
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from typing import TYPE_CHECKING, Any

from adaptlab.server.capacity import Capacity
from adaptlab.server.database import AttemptRecord
from adaptlab.server.exercise import Exercise, OpenedHint, StudentContext
from adaptlab.server.grading import TruthCache, apply_variant
from adaptlab.server.metrics import Metrics
from adaptlab.server.outbox import Outbox
from adaptlab.server.page import Page
from adaptlab.server.protocol import ErrorMessage, ProtocolError, RateLimiter, ServerMessage
from adaptlab.server.session import Session
from adaptlab.server.settings import Settings
from adaptlab.server.warmup import WarmUp

if TYPE_CHECKING:
    from adaptlab.server.lesson import Lesson
    from adaptlab.server.systems import Experiment
    from adaptlab.sim.simulate import Simulation

log = logging.getLogger("adaptlab.scheduler")

BuildSimulations = Callable[["Experiment", list[str] | None], Mapping[str, "Simulation"]]
"""``server.simulations.build_simulations``: one Simulation per named controller."""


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


CPU_WINDOW_S = 2.0
"""[s] the window over which the process's CPU use is measured for admission."""


class ServerFullError(RuntimeError):
    """Settings.max_sessions sessions are open."""


class TooManySessionsError(RuntimeError):
    """One client address already has Settings.max_sessions_per_client sessions."""


class Hub:
    """Owns every session of the server and the one scheduler that steps them."""

    def __init__(
        self, settings: Settings, build: BuildSimulations, metrics: Metrics | None = None
    ) -> None:
        self.settings = settings
        self._build = build
        self.metrics = metrics if metrics is not None else Metrics()
        """Where sessions, ticks, frames and refusals are counted (server/metrics.py)."""
        self.capacity = Capacity(settings)
        """Admission: each lesson's cost and whether one more session fits."""
        self._opening: list[float] = []  # stepping reserved by sessions being opened
        self.warmup = WarmUp(build, step_costs=self.capacity.start_up_step_costs,
                             tick_s=1.0 / settings.frame_hz)  # fmt: skip
        """The first load of the compiled core at start (``warm_up``)."""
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
        self.recent_scale: deque[float] = deque(maxlen=600)  # least share granted per tick
        self.recent_ticks_s: deque[float] = deque(maxlen=600)  # busy ticks only
        # (monotonic, loop thread's CPU) [s] at each tick of the last CPU_WINDOW_S
        self.cpu_clock: deque[tuple[float, float]] = deque(
            maxlen=max(2, round(CPU_WINDOW_S * settings.frame_hz))
        )
        self._client_limits: dict[str, RateLimiter] = {}  # client address -> its messages
        # Predict truths: headless runs, one at a time, beside the live sessions.
        self.truths = TruthCache()
        self.grading_pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="adaptlab-grade")
        self.store: Callable[[list[AttemptRecord | OpenedHint]], None] | None = None
        """Where the attempts and opened hints of a session go (server/app.py: the
        database, written off the event loop); None: they are dropped."""

    # -- lifecycle --------------------------------------------------------------------------
    def start(self) -> None:
        """Start the scheduler on the running loop (idempotent)."""
        self._loop = asyncio.get_running_loop()
        if self.settings.autostart_scheduler and self._task is None:
            self._task = self._loop.create_task(self.run(), name="adaptlab-scheduler")

    def warm_up(self, lessons: Mapping[str, Lesson]) -> None:
        """Compile and load the kernels of every system of ``lessons`` on a thread of its
        own (server/warmup.py), so the server answers meanwhile and no session compiles
        on the event loop, and measure each lesson's stepping for admission (by id);
        failures only get logged."""
        self.warmup.start(lessons)

    def warming_up(self) -> list[str]:
        """The systems whose warm-up has not finished (empty: the core is loaded, or no
        warm-up was asked for); /readyz waits for them."""
        return self.warmup.pending()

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
        self.grading_pool.shutdown(wait=False, cancel_futures=True)

    async def open(
        self,
        lesson_id: str,
        lesson: Lesson,
        student: StudentContext | None = None,
        client: str = "",
    ) -> Session:
        """Create a session for ``lesson`` for ``client`` (its address): builds its runs on
        a worker (with the student's variant), queues hello, scene and a first frame.
        Raises ServerFullError, TooManySessionsError, LabFullError (one more session
        would slow the others: server/capacity.py), or what building the runs raises."""
        if len(self.sessions) >= self.settings.max_sessions:
            raise ServerFullError(f"the server has {len(self.sessions)} sessions, its limit")
        per_client = self.settings.max_sessions_per_client
        mine = sum(s.client == client for s in self.sessions.values())
        if per_client and mine >= per_client:
            raise TooManySessionsError(
                f"this computer already has {mine} lessons open, the limit "
                f"(ADAPTLAB_MAX_SESSIONS_PER_CLIENT); close one to open another"
            )
        recent = list(itertools.islice(reversed(self.recent_scale), int(self.settings.frame_hz)))
        reserved = self.capacity.admit(lesson_id, self.sessions, self._opening,
                                       min(recent, default=1.0), self.cpu_share())  # fmt: skip
        self._opening.append(reserved)
        try:
            return await self._open(lesson_id, lesson, student, client)
        finally:
            self._opening.remove(reserved)

    async def _open(
        self, lesson_id: str, lesson: Lesson, student: StudentContext | None, client: str
    ) -> Session:
        if self._loop is None:
            self.start()
        worker = self.workers[next(self._next_worker)]
        names = lesson.runs
        session_id = uuid.uuid4().hex[:12]

        def create() -> tuple[Session, list[ServerMessage]]:
            built = self._build(lesson.experiment, names)
            # Keep the lesson's order: the first run is the solid one.
            sims = {name: built[name] for name in names}
            context = student if student is not None else StudentContext()
            apply_variant(lesson, sims, context.variant)

            def exercise(page: Page) -> Exercise:
                return Exercise(
                    lesson_id=lesson_id,
                    lesson=lesson,
                    sims=sims,
                    page=page,
                    context=context,
                    truths=self.truths,
                    pool=self.grading_pool,
                )

            session = Session(
                session_id=session_id,
                lesson_id=lesson_id,
                lesson=lesson,
                sims=sims,
                settings=self.settings,
                worker=worker,
                exercise=exercise,
                metrics=self.metrics,
            )
            return session, [session.hello(), session.scene(), session.frame(None, 0)]

        session, first = await asyncio.wrap_future(worker.submit(create))
        session.client = client
        session.outbox = Outbox(
            session.max_rows, max_control=self.settings.max_queued_messages, metrics=self.metrics
        )
        for message in first:
            session.outbox.put(message)
        self.sessions[session.id] = session
        self.metrics.session_opened(lesson_id)
        return session

    def close(self, session: Session) -> None:
        """Forget ``session``: its simulations are freed once the worker lets go."""
        session.closed = True
        session.outbox.close()
        session.pending.clear()
        if self.sessions.pop(session.id, None) is not None:  # closed once, counted once
            self.metrics.session_closed(session.page.lesson_id)
        if not any(s.client == session.client for s in self.sessions.values()):
            self._client_limits.pop(session.client, None)

    # -- messages ---------------------------------------------------------------------------
    def receive(self, session: Session, raw: str | bytes) -> None:
        """A client message (event loop): an error now, or a command for the next tick."""
        now = time.monotonic()
        limiter = self._client_limits.get(session.client)
        if limiter is None:
            limiter = RateLimiter(self.settings.max_client_messages_per_second)
            self._client_limits[session.client] = limiter
        if not limiter.allow(now):
            self.metrics.message_refused("rate_limited")
            if limiter.should_report(now):
                limit = self.settings.max_client_messages_per_second
                session.outbox.put(
                    ProtocolError(
                        "rate_limited",
                        f"more than {limit} messages per second from this computer; "
                        "some were dropped",
                    ).to_message()
                )
            return
        error = session.receive(raw, now)
        if error is not None:
            session.outbox.put(error)
        if session.pending and now - session.prompted_at >= 1.0 / self.settings.frame_hz:
            # Answer at once instead of at the next tick (it halves the click-to-visible
            # latency), but at most once per frame period: a flood then costs at most one
            # extra frame per period, and the rest waits for the tick, merged.
            session.prompted_at = now
            self._submit(session.worker, [session], prompt=True)

    def _deliver(self, results: list[tuple[Session, list[ServerMessage]]]) -> None:
        for session, messages in results:
            exercise = session.exercise
            if exercise is not None and exercise.records:
                records, exercise.records = exercise.records, []
                if self.store is not None:
                    self.store(records)
            if session.closed:
                continue
            for message in messages:
                session.outbox.put(message)

    def _submit(
        self, worker: Executor, batch: list[Session], *, prompt: bool = False
    ) -> Future[None]:
        """Service ``batch`` on ``worker``: a tick (shares computed afresh), or with
        ``prompt`` one session's early answer at the share it was granted last."""
        loop = self._loop
        assert loop is not None, "Hub.start() was not called"
        budget = self.settings.tick_budget / self.settings.frame_hz

        def job() -> None:
            now = time.monotonic()
            if prompt:
                scales = {s.id: s.scale for s in batch}
            else:
                scales = fair_shares(
                    {
                        s.id: s.speed / self.settings.frame_hz / s.dt * s.cost_per_step
                        for s in batch
                        if s.state == "playing"
                    },
                    budget,
                )
                self.recent_scale.append(min(scales.values(), default=1.0))
                for s in batch:
                    s.scale = scales.get(s.id, 1.0)
            results = []
            for session in batch:
                if session.closed:
                    continue
                try:
                    messages = session.service(now, tick=True, scale=scales.get(session.id, 1.0))
                except Exception as exc:  # a bug in one run must not stop the class
                    log.exception("session %s failed", session.id)
                    session.state = "paused"
                    messages = [
                        ErrorMessage(
                            type="error",
                            code="internal",
                            message=f"the simulation stopped: {type(exc).__name__}: {exc}",
                            where="server",
                        )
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
            asyncio.wrap_future(self._submit(batch[0].worker, batch)) for batch in batches.values()
        ]
        if futures:
            await asyncio.gather(*futures)
        # Let the call_soon_threadsafe deliveries run before the caller looks at outboxes.
        await asyncio.sleep(0)
        self.ticks += 1
        self.last_tick_s = time.perf_counter() - started
        if self.sessions:
            self.recent_ticks_s.append(self.last_tick_s)
            # Busy ticks only, as /api/status: an idle tick costs microseconds and would
            # bury the ones that matter.
            self.metrics.tick_seconds.observe(self.last_tick_s)
            self.metrics.realtime_share.set(min(self.recent_scale, default=1.0))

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
            self.cpu_clock.append((time.monotonic(), time.thread_time()))
            delay = deadline - time.monotonic()
            if delay < -period:
                deadline = time.monotonic()  # fell behind: skip ticks, do not burst
            await asyncio.sleep(max(0.0, delay))

    def cpu_share(self) -> float | None:
        """[cores] the CPU the event loop's thread used over the last ``CPU_WINDOW_S``:
        the stepping (with sim_threads = 0), the frames, the sending and HTTP all happen
        there, so 1.0 is a saturated process; None before half a second was measured."""
        if len(self.cpu_clock) < 2:
            return None
        (wall0, cpu0), (wall1, cpu1) = self.cpu_clock[0], self.cpu_clock[-1]
        return (cpu1 - cpu0) / (wall1 - wall0) if wall1 - wall0 >= 0.5 else None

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
            "compiling": self.warmup.pending(),  # systems whose first load is not done
            "capacity": self.capacity.status(self.sessions),
            "cpu_cores": self.cpu_share(),  # measured over the last CPU_WINDOW_S
        }


def fair_shares(demands: Mapping[str, float], budget: float) -> dict[str, float]:
    """Max-min fair share of ``budget`` [s of worker time per tick] among sessions that
    ask for ``demands[id]`` [s]: the share of its demand each session gets (0 < x <= 1).

    Water-filling: the level L with sum(min(d, L)) = budget; a session asking for at
    most L gets everything (scale 1), a costlier one gets L (scale L / d). So the
    cheap sessions of a class keep real time while the expensive ones slow themselves.
    """
    total = sum(demands.values())
    if total <= budget:
        return {key: 1.0 for key in demands}
    level, left, remaining = 0.0, budget, len(demands)
    for demand in sorted(demands.values()):
        if demand * remaining <= left:
            left -= demand
            remaining -= 1
        else:
            level = left / remaining
            break
    return {key: 1.0 if d <= level else level / d for key, d in demands.items()}


def _quantile(values: Iterable[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else 0.0
