"""Every command the README shows, run in a subprocess as a user types it.

`./scripts/test` itself is what runs this file, so it is the one command left out;
`./scripts/start` and `adaptlab serve` are started, asked for a page over HTTP on a free
loopback port, and stopped; `adaptlab studio` likewise answers HTTP on its port. The
package commands (`python -m build`, `pip install`, `adaptlab lessons init`) are run by
tests/test_wheel.py.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

from tests.conftest import LESSONS, ROOT

ADAPTLAB = str(Path(sys.executable).parent / "adaptlab")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _run(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        args, cwd=ROOT, capture_output=True, text=True, timeout=timeout, check=False
    )


def _answers_http(cmd: list[str], url: str, timeout: float = 90) -> str:
    """Start ``cmd``, wait until ``url`` answers 200, return the body; always stop it."""
    proc = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        start_new_session=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + timeout
        while True:
            assert proc.poll() is None, f"{' '.join(cmd)} exited: {proc.stdout.read()}"
            try:
                with urllib.request.urlopen(url, timeout=2) as resp:
                    assert resp.status == 200
                    return resp.read().decode()
            except OSError:
                assert time.monotonic() < deadline, f"{' '.join(cmd)}: {url} never answered"
                time.sleep(0.3)
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def test_readme_lists_these_commands():
    readme = (ROOT / "README.md").read_text()
    for cmd in ("./scripts/start", "./scripts/test", "adaptlab serve", "adaptlab run",
                "adaptlab check", "adaptlab studio", "adaptlab approx", "adaptlab schema",
                "adaptlab class add", "adaptlab class list", "adaptlab grades",
                "adaptlab replay", "adaptlab export", "adaptlab lessons init", "adaptlab sweep",
                # run by tests/test_wheel.py (build, install in a fresh venv, serve):
                "python -m build", "pip install dist/adaptlab-*.whl"):
        assert cmd in readme, f"README no longer shows {cmd}; update this test"  # fmt: skip


def test_scripts_start_serves_the_catalogue():
    port = _free_port()
    body = _answers_http(["./scripts/start", "--port", str(port)], f"http://127.0.0.1:{port}/")
    assert "p000_jump_nodes" in body or "Adaptive Control Lab" in body


def test_adaptlab_serve_with_lessons_dir():
    port = _free_port()
    body = _answers_http(
        [ADAPTLAB, "serve", "--port", str(port), "--lessons", str(LESSONS)],
        f"http://127.0.0.1:{port}/api/lessons",
    )
    assert "p000_step" in body


def test_adaptlab_run_prints_the_summary():
    res = _run(ADAPTLAB, "run", "lessons/p000_step.yaml", "--controller", "augmented_nn")
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout.splitlines()[0])
    assert summary["controller"] == "augmented_nn"
    assert len(summary["rms_error"]) == 2


def test_adaptlab_run_records_and_replay_regenerates(tmp_path):
    readme = (ROOT / "README.md").read_text()
    shown = [line.strip()[2:].split() for line in readme.splitlines()
             if line.strip().startswith("$ adaptlab run lessons/p000_jump_nodes.yaml --at")
             or line.strip().startswith("$ adaptlab replay")]  # fmt: skip
    assert len(shown) == 2, shown
    record, replay = ([str(tmp_path / a) if a.startswith("run.") else a for a in cmd[1:]]
                      for cmd in shown)  # fmt: skip
    res = _run(ADAPTLAB, *record, "--out", str(tmp_path / "recorded.csv"))
    assert res.returncode == 0, res.stderr
    res = _run(ADAPTLAB, *replay)
    assert res.returncode == 0 and "note:" not in res.stderr, res.stderr
    assert (tmp_path / "run.csv").read_bytes() == (tmp_path / "recorded.csv").read_bytes()
    assert "`adaptlab export run.json --out run.html`" in readme
    res = _run(ADAPTLAB, "export", str(tmp_path / "run.json"), "--out", str(tmp_path / "run.html"))
    assert res.returncode == 0 and "MB" in res.stdout, res.stdout + res.stderr
    assert (tmp_path / "run.html").stat().st_size > 100_000


def test_adaptlab_check_passes_on_the_bundled_lessons():
    res = _run(ADAPTLAB, "check")
    assert res.returncode == 0, res.stdout + res.stderr
    assert res.stdout.count(": ok") == len(list(LESSONS.glob("*.yaml")))


def test_adaptlab_approx_prints_json():
    res = _run(ADAPTLAB, "approx")
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)


def test_adaptlab_schema_is_up_to_date():
    schema = LESSONS / "lesson.schema.json"
    before = schema.read_text()
    res = _run(ADAPTLAB, "schema")
    assert res.returncode == 0, res.stderr
    assert schema.read_text() == before, "lesson.schema.json was stale: commit the new one"


def test_adaptlab_studio_answers_http():
    port = _free_port()
    cmd = [ADAPTLAB, "studio", "lessons/p000_jump_nodes.yaml", "--port", str(port)]
    body = _answers_http(cmd,
                         f"http://127.0.0.1:{port}/")  # fmt: skip
    assert "<html" in body.lower()


def test_adaptlab_class_and_grades_on_a_fresh_data_directory(tmp_path):
    env = {**os.environ, "ADAPTLAB_DATA_DIR": str(tmp_path / "data")}
    env.pop("ADAPTLAB_DATABASE_URL", None)

    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([ADAPTLAB, *args], cwd=ROOT, capture_output=True, text=True,
                              timeout=120, env=env, check=False)  # fmt: skip

    added = run("class", "add", "CTL-2026", "--name", "Control, spring term")
    assert added.returncode == 0, added.stdout + added.stderr
    listed = run("class", "list")
    assert listed.returncode == 0 and "CTL-2026" in listed.stdout, listed.stdout + listed.stderr
    out = tmp_path / "grades.csv"
    graded = run("grades", "--class", "CTL-2026", "--out", str(out))
    assert graded.returncode == 0, graded.stdout + graded.stderr
    header = out.read_text().splitlines()[0]
    assert header.startswith("Student,ID,SIS User ID,SIS Login ID,Section,")
    assert "p000_jump_or_rate: slow_transient (1 pts)" in header


def test_the_readme_python_example_runs():
    """The indented block under "From Python or a notebook", as a user pastes it."""
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## From Python or a notebook", 1)[1]
    block = [line[4:] for line in section.split("\n\n", 2)[1].splitlines()]
    assert block[0] == "from adaptlab import run_lesson", block
    code = "\n".join(block) + "\nprint(result.metric('rms(run.augmented_nn.e[1], last=2 s)'))"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, cwd="/", env=env)  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    assert 0 < float(done.stdout.split()[-1]) < 0.05  # [rad]: joint 2 settles within 50 mrad
