"""How many students a server process can hold: each lesson's cost, and admission.

A session costs CPU in two ways: stepping its simulations (what the scheduler's tick
budget shares out: server/scheduler.py) and building, encoding and sending its frames.
The fair scheduler keeps every session on time while the stepping of all sessions fits
in ``tick_budget`` seconds per second; beyond, *every* session slows down. So a new
session is refused ("the lab is full") when admitting it would push either

1. the stepping of all open sessions, at real time, past ``tick_budget`` [s/s], or
2. the whole CPU of all open sessions past ``capacity`` student equivalents,

while the sessions already open keep real time. Paused sessions count too: their
student will press Play. Those are predictions from each session's cost; what the
process measures overrules them (a machine shared with other programs, a lesson whose
frames cost more than :data:`FRAME_COST_S`): a newcomer is also refused while

3. the scheduler has granted some session less than :data:`REALTIME_FLOOR` of real time
   within the last second (the class is being slowed down already), or
4. the CPU the server's event loop used over the last seconds (``Hub.cpu_share``), plus
   one more session's share of it, exceeds ``capacity``.

Costs are in *student equivalents* (SE): 1 SE = :data:`STUDENT_EQUIVALENT_S` of CPU per
second, what one paper-000 session (p000_jump_nodes) costs in all, measured with
``bench/load.py`` (1.21 cores for 100 students, 2026-12-15). A session's cost is its own
measured stepping time (``Session.cost_per_step``, an EMA) plus :data:`FRAME_COST_S` per
frame; before it has been measured, the mean of the open sessions of its lesson, else
the lesson's stepping measured at start-up (server/warmup.py), else
:data:`UNKNOWN_STEP_COST_S`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from adaptlab.server.session import Session
    from adaptlab.server.settings import Settings

STUDENT_EQUIVALENT_S = 0.0121
"""[CPU s per s] 1 student equivalent: one p000_jump_nodes session in all (bench/load.py:
1.21 cores for 100 students on two workers, 2026-12-15)."""

FRAME_COST_S = 0.0003
"""[CPU s per frame] building, encoding and sending one frame: the p000 session's total
above minus its stepping (about 3 ms/s), over 30 frames per second."""

UNKNOWN_STEP_COST_S = 0.02
"""[CPU s per simulated s] the stepping of a lesson never measured (a guess between the
bundled lessons' 2 and 50 ms)."""


REALTIME_FLOOR = 0.98
"""The least share of real time granted in the last second (``Hub.recent_scale``) below
which nobody more is admitted."""


class LabFullError(RuntimeError):
    """One more session would slow every session down; the message says so kindly."""

    def __init__(self, students: int) -> None:
        super().__init__(
            f"the lab is full: {students} student{'' if students == 1 else 's'} "
            f"{'is' if students == 1 else 'are'} working; try again in a minute, or ask "
            "your instructor"
        )
        self.students = students


class Capacity:
    """Admission for one server process (its sessions, its settings)."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.start_up_step_costs: dict[str, float] = {}
        """[s per simulated s] lesson id -> stepping measured by the warm-up."""

    # -- costs [CPU s per s, at real time] ------------------------------------------------
    def step_cost(self, lesson_id: str, sessions: Iterable[Session]) -> float:
        """Stepping of a new session of ``lesson_id``."""
        same = (_measured(s) for s in sessions if s.page.lesson_id == lesson_id)
        measured = [m for m in same if m is not None]
        if measured:
            return sum(measured) / len(measured)
        return self.start_up_step_costs.get(lesson_id, UNKNOWN_STEP_COST_S)

    def session_step_cost(self, session: Session, sessions: Iterable[Session]) -> float:
        own = _measured(session)
        return own if own is not None else self.step_cost(session.page.lesson_id, sessions)

    def frame_cost(self) -> float:
        return FRAME_COST_S * self.settings.frame_hz

    def capacity_se(self) -> float:
        """Student equivalents this process admits."""
        return self.settings.capacity

    # -- admission --------------------------------------------------------------------------
    def admit(
        self,
        lesson_id: str,
        sessions: Mapping[str, Session],
        opening: list[float],
        realtime_share: float = 1.0,
        cpu_share: float | None = None,
    ) -> float:
        """The stepping cost [s/s] a new session of ``lesson_id`` reserves; raises
        LabFullError if it does not fit beside ``sessions`` and the sessions being opened
        right now (``opening``: their reserved stepping costs), given the least share of
        real time granted in the last second and the CPU [cores] the process measured
        (None: not yet)."""
        open_ = list(sessions.values())
        students = len(open_) + len(opening)
        new = self.step_cost(lesson_id, open_)
        if not self.settings.admission:
            return new
        steps = [self.session_step_cost(s, open_) for s in open_] + opening + [new]
        stepping = sum(steps)
        total_se = (stepping + len(steps) * self.frame_cost()) / STUDENT_EQUIVALENT_S
        if stepping > self.settings.tick_budget or total_se > self.capacity_se():
            raise LabFullError(students)
        if students and realtime_share < REALTIME_FLOOR:
            raise LabFullError(students)
        if students and cpu_share is not None:
            each = max(cpu_share / students, new + self.frame_cost())
            if (cpu_share + each) / STUDENT_EQUIVALENT_S > self.capacity_se():
                raise LabFullError(students)
        return new

    def status(self, sessions: Mapping[str, Session]) -> dict[str, Any]:
        """For /api/status: capacity and load in student equivalents, per-lesson costs."""
        open_ = list(sessions.values())
        stepping = sum(self.session_step_cost(s, open_) for s in open_)
        frames = len(open_) * self.frame_cost()
        lessons = set(self.start_up_step_costs) | {s.page.lesson_id for s in open_}
        return {
            "capacity_se": self.capacity_se(),
            "used_se": round((stepping + frames) / STUDENT_EQUIVALENT_S, 2),
            "stepping_share": round(stepping / self.settings.tick_budget, 3),
            "lesson_se": {
                lesson: round((self.step_cost(lesson, open_) + self.frame_cost())
                              / STUDENT_EQUIVALENT_S, 2)
                for lesson in sorted(lessons)
            },  # fmt: skip
        }


def _measured(session: Session) -> float | None:
    """[s per simulated s] the session's own stepping cost, once measured."""
    return session.cost_per_step / session.dt if session.cost_per_step > 0 else None
