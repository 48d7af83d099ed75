"""The Dockerfile's steps, replayed without a Docker engine.

The ENV, WORKDIR, COPY and RUN lines of ./Dockerfile are parsed and performed in a
temporary directory standing in for the image's /app, with a fresh virtual environment
standing in for the image's Python: the copied sources are built into a wheel (by
`python -m build`, carrying the browser libraries that `npm ci` installed) and the wheel
is pip-installed, the compile cache is warmed by the Dockerfile's own command, and then
the Dockerfile's CMD is started on a free loopback port and asked for a lesson page and
the meshcat viewer bundle.

Steps that need root in a real image (apt-get, useradd, chown) are skipped: nodejs and
npm must already be on this machine. Set ADAPTLAB_DOCKER_TEST_SYSTEM_SITE=1 to let the
venv see this interpreter's packages (offline, faster; only our package is installed).
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCKERFILE = REPO / "Dockerfile"
ROOT_ONLY = re.compile(r"^\s*(apt-get|useradd|groupadd|chown|adduser)\b")

pytestmark = pytest.mark.slow


def parse_dockerfile(text: str) -> list[tuple[str, str]]:
    """(instruction, argument) pairs, continuation lines joined, comments dropped."""
    steps: list[tuple[str, str]] = []
    logical = ""
    for line in text.splitlines():
        stripped = line.strip()
        if not logical and (not stripped or stripped.startswith("#")):
            continue
        if stripped.endswith("\\"):
            logical += stripped[:-1] + " "
            continue
        logical += stripped
        instruction, _, argument = logical.partition(" ")
        steps.append((instruction.upper(), argument.strip()))
        logical = ""
    return steps


def parse_env(argument: str) -> dict[str, str]:
    """ENV KEY=VALUE [KEY=VALUE ...] (the legacy `ENV KEY VALUE` form too)."""
    words = shlex.split(argument)
    if words and "=" not in words[0]:
        return {words[0]: " ".join(words[1:])}
    return dict(word.split("=", 1) for word in words)


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def get(url: str, timeout: float = 10.0) -> tuple[int, bytes]:
    with urllib.request.urlopen(url, timeout=timeout) as response:  # loopback only
        return response.status, response.read()


def test_dockerfile_steps_install_and_serve(tmp_path: Path) -> None:
    if shutil.which("npm") is None:
        pytest.skip("npm is not installed (the image gets it from apt)")
    steps = parse_dockerfile(DOCKERFILE.read_text(encoding="utf-8"))
    instructions = [name for name, _ in steps]
    assert instructions[0] == "FROM" and steps[0][1].startswith("python:3.11")
    assert ("EXPOSE", "8000") in steps

    app = tmp_path / "app"  # the image's /app
    venv = tmp_path / "venv"  # the image's Python
    site = ["--system-site-packages"] if os.environ.get("ADAPTLAB_DOCKER_TEST_SYSTEM_SITE") else []
    subprocess.run([sys.executable, "-m", "venv", *site, str(venv)], check=True)

    def local(text: str) -> str:
        return re.sub(r"(?<![\w.])/app(?=/|\b)", str(app), text)

    env = {k: v for k, v in os.environ.items() if not k.startswith(("ADAPTLAB_", "NUMBA_"))}
    env.pop("PYTHONPATH", None)  # the installed package, not this checkout, must answer
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env['PATH']}"
    env["VIRTUAL_ENV"] = str(venv)
    workdir = tmp_path
    cmd: list[str] | None = None
    ran: list[str] = []
    for name, argument in steps:
        if name == "ENV":
            env.update({k: local(v) for k, v in parse_env(argument).items()})
        elif name == "WORKDIR":
            workdir = Path(local(argument))
            workdir.mkdir(parents=True, exist_ok=True)
        elif name == "COPY":
            *sources, target = shlex.split(argument)
            destination = Path(local(target))
            for source in sources:
                origin = REPO / source
                if origin.is_dir():
                    shutil.copytree(
                        origin, destination, ignore=shutil.ignore_patterns("__pycache__")
                    )
                else:
                    destination.mkdir(parents=True, exist_ok=True)
                    shutil.copy2(origin, destination / origin.name)
        elif name == "RUN":
            if ROOT_ONLY.match(argument):
                continue
            result = subprocess.run(
                ["bash", "-euo", "pipefail", "-c", local(argument)],
                cwd=workdir,
                env=env,
                capture_output=True,
                text=True,
                timeout=1800,
            )
            assert result.returncode == 0, (
                f"RUN {argument}\nfailed with {result.returncode}:\n"
                f"{result.stdout[-2000:]}\n{result.stderr[-4000:]}"
            )
            ran.append(argument)
        elif name == "CMD":
            cmd = json.loads(argument)
    assert any("npm ci" in a for a in ran), "the Dockerfile must run npm ci"
    assert any("pip install /app/wheel/adaptlab-" in a for a in ran), "it must install the wheel"
    assert not (app / "src").exists(), "the sources must not stay in the image"
    assert list((app / ".numba-cache").rglob("*.nbi")), "the compile cache was not warmed"
    assert cmd is not None and cmd[:2] == ["adaptlab", "serve"]

    port = free_port()
    argv = [str(venv / "bin" / cmd[0]), *cmd[1:]]
    argv[argv.index("--host") + 1] = "127.0.0.1"  # loopback only in a test
    argv[argv.index("--port") + 1] = str(port)
    log = tmp_path / "server.log"
    with log.open("wb") as log_file:
        server = subprocess.Popen(argv, cwd=workdir, env=env, stdout=log_file, stderr=log_file)
    try:
        base = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 120
        while True:
            assert server.poll() is None, log.read_text(errors="replace")[-3000:]
            try:
                status, body = get(f"{base}/api/lessons", timeout=2)
                break
            except OSError:
                assert time.monotonic() < deadline, "the server did not start in 120 s"
                time.sleep(0.3)
        lessons = json.loads(body)
        bundled = sorted(p.stem for p in (REPO / "lessons").glob("*.yaml"))
        assert sorted(entry["id"] for entry in lessons) == bundled
        assert not [entry for entry in lessons if entry.get("broken")]
        status, page = get(f"{base}/lessons/{bundled[0]}")
        assert status == 200 and b"/vendor/meshcat/main.min.js" in page
        status, bundle = get(f"{base}/vendor/meshcat/main.min.js")
        assert status == 200 and len(bundle) > 100_000
        status, _ = get(f"{base}/vendor/uplot/uPlot.esm.js")
        assert status == 200
        # The running code is the installed copy, not this checkout.
        out = subprocess.run(
            [str(venv / "bin" / "python"), "-c", "import adaptlab; print(adaptlab.__file__)"],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            check=True,
        )
        assert str(venv) in out.stdout, out.stdout
    finally:
        server.terminate()
        try:
            server.wait(timeout=15)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()
