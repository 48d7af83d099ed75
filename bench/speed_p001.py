"""Speed of the paper-001 closed loop (unicycle, figure eight, 150 s), measured in one run.

    python bench/speed_p001.py [--duration 150] [--repeats 5]

For FLC, Martins and ANSMC: (a) our compiled kernel at the spec's dt = 0.01 s and at the
lessons' dt = 1 ms, best of ``repeats``; (b) the *same* closed-loop code run as a plain
per-step Python/numpy loop: every numba function of the loop is swapped for its
``py_func`` (so the baseline computes exactly what the kernel computes, step by step, in
CPython).  Prints JSON with wall times [s] and ratios, and the first-ever compile time
(a fresh process with an empty NUMBA_CACHE_DIR).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
from numba.core.registry import CPUDispatcher  # noqa: E402

import adaptlab.sim.approximators.rbf as rbf_mod  # noqa: E402
import adaptlab.sim.controllers.unicycle_control as ctrl_mod  # noqa: E402
import adaptlab.sim.plants.unicycle as plant_mod  # noqa: E402
import adaptlab.sim.systems.unicycle as sys_mod  # noqa: E402
from adaptlab.sim.simulate import run  # noqa: E402
from adaptlab.sim.systems.unicycle import UnicycleSimulation  # noqa: E402

READY_SNIPPET = """
import time; t0 = time.perf_counter()
from adaptlab.sim.systems.unicycle import UnicycleSimulation
s = UnicycleSimulation("ansmc", controller="ansmc"); s.step(1)
print(time.perf_counter() - t0)
"""


@contextmanager
def interpreted():
    """Swap every compiled function of the loop for its pure-Python original."""
    saved = []
    for mod in (sys_mod, plant_mod, ctrl_mod, rbf_mod):
        for name, obj in list(vars(mod).items()):
            if isinstance(obj, CPUDispatcher):
                saved.append((mod, name, obj))
                setattr(mod, name, obj.py_func)
    try:
        yield
    finally:
        for mod, name, obj in saved:
            setattr(mod, name, obj)


def _make(kind, dt=0.01):
    return UnicycleSimulation(kind, controller=kind, dt=dt)


def _best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def _first_compile() -> float:
    with tempfile.TemporaryDirectory() as cache:
        out = subprocess.run(
            [sys.executable, "-c", READY_SNIPPET],
            cwd=ROOT,
            env=dict(os.environ, NUMBA_CACHE_DIR=cache),
            capture_output=True,
            text=True,
            check=True,
        )
    return float(out.stdout.strip())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=150.0)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    T = args.duration
    run(_make("ansmc"), 0.1)  # compile (or load the cache) outside the timings
    report = {"duration_s": T, "dt_s": 0.01, "Ts_s": 0.1, "first_compile_s": _first_compile()}
    report["controllers"] = {}
    for kind in ("flc", "martins", "ansmc"):
        ours, res = _best_of(lambda k=kind: run(_make(k), T), args.repeats)
        ours_1ms, _ = _best_of(lambda k=kind: run(_make(k, 1e-3), T), args.repeats)
        with interpreted():
            loop, res_py = _best_of(lambda k=kind: run(_make(k), T), 1)
        same = float(np.max(np.abs(res.signals["pose"] - res_py.signals["pose"])))
        report["controllers"][kind] = {
            "ours_s": ours,
            "ours_dt_1ms_s": ours_1ms,
            "python_loop_s": loop,
            "speedup_vs_python_loop": loop / ours,
            "max_pose_difference_m": same,
            "mean_error_norm_m": float(res.signals["e_norm"].mean()),
        }
    total = sum(c["ours_s"] for c in report["controllers"].values())
    report["all_three_150s_s"] = total
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
