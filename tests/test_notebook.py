"""The notebook API (server/notebook.py) and the example notebook that uses it
(docs/examples/five_papers.ipynb): runs by id and by path, overrides and timed changes
as the command line takes them, the check language on a result, plots, and every cell
of the notebook executed in a real kernel."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from adaptlab.server.cli import main as adaptlab
from adaptlab.server.notebook import RunSetupError, run_lesson, run_system
from adaptlab.server.settings import BUNDLED_LESSONS

NOTEBOOK = Path(__file__).resolve().parents[1] / "docs" / "examples" / "five_papers.ipynb"
LESSON = "p000_jump_nodes"  # runs augmented_nn, standard_nn; control jump_nodes targets the first
DURATION = 6.0  # [s] long enough for the networks to settle, short enough to be quick


@pytest.fixture(scope="module")
def base():
    return run_lesson(LESSON, duration=DURATION)


def _same_signals(a, b) -> bool:
    return a.runs == b.runs and all(
        np.array_equal(a.results[run].signals[name], b.results[run].signals[name])
        for run in a.runs
        for name in a.results[run].signals
    )


# ---------------------------------------------------------------------------------------
# The API
# ---------------------------------------------------------------------------------------
def test_a_lesson_by_id_and_by_path_give_the_same_run(base, tmp_path):
    copy = tmp_path / "my_copy.yaml"
    shutil.copyfile(BUNDLED_LESSONS / f"{LESSON}.yaml", copy)
    by_path = run_lesson(copy, duration=DURATION)
    assert _same_signals(base, by_path)
    assert (base.lesson, by_path.lesson) == (LESSON, "my_copy")
    assert base.runs == ["augmented_nn", "standard_nn"]
    rows = round(DURATION / 0.001)
    assert base.t.shape == (rows,) and base.t[1] - base.t[0] == pytest.approx(0.001)
    assert base.signals["augmented_nn"]["e"].shape == (rows, 2)
    assert base.signals["augmented_nn"]["norm_W1"].shape == (rows,)  # one column: (T,)
    assert base.units["augmented_nn"]["e"] == "rad"
    assert base.units["augmented_nn"]["tau"] == "N m"
    assert base.labels["augmented_nn"]["e"] == ("joint 1", "joint 2")
    assert base.stopped == {} and base.run_file is None


def test_overrides_change_the_result(base):
    rate = run_lesson(LESSON, {"experiment.controllers.augmented_nn.E": 50}, duration=DURATION)
    nodes = run_lesson(LESSON, {"jump_nodes": 0}, duration=DURATION)
    for changed in (rate, nodes):
        assert not np.array_equal(
            changed.signals["augmented_nn"]["e"], base.signals["augmented_nn"]["e"]
        ), "an override of the augmented NN left its error unchanged"
        # Both overrides name the augmented NN only (a controller key; a targeted control).
        assert np.array_equal(changed.signals["standard_nn"]["e"], base.signals["standard_nn"]["e"])
    assert nodes.parameter("controller.jump_nodes") == 0
    assert base.parameter("controller.jump_nodes") == 3
    # A control id in overrides is the change at t = 0 of adaptlab run --at 0:jump_nodes=0.
    at_zero = run_lesson(LESSON, changes=[(0.0, "jump_nodes", 0)], duration=DURATION)
    assert _same_signals(nodes, at_zero)
    # seed is experiment.seed: other initial weights, another run.
    other_seed = run_lesson(LESSON, seed=3, duration=DURATION)
    assert other_seed.definition.experiment.seed == 3
    assert not np.array_equal(
        other_seed.signals["augmented_nn"]["e"], base.signals["augmented_nn"]["e"]
    )


@pytest.mark.parametrize(
    ("kwargs", "named"),
    [
        ({"overrides": {"experiment.controllers.augmented_nn.Ex": 5}},
         r"experiment\.controllers\.augmented_nn\.Ex: unknown key"),
        ({"overrides": {"jump_nodez": 1}}, r"jump_nodez.*no run of this lesson has a live"),
        ({"overrides": {"jump_nodes": 9}}, r"overrides\['jump_nodes'\]: jump_nodes must be within"),
        ({"overrides": {"experiment.dt": "fast"}}, r"experiment\.dt: Input should be a valid"),
        ({"changes": [(1.0, "friction.joint1.alpha0", -5)]},
         r"changes\[0\] \(friction\.joint1\.alpha0 at t = 1 s\): .*-5 is outside \[0, 1000\]"),
        ({"changes": [(9.0, "jump_nodes", 1)], "duration": 2.0},
         r"changes\[0\] .*after the end of the run \(2 s\)"),
        ({"changes": [(1.0, "experiment.dt", 0.01)]}, r"changes\[0\]: experiment\.dt is a lesson"),
        ({"runs": ["augmented_nn", "pd"]}, r"compare: 'pd' is not a controller"),
        ({"duration": 0}, r"duration: expected seconds in \(0, 3600\]"),
        ({"variant": 1}, r"variant: this lesson declares no variants"),
    ],
)  # fmt: skip
def test_a_bad_key_or_value_is_a_value_error_naming_it(kwargs, named):
    with pytest.raises(ValueError, match=named):
        run_lesson(LESSON, **{"duration": 1.0, **kwargs})


def test_an_unknown_lesson_lists_the_bundled_ones():
    with pytest.raises(RunSetupError, match=r"'p999_nothing' is neither .*\(bundled: .*p000_step"):
        run_lesson("p999_nothing")


def test_a_timed_change_takes_effect_at_its_time(base):
    changed = run_lesson(LESSON, duration=DURATION, changes=[(3.0, "jump_nodes", 0)])
    assert changed.run_file is not None
    assert changed.run_file.events == [{"row": 3000, "control": "jump_nodes", "value": 0}]
    ours, theirs = changed.signals["augmented_nn"], base.signals["augmented_nn"]
    differs = np.flatnonzero(
        np.any([np.any(ours[k].reshape(len(base.t), -1) != theirs[k].reshape(len(base.t), -1),
                       axis=1) for k in theirs], axis=0)
    )  # fmt: skip
    assert differs.size and differs[0] == 3000, (
        f"the change at 3 s (step 3000) first shows at step {differs[:1]}"
    )
    assert changed.parameter("controller.jump_nodes") == 0  # the value at the end


def test_metric_is_the_numpy_reduction_of_the_same_window(base):
    e2 = base.signals["augmented_nn"]["e"][:, 1]
    last = base.metric("rms(e[1], last=2 s)")  # bare names: the first run
    assert last == pytest.approx(np.sqrt(np.mean(e2[-2000:] ** 2)), rel=1e-12)
    window = base.metric("rms(e[1], start=1 s, end=2 s)")  # both ends are samples
    assert window == pytest.approx(np.sqrt(np.mean(e2[1000:2001] ** 2)), rel=1e-12)
    peak = base.metric("max(abs(run.standard_nn.e[0]), start=4 s)")
    assert peak == pytest.approx(np.max(np.abs(base.signals["standard_nn"]["e"][4000:, 0])))
    assert base.metric("rms(e[1], last=2 s)", run="standard_nn") == pytest.approx(
        np.sqrt(np.mean(base.signals["standard_nn"]["e"][-2000:, 1] ** 2)), rel=1e-12
    )
    with pytest.warns(RuntimeWarning, match="no samples"):
        assert np.isnan(base.metric("rms(e[1], start=8 s)"))  # after the end of a 6 s run
    with pytest.raises(ValueError, match="unknown signal 'e_x'"):
        base.metric("rms(e_x)")


def test_run_lesson_equals_adaptlab_run_out(tmp_path, capsys):
    path = str(BUNDLED_LESSONS / f"{LESSON}.yaml")
    plain, live = tmp_path / "plain.json", tmp_path / "live.json"
    assert adaptlab(["run", path, "--set", "experiment.controllers.augmented_nn.E=50",
                     "--duration", "3", "--out", str(plain)]) == 0  # fmt: skip
    assert adaptlab(["run", path, "--at", "1.5:jump_nodes=0", "--at", "2:friction.joint1.alpha0=20",
                     "--duration", "3", "--out", str(live)]) == 0  # fmt: skip
    capsys.readouterr()
    ours = {
        plain: run_lesson(LESSON, {"experiment.controllers.augmented_nn.E": 50}, duration=3),
        live: run_lesson(LESSON, duration=3, changes=[(1.5, "jump_nodes", 0),
                                                      (2.0, "friction.joint1.alpha0", 20)]),
    }  # fmt: skip
    for out, result in ours.items():
        written = json.loads(out.read_text())
        assert list(written) == result.runs
        for run, signals in written.items():
            assert signals.pop("units") == result.results[run].units
            for name, values in signals.items():
                assert np.array_equal(np.array(values), result.results[run].signals[name]), (
                    f"{out.name}: {run}.{name} differs from adaptlab run --out"
                )


def test_a_divergence_is_reported_per_run():
    blow_up = {f"experiment.controllers.augmented_nn.{rate}": 1e5 for rate in ("E", "S")}
    plain = run_lesson(LESSON, blow_up, duration=1.0)
    assert list(plain.stopped) == ["augmented_nn"]
    assert "learning rates" in plain.stopped["augmented_nn"]
    stop = len(plain.results["augmented_nn"].t)
    assert stop < 1000 and np.isnan(plain.signals["augmented_nn"]["e"][stop:]).all()
    assert np.isfinite(plain.signals["standard_nn"]["e"]).all()  # a plain run stops alone
    # A live run stops every run when one diverges, as a page does.
    live = run_lesson(LESSON, blow_up, duration=1.0, changes=[(0.5, "jump_nodes", 2)])
    assert "with the other runs" in live.stopped["standard_nn"]
    assert len(live.results["standard_nn"].t) == stop


def test_run_system_runs_every_controller_kind_or_the_given_ones():
    every = run_system("two_link_arm", duration=0.5)
    assert every.runs == ["pd", "pid", "nn"] and every.lesson == "two_link_arm"
    mine = run_system(
        "two_link_arm", {"controllers": {"slow": {"kind": "pd", "Kv": 10}}},
        duration=1.0, changes=[(0.5, "controller.Kv", 40)],
    )  # fmt: skip
    assert mine.runs == ["slow"]
    assert np.array_equal(mine.parameter("controller.Kv"), [40.0, 40.0])
    tau = mine.signals["slow"]["tau"]
    r = mine.signals["slow"]["r"]
    assert np.allclose(tau[100], 10 * r[100]) and np.allclose(tau[900], 40 * r[900])  # PD: Kv r
    with pytest.raises(ValueError, match=r"experiment\.controllers\.slow\.Kvv: unknown key"):
        run_system("two_link_arm", {"controllers": {"slow": {"kind": "pd", "Kvv": 10}}})
    with pytest.raises(ValueError, match=r"no system 'three_link_arm' \(known: two_link_arm"):
        run_system("three_link_arm")


def test_plot_labels_the_axes_with_units(base):
    import matplotlib

    matplotlib.use("Agg")
    ax = base.plot("e[1]")
    assert ax.get_xlabel() == "t [s]" and ax.get_ylabel() == "e[1] [rad]"
    assert [line.get_label() for line in ax.get_lines()] == ["augmented NN", "standard NN"]
    scaled = base.plot("e", run="standard_nn", unit="mrad")
    assert scaled.get_ylabel() == "e [mrad]" and len(scaled.get_lines()) == 2  # two joints
    joint2 = base.signals["standard_nn"]["e"][:, 1]
    assert np.allclose(scaled.get_lines()[1].get_ydata(), 1e3 * joint2)
    with pytest.raises(ValueError, match="e is in rad, not in mm"):
        base.plot("e[0]", unit="mm")
    with pytest.raises(ValueError, match="no signal 'x'"):
        base.plot("x")
    matplotlib.pyplot.close("all")


def test_to_dataframe(base):
    pytest.importorskip("pandas")
    frame = base.to_dataframe()
    assert frame.index.name == "t [s]" and len(frame) == len(base.t)
    joint2 = base.signals["standard_nn"]["e"][:, 1]
    assert np.array_equal(frame["standard_nn.e[1]"].to_numpy(), joint2)
    assert frame.attrs["units"]["augmented_nn.tau[0]"] == "N m"


def test_the_module_does_not_import_matplotlib():
    code = "import sys, adaptlab.server.notebook; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", "importing the notebook API imported matplotlib"


def test_adaptlab_reexports_the_api():
    import adaptlab
    from adaptlab.server import notebook

    missing = [n for n in ("run_lesson", "run_system", "RunResult") if not hasattr(adaptlab, n)]
    assert not missing, (
        f"adaptlab does not re-export {', '.join(missing)} from adaptlab.server.notebook "
        "(adaptlab/__init__.py, PEP 562 __getattr__); the notebook imports them from adaptlab"
    )
    assert adaptlab.run_lesson is notebook.run_lesson
    assert adaptlab.run_system is notebook.run_system
    assert adaptlab.RunResult is notebook.RunResult


# ---------------------------------------------------------------------------------------
# The example notebook
# ---------------------------------------------------------------------------------------
def test_the_notebook_is_stored_without_outputs():
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(not c.outputs and c.execution_count is None for c in code), (
        "docs/examples/five_papers.ipynb is stored with outputs: clear them"
    )
    figures = [i for i, c in enumerate(nb.cells) if "figure" in c.metadata.get("tags", [])]
    assert len(figures) == 5, "one figure cell per paper"
    for i in figures:
        text = nb.cells[i - 1]
        assert text.cell_type == "markdown" and "What to look for" in text.source
        assert "Fig" in text.source
    papers = ["p000_", "p001_", "p002_", "p003_", "p004_"]
    assert [p for p in papers if any(p in nb.cells[i].source for i in figures)] == papers


def test_the_notebook_executes_and_draws_every_figure(tmp_path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    pytest.importorskip("ipykernel")
    from nbclient import NotebookClient

    # The kernel is this interpreter's ipykernel, whatever kernels the machine has: a
    # kernel spec of our own, found first on JUPYTER_PATH. The client owns the kernel
    # manager, so it shuts the kernel down when the notebook is done.
    spec_dir = tmp_path / "jupyter" / "kernels" / "adaptlab-test"
    spec_dir.mkdir(parents=True)
    spec = {
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "adaptlab test", "language": "python",
        "env": {"MPLBACKEND": "Agg", "IPYTHONDIR": str(tmp_path / "ipython")},
    }  # fmt: skip
    (spec_dir / "kernel.json").write_text(json.dumps(spec))
    monkeypatch.setenv("JUPYTER_PATH", str(tmp_path / "jupyter"))
    monkeypatch.setenv("JUPYTER_RUNTIME_DIR", str(tmp_path / "runtime"))
    nb = nbformat.read(NOTEBOOK, as_version=4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # jupyter_client's own
        NotebookClient(nb, kernel_name="adaptlab-test", timeout=180, allow_errors=False,
                       resources={"metadata": {"path": str(tmp_path)}}).execute()  # fmt: skip
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        errors = [o for o in cell.outputs if o.output_type == "error"]
        assert not errors, f"cell {cell.id}: {errors[0].ename}: {errors[0].evalue}"
        if "figure" in cell.metadata.get("tags", []):
            images = [o for o in cell.outputs if "image/png" in o.get("data", {})]
            assert images, f"figure cell {cell.id} drew no image"
