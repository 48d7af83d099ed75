"""Lesson files: every bundled lesson validates and runs; broken files give clear errors."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from adaptlab.server.headless import run_headless
from adaptlab.server.lesson import LessonError, json_schema, load_lesson
from adaptlab.server.simulations import check_against_simulations
from tests.conftest import LESSONS, ROOT

BUNDLED = sorted(LESSONS.glob("*.yaml"))

GOOD = """\
title: t
experiment:
  system: two_link_arm
  controllers:
    pd: {kind: pd}
"""


def test_there_are_lessons():
    assert len(BUNDLED) >= 4


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_bundled_lesson_validates_and_runs_two_seconds(path):
    lesson = load_lesson(path)
    assert check_against_simulations(lesson, str(path)) == []
    for name, res in run_headless(lesson.experiment, duration=2.0).items():
        assert res.diverged is None, f"{path.stem}/{name} diverged: {res.diverged}"
        assert len(res.t) == round(2.0 / lesson.experiment.dt), f"{path.stem}/{name}: rows"
        for sig, arr in res.signals.items():
            assert np.all(np.isfinite(arr)), f"{path.stem}/{name}: {sig} is not finite"


def _issues(tmp_path: Path, text: str, name="bad.yaml"):
    f = tmp_path / name
    f.write_text(text)
    with pytest.raises(LessonError) as exc:
        load_lesson(f)
    return exc.value.issues


def test_unknown_key_names_line_and_path(tmp_path):
    text = GOOD.replace("    pd: {kind: pd}", "    pd: {kind: pd, gain: 3}")
    (issue,) = _issues(tmp_path, text)
    assert (issue.line, issue.path) == (5, "experiment.controllers.pd.gain")
    assert "unknown key" in issue.message
    assert str(issue).startswith(f"{tmp_path / 'bad.yaml'}:5: experiment.controllers.pd.gain:")


def test_a_number_for_a_vector_parameter_means_every_component(tmp_path):
    """As the live sim.set does: Kv: 30 is Kv: [30, 30] (and a --set override likewise)."""
    f = tmp_path / "scalar.yaml"
    f.write_text(GOOD.replace("    pd: {kind: pd}", "    pd: {kind: pd, Kv: 30}"))
    assert load_lesson(f).experiment.controllers["pd"].Kv == [30, 30]
    over = load_lesson(f, overrides=["experiment.controllers.pd.Kv=12.5"])
    assert over.experiment.controllers["pd"].Kv == [12.5, 12.5]
    bad = tmp_path / "bad.yaml"
    bad.write_text(GOOD.replace("    pd: {kind: pd}", "    pd: {kind: pd, Kv: -1}"))
    with pytest.raises(LessonError, match=r"controllers\.pd\.Kv: \[-1, -1\] is outside"):
        load_lesson(bad)


def test_wrong_type(tmp_path):
    text = GOOD + "  dt: fast\n"
    (issue,) = _issues(tmp_path, text)
    assert issue.path == "experiment.dt" and issue.line == 6
    assert "number" in issue.message and "'fast'" in issue.message


def test_out_of_range_value(tmp_path):
    text = GOOD.replace("{kind: pd}", "{kind: nn, jump_nodes: 9}")
    (issue,) = _issues(tmp_path, text)
    assert issue.path == "experiment.controllers.pd.jump_nodes"
    assert "9 is outside [0, 6]" in issue.message


def test_every_error_is_reported_at_once(tmp_path):
    text = GOOD + "  dt: -1\n  seed: x\ncolour: red\n"
    paths = {i.path for i in _issues(tmp_path, text)}
    assert {"experiment.dt", "experiment.seed", "colour"} <= paths


def test_missing_file(tmp_path):
    with pytest.raises(LessonError, match="no such lesson file"):
        load_lesson(tmp_path / "absent.yaml")


def test_yaml_syntax_error_and_duplicate_key(tmp_path):
    (issue,) = _issues(tmp_path, "title: [unclosed\n")
    assert "YAML syntax" in issue.message
    (issue,) = _issues(tmp_path, GOOD + "  dt: 0.001\n  dt: 0.002\n")
    assert issue.line == 7 and "duplicate key" in issue.message


def test_loader_never_executes_tags(tmp_path):
    issues = _issues(tmp_path, "title: !!python/object/apply:os.system ['true']\n")
    assert "YAML syntax" in issues[0].message


def test_compare_and_control_targets_must_exist(tmp_path):
    text = GOOD + "compare: [pd, nope]\n"
    (issue,) = _issues(tmp_path, text)
    assert "'nope' is not a controller" in issue.message


def test_control_paths_are_checked_against_the_simulation(tmp_path):
    f = tmp_path / "l.yaml"
    f.write_text(
        GOOD + "controls:\n  - {id: c, label: C, path: controller.wobble, widget: toggle}\n"
    )
    issues = check_against_simulations(load_lesson(f), str(f))
    assert issues and "controller.wobble" in issues[0].message
    assert issues[0].line == 7, "the issue points at the control's line"


def test_checked_in_schema_is_current():
    on_disk = json.loads((LESSONS / "lesson.schema.json").read_text())
    assert on_disk == json.loads(json.dumps(json_schema())), (
        "lessons/lesson.schema.json is stale: run `adaptlab schema`"
    )


def _cli(*args, cwd=ROOT):
    return subprocess.run(
        [sys.executable, "-m", "adaptlab.server.cli", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_check_command_prints_locations_and_fails(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(GOOD + "  dt: fast\n")
    out = _cli("check", str(bad), str(LESSONS / "p000_step.yaml"))
    assert out.returncode == 1
    assert f"{bad}:6: experiment.dt:" in out.stdout
    assert _cli("check").returncode == 0


def test_run_command_prints_a_summary_per_controller_and_writes_signals(tmp_path):
    out_csv, out_json = tmp_path / "s.csv", tmp_path / "s.json"
    res = _cli(
        "run",
        str(LESSONS / "p000_step.yaml"),
        "--duration",
        "1",
        "--out",
        str(out_csv),
        "--controller",
        "pd",
        "--controller",
        "augmented_nn",
        "--set",
        "experiment.controllers.augmented_nn.E=50",
    )
    assert res.returncode == 0, res.stderr
    rows = [json.loads(line) for line in res.stdout.splitlines()]
    assert [r["controller"] for r in rows] == ["pd", "augmented_nn"]
    for r in rows:
        assert {"rms_error", "rms_error_last_2s", "final_error", "max_abs_tau"} <= set(r)
        assert len(r["rms_error"]) == 2
    header = out_csv.read_text().splitlines()[0].split(",")
    # The one CSV layout of server/headless.py (the download writes the same).
    assert header[0] == "t [s]" and "pd.t [s]" not in header
    assert "pd.e[0] [rad]" in header and "augmented_nn.norm_W2" in header
    assert len(out_csv.read_text().splitlines()) == 1001
    res = _cli("run", str(LESSONS / "p000_step.yaml"), "--duration", "0.5", "--out", str(out_json))
    data = json.loads(out_json.read_text())
    assert set(data) == {"pd", "standard_nn", "augmented_nn"} and len(data["pd"]["q"]) == 500


def test_run_command_rejects_bad_input():
    res = _cli("run", str(LESSONS / "p000_step.yaml"), "--controller", "ghost")
    assert res.returncode == 1 and "no controller ghost" in res.stderr
    res = _cli("run", str(LESSONS / "p000_step.yaml"), "--set", "experiment.dt=-3")
    assert res.returncode == 1 and "experiment.dt" in res.stderr


def test_approx_command_prints_json():
    res = _cli("approx", "--iterations", "300")
    data = json.loads(res.stdout)
    assert data["line_jump_at_0"]["max_error_ratio"] > 10
