"""server/warmup.py: the first load of the compiled core, system by system, on a thread.

The builder is the real one (server/simulations.py), held at a gate per system so the
test decides when each "compile" ends; the websocket side of it (a page that waits sees
``preparing``, then its hello) is tests/browser/test_first_start.py.
"""

from __future__ import annotations

import asyncio
import threading

from adaptlab.server.lesson import load_lesson
from adaptlab.server.simulations import build_simulations
from adaptlab.server.warmup import FIRST_COMPILE_S, WarmUp
from tests.conftest import LESSONS


def gated_build(gates: dict[str, threading.Event], order: list[str]):
    def build(experiment, names):
        if not order or order[-1] != experiment.system:
            order.append(experiment.system)
        assert gates[experiment.system].wait(20), f"{experiment.system} never let go"
        return build_simulations(experiment, names)

    return build


def test_systems_load_in_order_a_waiting_page_jumps_the_queue_and_progress_is_printed():
    lessons = {name: load_lesson(LESSONS / f"{name}.yaml")
               for name in ("p000_step", "p002_step", "p004_push", "p000_pid")}  # fmt: skip
    gates = {s: threading.Event() for s in ("two_link_arm", "flexible_link", "mobile_manipulator")}
    order: list[str] = []
    lines: list[str] = []
    warmup = WarmUp(gated_build(gates, order), announce=lines.append)
    warmup.start(lessons)
    assert warmup.pending() == ["two_link_arm", "flexible_link", "mobile_manipulator"]
    assert not warmup.is_ready("two_link_arm") and warmup.is_ready("unknown_system")

    # A page of paper 004 waits: its system comes right after the one compiling now.
    warmup.request("mobile_manipulator")
    assert warmup.pending() == ["two_link_arm", "mobile_manipulator", "flexible_link"]
    left = warmup.seconds_left("mobile_manipulator")
    assert FIRST_COMPILE_S["mobile_manipulator"] <= left
    assert left <= FIRST_COMPILE_S["mobile_manipulator"] + FIRST_COMPILE_S["two_link_arm"]
    # Held over a second, as a real compile: from then on each system gets its line.
    assert asyncio.run(warmup.wait("mobile_manipulator", timeout=1.2)) is False

    gates["two_link_arm"].set()
    gates["mobile_manipulator"].set()
    assert asyncio.run(warmup.wait("mobile_manipulator", timeout=60)) is True
    assert warmup.seconds_left("mobile_manipulator") == 0.0
    assert warmup.is_ready("two_link_arm") and not warmup.is_ready("flexible_link")
    gates["flexible_link"].set()
    warmup.join(60)
    assert warmup.pending() == []
    assert order == ["two_link_arm", "mobile_manipulator", "flexible_link"]
    # Both p000 lessons were warmed before two_link_arm counted as ready (one entry).
    assert [line.split(":")[2].split()[0] for line in lines[:3]] == order
    assert lines[-1].startswith("adaptlab: simulation core ready (")
    # Each lesson's stepping was measured for admission (server/capacity.py): the
    # mobile manipulator costs more per simulated second than the two-link arm.
    costs = warmup.step_costs
    assert set(costs) == set(lessons) and all(cost > 0 for cost in costs.values())
    assert costs["p004_push"] > 2 * costs["p000_step"]


def test_a_lesson_that_fails_to_warm_up_does_not_hold_its_system_back():
    lesson = load_lesson(LESSONS / "p000_step.yaml")

    def failing(experiment, names):
        raise RuntimeError("a kernel that does not compile")

    warmup = WarmUp(failing, announce=lambda line: None)
    warmup.start({"p000_step": lesson})
    warmup.join(30)
    assert warmup.is_ready("two_link_arm") and warmup.pending() == []
