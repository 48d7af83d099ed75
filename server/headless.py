"""Headless runs of a lesson's experiment: batch runs, their summaries, CSV/JSON export.

Used by ``adaptlab run`` (server/cli.py) and ``GET /api/lessons/{id}/run``
(server/app.py); both write the one CSV layout below. The live sessions do not come
here: they step their simulations themselves (server/session.py).

CSV layout
----------
A header row, then one row per time step (every step, or every ``every``-th for a
download at a lower sample rate)::

    t [s],pd.q[0] [rad],pd.q[1] [rad],...,pd.norm_W1,...,augmented_nn.q[0] [rad],...

* The first column is the time ``t [s]``, shared by every run (the runs of one
  experiment have one ``dt`` and all start at t = 0).
* Then, run after run and signal after signal in the simulation's column order (its
  ``t`` left out), one column per signal column, named ``<run>.<signal>[<i>] [<unit>]``:
  ``[<i>]`` (0-based) only for a signal wider than one column, `` [<unit>]`` (SI, as the
  simulation declares it) only for a signal that has a unit.
* Numbers are written with ``repr(float)``, so they read back exactly. A run that
  stopped early (it diverged) leaves its cells blank after its last step.

JSON: ``adaptlab run --out FILE.json`` writes ``{run: {"units": {signal: unit},
signal: (T, width) nested lists}}``; the download writes :meth:`SampledRun.to_json`.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from adaptlab.server.simulations import build_simulations
from adaptlab.sim.simulate import Result, Simulation, run

if TYPE_CHECKING:
    from adaptlab.server.systems import Experiment


def run_headless(
    experiment: Experiment, names: list[str] | None = None, duration: float | None = None
) -> dict[str, Result]:
    """Batch-run every (or the named) controller for ``duration`` s (default the lesson's)."""
    sims = build_simulations(experiment, names)
    T = experiment.duration if duration is None else duration
    return {n: run(s, T) for n, s in sims.items()}


def summarize(result: Result, tail: float = 2.0) -> dict[str, Any]:
    """The JSON summary of one run: RMS error over the run and the last ``tail`` s,
    final error and peak |tau|, per joint."""
    e = result.signals["e"]
    tau = result.signals["tau"]
    dt = float(result.t[1] - result.t[0]) if len(result.t) > 1 else 0.0
    n_tail = max(1, int(round(tail / dt))) if dt > 0 else len(e)
    out = {
        "controller": result.name,
        "duration_s": float(result.t[-1] + dt) if len(result.t) else 0.0,
        "rms_error": np.sqrt(np.mean(e**2, axis=0)).tolist() if len(e) else [],
        f"rms_error_last_{tail:g}s": np.sqrt(np.mean(e[-n_tail:] ** 2, axis=0)).tolist()
        if len(e)
        else [],
        "final_error": e[-1].tolist() if len(e) else [],
        "max_abs_tau": np.max(np.abs(tau), axis=0).tolist() if len(tau) else [],
        "diverged": None
        if result.diverged is None
        else {
            "t": result.diverged.t,
            "message": result.diverged.message,
            "advice": result.diverged.advice,
        },
    }
    return out


# ---------------------------------------------------------------------------------------
# Export
# ---------------------------------------------------------------------------------------


def signals_csv(results: Mapping[str, Result]) -> str:
    """Every signal of every run as CSV text, in the layout of the module docstring."""
    longest = max(results.values(), key=lambda r: len(r.t), default=None)
    t = np.empty(0) if longest is None else longest.t
    for name, result in results.items():
        if not np.array_equal(result.t, t[: len(result.t)]):
            raise ValueError(f"run {name!r} has other time steps than the others")
    header = ["t [s]"]
    columns = [t]
    for name, result in results.items():
        for signal, values in result.signals.items():
            if signal == "t":
                continue
            unit = f" [{result.units[signal]}]" if result.units.get(signal) else ""
            for i in range(values.shape[1]):
                index = f"[{i}]" if values.shape[1] > 1 else ""
                header.append(f"{name}.{signal}{index}{unit}")
                columns.append(values[:, i])
    out = io.StringIO()
    writer = csv.writer(out)
    writer.writerow(header)
    lists: list[list[float]] = [c.tolist() for c in columns]
    for k in range(len(t)):
        writer.writerow([repr(c[k]) if k < len(c) else "" for c in lists])
    return out.getvalue()


def write_signals(results: Mapping[str, Result], out: Path) -> None:
    """Every signal of every run to ``out``: JSON {run: {"units": ..., signal: (T, w)
    lists}} for a ``.json`` name, otherwise the CSV of the module docstring."""
    if out.suffix == ".json":
        payload = {
            name: {"units": r.units, **{k: v.tolist() for k, v in r.signals.items()}}
            for name, r in results.items()
        }
        out.write_text(json.dumps(payload))
        return
    with out.open("w", newline="") as fh:
        fh.write(signals_csv(results))


@dataclass(frozen=True)
class SampledRun:
    """One controller run headless from t = 0 and sampled for download."""

    lesson: str
    controller: str
    sim: Simulation
    result: Result  # every ``every``-th step, cut before the first non-finite row
    duration: float  # [s] asked for
    every: int  # steps between two samples

    @classmethod
    def run(
        cls,
        lesson_id: str,
        experiment: Experiment,
        controller: str,
        duration: float,
        sample_hz: float,
    ) -> SampledRun:
        """Run ``controller`` for ``duration`` [s]; signals every ``1/sample_hz`` [s] (at
        most every step). Non-finite rows (a divergence) are cut."""
        sim = build_simulations(experiment, [controller])[controller]
        result = run(sim, duration)
        every = max(1, round(1.0 / (sample_hz * sim.dt)))
        blocks = {name: np.asarray(v)[::every] for name, v in result.signals.items()}
        t = np.asarray(result.t)[::every]
        finite = np.ones(t.shape[0], dtype=bool)
        for block in blocks.values():
            finite &= np.isfinite(block).all(axis=1)
        keep = int(np.argmin(finite)) if not finite.all() else t.shape[0]
        sampled = Result(
            name=result.name,
            t=np.ascontiguousarray(t[:keep]),
            signals={name: np.ascontiguousarray(block[:keep]) for name, block in blocks.items()},
            diverged=result.diverged,
            units=result.units,
        )
        return cls(lesson_id, controller, sim, sampled, duration, every)

    def to_json(self) -> dict[str, Any]:
        """{lesson, controller, dt, sample_dt, duration, t, signals: {name: {unit, labels,
        values (T, width)}}, diverged}; arrays stay numpy (protocol.finite_json)."""
        sim, diverged = self.sim, self.result.diverged
        return {
            "lesson": self.lesson,
            "controller": self.controller,
            "dt": sim.dt,
            "sample_dt": self.every * sim.dt,
            "duration": self.duration,
            "t": self.result.t,
            "signals": {
                name: {
                    "unit": sim.signals[name].unit,
                    "labels": list(sim.signals[name].labels),
                    "values": values,
                }
                for name, values in self.result.signals.items()
                if name != "t"
            },
            "diverged": None
            if diverged is None
            else {"t": float(diverged.t), "message": diverged.message, "advice": diverged.advice},
        }

    def to_csv(self) -> str:
        """The CSV of the module docstring, for this one run."""
        return signals_csv({self.controller: self.result})
