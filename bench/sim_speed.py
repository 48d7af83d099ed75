"""Speed of the paper-000 closed loop against two baselines, measured in one run.

    python bench/sim_speed.py [--duration 10] [--ivp-eps 1e-2]

Runs the 10 s step experiment at 1 kHz for PD, the standard NN and the augmented NN
with (a) our compiled simulator, (b) scipy solve_ivp (RK45) on the same closed loop with
friction smoothed by tanh(v/eps) (the exact set-valued friction cannot be integrated by
an ODE solver), (c) the plain per-step numpy loop of sim/systems/arm_friction_numpy.py.
Prints JSON with wall times [s] and ratios.  Also: the time a fresh process with a warm
compile cache needs until its first step, and the first-ever compile time (a fresh
process with an empty NUMBA_CACHE_DIR).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

from adaptlab.sim.simulate import run  # noqa: E402
from adaptlab.sim.systems.arm_friction import ArmFrictionSimulation  # noqa: E402
from adaptlab.sim.systems.arm_friction_numpy import run_numpy_loop, smoothed_rhs  # noqa: E402

CONTROLLERS = {"pd": ("pd", 0), "standard_nn": ("nn", 0), "augmented_nn": ("nn", 3)}

READY_SNIPPET = """
import time; t0 = time.perf_counter()
from adaptlab.sim.systems.arm_friction import ArmFrictionSimulation
s = ArmFrictionSimulation("augmented_nn"); s.step(1)
print(time.perf_counter() - t0)
"""


def _make(name):
    kind, nodes = CONTROLLERS[name]
    values = {} if kind == "pd" else {"controller.jump_nodes": nodes,
                                      "controller.fast_bias": nodes > 0}  # fmt: skip
    return ArmFrictionSimulation(name, controller=kind, values=values)


def _best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def _fresh_process(env_extra):
    env = dict(os.environ, **env_extra)
    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-c", READY_SNIPPET],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return float(out.stdout.strip()), time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--ivp-eps", type=float, default=1e-2, help="tanh smoothing [rad/s]")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()

    with tempfile.TemporaryDirectory() as cache:
        first_compile, _ = _fresh_process({"NUMBA_CACHE_DIR": cache})
    run(_make("augmented_nn"), 0.01)  # make sure this process's cache is warm
    warm_ready, warm_wall = _fresh_process({})

    report = {
        "duration_s": args.duration,
        "dt_s": 1e-3,
        "ivp_eps": args.ivp_eps,
        "first_compile_s": first_compile,
        "warm_start_ready_s": warm_ready,
        "warm_start_process_wall_s": warm_wall,
        "controllers": {},
    }
    for name in CONTROLLERS:
        ours = _best_of(lambda n=name: run(_make(n), args.duration), args.repeats)
        numpy_loop = _best_of(lambda n=name: run_numpy_loop(_make(n), args.duration), 1)
        f, y0 = smoothed_rhs(_make(name), args.ivp_eps)
        t0 = time.perf_counter()
        sol = solve_ivp(
            f,
            (0.0, args.duration),
            y0,
            method="RK45",
            t_eval=np.arange(0, args.duration, 1e-3),
            rtol=1e-6,
            atol=1e-8,
        )
        ivp = time.perf_counter() - t0
        report["controllers"][name] = {
            "ours_s": ours,
            "numpy_loop_s": numpy_loop,
            "solve_ivp_s": ivp,
            "solve_ivp_status": sol.message,
            "solve_ivp_rhs_evaluations": int(sol.nfev),
            "speedup_vs_solve_ivp": ivp / ours,
            "speedup_vs_numpy_loop": numpy_loop / ours,
        }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
