"""Run files (server/runfile.py): recorded, written, read back and replayed, a run's
signals are the same numbers bit for bit; a hostile run file is a located error and
nothing runs; ``adaptlab run --at --record`` and ``adaptlab replay`` from a shell."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from adaptlab.server.grading import prepare, set_control
from adaptlab.server.lesson import Control, load_lesson
from adaptlab.server.runfile import MAX_EVENTS, RunFileError, parse_run_file, record, replay
from tests.conftest import LESSONS

BUNDLED = sorted(LESSONS.glob("*.yaml"))
ROOT = Path(__file__).resolve().parents[2]


def _other_value(control: Control, current):
    """A valid value of ``control`` other than ``current``."""
    if control.widget == "toggle":
        return not current
    if control.options:
        values = [o.value for o in control.options]
        return next((v for v in values if v != current), values[0])
    assert control.min is not None and control.max is not None
    mid = control.min + (control.max - control.min) / 3
    if control.step:
        mid = control.min + round((mid - control.min) / control.step) * control.step
    return mid if mid != current else control.max


def _three_changes(lesson, until: float) -> list[dict]:
    """Three timed changes of the lesson's controls at 1/4, 1/2 and 3/4 of ``until``."""
    sims, page = prepare(lesson, {}, {})
    controls = list(page.controls.values())
    dt = float(lesson.experiment.dt)
    events = []
    for i, fraction in enumerate((0.25, 0.5, 0.75)):
        control = controls[i % len(controls)]
        value = _other_value(control, page.control_value(control))
        set_control(page, sims, control.id, value)  # so the next change differs again
        events.append({"row": round(fraction * until / dt), "control": control.id,
                       "value": value})  # fmt: skip
    return events


def _stepped_like_a_session(lesson, events, until: float, seed: int):
    """The live runs stepped in uneven chunks, as a session's ticks step them, with each
    change applied before its row: ({run: (rows, columns)}, the runs)."""
    sims, page = prepare(lesson, {}, {})
    rng = np.random.default_rng(seed)
    end = round(until / float(lesson.experiment.dt))
    out = {name: [] for name in sims}
    row, pending = 0, list(events)
    while row < end:
        while pending and pending[0]["row"] <= row:
            e = pending.pop(0)
            set_control(page, sims, e["control"], e["value"])
        stop = min(end, row + int(rng.integers(1, 97)), pending[0]["row"] if pending else end)
        for name, sim in sims.items():
            out[name].append(sim.step(stop - row))
        row = stop
    return {name: np.concatenate(blocks) for name, blocks in out.items()}, sims


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_a_run_with_three_changes_replays_bit_for_bit(path: Path) -> None:
    lesson = load_lesson(path)
    until = min(2.0, float(lesson.experiment.duration))
    events = _three_changes(lesson, until)
    run = record(path.stem, path.read_text(), lesson, until=until, events=events)
    text = run.dumps()
    assert len(text.encode()) < 64 * 1024  # a few kB beside the lesson text
    replayed = replay(parse_run_file(text, "run.json"))
    live, sims = _stepped_like_a_session(lesson, events, until, seed=len(path.stem))
    for name, data in live.items():
        result = replayed[name]
        assert result.t.shape[0] == data.shape[0] == round(until / lesson.experiment.dt)
        for sig in sims[name].signals.values():
            columns = data[:, sig.start : sig.start + sig.width]
            assert np.array_equal(result.signals[sig.name], columns), f"{name}.{sig.name}"


def _good() -> dict:
    lesson = load_lesson(LESSONS / "p000_jump_nodes.yaml")
    text = (LESSONS / "p000_jump_nodes.yaml").read_text()
    run = record("p000_jump_nodes", text, lesson, until=1.0,
                 events=[{"row": 500, "control": "jump_nodes", "value": 0}])  # fmt: skip
    return json.loads(run.dumps())


GOOD = _good()


def _hostile(edit) -> RunFileError:
    data = copy.deepcopy(GOOD)
    edit(data)
    with pytest.raises(RunFileError) as info:
        parse_run_file(json.dumps(data), "bad.json")
    return info.value


@pytest.mark.parametrize(
    ("edit", "where", "words"),
    [
        (lambda d: d.update(format="x"), "format", "expected 'adaptlab-run/1'"),
        (lambda d: d.update(events="many"), "events", "expected a list"),
        (lambda d: d["events"].__setitem__(0, {"row": "5", "control": "jump_nodes",
                                               "value": 0}), "events.0.row", "step number"),
        (lambda d: d["events"].__setitem__(0, {"row": 5, "control": "jump_nodes",
                                               "value": "four"}), "events.0.value", ""),
        (lambda d: d["events"].__setitem__(0, {"row": 5, "control": "jump_nodes",
                                               "value": 400}), "events.0.value", "within"),
        (lambda d: d["events"].__setitem__(0, {"row": 5, "control": "jump_nodes",
                                               "value": 1.6}), "events.0.value", "whole number"),
        (lambda d: d["initial"].update(jump_nodes=2.5), "initial.jump_nodes", "whole number"),
        (lambda d: d["events"].__setitem__(0, {"row": 5, "control": "warp", "value": 1}),
         "events.0.control", "no control 'warp'"),
        (lambda d: d["events"].__setitem__(0, {"row": 5, "path": "plant.warp", "value": 1}),
         "events.0.path", "no run of this lesson has a live parameter 'plant.warp'"),
        (lambda d: d["events"].__setitem__(0, {"row": 5, "path": "plant.m2", "value": -3}),
         "events.0.value", ""),
        (lambda d: d["events"].extend([{"row": 400, "control": "jump_nodes", "value": 1}]),
         "events.1.row", "must be in order"),
        (lambda d: d["events"].extend([{"row": 1, "action": "pause"}] * (MAX_EVENTS + 1)),
         "events", f"at most {MAX_EVENTS}"),
        (lambda d: d["initial"].update(jump_nodes=True), "initial.jump_nodes", ""),
        (lambda d: d.update(end={"row": 10}), "end.row", "before the last event"),
        (lambda d: d.update(spare=1), "spare", "unknown key"),
        (lambda d: d["variant"].update(values={"controller.K": 3}), "variant.values",
         "not a variant of this lesson"),
        (lambda d: d["lesson"].update(text=d["lesson"]["text"].replace("system: two_link_arm",
                                                                       "system: warp_drive")),
         "lesson.text", ": experiment"),
    ],
)  # fmt: skip
def test_a_hostile_run_file_is_a_located_error(edit, where: str, words: str) -> None:
    error = _hostile(edit)
    found = [m for w, m in error.problems if w == where or w.startswith(where)]
    assert found, error.problems
    assert words in " ".join(found) and str(error).startswith("bad.json: ")


def test_a_lesson_text_error_keeps_its_line() -> None:
    def edit(d):
        d["lesson"]["text"] = d["lesson"]["text"].replace("title:", "titel:", 1)
        d["lesson"].pop("sha256")

    error = _hostile(edit)
    line = GOOD["lesson"]["text"].splitlines().index(
        next(l for l in GOOD["lesson"]["text"].splitlines() if l.startswith("title:"))) + 1
    assert any(f"bad.json: lesson.text:{line}: titel: unknown key" in m
               for _, m in error.problems), error.problems  # fmt: skip


def test_not_json_or_nan_is_refused() -> None:
    for raw in (b"\xff\xfe", b"{", b'{"format": NaN}'):
        with pytest.raises(RunFileError):
            parse_run_file(raw, "x.json")


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "adaptlab.server.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300,
                          env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})  # fmt: skip


def test_record_and_replay_from_the_shell_and_an_edited_lesson(tmp_path: Path) -> None:
    lesson = tmp_path / "lessons" / "p000_jump_nodes.yaml"
    lesson.parent.mkdir()
    lesson.write_text((LESSONS / "p000_jump_nodes.yaml").read_text())
    made = _cli("run", str(lesson), "--duration", "2", "--at", "0.5:controller.jump_nodes=0",
                "--at", "1:friction.joint1.alpha0=20", "--at", "1.5:fast_bias=false",
                "--record", "run.json", "--out", "first.csv", cwd=tmp_path)  # fmt: skip
    assert made.returncode == 0, made.stderr
    events = json.loads((tmp_path / "run.json").read_text())["events"]
    assert [e.get("control") or e.get("path") for e in events] == [
        "jump_nodes", "friction.joint1.alpha0", "fast_bias"]
    lesson.write_text(lesson.read_text().replace("duration: 10", "duration: 11"))
    again = _cli("replay", "run.json", "--lessons", str(lesson.parent), "--out", "again.csv",
                 cwd=tmp_path)  # fmt: skip
    assert again.returncode == 0, again.stderr
    assert "has changed since this run was recorded" in again.stderr
    assert (tmp_path / "first.csv").read_bytes() == (tmp_path / "again.csv").read_bytes()
    part = _cli("replay", "run.json", "--until", "1", "--out", "part.json", cwd=tmp_path)
    assert part.returncode == 0, part.stderr
    assert len(json.loads((tmp_path / "part.json").read_text())["augmented_nn"]["t"]) == 1000
    bad = _cli("run", str(lesson), "--at", "soon:jump_nodes=1", cwd=tmp_path)
    assert bad.returncode == 1 and "expected T:KEY=VALUE" in bad.stderr
