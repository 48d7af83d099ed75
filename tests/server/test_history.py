"""The check history of a session: decimated, bounded, reused across resets."""

from __future__ import annotations

import numpy as np

from adaptlab.server.check_language import Namespace, SignalInfo, compile_check
from adaptlab.server.grading import RunData
from adaptlab.server.history import History
from adaptlab.server.lesson import load_lesson
from adaptlab.server.simulations import build_simulations
from tests.conftest import LESSONS


def _sims():
    lesson = load_lesson(LESSONS / "p000_jump_or_rate.yaml")
    return lesson, build_simulations(lesson.experiment, lesson.runs)


def _blocks(sims, first_row: int, n: int) -> dict[str, np.ndarray]:
    """Synthetic step blocks: t in column 0, e[1] = the step index (to check decimation)."""
    out = {}
    for run, sim in sims.items():
        block = np.zeros((n, sim.n_columns))
        rows = first_row + np.arange(n)
        block[:, 0] = rows * sim.dt
        block[:, sim.signals["e"].start + 1] = rows
        out[run] = block
    return out


def test_it_keeps_every_decimated_row_of_only_the_columns_asked_for() -> None:
    _, sims = _sims()
    history = History([("augmented_nn", "e", 1)], sims, decimation=5, capacity=1000)
    history.record(_blocks(sims, 0, 33), 0, 33)
    history.record(_blocks(sims, 33, 33), 33, 30)  # k < n: a run that diverged mid-block
    t, x = history.series("augmented_nn", "e", 1)
    assert x.tolist() == list(range(0, 63, 5))
    assert np.allclose(t, x * 0.001)
    assert history.nbytes == 1000 * 2 * 8


def test_memory_is_bounded_and_the_oldest_samples_go_first() -> None:
    _, sims = _sims()
    history = History([("augmented_nn", "e", 1)], sims, decimation=1, capacity=100)
    for start in range(0, 10_000, 50):
        history.record(_blocks(sims, start, 50), start, 50)
    t, x = history.series("augmented_nn", "e", 1)
    assert history.size <= 100 and x[-1] == 9_999
    assert np.all(np.diff(x) == 1) and history.dropped_before == t[0]
    history.clear()
    assert history.size == 0 and history.nbytes == 100 * 2 * 8  # reused, not regrown


def test_a_window_older_than_the_history_is_not_measured_as_a_partial_one() -> None:
    lesson, sims = _sims()
    history = History([("augmented_nn", "e", 1)], sims, decimation=1, capacity=100)
    for start in range(0, 1000, 50):
        history.record(_blocks(sims, start, 50), start, 50)
    namespace = Namespace(
        runs={"augmented_nn": {"e": SignalInfo(2, "rad")}},
        default_run="augmented_nn",
        controls={},
        params={},
    )
    data = RunData(history, 1.0, 10.0, {}, sims, "augmented_nn")
    old = compile_check("max(e[1], start=0.5 s, end=1 s) > 0", namespace).evaluate(data)
    assert old.passed is False and "only the samples from 0.90 s on are kept" in old.describe()
    recent = compile_check("max(e[1], last=0.05 s) > 990", namespace).evaluate(data)
    assert recent.passed is True
