"""Regenerate the golden rollouts: ``python -m tests.golden.make_golden``.

For every bundled lesson and every controller of its experiment (not only the compared
ones) the first 2 s are run headless at the lesson's dt and seed, and every signal is
kept at 20 evenly spaced rows (every ``duration / dt / 20``-th step). The file
``rollouts.json`` stores them with ``repr`` floats, so a reload is exact.

``tests/golden/test_golden.py`` compares the current code against it to 1e-12.
Regenerate only in a commit that says why the numbers changed.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from adaptlab.server.headless import run_headless
from adaptlab.server.lesson import load_lesson

HERE = Path(__file__).resolve().parent
LESSONS = HERE.parents[1] / "lessons"
GOLDEN = HERE / "rollouts.json"
DURATION = 2.0  # [s] simulated per rollout
ROWS = 20  # rows kept per rollout


def rollouts() -> dict[str, dict[str, dict[str, list]]]:
    """{lesson id: {controller: {"t": [...], signal: [[row]...]}}} for every lesson."""
    out: dict[str, dict[str, dict[str, list]]] = {}
    for path in sorted(LESSONS.glob("*.yaml")):
        lesson = load_lesson(path)
        runs: dict[str, dict[str, list]] = {}
        for name, res in run_headless(lesson.experiment, duration=DURATION).items():
            n = len(res.t)
            keep = np.unique(np.linspace(0, n - 1, ROWS).round().astype(int))
            runs[name] = {"t": res.t[keep].tolist()}
            for sig, arr in res.signals.items():
                if sig != "t":
                    runs[name][sig] = arr[keep].tolist()
        out[path.stem] = runs
    return out


def main() -> None:
    GOLDEN.write_text(json.dumps(rollouts(), indent=0, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN.relative_to(HERE.parents[1])}")


if __name__ == "__main__":
    main()
