"""Replicas behind one load balancer (docs/deploy.md), with real processes.

One PostgreSQL (tests/server/postgres.py) and two servers started as a deployment
starts them (``python -m adaptlab.server.cli serve``, the browser tests' ``Server``
helper), each with its own data directory, both with the database URL, the cookie key
and the instructor token from the environment. Replica B runs two worker processes,
so its /metrics is the merged view of Prometheus's multi-process mode.

What an instructor and two students would see: the class made with ``adaptlab class
add``; Ada joins on A, Bea on B, each answers a graded task over a real websocket; the
gradebook read from either replica lists both; Ada's cookie is good on B; each /readyz
is 200 and each /metrics shows its session. A replica whose database does not answer
serves its lessons but says 503 on /readyz, naming the database. And every ```yaml block
of docs/deploy.md parses, with the settings the text promises.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import secrets
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from http.cookies import SimpleCookie
from pathlib import Path
from typing import Any

import pytest
import yaml
from prometheus_client.parser import text_string_to_metric_families
from websockets.sync.client import connect as ws_connect

from tests.browser.test_lesson_page import Server
from tests.conftest import LESSONS
from tests.server.postgres import create_database, postgres_url  # noqa: F401 (a fixture)

REPO = Path(__file__).resolve().parents[2]
LESSON_ID = "p000_jump_or_rate"
TASK = "what_carries"  # a choice: graded on the server at once, stored in the database
CLASS_CODE = "CTL-REPLICAS"
TOKEN = "instructor-token-of-the-replica-test"
READY_TIMEOUT_S = 120.0  # a cold start compiles the numba kernels

# No proxy from the environment: everything here is on loopback.
_http = urllib.request.build_opener(urllib.request.ProxyHandler({}))


def request(url: str, *, data: Any = None, headers: dict[str, str] | None = None,
            timeout: float = 10.0) -> tuple[int, dict[str, str], bytes]:  # fmt: skip
    """(status, headers, body) of a GET, or a POST of ``data`` as JSON."""
    body = None if data is None else json.dumps(data).encode()
    req = urllib.request.Request(url, data=body, headers={**(headers or {})})
    if body is not None:
        req.add_header("content-type", "application/json")
    try:
        with _http.open(req, timeout=timeout) as res:
            return res.status, dict(res.headers), res.read()
    except urllib.error.HTTPError as err:
        return err.code, dict(err.headers), err.read()


def wait_ready(server: Server) -> None:
    deadline = time.monotonic() + READY_TIMEOUT_S
    while True:
        status, _, body = request(f"{server.url}/readyz")
        if status == 200:
            assert json.loads(body) == {"status": "ready"}
            return
        assert time.monotonic() < deadline, f"/readyz: {status} {body!r}\n{server.output()}"
        time.sleep(0.25)


def metric_samples(server: Server) -> dict[tuple[str, tuple[tuple[str, str], ...]], float]:
    status, headers, body = request(f"{server.url}/metrics")
    assert status == 200, body
    assert headers["content-type"].startswith("text/plain; version=0.0.4")
    return {
        (s.name, tuple(sorted(s.labels.items()))): s.value
        for family in text_string_to_metric_families(body.decode())
        for s in family.samples
    }


def join(server: Server, name: str) -> str:
    """POST /api/me as the page does; the ``Cookie`` header value it earns."""
    joining = {"display_name": name, "class_code": CLASS_CODE}
    status, headers, body = request(f"{server.url}/api/me", data=joining)
    assert status == 200, body
    cookie = SimpleCookie(headers["set-cookie"])
    return "; ".join(f"{k}={m.value}" for k, m in cookie.items())


def answer_choice(websocket) -> dict[str, Any]:
    """The graded answer of the page's Submit, and the server's result."""
    websocket.send(json.dumps({"type": "answer", "task": TASK, "choice": ["fast_rate"]}))
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        message = json.loads(websocket.recv(timeout=10))
        if message["type"] == "result":
            return message
        assert message["type"] != "error", message
    raise AssertionError("no result within 30 s")


def await_frame(websocket) -> None:
    """Read until the session's first frame: the server has counted a sent frame then."""
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if json.loads(websocket.recv(timeout=10))["type"] == "frame":
            return
    raise AssertionError("no frame within 30 s")


def gradebook(server: Server) -> dict[str, float]:
    """Student -> points of TASK, from this replica's grades.csv of the class."""
    status, _, body = request(f"{server.url}/api/instructor/grades.csv?class={CLASS_CODE}",
                              headers={"Authorization": f"Bearer {TOKEN}"})  # fmt: skip
    assert status == 200, body
    rows = list(csv.reader(io.StringIO(body.decode("utf-8"))))
    column = rows[0].index(f"{LESSON_ID}: {TASK} (1 pts)")
    return {row[0]: float(row[column] or 0) for row in rows[1:]}


@pytest.fixture(scope="module")
def lessons(tmp_path_factory: pytest.TempPathFactory) -> Path:
    directory = tmp_path_factory.mktemp("lessons")
    (directory / f"{LESSON_ID}.yaml").write_bytes((LESSONS / f"{LESSON_ID}.yaml").read_bytes())
    return directory


@pytest.fixture
def replicas(postgres_url: str, lessons: Path, tmp_path: Path) -> Iterator[tuple[Server, ...]]:  # noqa: F811
    """Replica A (one process) and replica B (two workers), one database, one key."""
    shared = {
        "ADAPTLAB_DATABASE_URL": create_database(postgres_url),
        "ADAPTLAB_SECRET_KEY": secrets.token_hex(32),
        "ADAPTLAB_INSTRUCTOR_TOKEN": TOKEN,
        "ADAPTLAB_WORKERS": None,
        "PROMETHEUS_MULTIPROC_DIR": None,
    }
    (tmp_path / "tmp-b").mkdir()
    a = Server(lessons=lessons, data=tmp_path / "data-a", env=shared)
    two_workers = {**shared, "ADAPTLAB_WORKERS": "2", "TMPDIR": str(tmp_path / "tmp-b")}
    b = Server(lessons=lessons, data=tmp_path / "data-b", env=two_workers)
    started: list[Server] = []
    try:
        for server in (a, b):
            started.append(server.start())
        yield a, b
    finally:
        for server in started:
            server.stop()


def test_two_replicas_share_the_class_the_gradebook_and_the_cookie_key(
    replicas: tuple[Server, Server], tmp_path: Path
) -> None:
    a, b = replicas
    for server in (a, b):
        wait_ready(server)
    metrics_dirs = list((tmp_path / "tmp-b").glob("adaptlab-metrics-*"))
    assert len(metrics_dirs) == 1, "replica B has one multi-process metrics directory"

    # The instructor makes the class, as docs/exercises.md says, against the shared database.
    made = subprocess.run(
        [sys.executable, "-m", "adaptlab.server.cli", "class", "add", CLASS_CODE,
         "--name", "Control, two replicas"],
        cwd=REPO, capture_output=True, text=True, timeout=60, check=False,
        env={**os.environ, "ADAPTLAB_DATABASE_URL": a.env["ADAPTLAB_DATABASE_URL"]},
    )  # fmt: skip
    assert made.returncode == 0, made.stderr
    assert made.stdout == f"added class {CLASS_CODE}\n"

    ada = join(a, "Ada")
    bea = join(b, "Bea")
    # One key for every replica: Ada's cookie, signed by A, is Ada on B too.
    status, _, body = request(f"{b.url}/api/me", headers={"Cookie": ada})
    assert status == 200
    assert json.loads(body)["student"] == {"name": "Ada", "class_code": CLASS_CODE}

    def lesson_socket(server: Server, cookie: str):
        return ws_connect(f"ws://127.0.0.1:{server.port}/ws/{LESSON_ID}", proxy=None,
                          additional_headers={"Cookie": cookie}, open_timeout=30)  # fmt: skip

    with lesson_socket(a, ada) as on_a, lesson_socket(b, bea) as on_b:
        for websocket in (on_a, on_b):
            hello = json.loads(websocket.recv(timeout=30))
            assert hello["type"] == "hello" and hello["exercise"]["saved"] is True, hello
        for websocket in (on_a, on_b):
            result = answer_choice(websocket)
            assert result["task"] == TASK and result["passed"] is True, result
            await_frame(websocket)
        # Each replica counts the session its websocket reached; B's answer is the same
        # whichever of its two workers takes the scrape (several scrapes).
        for server in (a, b, b, b, b):
            metrics = metric_samples(server)
            assert metrics[("adaptlab_sessions", (("lesson", LESSON_ID),))] == 1, server.url
            assert metrics[("adaptlab_websocket_sessions_opened_total", ())] == 1, server.url
            assert metrics[("adaptlab_frames_sent_total", ())] > 0, server.url
            assert metrics[("adaptlab_tick_seconds_count", ())] > 0, server.url
        assert list(metrics_dirs[0].glob("*.db")), "B's workers write their values there"

    # The attempts are written on a thread after the result: wait for them, then read
    # the class's gradebook from either replica.
    deadline = time.monotonic() + 20
    while True:
        books = [gradebook(server) for server in (a, b)]
        if all(book == {"Ada": 1.0, "Bea": 1.0} for book in books):
            break
        assert time.monotonic() < deadline, books
        time.sleep(0.2)
    for server in (a, b):
        status, _, body = request(f"{server.url}/readyz")
        assert status == 200, body

    b.stop()
    assert not metrics_dirs[0].exists(), "replica B removes its metrics directory when it stops"


def test_readyz_is_503_naming_the_database_when_it_does_not_answer(
    lessons: Path, tmp_path: Path
) -> None:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        closed = probe.getsockname()[1]
    server = Server(lessons=lessons, data=tmp_path / "data", env={
        "ADAPTLAB_DATABASE_URL": f"postgresql+psycopg://lab@127.0.0.1:{closed}/lab",
        "ADAPTLAB_WARM_UP": "false", "ADAPTLAB_WORKERS": None,
        "PROMETHEUS_MULTIPROC_DIR": None,
    }).start()  # fmt: skip
    try:
        status, _, body = request(f"{server.url}/readyz")
        assert status == 503, body
        answer = json.loads(body)
        assert answer["status"] == "not ready"
        assert [item.split(":")[0] for item in answer["waiting_for"]] == ["database"], answer
        assert f"port {closed}" in answer["waiting_for"][0], answer
        assert request(f"{server.url}/healthz")[0] == 200  # alive: not to be restarted
        assert request(f"{server.url}/api/lessons")[0] == 200  # the lessons still serve
    finally:
        server.stop()
    assert "cannot be opened" in server.output(), server.output()


# --------------------------------------------------------------------------- docs/deploy.md


def deploy_documents() -> list[dict[str, Any]]:
    text = (REPO / "docs" / "deploy.md").read_text(encoding="utf-8")
    blocks = re.findall(r"^```yaml\n(.*?)^```", text, flags=re.S | re.M)
    assert blocks, "docs/deploy.md has no ```yaml block"
    documents = []
    for block in blocks:
        documents += [d for d in yaml.safe_load_all(block) if d is not None]
    return documents


def test_every_yaml_block_of_the_deployment_guide_parses_with_what_it_promises() -> None:
    documents = deploy_documents()
    kinds = {d.get("kind"): d for d in documents if isinstance(d, dict) and "kind" in d}
    assert {"Deployment", "Service", "Ingress", "Secret"} <= set(kinds), sorted(kinds)

    deployment = kinds["Deployment"]["spec"]
    assert deployment["replicas"] == 3
    container = deployment["template"]["spec"]["containers"][0]
    assert container["readinessProbe"]["httpGet"]["path"] == "/readyz"
    assert container["livenessProbe"]["httpGet"]["path"] == "/healthz"
    assert container["resources"]["limits"]["cpu"] in (2, "2", "2000m")
    env = {e["name"]: e for e in container["env"]}
    for name in ("ADAPTLAB_DATABASE_URL", "ADAPTLAB_SECRET_KEY", "ADAPTLAB_INSTRUCTOR_TOKEN"):
        assert "secretKeyRef" in env[name]["valueFrom"], name
        secret = env[name]["valueFrom"]["secretKeyRef"]
        assert secret["name"] == kinds["Secret"]["metadata"]["name"]
        assert secret["key"] in kinds["Secret"]["stringData"], name

    annotations = kinds["Ingress"]["metadata"]["annotations"]
    for timeout in ("proxy-read-timeout", "proxy-send-timeout"):
        assert int(annotations[f"nginx.ingress.kubernetes.io/{timeout}"]) >= 3600
    assert not any("affinity" in key for key in annotations), "no session affinity needed"

    scrape = [d for d in documents if isinstance(d, dict) and "scrape_configs" in d]
    assert scrape and scrape[0]["scrape_configs"][0]["metrics_path"] == "/metrics"
