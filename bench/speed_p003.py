"""Speed of the paper-003 closed loop (DD arm, 24 s, Ts = 1 ms, 4 plant substeps).

    python bench/speed_p003.py [--duration 24] [--baseline-duration 0.5] [--repeats 3]

(a) our compiled kernel: the full headless 24 s run of each controller (CT, FLS, SM-NN),
    fresh Simulation each time, best of ``repeats``, after one warm-up (compile cache);
(b) the same closed loop as a plain per-step Python/numpy loop: the identical code run
    with NUMBA_DISABLE_JIT=1 in a child process, for ``baseline-duration`` seconds of
    simulated time, scaled to the full duration (it would take minutes otherwise).
Prints JSON: wall times [s], the real-time factor and the ratio (b) / (a).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from adaptlab.sim.simulate import run  # noqa: E402
from adaptlab.sim.systems.dd_arm import DDArmSimulation  # noqa: E402

KINDS = ("ct", "fls", "smnn")

CHILD = """
import sys, time
sys.path.insert(0, {root!r})
from adaptlab.sim.simulate import run
from adaptlab.sim.systems.dd_arm import DDArmSimulation
s = DDArmSimulation({kind!r}, {kind!r})
t0 = time.perf_counter(); run(s, {dur!r}); print(time.perf_counter() - t0)
"""


def _best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--duration", type=float, default=24.0)
    ap.add_argument("--baseline-duration", type=float, default=0.5)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    out = {"duration_s": a.duration, "controller_rate_hz": 1000, "plant_substeps": 4}
    for kind in KINDS:
        run(DDArmSimulation(kind, kind), 0.01)  # warm-up
        wall = _best_of(
            lambda k=kind: run(DDArmSimulation(k, k), a.duration),
            a.repeats,
        )
        env = dict(os.environ, NUMBA_DISABLE_JIT="1")
        code = CHILD.format(root=str(ROOT), kind=kind, dur=a.baseline_duration)
        res = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        )
        py = float(res.stdout.strip().splitlines()[-1]) * a.duration / a.baseline_duration
        out[kind] = {
            "compiled_wall_s": round(wall, 4),
            "real_time_factor": round(a.duration / wall, 1),
            "python_loop_wall_s_extrapolated": round(py, 2),
            "ratio_python_over_compiled": round(py / wall, 1),
        }
    out["all_three_compiled_wall_s"] = round(sum(out[k]["compiled_wall_s"] for k in KINDS), 4)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
