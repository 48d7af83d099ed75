"""The first load of the compiled simulation core, one system at a time, off the event loop.

On a machine whose numba cache is empty, building and stepping a system's simulations
the first time compiles its kernels: about a minute for the five systems on the 2-core
reference machine (:data:`FIRST_COMPILE_S`). Done on the event loop, as the scheduler's
sessions are, the server would not answer HTTP for that minute, and the URL it had just
printed would look dead. So :class:`WarmUp` compiles on a thread of its own, system by
system, and prints one progress line per system with the time it took; the server
answers at once, a lesson page whose system is not ready yet says "preparing the
simulation, about N s" (the websocket handler sends ``preparing`` messages and waits:
server/app.py) and starts the session when it is. A page that waits moves its system to
the front of the queue. With a warm cache every system loads in well under a second.

Once a system is *ready*, every lesson of it found at start has been built and stepped,
so a session never compiles on the event loop. A system the warm-up does not know (a
lesson added later) counts as ready: its first session compiles on the loop, as before.
"""

from __future__ import annotations

import asyncio
import logging
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

from adaptlab.server.lesson import Lesson

log = logging.getLogger("adaptlab.warmup")

FIRST_COMPILE_S: Mapping[str, float] = {
    "two_link_arm": 15.0, "unicycle": 12.0, "flexible_link": 5.0, "dd_arm": 9.0,
    "mobile_manipulator": 26.0,
}  # fmt: skip
"""[s] the first compile of each system's bundled lessons on the 2-core reference
machine, numba cache empty (measured 2026-12-22); the page's "about N s"."""

UNKNOWN_COMPILE_S = 15.0
"""[s] the guess for a system not in :data:`FIRST_COMPILE_S`."""


class WarmUp:
    """Compile and load each system's kernels on a daemon thread, in order, reporting.

    ``build(experiment, names)`` is the hub's simulation builder; ``announce`` gets each
    progress line (default: printed, for the instructor watching the terminal).
    """

    def __init__(
        self,
        build: Callable[[Any, list[str] | None], Mapping[str, Any]],
        announce: Callable[[str], None] | None = None,
        step_costs: dict[str, float] | None = None,
        tick_s: float = 1 / 30,
    ) -> None:
        self._build = build
        self.tick_s = tick_s  # [s] simulated per tick at real time: the block measured
        self.step_costs = step_costs if step_costs is not None else {}
        """[s per simulated s] lesson id -> the stepping of its runs, measured once warm
        (admission: server/capacity.py)."""
        self._announce = announce or (lambda line: print(line, flush=True))
        self._lock = threading.Lock()
        self._queue: list[str] = []  # systems not started, in the order they will be
        self._lessons: dict[str, list[tuple[str, Lesson]]] = {}
        self._ready: dict[str, threading.Event] = {}
        self._current: str | None = None
        self._current_since = 0.0
        self._thread: threading.Thread | None = None

    def start(self, lessons: Mapping[str, Lesson]) -> None:
        """Queue every system of ``lessons`` (id -> lesson, in their order) and start the
        thread."""
        with self._lock:
            for lesson_id, lesson in lessons.items():
                system = lesson.experiment.system
                if system not in self._ready:
                    self._ready[system] = threading.Event()
                    self._queue.append(system)
                    self._lessons[system] = []
                self._lessons[system].append((lesson_id, lesson))
            if not self._queue or self._thread is not None:
                return
            self._thread = threading.Thread(target=self._run, name="adaptlab-warm-up",
                                            daemon=True)  # fmt: skip
        self._thread.start()

    # -- what the server asks --------------------------------------------------------------
    def is_ready(self, system: str) -> bool:
        event = self._ready.get(system)
        return event is None or event.is_set()

    def pending(self) -> list[str]:
        """The systems not ready yet (compiling or queued), in order."""
        with self._lock:
            current = [self._current] if self._current is not None else []
            return current + list(self._queue)

    def request(self, system: str) -> None:
        """A page waits for ``system``: compile it next (after the one compiling now)."""
        with self._lock:
            if system in self._queue:
                self._queue.remove(system)
                self._queue.insert(0, system)

    def seconds_left(self, system: str) -> float:
        """[s] about how long until ``system`` is ready (0 when it is)."""
        if self.is_ready(system):
            return 0.0
        with self._lock:
            ahead = [self._current] if self._current not in (None, system) else []
            if system in self._queue:
                ahead += self._queue[: self._queue.index(system)]
            left = sum(_estimate(s) for s in ahead) + _estimate(system)
            if self._current is not None:
                left -= min(time.monotonic() - self._current_since, _estimate(self._current))
        return max(1.0, left)

    async def wait(self, system: str, timeout: float, poll_s: float = 0.2) -> bool:
        """Wait up to ``timeout`` s for ``system`` without blocking the loop; ready?"""
        deadline = time.monotonic() + timeout
        while not self.is_ready(system) and time.monotonic() < deadline:
            await asyncio.sleep(poll_s)
        return self.is_ready(system)

    # -- the thread ------------------------------------------------------------------------
    def _run(self) -> None:
        began = time.monotonic()
        slow = False
        while True:
            with self._lock:
                if not self._queue:
                    self._current = None
                    break
                system = self._current = self._queue.pop(0)
                self._current_since = time.monotonic()
                lessons = list(self._lessons[system])
            for lesson_id, lesson in lessons:
                try:
                    sims = self._build(lesson.experiment, None)
                    for sim in sims.values():
                        sim.step(2)
                        sim.body_poses()
                    runs = [sims[n] for n in lesson.runs]
                    self.step_costs[lesson_id] = _step_cost(runs, self.tick_s)
                except Exception:
                    log.exception("warm-up of lesson %r failed", lesson_id)
            took = time.monotonic() - self._current_since
            with self._lock:
                self._current = None
            self._ready[system].set()
            slow = slow or took > 1.0
            if slow:
                left = self.pending()
                self._announce(
                    f"adaptlab: simulation core: {system} ready in {took:.1f} s"
                    + (f" ({len(left)} more to compile: {', '.join(left)})" if left else "")
                )
        total = time.monotonic() - began
        self._announce(f"adaptlab: simulation core ready ({total:.1f} s"
                       + (", compiled: later starts take seconds)" if slow else ")"))  # fmt: skip

    def join(self, timeout: float | None = None) -> None:
        if self._thread is not None:
            self._thread.join(timeout)


def _step_cost(sims: list[Any], block_s: float, blocks: int = 5) -> float:
    """[s per simulated s] wall time to step ``sims`` (a session's runs), compiled, in
    blocks of ``block_s`` simulated seconds: one tick's worth, as a live session steps
    (the per-call overhead counts, as it does live)."""
    began = time.perf_counter()
    for _ in range(blocks):
        for sim in sims:
            sim.step(max(1, round(block_s / sim.dt)))
    return (time.perf_counter() - began) / (blocks * block_s)


def _estimate(system: str | None) -> float:
    return FIRST_COMPILE_S.get(system or "", UNKNOWN_COMPILE_S)
