"""The rough edges a class meets first: a mistyped address, a lesson file with an error,
the catalogue's papers and order, and what ``adaptlab serve`` says when it starts or
cannot (server/error_pages.py, server/papers.py, server/catalogue.py, server/startup.py).
"""

from __future__ import annotations

import os
import re
import select
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

from adaptlab.server.catalogue import LessonCatalog, papers_with_lessons
from adaptlab.server.papers import PAPERS
from adaptlab.server.settings import Settings
from adaptlab.server.startup import browser_url, startup_lines
from tests.server.support import FIXTURE_LESSON

ADAPTLAB = str(Path(sys.executable).parent / "adaptlab")
REPO = Path(__file__).resolve().parents[2]


def _variant(lessons_dir: Path, stem: str, *, title: str, paper: str, order: int | None) -> None:
    """A copy of the fixture lesson with its own title, paper and (optional) order."""
    text = FIXTURE_LESSON.read_text(encoding="utf-8")
    text = re.sub(r'(?m)^title: .*$', f'title: "{title}"', text, count=1)
    text = re.sub(r'(?m)^paper: .*$', f'paper: "{paper}"', text, count=1)
    if order is not None:
        text = text.replace(f'paper: "{paper}"', f'paper: "{paper}"\norder: {order}', 1)
    (lessons_dir / f"{stem}.yaml").write_text(text, encoding="utf-8")


def _broken_with_unknown_key(lessons_dir: Path, stem: str) -> int:
    """A copy of the fixture lesson with an unknown key on its last line; returns the line."""
    text = FIXTURE_LESSON.read_text(encoding="utf-8").rstrip("\n") + "\ncolour: blue\n"
    (lessons_dir / f"{stem}.yaml").write_text(text, encoding="utf-8")
    return text.count("\n")


# --------------------------------------------------------------------------- 404 page


def test_a_missing_lesson_is_a_404_page_that_links_to_the_catalogue(make_client) -> None:
    client = make_client()
    response = client.get("/lessons/nope")
    assert response.status_code == 404
    assert response.headers["content-type"].startswith("text/html")
    assert "default-src 'self'" in response.headers["content-security-policy"]
    body = response.text
    assert "“nope”" in body and "does not exist" in body
    assert '<a href="/" data-testid="catalogue-link">' in body
    assert "<script" not in body  # nothing the CSP would have to refuse


def test_any_unknown_page_is_a_404_page_but_the_api_keeps_json(make_client) -> None:
    client = make_client()
    page = client.get("/no/such/page")
    assert page.status_code == 404 and page.headers["content-type"].startswith("text/html")
    assert "There is no page at /no/such/page" in page.text
    for url in ("/api/lessons/nope", "/api/no_such_endpoint", "/api/lessons/nope/run"):
        response = client.get(url)
        assert response.status_code == 404, url
        assert response.headers["content-type"] == "application/json", url
        assert "detail" in response.json(), url


def test_the_404_page_escapes_the_address(make_client) -> None:
    body = make_client().get("/lessons/%3Cimg%20src%3Dx%20onerror%3Dalert(1)%3E").text
    assert "<img" not in body
    assert "&lt;img src=x onerror=alert(1)&gt;" in body


# --------------------------------------------------------------------------- broken lesson


def test_a_broken_lesson_page_lists_its_errors_with_file_and_line(
    make_client, lessons_dir: Path
) -> None:
    line = _broken_with_unknown_key(lessons_dir, "p003_broken")
    (lessons_dir / "p001_syntax.yaml").write_text("title: [unclosed\n", encoding="utf-8")
    client = make_client()

    response = client.get("/lessons/p003_broken")
    assert response.status_code == 200  # the lesson exists; this is its page until fixed
    assert response.headers["content-type"].startswith("text/html")
    assert response.headers["cache-control"] == "no-store"  # the fix shows on a reload
    body = response.text
    expected = f"p003_broken.yaml:{line}: colour: unknown key (not part of the lesson schema)"
    assert f"<li><code>{expected}</code></li>" in body
    assert "This lesson cannot start" in body and "adaptlab check" in body
    assert str(lessons_dir) not in body  # the server's directories are not shown
    assert "<script" not in body  # no lesson script: no websocket retrying for ever

    syntax = client.get("/lessons/p001_syntax").text
    assert re.search(r"<code>p001_syntax\.yaml:\d+: [^<]*YAML syntax", syntax), syntax

    # The catalogue lists both under the paper their file names give, with the first error.
    entries = {e["id"]: e for e in client.get("/api/lessons").json()}
    assert entries["p003_broken"]["broken"] is True
    assert entries["p003_broken"]["paper"] == "003"
    assert entries["p003_broken"]["first_error"] == expected
    assert entries["p003_broken"]["order"] == 100
    assert "YAML syntax" in entries["p001_syntax"]["first_error"]
    papers = {p["id"]: p["lessons"] for p in client.get("/api/papers").json()}
    assert "p003_broken" in papers["003"] and "p001_syntax" in papers["001"]
    # A fixed file is a lesson again at the next request.
    (lessons_dir / "p003_broken.yaml").write_text(
        FIXTURE_LESSON.read_text(encoding="utf-8"), encoding="utf-8"
    )
    stat = (lessons_dir / "p003_broken.yaml").stat()
    os.utime(lessons_dir / "p003_broken.yaml", ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))
    assert "lesson-problems" not in client.get("/lessons/p003_broken").text


def test_a_broken_lessons_websocket_closes_with_a_reason_to_reload(
    make_client, lessons_dir: Path
) -> None:
    _broken_with_unknown_key(lessons_dir, "broken")
    client = make_client()
    with client.websocket_connect("/ws/broken") as ws:
        assert ws.receive_json()["code"] == "broken_lesson"
        close = ws.receive()
    assert close["type"] == "websocket.close" and close["code"] == 4422
    assert "reload the page" in close["reason"]
    with client.websocket_connect("/ws/nope") as ws:
        assert ws.receive_json()["code"] == "unknown_lesson"
        close = ws.receive()
    assert close["code"] == 4404 and "catalogue" in close["reason"]


# --------------------------------------------------------------------------- papers, order


def test_the_five_papers_are_named_from_their_seeds() -> None:
    assert sorted(PAPERS) == ["000", "001", "002", "003", "004"]
    assert PAPERS["000"].short_authors == "Šelmić & Lewis" and PAPERS["000"].year == 2000
    assert PAPERS["000"].title.startswith("Neural network approximation of piecewise")
    assert PAPERS["001"].short_authors == "Rossomando, Soria & Carelli"
    assert PAPERS["001"].year == 2013 and "sliding mode compensator" in PAPERS["001"].title
    assert PAPERS["002"].short_authors == "Gutiérrez, Lewis & Lowe" and PAPERS["002"].year == 1998
    assert PAPERS["002"].title.endswith("comparison with PD and PID controllers")
    # Our copy of paper 003 does not name its authors or year: left empty, and said so.
    assert PAPERS["003"].authors == () and PAPERS["003"].year is None
    assert "not in our copy" in PAPERS["003"].note
    assert PAPERS["004"].short_authors == "Li, Liu & Yan" and PAPERS["004"].year == 2005


def test_the_catalogue_orders_lessons_by_order_then_title_within_papers_in_id_order(
    make_client, lessons_dir: Path
) -> None:
    (lessons_dir / FIXTURE_LESSON.name).unlink()
    _variant(lessons_dir, "a_late", title="Alpha, but late", paper="000", order=200)
    _variant(lessons_dir, "b_first", title="Zulu, but first", paper="000", order=1)
    _variant(lessons_dir, "c_default", title="Mike", paper="000", order=None)
    _variant(lessons_dir, "d_default", title="Echo", paper="000", order=None)
    _variant(lessons_dir, "e_mobile", title="Mobile", paper="004", order=None)
    _variant(lessons_dir, "f_nopaper", title="Loose", paper="", order=None)
    _variant(lessons_dir, "g_unknown", title="New paper", paper="007", order=None)
    client = make_client()

    lessons = client.get("/api/lessons").json()
    # The list keeps its file-name order and its fields; it gains each lesson's order.
    assert [e["id"] for e in lessons] == sorted(e["id"] for e in lessons)
    assert {e["id"]: e["order"] for e in lessons} == {
        "a_late": 200, "b_first": 1, "c_default": 100, "d_default": 100, "e_mobile": 100,
        "f_nopaper": 100, "g_unknown": 100,
    }  # fmt: skip
    assert all({"id", "title", "summary", "paper", "broken", "order"} <= set(e) for e in lessons)

    papers = client.get("/api/papers").json()
    assert [p["id"] for p in papers] == ["000", "004", "007", ""]
    assert papers[0]["lessons"] == ["b_first", "d_default", "c_default", "a_late"]
    assert papers[0]["short_authors"] == "Šelmić & Lewis" and papers[0]["year"] == 2000
    assert papers[0]["title"] == PAPERS["000"].title
    assert papers[1]["lessons"] == ["e_mobile"] and papers[1]["title"] == PAPERS["004"].title
    unknown = {"id": "007", "authors": [], "short_authors": "", "title": "", "venue": "",
               "year": None, "note": "", "lessons": ["g_unknown"]}  # fmt: skip
    assert papers[2] == unknown  # a paper we know nothing of is still a group of its own
    assert papers[3]["lessons"] == ["f_nopaper"]


def test_the_bundled_lessons_all_sit_under_a_named_paper() -> None:
    entries = LessonCatalog(REPO / "lessons").refresh()
    papers = papers_with_lessons(entries.values())
    assert [p["id"] for p in papers] == ["000", "001", "002", "003", "004"]
    assert all(p["title"] for p in papers)
    assert sorted(i for p in papers for i in p["lessons"]) == sorted(entries)


# --------------------------------------------------------------------------- adaptlab serve


def _env(tmp_path: Path) -> dict[str, str]:
    env = {**os.environ, "ADAPTLAB_DATA_DIR": str(tmp_path / "data"), "ADAPTLAB_WARM_UP": "false"}
    for key in ("ADAPTLAB_DATABASE_URL", "ADAPTLAB_PORT", "ADAPTLAB_HOST", "ADAPTLAB_WORKERS"):
        env.pop(key, None)
    return env


def test_serve_on_a_busy_port_says_which_and_how_to_pick_another(tmp_path: Path) -> None:
    with socket.socket() as holder:
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        port = holder.getsockname()[1]
        res = subprocess.run(
            [ADAPTLAB, "serve", "--port", str(port), "--lessons", str(tmp_path)],
            capture_output=True, text=True, timeout=120, env=_env(tmp_path), check=False,
        )  # fmt: skip
    assert res.returncode != 0
    assert f"port {port} is in use" in res.stderr, res.stderr
    assert "--port 8001" in res.stderr and "./scripts/start --port 8001" in res.stderr
    assert "Traceback" not in res.stdout + res.stderr, res.stdout + res.stderr
    assert "Open http" not in res.stdout  # nothing claims to serve


def test_serve_prints_the_address_to_open_and_the_lessons_found(
    tmp_path: Path, lessons_dir: Path
) -> None:
    line = _broken_with_unknown_key(lessons_dir, "p002_broken")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen(
        [ADAPTLAB, "serve", "--port", str(port), "--lessons", str(lessons_dir)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=_env(tmp_path),
        start_new_session=True,
    )  # fmt: skip
    out: list[str] = []
    try:
        assert proc.stdout is not None
        deadline = time.monotonic() + 90
        while not any(line.startswith("Open ") for line in out):
            assert time.monotonic() < deadline, "".join(out)
            ready, _, _ = select.select([proc.stdout], [], [], 1.0)
            if ready:
                text = proc.stdout.readline()
                assert text, f"adaptlab serve exited: {''.join(out)}"
                out.append(text)
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    printed = "".join(out)
    assert f"adaptlab: 2 lessons found in {lessons_dir}, 1 broken\n" in printed
    assert f"broken: p002_broken.yaml:{line}: colour: unknown key" in printed
    assert f"Open http://127.0.0.1:{port} in a browser\n" in printed


def test_startup_lines_on_a_classroom_network(lessons_dir: Path) -> None:
    settings = Settings(lessons_dir=lessons_dir, host="0.0.0.0", port=8080,
                        instructor_token="t" * 24)  # fmt: skip
    lines = startup_lines(settings, LessonCatalog(lessons_dir).refresh())
    assert lines[0] == f"adaptlab: 1 lesson found in {lessons_dir}, 0 broken"
    assert "Open http://127.0.0.1:8080 in a browser" in lines
    assert any("other computers: http://<this computer's address>:8080" in x for x in lines)
    assert any(f"grades.csv?token={'t' * 24}" in x for x in lines)


def test_the_address_of_an_ipv6_host_is_bracketed(lessons_dir: Path) -> None:
    settings = Settings(lessons_dir=lessons_dir, host="::1", port=8000)
    assert browser_url(settings) == "http://[::1]:8000"
