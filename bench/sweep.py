"""Runs per second of ``adaptlab sweep``: one process, a local pool, a local Ray instance.

    python bench/sweep.py [--runs 200] [--workers 2]

The sweep is the paper-000 step lesson (lessons/p000_step.yaml: the 1 rad step of
Figs. 7.2-7.4, 10 s at 1 kHz, PD, standard NN and augmented NN side by side), one run
per seed, metric ``rms(run.augmented_nn.e[1], last=2 s)``. Measured in the same run:

* ``single``: every point in this process (``--workers 1``), kernels already warm;
* ``pool``: a ``ProcessPoolExecutor`` of ``--workers`` processes, its start-up (the
  forkserver, each worker loading the lesson and warming the kernels) included, as each
  ``adaptlab sweep`` pays it; ``pool_after_start``: a second pool (the forkserver already
  running) less the time of a pool of one point per worker (its start-up and one run);
* ``ray``: a local Ray instance of ``--workers`` CPUs; ``ray.init`` is timed apart
  (``ray_start_s``: a cluster is started once), the first sweep includes its workers'
  imports (``ray``), a second sweep on the same workers shows the steady rate
  (``ray_warm``).

Prints JSON (rates [runs/s], ratios against ``single``, times [s]) and one line for
people. The three must give the same metric values: the script fails otherwise.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from adaptlab.server.sweep import Progress, load, plan_sweep, run_sweep  # noqa: E402

LESSON = ROOT / "lessons" / "p000_step.yaml"
METRIC = "rms(run.augmented_nn.e[1], last=2 s)"


class _Quiet:
    """A stream for the sweeps' progress lines (the benchmark prints its own)."""

    def write(self, text: str) -> int:
        return len(text)

    def flush(self) -> None:
        pass


def _timed(sweep, **kwargs):
    start = time.perf_counter()
    results = run_sweep(sweep, progress=Progress(sweep.size, _Quiet()), **kwargs)
    return time.perf_counter() - start, results


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200, help="points (seeds 0..runs-1)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()

    sweep = plan_sweep(LESSON, [f"seed=0..{args.runs - 1}"], [METRIC])
    load(sweep.lesson_text, sweep.file)  # warm this process's kernels before timing
    single_s, single = _timed(sweep, workers=1)
    pool_s, pool = _timed(sweep, workers=args.workers)  # starts the forkserver too
    # A pool of one point per worker is its start-up and one run each: what a second big
    # pool (the forkserver now running) is left with after subtracting it.
    small = plan_sweep(LESSON, [f"seed=0..{args.workers - 1}"], [METRIC])
    pool_start_s, _ = _timed(small, workers=args.workers)
    pool_again_s, _ = _timed(sweep, workers=args.workers)

    import ray

    start = time.perf_counter()
    ray.init(num_cpus=args.workers, include_dashboard=False, logging_level=logging.WARNING)
    ray_start_s = time.perf_counter() - start
    try:
        ray_s, on_ray = _timed(sweep, workers=args.workers, ray_address="local")
        ray_warm_s, on_ray_warm = _timed(sweep, workers=args.workers, ray_address="local")
    finally:
        ray.shutdown()

    reference = [r["metrics"] for r in single]
    for name, results in (("pool", pool), ("ray", on_ray), ("ray_warm", on_ray_warm)):
        if [r["metrics"] for r in results] != reference:
            raise SystemExit(f"{name}: the metric values differ from the single process's")
    n = args.runs
    rate = {"single": n / single_s, "pool": n / pool_s,
            "pool_after_start": (n - args.workers) / max(pool_again_s - pool_start_s, 1e-9),
            "ray": n / ray_s, "ray_warm": n / ray_warm_s}  # fmt: skip
    mean_run = {name: round(sum(r["wall_s"] for r in results) / n, 4)
                for name, results in (("single", single), ("pool", pool), ("ray", on_ray),
                                      ("ray_warm", on_ray_warm))}  # fmt: skip
    report = {
        "lesson": "p000_step",
        "simulated_s": sweep.duration,
        "dt_s": float(load(sweep.lesson_text).lesson.experiment.dt),
        "runs": n,
        "workers": args.workers,
        "cpu_count": os.cpu_count(),
        "runs_per_s": {k: round(v, 2) for k, v in rate.items()},
        "ratio_to_single": {k: round(v / rate["single"], 2) for k, v in rate.items()},
        "seconds": {"single": round(single_s, 2), "pool": round(pool_s, 2),
                    "pool_again": round(pool_again_s, 2),
                    "pool_start_and_one_run": round(pool_start_s, 2),
                    "ray": round(ray_s, 2), "ray_warm": round(ray_warm_s, 2),
                    "ray_start": round(ray_start_s, 2)},  # fmt: skip
        "mean_run_wall_s": mean_run,
        "load_average_1min": round(os.getloadavg()[0], 2),
    }
    print(json.dumps(report, indent=2))
    print(f"{n} runs of p000_step ({sweep.duration:g} s at 1 kHz, three controllers): "
          f"single {rate['single']:.1f} runs/s; pool of {args.workers} "
          f"{rate['pool']:.1f} ({rate['pool'] / rate['single']:.2f}x, "
          f"{rate['pool_after_start'] / rate['single']:.2f}x after its start-up); Ray local "
          f"{rate['ray']:.1f} ({rate['ray'] / rate['single']:.2f}x), warm "
          f"{rate['ray_warm']:.1f} ({rate['ray_warm'] / rate['single']:.2f}x); "
          f"ray.init {ray_start_s:.1f} s")  # fmt: skip


if __name__ == "__main__":
    main()
