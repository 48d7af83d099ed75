"""The lab as an installed package, away from any checkout.

``python -m build --wheel`` makes the wheel, a fresh virtual environment installs it
(with its dependencies, as a user would), and ``adaptlab serve`` is started from an
empty temporary directory with no ADAPTLAB_* setting: the bundled lessons, the pages and
the browser libraries must all come from the wheel. Debian's chromium then loads a
lesson page and must receive frames, contacting nothing but loopback. Finally one
browser library is removed from the installation, and the server must refuse to start
and name it.

The fast tests below (no wheel) check the same refusal and ``adaptlab lessons init`` in
this checkout's environment.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
import urllib.error
import urllib.request
import zipfile
from pathlib import Path

import pytest

from tests.browser.test_lesson_page import CHROMIUM, CHROMIUM_ARGS, Watched, _free_port

REPO = Path(__file__).resolve().parents[1]
START_TIMEOUT_S = 240  # a fresh installation compiles the simulation core first


def _clean_env(venv: Path, home: Path) -> dict[str, str]:
    """The environment of a user who installed the wheel: no ADAPTLAB_*, no NUMBA_*
    from the test run, no PYTHONPATH into this checkout."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("ADAPTLAB_", "NUMBA_", "PYTHON", "VIRTUAL_ENV"))}  # fmt: skip
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["HOME"] = str(home)  # the data directory defaults under it, away from the checkout
    return env


def _serve(venv: Path, cwd: Path, env: dict[str, str], port: int, log: Path):
    return subprocess.Popen([str(venv / "bin" / "adaptlab"), "serve", "--port", str(port)],
                            cwd=cwd, env=env, stdout=log.open("wb"),
                            stderr=subprocess.STDOUT)  # fmt: skip


def _wait_http(url: str, proc: subprocess.Popen, log: Path) -> None:
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"adaptlab serve exited with {proc.returncode}:\n{log.read_text()[-3000:]}")
        try:
            with urllib.request.urlopen(url, timeout=2) as response:  # loopback only
                if response.status == 200:
                    return
        except (urllib.error.URLError, ConnectionError, TimeoutError):
            time.sleep(0.5)
    pytest.fail(f"no answer from {url} in {START_TIMEOUT_S} s:\n{log.read_text()[-3000:]}")


@pytest.mark.slow
@pytest.mark.browser
def test_the_wheel_installs_and_serves_lesson_pages_offline(tmp_path: Path) -> None:
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)")
    if not (REPO / "node_modules" / "uplot").is_dir():
        pytest.fail("run `npm ci` first: the wheel copies the browser libraries from it")
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "build", "--wheel", "--outdir", str(dist), str(REPO)],
                   check=True, capture_output=True)  # fmt: skip
    (wheel,) = dist.glob("adaptlab-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    tops = {name.split("/")[0] for name in names if not name.split("/")[0].endswith(".dist-info")}
    assert tops == {"adaptlab"}, f"the wheel's top-level import names: {tops}"
    for needed in ("adaptlab/lessons/p000_step.yaml", "adaptlab/static/lesson.html",
                   "adaptlab/node_modules/uplot/LICENSE", "adaptlab/sim/simulate.py",
                   "adaptlab/server/migrations/script.py.mako"):  # fmt: skip
        assert needed in names, f"{needed} is not in the wheel"

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet",
                    "--disable-pip-version-check", str(wheel)], check=True)  # fmt: skip
    somewhere = tmp_path / "somewhere"  # no lessons/, static/ or node_modules/ here
    somewhere.mkdir()
    env = _clean_env(venv, tmp_path / "home")
    port, log = _free_port(), tmp_path / "serve.log"
    server = _serve(venv, somewhere, env, port, log)
    url = f"http://127.0.0.1:{port}"
    try:
        _wait_http(f"{url}/api/lessons", server, log)
        from playwright.sync_api import sync_playwright

        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            try:
                page = browser.new_page()
                page.set_default_timeout(60_000)
                watched = Watched(page)
                page.goto(f"{url}/lessons/p000_step")
                page.wait_for_function("() => window.adaptlab && window.adaptlab.hellos >= 1")
                page.wait_for_function("() => window.adaptlab.framesReceived > 10")
                page.wait_for_function("() => window.adaptlab.samplesReceived > 20")
                assert "t = 0.00 s" not in page.locator("[data-testid=sim-time]").inner_text()
                watched.assert_clean()
            finally:
                browser.close()
    finally:
        server.terminate()
        server.wait(timeout=20)

    # The same installation without one of its browser libraries refuses to start.
    site = next((venv / "lib").glob("python3*/site-packages/adaptlab"))
    shutil.rmtree(site / "node_modules" / "uplot")
    result = subprocess.run([str(venv / "bin" / "adaptlab"), "serve", "--port", str(port)],
                            cwd=somewhere, env=env, capture_output=True, text=True,
                            timeout=120)  # fmt: skip
    assert result.returncode == 2, result.stdout + result.stderr
    assert "browser library uplot" in result.stderr
    assert str(site / "node_modules" / "uplot") in result.stderr


def test_serve_refuses_to_start_without_the_browser_libraries(tmp_path: Path) -> None:
    env = {**os.environ, "ADAPTLAB_NODE_MODULES_DIR": str(tmp_path / "nothing"),
           "ADAPTLAB_DATA_DIR": str(tmp_path / "data")}  # fmt: skip
    result = subprocess.run(
        [sys.executable, "-m", "adaptlab.server.cli", "serve", "--port", str(_free_port())],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120,
    )
    assert result.returncode == 2, result.stdout + result.stderr
    for library in ("uplot", "katex", "marked"):
        assert f"browser library {library}: {tmp_path / 'nothing'}" in result.stderr
    assert "npm ci" in result.stderr
    assert "Uvicorn running" not in result.stdout + result.stderr
    assert not (tmp_path / "data").exists(), "nothing may be created before the refusal"


def test_lessons_init_copies_the_bundled_lessons_and_never_overwrites(tmp_path: Path) -> None:
    def init(*extra: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "adaptlab.server.cli", "lessons", "init",
                               str(tmp_path / "mine"), *extra],
                              capture_output=True, text=True, timeout=60)  # fmt: skip

    first = init()
    assert first.returncode == 0, first.stderr
    bundled = sorted(p.name for p in (REPO / "lessons").glob("*.yaml"))
    assert sorted(p.name for p in (tmp_path / "mine").glob("*.yaml")) == bundled
    assert (tmp_path / "mine" / "lesson.schema.json").is_file()
    assert f"adaptlab serve --lessons {tmp_path / 'mine'}" in first.stdout

    edited = tmp_path / "mine" / bundled[0]
    edited.write_text(edited.read_text() + "\n# the instructor's edit\n")
    again = init()
    assert again.returncode == 2 and bundled[0] in again.stderr and "--force" in again.stderr
    assert edited.read_text().endswith("# the instructor's edit\n")
    forced = init("--force")
    assert forced.returncode == 0
    assert edited.read_text() == (REPO / "lessons" / bundled[0]).read_text()

    check = subprocess.run([sys.executable, "-m", "adaptlab.server.cli", "check",
                            str(tmp_path / "mine" / bundled[0])],
                           capture_output=True, text=True, timeout=600)  # fmt: skip
    assert check.returncode == 0, check.stdout + check.stderr
