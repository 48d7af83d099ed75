"""Only the instructor drives the studio: a real viser server on loopback, real websockets.

`Page` below speaks viser's wire protocol as its page does (msgpack messages up; zstd
msgpack windows down, server/studio.py has the format's source), so what is checked is
what a browser tab could do: the token, the Origin of the handshake, the per-client
GUI, and where "Save lesson" may write.
"""

from __future__ import annotations

import contextlib
import http.client
import http.server
import socket
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import msgspec
import pytest
import viser
import websockets.sync.client
import zstandard
from viser import _messages as vm
from websockets.exceptions import InvalidStatus
from websockets.typing import Origin, Subprotocol

from adaptlab.server.cli import main
from adaptlab.server.settings import Settings
from adaptlab.server.studio import Studio, StudioError, lesson_file_name_problem
from tests.conftest import LESSONS

TOKEN = "t0k3n-for-the-tests-only-0123456789"
LESSON = LESSONS / "p000_jump_nodes.yaml"
RUN, PARAM = "augmented_nn", "controller.jump_nodes"  # an int slider, 0..6 (3 in the lesson)
WAIT_S = 20.0  # generous: the machine may be busy


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Page:
    """One browser tab of the studio over a real websocket."""

    def __init__(self, port: int, origin: str | None = None, cookie: str | None = None):
        self.ws = websockets.sync.client.connect(
            f"ws://127.0.0.1:{port}",
            origin=Origin(origin) if origin else None,
            subprotocols=[Subprotocol(f"viser-v{viser.__version__}")],
            additional_headers={"Cookie": cookie} if cookie else None,
            max_size=None, open_timeout=10,
        )  # fmt: skip
        self.gui: dict[str, dict[str, Any]] = {}  # uuid -> {type, label, value, content, folder}
        self._zstd = zstandard.ZstdDecompressor()
        # viser registers a client (and builds its GUI) at its first camera message.
        self.send(vm.ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0), position=(3.0, 3.0, 3.0), fov=1.0, near=0.01,
            far=100.0, image_height=480, image_width=640, look_at=(0.0, 0.0, 0.0),
            up_direction=(0.0, 0.0, 1.0)))  # fmt: skip

    def close(self) -> None:
        self.ws.close()

    def send(self, message: vm.Message) -> None:
        self.ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))

    def _take(self, frame: bytes) -> None:
        inner_len = int.from_bytes(frame[:8], "little")
        packed_len = int.from_bytes(frame[8:16], "little")
        inner = self._zstd.decompress(frame[16 : 16 + packed_len], max_output_size=inner_len)
        for m in msgspec.msgpack.decode(inner)["messages"]:
            kind = m["type"]
            if kind == "GuiRemoveMessage":
                self.gui.pop(m["uuid"], None)
            elif kind == "GuiUpdateMessage" and m["uuid"] in self.gui:
                self.gui[m["uuid"]].update(m["updates"])
            elif kind.startswith("Gui") and "uuid" in m and isinstance(m.get("props"), dict):
                self.gui[m["uuid"]] = {"type": kind, "folder": m.get("container_uuid"),
                                       "value": m.get("value"), **m["props"]}  # fmt: skip

    def pump(self, until: Callable[[], bool], what: str, timeout: float = WAIT_S) -> None:
        deadline = time.monotonic() + timeout
        while not until():
            left = deadline - time.monotonic()
            assert left > 0, f"the page never showed {what}; it shows {self.labels()}"
            with contextlib.suppress(TimeoutError):
                self._take(self.ws.recv(timeout=min(left, 0.5)))  # type: ignore[arg-type]

    def labels(self) -> set[str]:
        return {e["label"] for e in self.gui.values() if e.get("label")}

    def uuid(self, label: str, folder: str | None = None) -> str:
        folders = {u: e["label"] for u, e in self.gui.items() if e["type"] == "GuiFolderMessage"}
        found = [u for u, e in self.gui.items() if e.get("label") == label
                 and (folder is None or folders.get(e["folder"]) == folder)]  # fmt: skip
        assert len(found) == 1, f"{label!r} in {folder!r}: {len(found)} elements"
        return found[0]

    def markdown(self) -> str:
        # viser sends a markdown element's text as its "_markdown" property.
        return "\n".join(str(e.get("_markdown", "")) for e in self.gui.values()
                         if e["type"] == "GuiMarkdownMessage")  # fmt: skip

    def wait_for_text(self, text: str) -> None:
        self.pump(lambda: text in self.markdown(), f"the text {text!r}")

    def set(self, uuid: str, value: Any) -> None:
        self.send(vm.GuiUpdateMessage(uuid, {"value": value}))

    def click(self, uuid: str) -> None:
        self.send(vm.GuiUpdateMessage(uuid, {"value": True}))


def _studio(tmp_path, **kwargs) -> Studio:
    kwargs.setdefault("settings", Settings(instructor_token=TOKEN))
    st = Studio(LESSON, port=_free_port(), lessons_dir=tmp_path, **kwargs)
    st.start()
    return st


@pytest.fixture
def studio(tmp_path):
    st = _studio(tmp_path)
    yield st
    st.stop()


def _own_origin(st: Studio) -> str:
    return f"http://127.0.0.1:{st.port}"


def _get(st: Studio, path: str, headers: dict[str, str] | None = None):
    conn = http.client.HTTPConnection("127.0.0.1", st.port, timeout=10)
    try:
        conn.request("GET", path, headers=headers or {})
        res = conn.getresponse()
        return res.status, dict(res.getheaders()), res.read()
    finally:
        conn.close()


def _cookie(st: Studio, token: str) -> str:
    status, headers, _ = _get(st, f"/?token={token}")
    assert status == 303 and headers["Location"] == "/", (status, headers)
    assert "HttpOnly" in headers["Set-Cookie"] and "SameSite=Strict" in headers["Set-Cookie"]
    return headers["Set-Cookie"].split(";", 1)[0]


def _unlocked_page(st: Studio) -> Page:
    page = Page(st.port, origin=_own_origin(st), cookie=_cookie(st, st.token))
    page.pump(lambda: "Save lesson" in page.labels(), "the unlocked panel")
    return page


def _locked_page(st: Studio, origin: str | None = None) -> Page:
    page = Page(st.port, origin=origin or _own_origin(st))
    page.pump(lambda: "Unlock" in page.labels(), "the lock")
    return page


# -- binding ---------------------------------------------------------------------------------


def test_a_non_loopback_host_needs_allow_remote(tmp_path, capsys):
    with pytest.raises(StudioError, match="--allow-remote"):
        Studio(LESSON, host="0.0.0.0", port=_free_port(), lessons_dir=tmp_path)
    assert main(["studio", str(LESSON), "--host", "0.0.0.0"]) == 2
    err = capsys.readouterr().err
    assert "0.0.0.0 is not a loopback address" in err and "--allow-remote" in err, err


# -- the Origin of the handshake -------------------------------------------------------------


@pytest.mark.parametrize("origin", [
    "http://evil.example", "http://evil.example:{port}", "https://127.0.0.1.evil.example:{port}",
    "http://127.0.0.1:{other}", "http://localhost:{other}", "null", "file://",
])  # fmt: skip
def test_a_foreign_origin_is_refused_at_the_handshake(studio, origin):
    origin = origin.format(port=studio.port, other=studio.port + 1)
    with pytest.raises(InvalidStatus) as refused:
        Page(studio.port, origin=origin)
    assert refused.value.response.status_code == 403
    assert b"origin not allowed" in refused.value.response.body
    time.sleep(0.2)
    assert studio.server.get_clients() == {}, "a refused handshake must not become a client"


@pytest.mark.parametrize("origin", ["http://127.0.0.1:{port}", "http://localhost:{port}", None])
def test_the_studios_own_origin_and_scripts_connect(studio, origin):
    page = _locked_page(studio, origin=origin.format(port=studio.port) if origin else None)
    page.close()


# -- the token -------------------------------------------------------------------------------


def test_a_client_without_the_token_sees_a_lock_and_changes_nothing(studio, tmp_path):
    owner = _unlocked_page(studio)
    intruder = _locked_page(studio)
    assert intruder.labels() == {"Instructor token", "Unlock"}, intruder.labels()
    slider = owner.uuid(PARAM, folder=f"Parameters: {RUN}")
    before = studio.sims[RUN].get(PARAM)
    assert before not in (1, 2)
    # The intruder knows every uuid of the owner's panel and sends what the owner would.
    intruder.set(slider, 1)
    intruder.set(owner.uuid("File name"), "intruder.yaml")
    intruder.click(owner.uuid("Save lesson"))
    intruder.click(owner.uuid("Play / pause"))
    intruder.set(intruder.uuid("Instructor token"), "not-the-token")
    intruder.click(intruder.uuid("Unlock"))  # answered after the messages above
    intruder.wait_for_text("Wrong token")
    time.sleep(0.3)
    assert studio.sims[RUN].get(PARAM) == before, "a locked client changed a parameter"
    assert not studio.playing, "a locked client pressed play"
    assert list(tmp_path.iterdir()) == [], "a locked client saved a lesson"
    assert "Save lesson" not in intruder.labels()
    # The same messages from the owner do act.
    owner.set(slider, 2)
    owner.wait_for_text(f"{RUN}: {PARAM} = 2")
    assert studio.sims[RUN].get(PARAM) == 2
    owner.set(owner.uuid("File name"), "mine.yaml")
    owner.click(owner.uuid("Save lesson"))
    owner.wait_for_text("Saved")
    assert [p.name for p in tmp_path.iterdir()] == ["mine.yaml"]
    owner.close()
    intruder.close()


def test_the_token_field_unlocks(studio, tmp_path):
    page = _locked_page(studio)
    page.set(page.uuid("Instructor token"), TOKEN)
    page.click(page.uuid("Unlock"))
    page.pump(lambda: "Save lesson" in page.labels(), "the unlocked panel")
    assert "Instructor token" not in page.labels()
    page.set(page.uuid(PARAM, folder=f"Parameters: {RUN}"), 4)
    page.wait_for_text(f"{RUN}: {PARAM} = 4")
    page.click(page.uuid("Save lesson"))
    page.wait_for_text("Saved")
    assert (tmp_path / "p000_jump_nodes_studio.yaml").is_file()
    page.close()


def test_the_url_token_sets_a_cookie_only_when_right(studio):
    status, headers, body = _get(studio, "/?token=wrong")
    assert status == 403 and "Set-Cookie" not in headers and b"Wrong token" in body
    # A link another site's page follows: its token is not even tried.
    status, headers, _ = _get(studio, f"/?token={TOKEN}", {"Sec-Fetch-Site": "cross-site"})
    assert status == 200 and "Set-Cookie" not in headers
    status, headers, body = _get(studio, "/")
    assert status == 200 and b"<html" in body.lower()
    assert headers["X-Frame-Options"] == "DENY", "the studio page must not be framed"
    forged = Page(studio.port, origin=_own_origin(studio),
                  cookie=f"adaptlab_studio_{studio.port}=forged")  # fmt: skip
    forged.pump(lambda: "Unlock" in forged.labels(), "the lock")
    forged.close()
    page = _unlocked_page(studio)
    page.close()


def test_a_random_token_is_made_when_none_is_configured(tmp_path):
    st = _studio(tmp_path, settings=Settings(instructor_token=None))
    try:
        assert len(st.token) >= 24 and st.token != TOKEN
        assert st.instructor_url == f"http://127.0.0.1:{st.port}/?token={st.token}"
        _unlocked_page(st).close()
    finally:
        st.stop()


def test_wrong_tokens_are_limited(studio):
    page = _locked_page(studio)
    field, unlock = page.uuid("Instructor token"), page.uuid("Unlock")
    limit = 10  # the default studio_token_failures_per_minute
    for i in range(1, limit + 1):
        page.set(field, f"wrong-{i}")
        page.click(unlock)
        page.wait_for_text(f"Wrong token ({i} of the {limit}")
    page.set(field, TOKEN)
    page.click(unlock)
    page.wait_for_text("Too many wrong tokens")
    assert "Save lesson" not in page.labels()
    status, _, body = _get(studio, f"/?token={TOKEN}")
    assert status == 403 and b"Too many" in body, "the URL is limited like the field"
    page.close()


# -- saving ----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", [
    "../escape.yaml", "/elsewhere/escape.yaml", "sub/escape.yaml", "..\\escape.yaml",
    "escape\x00.yaml", "..yaml", ".hidden.yaml", "escape.txt", "", "C:escape.yaml",
    "a" * 200 + ".yaml",
])  # fmt: skip
def test_save_refuses_names_that_leave_the_directory(tmp_path, name):
    lessons = tmp_path / "lessons"
    lessons.mkdir()
    st = Studio(LESSON, port=_free_port(), lessons_dir=lessons,
                settings=Settings(instructor_token=TOKEN))  # fmt: skip
    try:
        message = st.save(name)
    finally:
        st.stop()
    assert message.startswith("**Not saved:**"), message
    assert list(tmp_path.rglob("*.yaml")) == [] and list(lessons.iterdir()) == []
    assert lesson_file_name_problem(name, 100) is not None


def test_save_does_not_overwrite_without_the_checkbox(studio, tmp_path):
    page = _unlocked_page(studio)
    name_field, save = page.uuid("File name"), page.uuid("Save lesson")
    page.set(name_field, "kept.yaml")
    page.click(save)
    page.wait_for_text("Saved")
    first = (tmp_path / "kept.yaml").read_text()
    page.set(page.uuid(PARAM, folder=f"Parameters: {RUN}"), 5)
    page.wait_for_text(f"{RUN}: {PARAM} = 5")
    page.click(save)
    page.wait_for_text("already exists")
    assert (tmp_path / "kept.yaml").read_text() == first
    page.set(page.uuid("Overwrite an existing file"), True)
    page.click(save)
    page.wait_for_text("Saved")
    assert "jump_nodes: 5" in (tmp_path / "kept.yaml").read_text()
    # The box is cleared by each save: the next one needs it ticked again.
    page.set(page.uuid(PARAM, folder=f"Parameters: {RUN}"), 6)
    page.wait_for_text(f"{RUN}: {PARAM} = 6")
    page.click(save)
    page.wait_for_text("already exists")
    assert "jump_nodes: 5" in (tmp_path / "kept.yaml").read_text()
    for bad in ("../escape.yaml", "/elsewhere/escape.yaml", "a\x00.yaml"):
        page.set(name_field, bad)
        page.click(save)
        page.wait_for_text(f"**Not saved:** {bad!r}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept.yaml"]
    assert not (tmp_path.parent / "escape.yaml").exists()
    page.close()


def test_save_never_follows_a_link(studio, tmp_path):
    outside = tmp_path.parent / f"{tmp_path.name}-outside.yaml"
    outside.write_text("precious\n")
    try:
        (tmp_path / "link.yaml").symlink_to(outside)
        assert studio.save("link.yaml").startswith("**Not saved:**")
        assert studio.save("link.yaml", overwrite=True).startswith("**Not saved:**")
        assert outside.read_text() == "precious\n"
    finally:
        outside.unlink()


# -- the real page ---------------------------------------------------------------------------

_FOREIGN_PAGE = """<html><body><script>
window.result = "pending";
const ws = new WebSocket("ws://127.0.0.1:{port}/", ["viser-v{version}"]);
ws.onopen = () => window.result = "open";
ws.onclose = (e) => {{ if (window.result !== "open") window.result = "refused " + e.code; }};
</script></body></html>"""


@pytest.mark.browser
def test_in_chromium_the_printed_address_unlocks_and_a_foreign_page_cannot(tmp_path):
    """viser's page drops the query string from its websocket address, so the token of the
    printed address reaches the websocket only through the cookie the studio sets."""
    sync_api = pytest.importorskip("playwright.sync_api", reason="Playwright is not installed")
    chromium = Path("/usr/bin/chromium")
    if not chromium.exists():
        pytest.skip(f"{chromium} is missing (apt-get install chromium)")
    st = _studio(tmp_path, settings=Settings(instructor_token=None))
    body = _FOREIGN_PAGE.format(port=st.port, version=viser.__version__).encode()

    class ForeignSite(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802 (the http.server interface)
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args: Any) -> None:
            pass

    foreign = http.server.HTTPServer(("127.0.0.1", _free_port()), ForeignSite)
    threading.Thread(target=foreign.serve_forever, daemon=True).start()
    timeout_ms = WAIT_S * 3000
    try:
        with sync_api.sync_playwright() as p:
            b = p.chromium.launch(executable_path=str(chromium), args=["--no-sandbox",
                                                                        "--disable-gpu"])
            try:
                tab = b.new_context().new_page()
                tab.goto(st.url)
                tab.get_by_text("Unlock", exact=True).wait_for(timeout=timeout_ms)
                assert tab.get_by_text("Save lesson").count() == 0
                tab.goto(st.instructor_url)
                tab.get_by_text("Save lesson", exact=True).wait_for(timeout=timeout_ms)
                assert "token" not in tab.url, f"the token stayed in the address: {tab.url}"
                # Another site's page in the same browser, which holds the cookie.
                evil = tab.context.new_page()
                evil.goto(f"http://127.0.0.1:{foreign.server_port}/")
                evil.wait_for_function("window.result !== 'pending'", timeout=timeout_ms)
                assert evil.evaluate("window.result").startswith("refused")
                assert len(st.server.get_clients()) == 1
            finally:
                b.close()
    finally:
        foreign.shutdown()
        st.stop()
