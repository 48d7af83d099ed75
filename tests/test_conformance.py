"""One conformance suite for every registered system (like Gymnasium's env checker).

Each system is exercised through every controller kind its bundled lessons use, built
from the first lesson (and run) that uses that kind. The contract (docs/architecture.md
sec. 1): the same seed replays bit for bit; live stepping equals a batch run; a reset
replays; every parameter of the system's table is settable live within its range,
refused outside it with its path in the message, and round-trips through a lesson file;
every live path is a lesson key path declared once in the table, with the lesson
schema's default; a parameter change takes effect between two steps; every stop reason
is explained in words; 3D poses are rigid transforms.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
import yaml
from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from adaptlab.server.lesson import load_lesson, parse_lesson
from adaptlab.server.simulations import build_simulations
from adaptlab.server.studio import edited_lesson
from adaptlab.server.systems import SYSTEMS
from adaptlab.sim.parameters import Spec
from adaptlab.sim.simulate import Parameter, ParameterError, Simulation, run
from tests.conftest import LESSONS

SYSTEM_KEYS = sorted(m.model_fields["system"].annotation.__args__[0] for m in SYSTEMS)


def _cases() -> list[tuple[str, str, str, str]]:
    """(system, controller kind, lesson file, run name): one per kind of each system."""
    seen: dict[tuple[str, str], tuple[str, str, str, str]] = {}
    for path in sorted(LESSONS.glob("*.yaml")):
        x = load_lesson(path).experiment
        for run_name, c in x.controllers.items():
            seen.setdefault((x.system, c.kind), (x.system, c.kind, path.name, run_name))
    return list(seen.values())


CASES = _cases()
IDS = [f"{s}-{k}" for s, k, _, _ in CASES]


def _build(lesson_file: str, run_name: str) -> Simulation:
    lesson = load_lesson(LESSONS / lesson_file)
    return build_simulations(lesson.experiment, [run_name])[run_name]


@pytest.fixture(params=CASES, ids=IDS)
def case(request) -> tuple[str, str, str, str]:
    return request.param


def _steps(sim: Simulation, seconds: float) -> int:
    return max(10, int(round(seconds / sim.dt)))


def test_every_system_has_a_lesson():
    assert sorted({s for s, _, _, _ in CASES}) == SYSTEM_KEYS


def test_same_seed_replays_bit_for_bit(case):
    _, _, lesson, run_name = case
    a, b = _build(lesson, run_name), _build(lesson, run_name)
    n = _steps(a, 0.5)
    np.testing.assert_array_equal(a.step(n), b.step(n))


def test_live_stepping_equals_a_batch_run(case):
    _, _, lesson, run_name = case
    batch_sim, live = _build(lesson, run_name), _build(lesson, run_name)
    n = _steps(batch_sim, 0.5)
    batch = run(batch_sim, n * batch_sim.dt)
    rows = np.concatenate([live.step(k) for k in (1, 7, 33, n - 41)])
    for name, sig in live.signals.items():
        np.testing.assert_array_equal(
            rows[:, sig.start : sig.start + sig.width], batch.signals[name], err_msg=name
        )


def test_reset_replays_the_same_run(case):
    _, _, lesson, run_name = case
    sim = _build(lesson, run_name)
    n = _steps(sim, 0.3)
    first = sim.step(n)
    sim.step(n)
    sim.reset()
    assert sim.t == 0.0 and sim.diverged is None
    np.testing.assert_array_equal(sim.step(n), first)


def _other_value(p: Parameter, current: Any) -> Any:
    """A valid value of ``p`` different from ``current`` (None if it has only one)."""
    if p.kind == "bool":
        return not current
    if p.kind == "choice":
        return next((c for c in p.choices if c != current), None)
    lo = p.lo if math.isfinite(p.lo) else -1e3
    hi = p.hi if math.isfinite(p.hi) else 1e3
    if p.kind == "int":
        return int(lo) if int(current) != int(lo) else int(hi)
    x = float(np.mean(current)) if p.kind == "vector" else float(current)
    y = x * 1.25 if x != 0.0 else 0.5 * (lo + hi)
    y = min(max(y, lo), hi)
    if y == x:
        y = 0.5 * (lo + x) if x == hi else 0.5 * (x + hi)
    return [y] * p.width if p.kind == "vector" else y


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, (str, bool)) or isinstance(b, (str, bool)):
        return a == b
    return bool(np.allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                            rtol=1e-12, atol=0.0))  # fmt: skip


def _table_parameters(sim: Simulation) -> dict[str, Parameter]:
    return {k: p for k, p in sim.parameters().items() if not k.startswith("reference.")}


def test_every_live_path_is_declared_once_in_the_table(case):
    _, kind, lesson, run_name = case
    sim = _build(lesson, run_name)
    for path, p in _table_parameters(sim).items():
        assert path in sim.TABLE, f"{path} is live but not in {sim.TABLE.system}'s table"
        spec = sim.TABLE[path]
        assert spec.live, f"{path} is bound live but its spec says live=False"
        assert spec.applies_to(kind), f"{path} is live for {kind} but not declared for it"
        assert (p.kind, p.lo, p.hi, p.unit, p.choices, p.width) == (
            spec.kind, spec.lo, spec.hi, spec.unit, spec.choices, spec.width), path  # fmt: skip
    missing = [s.path for s in sim.TABLE if s.live and s.applies_to(kind)
               and s.path not in sim.parameters()]  # fmt: skip
    assert not missing, f"table parameters that are not live for {kind}: {missing}"


def test_every_parameter_is_settable_in_range_and_refused_outside(case):
    _, _, lesson, run_name = case
    sim = _build(lesson, run_name)
    for path, p in _table_parameters(sim).items():
        before = sim.get(path)
        other = _other_value(p, before)
        if other is not None:
            sim.set(path, other)
            assert _same(sim.get(path), other), f"{path}: set {other}, got {sim.get(path)}"
            sim.set(path, before)
            assert _same(sim.get(path), before), f"{path}: not restored"
        bad: list[Any] = {"bool": [2, "yes"], "choice": ["no such choice", 1]}.get(
            p.kind, [math.nan, "3"]
        )
        if p.kind in ("float", "int", "vector") and math.isfinite(p.hi):
            bad.append(p.hi + 1.0 + abs(p.hi))
        if p.kind in ("float", "int", "vector") and math.isfinite(p.lo):
            bad.append(p.lo - 1.0 - abs(p.lo))
        for value in bad:
            with pytest.raises(ParameterError, match=path.replace(".", r"\.")):
                sim.set(path, value)
            assert _same(sim.get(path), before), f"{path}: a refused {value!r} changed it"


def test_every_parameter_round_trips_through_a_lesson_file(case):
    """What the studio saves: the lesson with a changed value loads, validates and
    builds a simulation holding that value."""
    _, _, lesson, run_name = case
    raw = yaml.safe_load((LESSONS / lesson).read_text())
    sim = _build(lesson, run_name)
    for path, p in _table_parameters(sim).items():
        other = _other_value(p, sim.get(path))
        if other is None:
            continue
        text = yaml.safe_dump(edited_lesson(raw, {(run_name, path): other}), sort_keys=False)
        edited = parse_lesson(text, f"{lesson} with {path}={other}")
        rebuilt = build_simulations(edited.experiment, [run_name])[run_name]
        assert _same(rebuilt.get(path), other), f"{path}: saved {other}, built {rebuilt.get(path)}"


def _schema_default(experiment: BaseModel, run_name: str, spec: Spec) -> Any:
    """The lesson schema's default at ``spec.path`` for controller ``run_name``: walk the
    pydantic models along the key path, taking each field's default (or, where a field
    is required, the lesson's own value to reach the model below it)."""
    head, *rest = spec.path.split(".")
    node: Any = experiment.controllers[run_name] if head == "controller" else experiment  # type: ignore[attr-defined]
    keys = rest if head == "controller" else [head, *rest]
    value: Any = None
    for key in keys:
        field = type(node).model_fields.get(key)
        assert field is not None, f"{spec.path}: the lesson schema has no key {key!r}"
        value = field.get_default(call_default_factory=True)
        if value is PydanticUndefined:
            value = getattr(node, key)
        node = value
    return value


def test_table_defaults_are_the_lesson_schema_defaults(case):
    _, kind, lesson, run_name = case
    x = load_lesson(LESSONS / lesson).experiment
    sim = build_simulations(x, [run_name])[run_name]
    for spec in sim.TABLE:
        if not spec.applies_to(kind):
            continue
        default = _schema_default(x, run_name, spec)
        if isinstance(default, BaseModel):
            continue  # a required mapping without defaults: the lesson gives every value
        assert default is not None and _same(default, spec.default_value()), (
            f"{spec.path}: lesson schema default {default!r}, table {spec.default_value()!r}"
        )


def test_a_parameter_change_takes_effect_between_two_steps(case):
    """Some controller gain or rate changes the trajectory from the next step on."""
    _, _, lesson, run_name = case
    ref = _build(lesson, run_name)
    n = _steps(ref, 0.3)
    ref.step(n)
    expected = ref.step(n)
    for path, p in _table_parameters(ref).items():
        if not path.startswith("controller.") or p.kind not in ("float", "vector"):
            continue
        sim = _build(lesson, run_name)
        sim.step(n)
        sim.set(path, _other_value(p, sim.get(path)))
        rows = sim.step(n)
        if rows.shape != expected.shape or not np.array_equal(rows, expected):
            assert rows[0, 0] == expected[0, 0], "the change must not restart the run"
            return
    pytest.fail(f"no controller parameter of {run_name} changed its trajectory")


def test_every_stop_reason_is_explained(case):
    _, _, lesson, run_name = case
    sim = _build(lesson, run_name)
    assert sim.STOPS, "a system names its stop reasons"
    for code in sim.STOPS:
        d = sim._explain(code, 1.25)
        assert "1.250" in d.message and d.advice, (code, d)
        assert "{" not in d.message + d.advice, f"unformatted text in {d}"


def test_poses_are_rigid_and_finite(case):
    _, _, lesson, run_name = case
    sim = _build(lesson, run_name)
    sim.step(_steps(sim, 0.2))
    poses = sim.body_poses()
    assert poses.shape == (len(sim.bodies), 4, 4)
    assert np.all(np.isfinite(poses))
    R = poses[:, :3, :3]
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape),
                               atol=1e-9)  # fmt: skip
    np.testing.assert_array_equal(poses[:, 3], np.broadcast_to([0, 0, 0, 1.0], (len(poses), 4)))
