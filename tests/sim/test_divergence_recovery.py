"""A diverged run always recovers after a reset, and its stop names what to bring back.

For every system, runs of the bundled lessons are driven to a stop by pushing settings
to their table's bound (or past what the loop stands), then:

* restored to the lesson's values and reset, they replay a freshly built simulation bit
  for bit, every signal for 5 s, and hold the same state (every array: filters, weights,
  integrators, the previous samples of the backward differences, parameter vectors);
* reset without restoring, they replay a simulation built from the lesson file holding
  the changed values, up to and including the same stop;
* the stop implicates the settings that caused it (``Simulation.culprits``).

A parameter changed in the middle of a run, then a reset, gives the run a lesson holding
that value gives, for every live parameter of every controller kind (the initial state
is the lesson's, whatever was measured or drawn before).

The simulations are the real ones, built from the real lesson files.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
import yaml

from adaptlab.server.lesson import load_lesson, parse_lesson
from adaptlab.server.simulations import build_simulations
from adaptlab.sim.simulate import (
    BENDING,
    NONFINITE,
    SINGULAR,
    TOO_FAST,
    WEIGHTS,
    Parameter,
    Simulation,
)
from tests.conftest import LESSONS

DURATION = 5.0  # [s] compared after a restored reset


@dataclass
class Case:
    """Settings that stop ``run`` of ``lesson`` with ``reason`` before ``t_max`` [s]."""

    lesson: str
    run: str
    settings: dict[str, Any]
    reason: int
    t_max: float

    @property
    def id(self) -> str:
        shown = ",".join(f"{p.split('.')[-1]}={v}" for p, v in self.settings.items())
        return f"{self.lesson.removesuffix('.yaml')}-{self.run}-{shown}"


CASES = [
    # paper 000: a gain at its table's bound; a learning rate at its bound; and the PID's
    # integral action running away with Kv at the *lesson's* lowest value
    Case("p000_pid.yaml", "pid", {"controller.Kv": 1e4}, TOO_FAST, 1.0),
    Case("p000_jump_nodes.yaml", "augmented_nn", {"controller.E": 1e6}, WEIGHTS, 1.0),
    Case("p000_pid.yaml", "pid", {"controller.Kv": 5.0}, TOO_FAST, 20.0),
    # paper 002: the fast-loop (mode) gains at 1000, the integral gain at its bound
    Case("p002_pd_pid_nn.yaml", "nn", {"controller.KpF": 1000.0}, BENDING, 5.0),
    Case("p002_pd_pid_nn.yaml", "pid", {"controller.Ki": 1e4}, BENDING, 5.0),
    # paper 001: the paper's laws at every sample, error gain and learning rate at bound
    Case("p001_network.yaml", "ansmc", {"controller.freeze_when_saturated": False,
                                        "controller.k": 100.0, "controller.lambda_w": 100.0},
         WEIGHTS, 40.0),  # fmt: skip
    # paper 003: Kp at 1e5 under SM + NN; the FLS position weight at its bound
    Case("p003_load_arrives.yaml", "smnn", {"controller.Kp": 1e5}, WEIGHTS, 5.0),
    Case("p003_load_arrives.yaml", "fls", {"controller.a1": 1e4}, WEIGHTS, 5.0),
    # paper 004: the helix rising at its bound; Gamma at its bound with the sgn of (12)
    Case("p004_push.yaml", "annc", {"reference.rise": 0.1}, SINGULAR, 10.0),
    Case("p004_push.yaml", "annc", {"controller.Gamma": 1e3, "controller.phi_b": 0.0},
         TOO_FAST, 2.0),  # fmt: skip
]


@pytest.fixture(params=CASES, ids=[c.id for c in CASES])
def case(request) -> Case:
    return request.param


# -- helpers -----------------------------------------------------------------------------
def _raw(lesson: str) -> dict:
    return yaml.safe_load((LESSONS / lesson).read_text(encoding="utf-8"))


def _lesson_with(lesson: str, run_name: str, values: dict[str, Any]) -> Any:
    """The lesson's experiment with ``values`` written where a lesson holds them
    (``controller.X`` under the run's controller, ``a.b`` under the experiment;
    docs/architecture.md sec. 1), then loaded and validated as a lesson file."""
    data = copy.deepcopy(_raw(lesson))
    for path, value in values.items():
        head, *rest = path.split(".")
        keys = ["controllers", run_name, *rest] if head == "controller" else [head, *rest]
        node = data["experiment"]
        for key in keys[:-1]:
            node = node.setdefault(key, {})
        node[keys[-1]] = value.tolist() if isinstance(value, np.ndarray) else value
    text = yaml.safe_dump(data, sort_keys=False)
    return parse_lesson(text, f"{lesson} with {values}").experiment


def _build(experiment: Any, run_name: str) -> Simulation:
    return build_simulations(experiment, [run_name])[run_name]


def _fresh(lesson: str, run_name: str) -> Simulation:
    return _build(load_lesson(LESSONS / lesson).experiment, run_name)


def _rows(sim: Simulation, seconds: float) -> np.ndarray:
    """Up to ``seconds`` of rows from the current state (fewer if the run stops)."""
    out = np.empty((int(round(seconds / sim.dt)), sim.n_columns))
    return out[: sim.step_into(out)]


def _diverge(sim: Simulation, c: Case) -> None:
    for path, value in c.settings.items():
        sim.set(path, value)
    _rows(sim, c.t_max)
    assert sim.diverged is not None, f"{c.id}: no stop within {c.t_max} s"
    assert sim.diverged.reason == c.reason, f"{c.id}: stopped for {sim.diverged}"


def _assert_same_rows(sim: Simulation, got: np.ndarray, want: np.ndarray, what: str) -> None:
    assert got.shape == want.shape, f"{what}: {len(got)} rows, expected {len(want)}"
    for name, sig in sim.signals.items():
        cols = slice(sig.start, sig.start + sig.width)
        bad = np.flatnonzero(np.any(got[:, cols] != want[:, cols], axis=1))
        assert bad.size == 0, (
            f"{what}: signal {name} [{sig.unit}] differs from t = {got[bad[0], 0]:.4f} s "
            f"({got[bad[0], cols]} instead of {want[bad[0], cols]})"
        )


def _state(obj: Any, depth: int = 0) -> dict[str, Any]:
    """Every number a simulation holds: its arrays and scalars, and those of the objects
    it owns (plant, reference, force, views), by attribute path. Bound closures, signal
    layouts and bodies are descriptions, not state."""
    out: dict[str, Any] = {}

    def visit(key: str, v: Any, depth: int) -> None:
        if isinstance(v, np.ndarray):
            out[key] = v.copy()
        elif isinstance(v, (bool, int, float, str, type(None), np.generic)):
            out[key] = v
        elif isinstance(v, (tuple, list)):
            for i, item in enumerate(v):
                visit(f"{key}[{i}]", item, depth)
        elif isinstance(v, dict):
            for k, item in v.items():
                visit(f"{key}[{k!r}]", item, depth)
        elif hasattr(v, "__dict__") and depth < 3:
            for k, item in vars(v).items():
                visit(f"{key}.{k}", item, depth + 1)
        else:
            out[key] = f"<{type(v).__name__}>"

    for k, v in vars(obj).items():
        if k not in ("_params", "signals", "bodies", "TABLE", "STOPS"):
            visit(k, v, depth)
    return out


def _assert_same_state(sim: Simulation, fresh: Simulation, what: str) -> None:
    a, b = _state(sim), _state(fresh)
    assert sorted(a) == sorted(b), f"{what}: attributes {sorted(set(a) ^ set(b))}"
    for key in a:
        x, y = a[key], b[key]
        same = (np.shape(x) == np.shape(y) and np.array_equal(x, y)
                if isinstance(x, np.ndarray) or isinstance(y, np.ndarray) else x == y)  # fmt: skip
        assert same, f"{what}: {key} survived the reset: {x!r} instead of {y!r}"


# -- a diverged run, restored and reset ---------------------------------------------------
def test_restored_and_reset_a_diverged_run_replays_a_fresh_one(case):
    sim = _fresh(case.lesson, case.run)
    lesson_values = {path: sim.get(path) for path in case.settings}
    _diverge(sim, case)
    for path, value in lesson_values.items():
        sim.set(path, value)
    sim.reset()
    fresh = _fresh(case.lesson, case.run)
    for built in (sim, fresh):  # views are built on first use: in both
        built.body_poses()
    _assert_same_state(sim, fresh, f"{case.id}, right after the reset")
    got, want = _rows(sim, DURATION), _rows(fresh, DURATION)
    assert sim.diverged is None and len(want) == round(DURATION / fresh.dt)
    _assert_same_rows(sim, got, want, f"{case.id}, restored and reset")
    _assert_same_state(sim, fresh, f"{case.id}, {DURATION} s after the reset")


def test_reset_without_restoring_replays_a_lesson_holding_those_values(case):
    sim = _fresh(case.lesson, case.run)
    _diverge(sim, case)
    stop = sim.diverged
    sim.reset()
    assert sim.t == 0.0 and sim.diverged is None and sim.culprits() == []
    got = _rows(sim, case.t_max)
    lesson = _build(_lesson_with(case.lesson, case.run, case.settings), case.run)
    want = _rows(lesson, case.t_max)
    _assert_same_rows(sim, got, want, f"{case.id}, reset with the values kept")
    assert sim.diverged == lesson.diverged == stop, (sim.diverged, lesson.diverged, stop)


# -- what the stop names ------------------------------------------------------------------
def test_the_stop_names_the_settings_that_caused_it(case):
    sim = _fresh(case.lesson, case.run)
    assert sim.culprits() == [], "nothing is implicated before a stop"
    _diverge(sim, case)
    named = sim.culprits()
    assert named == sim.culprits(case.reason)
    missing = [p for p in case.settings if p not in named]
    assert not missing, f"{case.id}: the stop names {named}, not {missing}"
    explanation = sim.STOPS[case.reason]
    assert sim.diverged is not None
    assert sim.diverged.message == explanation.message.format(
        t=f"{sim.diverged.t:.3f}", lower=sim.to_lower()
    )


def _kinds() -> list[tuple[str, str, str]]:
    """(system-kind, lesson, run): the first run of each controller kind of each system."""
    seen: dict[tuple[str, str], tuple[str, str, str]] = {}
    for path in sorted(LESSONS.glob("*.yaml")):
        x = load_lesson(path).experiment
        for run_name, c in x.controllers.items():
            seen.setdefault((x.system, c.kind), (f"{x.system}-{c.kind}", path.name, run_name))
    return list(seen.values())


KINDS = _kinds()


@pytest.mark.parametrize(("label", "lesson", "run_name"), KINDS, ids=[k[0] for k in KINDS])
def test_culprits_are_live_table_paths_most_likely_first(label, lesson, run_name):
    sim = _fresh(lesson, run_name)
    for code, explanation in sim.STOPS.items():
        unknown = [p for p in explanation.culprit_paths if p not in sim.TABLE]
        assert not unknown, f"{label}: STOPS[{code}] names {unknown}, not in the table"
        named = sim.culprits(code)
        assert named, f"{label}: stop {code} implicates nothing this run has"
        assert len(set(named)) == len(named), named
        assert all(p in sim.TABLE and p in sim.parameters() for p in named), named
        kept = [p for p in explanation.culprit_paths if p in named]
        assert named == list(dict.fromkeys(kept)), f"{label}: the table's order is kept"
    assert sim.culprits(99) == sim.culprits(NONFINITE), "an unnamed stop is a non-finite one"


def test_paper000_nonfinite_implicates_the_learning_rates_then_kv():
    sim = _fresh("p000_jump_nodes.yaml", "augmented_nn")
    assert sim.culprits(NONFINITE)[:3] == ["controller.E", "controller.S", "controller.Kv"]
    pd = _fresh("p000_pid.yaml", "pd")
    assert pd.culprits(NONFINITE) == ["controller.Kv", "controller.Lambda"]


def test_paper004_network_settings_are_suspects_only_while_it_is_on():
    sim = _fresh("p004_push.yaml", "annc")
    assert "controller.Gamma" in sim.culprits(TOO_FAST)
    sim.set("controller.nn", False)
    named = sim.culprits(TOO_FAST)
    assert "controller.Gamma" not in named and named[:2] == ["controller.K", "controller.phi_b"]


# -- any parameter changed mid-run, then a reset ------------------------------------------
def _changed(p: Parameter, current: Any) -> Any:
    """A valid value of ``p`` away from ``current``: its bound, the other choice."""
    if p.kind == "bool":
        return not current
    if p.kind == "choice":
        return next((c for c in p.choices if c != current), None)
    lo = p.lo if math.isfinite(p.lo) else -1e3
    hi = p.hi if math.isfinite(p.hi) else 1e3
    x = float(np.max(current)) if p.kind == "vector" else float(current)
    y = hi if x != hi else lo
    return int(y) if p.kind == "int" else y


@pytest.mark.parametrize(("label", "lesson", "run_name"), KINDS, ids=[k[0] for k in KINDS])
def test_a_reset_after_any_change_starts_from_the_lessons_initial_state(label, lesson,
                                                                        run_name):  # fmt: skip
    probe = _fresh(lesson, run_name)
    before = after = 50 * probe.dt  # [s] run before the change, and compared after the reset
    for path, p in probe.parameters().items():
        if path not in probe.TABLE or path.startswith("view."):
            continue
        value = _changed(p, probe.get(path))
        if value is None:
            continue
        sim = _fresh(lesson, run_name)
        _rows(sim, before)
        sim.set(path, value)
        _rows(sim, 2 * before)
        sim.reset()
        got = _rows(sim, after)
        want = _rows(_build(_lesson_with(lesson, run_name, {path: value}), run_name), after)
        _assert_same_rows(sim, got, want, f"{label}: {path} = {value}, then a reset")

