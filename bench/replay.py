"""What a run file costs: its size per minute of student activity and its replay time.

For every bundled lesson (or those named), a run of ``--seconds`` simulated seconds
(default 60 s) with one control change per ``--every`` seconds (default 2 s: a busy
student) is recorded as a run file (server/runfile.py) and replayed. Printed as JSON
per lesson:

* ``runs``: the lesson's live runs (all are replayed);
* ``file_bytes``: the run file; ``lesson_bytes``: the lesson text it embeds;
  ``bytes_per_minute``: what the events add per minute of activity (compact JSON);
* ``replay_s``: the median wall time of ``replay`` (parse excluded);
  ``ratio_to_plain``: that time over the median time of stepping the same runs for the
  same duration with no changes and nothing kept (measured in the same process, so the
  machine's noise cancels): the cost of the changes and of keeping every signal.

Targets (issue 10): replay of 60 s of paper 000 with three runs <= 0.2 s.

    python bench/replay.py [--seconds 60] [--every 2] [--repeat 3] [LESSON ...]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from adaptlab.server.grading import advance, prepare
from adaptlab.server.lesson import Control, load_lesson
from adaptlab.server.runfile import parse_run_file, record, replay

LESSONS = Path(__file__).resolve().parents[1] / "lessons"


def _values(control: Control) -> list:
    """Two valid values of a control, to alternate between."""
    if control.widget == "toggle":
        return [False, True]
    if control.options:
        return [o.value for o in control.options][:2]
    assert control.min is not None and control.max is not None
    values = [control.min + f * (control.max - control.min) for f in (0.4, 0.6)]
    if control.step:  # a slider's own grid (a whole number of jump nodes)
        values = [control.min + round((v - control.min) / control.step) * control.step
                  for v in values]  # fmt: skip
    return values


def measure(path: Path, seconds: float, every: float, repeat: int) -> dict:
    lesson = load_lesson(path)
    dt = float(lesson.experiment.dt)
    numeric = [c for c in lesson.controls if c.widget in ("slider", "number")]
    controls = numeric or lesson.controls
    events, k, t = [], 0, every
    while t < seconds:
        control = controls[k % len(controls)]
        events.append({"row": round(t / dt), "control": control.id,
                       "value": _values(control)[k % 2]})  # fmt: skip
        k, t = k + 1, t + every
    text = path.read_text()
    run = record(path.stem, text, lesson, until=seconds, events=events)
    parsed = parse_run_file(run.dumps(), path.name)
    replay(parsed)  # the first run of a system loads its compiled kernels: not replay cost
    replay_times, plain_times = [], []
    for _ in range(repeat):
        started = time.perf_counter()
        results = replay(parsed)
        replay_times.append(time.perf_counter() - started)
        sims, page = prepare(lesson, {}, {})
        started = time.perf_counter()
        advance(sims, page, seconds)
        plain_times.append(time.perf_counter() - started)
    size = len(run.dumps().encode())
    lesson_bytes = len(text.encode())
    event_bytes = len(json.dumps(run.to_json()["events"]).encode())
    replay_s = statistics.median(replay_times)
    return {
        "lesson": path.stem,
        "runs": list(results),
        "seconds": seconds,
        "events": len(events),
        "file_bytes": size,
        "lesson_bytes": lesson_bytes,
        "bytes_per_minute": round(event_bytes * 60 / seconds),
        "replay_s": round(replay_s, 4),
        "ratio_to_plain": round(replay_s / statistics.median(plain_times), 2),
        "diverged": [n for n, r in results.items() if r.diverged is not None],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("lessons", nargs="*", type=Path)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--every", type=float, default=2.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    for path in args.lessons or sorted(LESSONS.glob("*.yaml")):
        print(json.dumps(measure(path, args.seconds, args.every, args.repeat)), flush=True)


if __name__ == "__main__":
    main()
