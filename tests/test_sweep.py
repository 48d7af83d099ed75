"""``adaptlab sweep`` (server/sweep.py): grid parsing and its messages, the same numbers
in process, on a process pool and on Ray, the metric against a direct evaluation on the
same headless run, a 200-run sweep through the command line, and a diverging point.

Runs are short (0.05-2 s of simulated time) so the file stays well under two minutes;
the Ray test starts a local instance of two CPUs and shuts it down.
"""

from __future__ import annotations

import csv
import io
import math
import shlex
import subprocess
import sys

import numpy as np
import pytest

from adaptlab.server.check_language import compile_value
from adaptlab.server.grading import headless_history, namespace
from adaptlab.server.lesson import load_lesson
from adaptlab.server.simulations import build_simulations
from adaptlab.server.sweep import (
    Progress,
    SweepError,
    parse_grid,
    plan_sweep,
    run_sweep,
    sweep_command,
    write_table,
)
from adaptlab.server.tasks import draw_variant
from tests.conftest import LESSONS, ROOT

STEP = LESSONS / "p000_step.yaml"
METRIC = "rms(run.augmented_nn.e[1], last=1 s)"


def _plan(grid, metrics=(METRIC,), duration=2.0, lesson=STEP):
    return plan_sweep(lesson, list(grid), list(metrics), duration)


# ---------------------------------------------------------------------------------------
# Grid parsing
# ---------------------------------------------------------------------------------------
def test_grid_lists_ranges_and_yaml_values():
    assert parse_grid("controller.E=1,10,35,100") == ("controller.E", [1, 10, 35, 100])
    assert parse_grid("seed=0..4") == ("seed", [0, 1, 2, 3, 4])
    assert parse_grid("seed=-2..0,10") == ("seed", [-2, -1, 0, 10])
    key, values = parse_grid("x=1e-3, 0.5,true,stribeck,[1, 2]")
    assert key == "x"
    assert values == [0.001, 0.5, True, "stribeck", [1, 2]]
    assert isinstance(values[0], float), "1e-3 is a number, not YAML 1.1's string"


@pytest.mark.parametrize(
    ("argument", "message"),
    [
        ("controller.E", "--grid controller.E: expected KEY=V1,V2,... or KEY=A..B"),
        ("controller.E=", "--grid controller.E=: no values after '='"),
        ("controller.E=1,,2", "value 2 is empty (a stray comma?)"),
        ("seed=5..1", "the range 5..1 is empty (5 > 1); write 1..5"),
        ("controller.E=0.5..2", "a range A..B takes whole numbers, not '0.5..2'"),
        ("seed=1,2,1", "the value 1 is listed twice"),
        ("bad key=1", "'bad key' is not a key"),
        ("controller.E=1,.inf", "'.inf' is not a value (a finite number"),
    ],
)
def test_grid_syntax_errors_name_the_argument(argument, message):
    with pytest.raises(SweepError) as caught:
        parse_grid(argument)
    assert str(caught.value).startswith(f"--grid {argument}:")
    assert message in str(caught.value)


@pytest.mark.parametrize(
    ("grid", "message"),
    [
        (["nosuch=1"], "'nosuch' is neither seed, variant, a control of this lesson (jump_nodes)"),
        (["jump_nodes=1,7"], "--grid jump_nodes=1,7: the value 7: jump_nodes must be within"),
        (["controller.Kv=20,-1"], "the value -1: controller.Kv: [-1, -1] is outside [0, 10000]"),
        (["controller.jump_basis=nope"], "expected one of polynomial, sigmoid_jump"),
        (["experiment.controllers.augmented_nn.EE=1"],
         "experiment.controllers.augmented_nn.EE: unknown key"),
        (["experiment.dt=0.5"], "the value 0.5: experiment.dt: Input should be less than"),
        (["seed=-1"], "a seed is a whole number in 0..2147483647, not -1"),
        (["variant=1..3"], "this lesson declares no variants"),
        (["seed=0,1", "experiment.seed=2"], "sets the same thing as --grid seed=0,1"),
        (["controller.E=1", "controller.E=2"], "controller.E is already an axis"),
    ],
)
def test_every_value_is_checked_before_a_run(grid, message):
    with pytest.raises(SweepError) as caught:
        _plan(grid)
    assert message in str(caught.value), str(caught.value)


def test_a_bad_metric_names_its_column():
    with pytest.raises(SweepError) as caught:
        _plan(["seed=0"], metrics=[METRIC, "rms(e[1], last 2 s)"])
    text = str(caught.value)
    assert text.startswith("--metric 'rms(e[1], last 2 s)': column 16:"), text
    assert "last=2 s" in text
    with pytest.raises(SweepError, match="unknown run 'nosuch'"):
        _plan(["seed=0"], metrics=["rms(run.nosuch.e[1])"])
    with pytest.raises(SweepError, match="needs a number, but .* is a condition"):
        _plan(["seed=0"], metrics=["rms(e[1]) < 1 mrad"])


def test_the_command_exits_2_and_runs_nothing_on_a_bad_value(tmp_path):
    out = tmp_path / "sweep.csv"
    err = io.StringIO()
    status = sweep_command(STEP, ["seed=0..3", "jump_nodes=0,9"], [METRIC], out, stderr=err,
                           workers=1)  # fmt: skip
    assert status == 2
    assert "--grid jump_nodes=0,9: the value 9" in err.getvalue()
    assert "runs of" not in err.getvalue() and not out.exists()
    status = sweep_command(STEP, ["seed=0"], [METRIC], tmp_path / "sweep.xlsx", stderr=err)
    assert status == 2 and "expected a .csv or .parquet file name" in err.getvalue()


def test_ray_missing_says_how_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # what `import ray` does when it is absent
    err = io.StringIO()
    status = sweep_command(STEP, ["seed=0"], [METRIC], tmp_path / "s.csv", ray="local",
                           stderr=err)  # fmt: skip
    assert status == 2
    assert "pip install 'adaptlab[ray]'" in err.getvalue()


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_rewrites_one_line_on_a_terminal_and_logs_tenths_otherwise():
    terminal = _Terminal()
    progress = Progress(50, terminal)
    for _ in range(50):
        progress.advance()
    progress.close("50 ok")
    text = terminal.getvalue()
    assert text.count("\n") == 1 and text.endswith("50 ok\x1b[K\n"), repr(text[-80:])
    assert "\r" in text and "50/50 runs (100%)" in text
    log = io.StringIO()
    progress = Progress(50, log)
    for _ in range(50):
        progress.advance()
    lines = log.getvalue().splitlines()
    assert [line.split()[1] for line in lines] == [f"{5 * k}/50" for k in range(1, 11)]
    assert all("runs/s, ETA" in line for line in lines)


# ---------------------------------------------------------------------------------------
# Running: one code path, the same numbers everywhere
# ---------------------------------------------------------------------------------------
def test_same_metrics_in_process_on_a_pool_and_on_ray():
    try:
        import ray
    except ImportError:
        pytest.fail("Ray is part of the test extra: pip install -e '.[test]'")
    sweep = _plan(["controller.E=10,35", "seed=0,1"],
                  metrics=[METRIC, "max(abs(run.standard_nn.e[0]))"])  # fmt: skip
    here = run_sweep(sweep, workers=1)
    pool = run_sweep(sweep, workers=2)
    ray.init(num_cpus=2, include_dashboard=False)
    try:
        on_ray = run_sweep(sweep, workers=2, ray_address="local")
    finally:
        ray.shutdown()
    assert [r["status"] for r in here] == ["ok"] * 4
    for name, other in (("pool", pool), ("ray", on_ray)):
        for a, b in zip(here, other, strict=True):
            assert a["metrics"] == b["metrics"], f"{name} differs from the in-process run"
            assert a["seed"] == b["seed"]
    values = [r["metrics"][0] for r in here]
    assert len(set(values)) == 4, f"E and the seed should both change the error: {values}"
    assert [r["seed"] for r in here] == [0, 1, 0, 1], "rows in grid order (last axis fastest)"


def test_metric_equals_a_direct_evaluation_of_the_same_run():
    sweep = _plan(["jump_nodes=1", "seed=3"])
    (result,) = run_sweep(sweep, workers=1)
    lesson = load_lesson(STEP)
    lesson = lesson.model_copy(update={"experiment": lesson.experiment.model_copy(
        update={"seed": 3})})  # fmt: skip
    check = compile_value(METRIC, namespace(lesson, build_simulations(lesson.experiment), None))
    run = headless_history(lesson, variant={}, initial={"jump_nodes": 1}, needs=check.needs,
                           until=2.0)  # fmt: skip
    direct = check.evaluate(run.data(lesson, None)).value
    assert result["metrics"] == [direct]
    t, e = run.history.series("augmented_nn", "e", 1)
    window = e[t >= 1.0 - 1e-9]
    assert result["metrics"][0] == pytest.approx(float(np.sqrt(np.mean(window**2))), rel=1e-12)
    assert result["units"] == ["rad"]


def test_lesson_key_parameter_path_and_variant_axes():
    by_key = run_sweep(_plan(["experiment.controllers.augmented_nn.E=10"]), workers=1)
    by_path = run_sweep(_plan(["controller.E=10"]), workers=1)
    default = run_sweep(_plan(["seed=0"]), workers=1)
    assert by_key[0]["metrics"] == by_path[0]["metrics"] != default[0]["metrics"]
    lesson_file = LESSONS / "p000_pd_not_enough.yaml"
    metric = "final(e[1])"
    results = run_sweep(_plan(["variant=1,2"], [metric], 1.0, lesson_file), workers=1)
    lesson = load_lesson(lesson_file)
    check = compile_value(metric, namespace(lesson, build_simulations(lesson.experiment), None))
    for number, result in zip((1, 2), results, strict=True):
        run = headless_history(lesson, variant=draw_variant(lesson.variants, number),
                               initial={}, needs=check.needs, until=1.0)  # fmt: skip
        assert result["metrics"] == [check.evaluate(run.data(lesson, None)).value]
    assert results[0]["metrics"] != results[1]["metrics"], "variants draw other tip masses"


def test_a_diverging_point_is_a_stopped_row(tmp_path):
    sweep = _plan(["controller.Kv=20,10000"])
    results = run_sweep(sweep, workers=1)
    assert results[0]["status"] == "ok" and math.isfinite(results[0]["metrics"][0])
    assert results[1]["status"].startswith("stopped: "), results[1]["status"]
    assert "diverged at t =" in results[1]["status"]
    assert math.isnan(results[1]["metrics"][0])
    out = tmp_path / "s.csv"
    write_table(sweep, results, out)
    rows = list(csv.DictReader(out.open()))
    assert [r["controller.Kv"] for r in rows] == ["20", "10000"]
    assert rows[1][f"{METRIC} [rad]"] == "" and rows[1]["status"].startswith("stopped: ")
    assert rows[0]["seed"] == "0", "the lesson's seed is a column even when not an axis"


def test_a_seed_that_changes_nothing_is_said(tmp_path):
    err = io.StringIO()
    out = tmp_path / "s.parquet"
    png = tmp_path / "s.png"
    status = sweep_command(LESSONS / "p001_race.yaml", ["seed=0,1", "gamma=0,0.01"],
                           ["mean(run.ansmc.e_norm, start=0.5 s)"], out, duration=1.0,
                           workers=1, plot=png, stderr=err)  # fmt: skip
    assert status == 0, err.getvalue()
    assert "note: seed: every seed gave the same metric values" in err.getvalue()
    import pyarrow.parquet as pq  # the test extra has it (optional for users)

    table = pq.read_table(out)
    assert table.column_names[:2] == ["seed", "gamma"] and table.num_rows == 4
    assert b"every seed gave the same" in table.schema.metadata[b"adaptlab.sweep"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_two_hundred_runs_through_the_command_line(tmp_path):
    out = tmp_path / "sweep.csv"
    cmd = [sys.executable, "-m", "adaptlab.server.cli", "sweep", str(STEP),
           "--grid", "seed=0..99", "--grid", "jump_nodes=0,1", "--duration", "0.05",
           "--metric", "max(abs(run.augmented_nn.e[0]))", "--workers", "2",
           "--out", str(out)]  # fmt: skip
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    progress = [line for line in lines if "/200 runs" in line]
    # Not a terminal: one line per tenth, the last at 200/200, each with a rate and an ETA.
    assert len(progress) == 10, proc.stderr
    assert progress[-1].startswith("sweep: 200/200 runs (100%)")
    assert all("runs/s" in line and "ETA" in line for line in progress)
    assert any("200 runs in" in line and "200 ok" in line for line in lines), proc.stderr
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 200
    assert [(r["seed"], r["jump_nodes"]) for r in rows[:3]] == [("0", "0"), ("0", "1"),
                                                                 ("1", "0")]  # fmt: skip
    assert all(r["status"] == "ok" and float(r["wall time [s]"]) > 0 for r in rows)
    assert len({r["max(abs(run.augmented_nn.e[0])) [rad]"] for r in rows}) > 1


def _doc_commands() -> list[list[str]]:
    """The `adaptlab sweep` commands docs/sweeps.md shows, as argument lists."""
    commands, current = [], ""
    for line in (ROOT / "docs" / "sweeps.md").read_text().splitlines():
        text = line.strip()
        if text.startswith("adaptlab sweep lessons/") or current:
            current += " " + text.rstrip("\\")
            if not text.endswith("\\"):
                commands.append(shlex.split(current)[2:])
                current = ""
    return commands


def test_the_documented_sweeps_are_valid_commands():
    commands = _doc_commands()
    assert len(commands) >= 6, "docs/sweeps.md shows one sweep per paper and an example"
    papers = set()
    for args in commands:
        grid = [args[i + 1] for i, a in enumerate(args) if a == "--grid"]
        metrics = [args[i + 1] for i, a in enumerate(args) if a == "--metric"]
        duration = float(args[args.index("--duration") + 1]) if "--duration" in args else None
        sweep = plan_sweep(ROOT / args[0], grid, metrics, duration)
        assert sweep.size <= 100, f"{args[0]}: a documented sweep runs in a minute or two"
        papers.add(args[0].split("/")[1][:4])
    assert papers == {"p000", "p001", "p002", "p003", "p004"}
