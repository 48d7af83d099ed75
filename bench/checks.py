"""What the exercises cost a session: history memory and the time of one goal check.

For every bundled lesson with goals, the session's check history
(server/history.py) is filled by a real headless run of ``--seconds`` simulated seconds
(default 60 s, the issue's figure), then every goal of the lesson is evaluated
``--repeat`` times on it. Printed as JSON per lesson:

* ``history_bytes``: the preallocated history (its bound: HISTORY_S of samples);
  ``bytes_at_60s``: what 60 s of samples occupy (rows x columns x 8 B);
* ``check_ms_best`` / ``check_ms_median``: one evaluation of the lesson's most
  expensive goal over the whole history;
* ``ratio_to_step_ms``: that median divided by the median wall time of stepping the
  lesson's runs for one 30 Hz frame (measured in the same run: the machine's noise
  cancels), i.e. how many frames of stepping one check costs.

Targets (issue 9): one check over 60 s of history <= 5 ms; history <= 2 MB per session
at 60 s.

    python bench/checks.py [--seconds 60] [--repeat 50] [--lessons lessons]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from adaptlab.server.check_language import compile_check
from adaptlab.server.grading import RunData, control_values, headless_history, namespace
from adaptlab.server.lesson import load_lesson
from adaptlab.server.simulations import build_simulations
from adaptlab.server.tasks import GoalTask, lesson_tasks

FRAME_HZ = 30.0


def step_ms(lesson, frames: int = 60) -> float:
    """Median wall time [ms] of one frame's worth of steps of all the lesson's runs."""
    sims = build_simulations(lesson.experiment, lesson.runs)
    dt = next(iter(sims.values())).dt
    n = max(1, round(1.0 / (FRAME_HZ * dt)))
    for sim in sims.values():
        sim.step(n)  # load the compiled core
    times = []
    for _ in range(frames):
        started = time.perf_counter()
        for sim in sims.values():
            sim.step(n)
        times.append(1e3 * (time.perf_counter() - started))
    return statistics.median(times)


def measure(path: Path, seconds: float, repeat: int) -> dict | None:
    lesson = load_lesson(path)
    goals = [t for t in lesson_tasks(lesson) if isinstance(t, GoalTask)]
    if not goals:
        return None
    probe = build_simulations(lesson.experiment, lesson.runs)
    checks = [compile_check(t.check, namespace(lesson, probe, t.run)) for t in goals]
    needs = {need for check in checks for need in check.needs}
    run = headless_history(lesson, variant={}, initial={}, needs=needs, until=seconds)
    history = run.history
    data = RunData(
        history, run.rows * next(iter(run.sims.values())).dt, float(lesson.experiment.duration),
        control_values(run.page), run.sims, lesson.runs[0],
    )  # fmt: skip
    worst: list[float] = []
    for check in checks:
        times = []
        for _ in range(repeat):
            started = time.perf_counter()
            check.evaluate(data)
            times.append(1e3 * (time.perf_counter() - started))
        if not worst or statistics.median(times) > statistics.median(worst):
            worst = times
    frame = step_ms(lesson)
    columns = 1 + len(history.needs)
    return {
        "lesson": path.stem,
        "goals": len(goals),
        "history_columns": columns,
        "history_samples": history.size,
        "history_bytes": history.nbytes,
        "bytes_at_60s": int(60.0 / (history.decimation * data.now / run.rows) * columns * 8)
        if run.rows
        else 0,
        "check_ms_best": round(min(worst), 3),
        "check_ms_median": round(statistics.median(worst), 3),
        "step_ms_per_frame": round(frame, 3),
        "ratio_to_step_ms": round(statistics.median(worst) / frame, 3) if frame else None,
        "diverged": run.diverged,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--repeat", type=int, default=50)
    parser.add_argument("--lessons", type=Path, default=Path(__file__).parents[1] / "lessons")
    args = parser.parse_args()
    for path in sorted(args.lessons.glob("*.yaml")):
        result = measure(path, args.seconds, args.repeat)
        if result is not None:
            print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
