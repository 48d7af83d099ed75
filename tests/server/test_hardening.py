"""What a curious class cannot abuse (issue 14): headers, API docs, paths, origins, JSON.

Most checks go through TestClient; the ones where the wire matters (a browser's
websocket handshake, the raw bytes of a URL path) run against uvicorn on loopback.
"""

from __future__ import annotations

import http.client
import logging
from collections.abc import Iterator
from pathlib import Path

import orjson
import pytest
from starlette.websockets import WebSocketDisconnect
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect
from websockets.typing import Origin

from adaptlab.server.app import create_app
from adaptlab.server.protocol import MAX_JSON_DEPTH, ProtocolError, parse_client_message, too_deep
from adaptlab.server.security import CONTENT_SECURITY_POLICY, origin_allowed
from adaptlab.server.settings import Settings
from tests.server.support import LESSON_ID, make_settings, serve_on_loopback

EXPECTED_HEADERS = {
    "content-security-policy": CONTENT_SECURITY_POLICY,
    "x-content-type-options": "nosniff",
    "x-frame-options": "DENY",
    "referrer-policy": "no-referrer",
}


def _assert_security_headers(response) -> None:
    for name, value in EXPECTED_HEADERS.items():
        assert response.headers.get(name) == value, (response.url, name, response.headers)
    assert not any(h.lower().startswith("access-control-") for h in response.headers), (
        f"a CORS header on {response.url}: {response.headers}"
    )


def test_the_policy_is_strict() -> None:
    directives = dict(d.split(" ", 1) for d in CONTENT_SECURITY_POLICY.split("; "))
    assert directives["default-src"] == "'self'"
    assert directives["script-src"] == "'self'"  # no 'unsafe-inline', no 'unsafe-eval'
    assert directives["connect-src"] == "'self'"
    assert directives["frame-ancestors"] == "'none'"
    assert directives["object-src"] == "'none'"
    assert "http" not in CONTENT_SECURITY_POLICY  # no other host, no CDN


@pytest.mark.parametrize(
    "url",
    [
        "/",
        f"/lessons/{LESSON_ID}",
        "/api/lessons",
        f"/api/lessons/{LESSON_ID}",
        "/static/js/ws.js",
        "/vendor/katex/katex.min.css",
        "/vendor/meshcat/main.min.js",
        "/api/lessons/no_such_lesson",  # errors too
        "/static/index.html%00.js",
    ],
)
def test_every_response_carries_the_security_headers(make_client, url: str) -> None:
    response = make_client().get(url, headers={"Origin": "http://evil.example"})
    assert response.status_code in (200, 400, 404), response.status_code
    _assert_security_headers(response)


def test_no_inline_script_in_the_pages() -> None:
    static = Path(__file__).resolve().parents[2] / "static"
    for page in static.glob("*.html"):
        html = page.read_text()
        for start in range(len(html)):
            if html.startswith("<script", start):
                tag = html[start : html.index(">", start)]
                assert " src=" in tag, f"{page.name}: inline <script> {tag}"
        for handler in ("onclick=", "onsubmit=", "onload=", "onchange=", "javascript:"):
            assert handler not in html, f"{page.name}: inline handler {handler}"


def test_api_docs_are_off_by_default(make_client) -> None:
    client = make_client()
    for url in ("/docs", "/redoc", "/openapi.json", "/docs/oauth2-redirect"):
        assert client.get(url).status_code == 404, url


def test_api_docs_setting_serves_only_the_openapi_json(make_client) -> None:
    client = make_client(api_docs=True)
    response = client.get("/openapi.json")
    assert response.status_code == 200
    assert "/api/lessons" in response.json()["paths"]
    for url in ("/docs", "/redoc"):  # the pages would load Swagger/ReDoc from a CDN
        assert client.get(url).status_code == 404, url


@pytest.mark.parametrize(
    "url",
    [
        "/static/index.html%00.js",
        "/vendor/%00",
        "/vendor/katex/%00",
        "/lessons/%00",
        "/api/lessons/%00",
        "/static/%01x",
        "/static/a%0Ab",
        "/static/" + "a" * 5000,  # a name too long for the file system
        "/vendor/katex/" + "b" * 300,
    ],
)
def test_invalid_path_bytes_are_never_a_server_error(make_client, url: str) -> None:
    client = make_client()
    response = client.get(url)
    assert response.status_code in (400, 404), (url[:40], response.status_code)


def test_a_websocket_with_a_control_character_in_its_path_is_refused(make_client) -> None:
    with pytest.raises(WebSocketDisconnect), make_client().websocket_connect("/ws/a%00b"):
        pass


# --------------------------------------------------------------------------- origin


@pytest.mark.parametrize(
    ("origin", "host", "allowed", "ok"),
    [
        (None, "lab:8000", [], True),
        ("http://lab:8000", "lab:8000", [], True),
        ("https://LAB:8000", "lab:8000", [], True),  # scheme and case do not matter
        ("http://lab:8001", "lab:8000", [], False),  # another port is another site
        ("http://evil.example", "lab:8000", [], False),
        ("null", "lab:8000", [], False),  # a sandboxed or file:// page
        ("http://proxy.school", "127.0.0.1:8000", ["https://proxy.school"], True),
        ("http://proxy.school", "127.0.0.1:8000", ["proxy.school"], True),
        ("http://other.school", "127.0.0.1:8000", ["proxy.school"], False),
        ("http://lab:8000", None, [], False),
    ],
)
def test_origin_rule(origin, host, allowed, ok) -> None:
    assert origin_allowed(origin, host, allowed) is ok


def test_allowed_origins_come_comma_separated_from_the_environment(
    monkeypatch, lessons_dir: Path
) -> None:
    monkeypatch.setenv("ADAPTLAB_ALLOWED_ORIGINS", "http://proxy.school, 10.0.0.5:8000")
    settings = Settings(lessons_dir=lessons_dir)
    assert settings.allowed_origins == ["http://proxy.school", "10.0.0.5:8000"]
    with pytest.raises(ValueError, match="not an origin"):
        Settings(lessons_dir=lessons_dir, allowed_origins=["http://proxy.school/lab"])


def test_a_foreign_origin_is_refused_with_1008(make_client, caplog) -> None:
    client = make_client()
    caplog.set_level(logging.WARNING, logger="adaptlab.app")
    for _ in range(3):
        with (
            client.websocket_connect(
                f"/ws/{LESSON_ID}", headers={"origin": "http://evil.example"}
            ) as ws,
            pytest.raises(WebSocketDisconnect) as refused,
        ):
            ws.receive_text()
        assert refused.value.code == 1008
        assert "origin" in refused.value.reason
    assert client.app.state.hub.sessions == {}  # type: ignore[attr-defined]
    refusals = [r for r in caplog.records if "refused a websocket" in r.getMessage()]
    assert len(refusals) == 1, "logged once, not once per attempt"
    assert refusals[0].exc_info is None


@pytest.mark.parametrize("origin", [None, "http://testserver", "https://allowed.example"])
def test_same_host_configured_or_no_origin_is_accepted(make_client, origin) -> None:
    client = make_client(allowed_origins=["allowed.example"])
    headers = {} if origin is None else {"origin": origin}
    with client.websocket_connect(f"/ws/{LESSON_ID}", headers=headers) as ws:
        assert orjson.loads(ws.receive_text())["type"] == "hello"


# --------------------------------------------------------------------------- JSON depth


def _nested(depth: int) -> str:
    return '{"type": "set", "id": "kv", "value": ' + "[" * depth + "1" + "]" * depth + "}"


def test_deep_nesting_is_refused_before_parsing() -> None:
    # Depth counts the message object itself.
    assert not too_deep(_nested(MAX_JSON_DEPTH - 1).encode())
    assert too_deep(_nested(MAX_JSON_DEPTH).encode())
    assert not too_deep(b'{"type": "set", "id": "kv", "value": "' + b"[" * 100 + b'"}')
    assert not too_deep(b'{"a": "\\"' + b"{" * 100 + b'"}')  # an escaped quote, still a string
    for raw in (_nested(5000)[:4000], "[" * 4000, "{" * 2000 + "}" * 2000):
        with pytest.raises(ProtocolError) as refused:
            parse_client_message(raw)
        assert refused.value.code in ("too_deep", "bad_json"), raw[:20]
    with pytest.raises(ProtocolError) as refused:
        parse_client_message("[" * 2000 + "]" * 2000)
    assert refused.value.code == "too_deep"


def test_deep_nesting_gets_its_own_error_and_the_session_carries_on(
    make_client, connect, caplog
) -> None:
    client = make_client(start_playing=False)
    socket = connect(client)
    socket.recv_until("frame")
    caplog.set_level(logging.DEBUG)
    for text in (_nested(MAX_JSON_DEPTH), "[" * 2000 + "]" * 2000, '{"a":' * 500 + "1" + "}" * 500):
        socket.send_text(text)
        error = socket.recv(timeout=2.0)
        assert error["type"] == "error" and error["code"] == "too_deep", error
        assert error["where"] == "message" and error["message"]
    socket.send({"type": "speed", "value": 2})
    assert socket.recv_until("frame")["speed"] == 2
    socket.send({"type": "set", "id": "kv", "value": 30})
    assert socket.recv_until("ack")["value"] == 30.0
    assert not [r for r in caplog.records if r.exc_info], "a traceback was logged"


# --------------------------------------------------------------------------- on the wire


@pytest.fixture
def live_server(lessons_dir: Path) -> Iterator[int]:
    """The port of a uvicorn server on 127.0.0.1, in a thread."""
    with serve_on_loopback(create_app(make_settings(lessons_dir, warm_up=False))) as port:
        yield port


def test_on_the_wire_nul_paths_are_400_with_headers(live_server: int) -> None:
    for path in ("/static/index.html%00.js", "/vendor/%00", "/lessons/%00"):
        conn = http.client.HTTPConnection("127.0.0.1", live_server, timeout=5)
        conn.request("GET", path)
        response = conn.getresponse()
        assert response.status == 400, (path, response.status)
        assert response.getheader("x-content-type-options") == "nosniff"
        conn.close()


def test_on_the_wire_a_browser_from_another_site_is_refused(live_server: int) -> None:
    url = f"ws://127.0.0.1:{live_server}/ws/{LESSON_ID}"
    with (
        connect(url, origin=Origin("http://evil.example"), close_timeout=2) as ws,
        pytest.raises(ConnectionClosed) as closed,
    ):
        ws.recv(timeout=5)
    assert closed.value.rcvd is not None
    assert closed.value.rcvd.code == 1008
    assert "origin" in closed.value.rcvd.reason
    own = f"http://127.0.0.1:{live_server}"
    with connect(url, origin=Origin(own), max_size=None, close_timeout=2) as ws:
        assert orjson.loads(ws.recv(timeout=5))["type"] == "hello"
    with connect(url, max_size=None, close_timeout=2) as ws:  # no Origin: not a browser
        assert orjson.loads(ws.recv(timeout=5))["type"] == "hello"
