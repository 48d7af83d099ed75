"""The lesson pages in a real browser, against a real server.

Debian's chromium (``/usr/bin/chromium``) is driven by Playwright's sync API; no
browser is ever downloaded. The server is started here, on loopback, on a free port,
exactly as a teacher would start it (``python -m adaptlab.server.cli serve ...``).

What is checked is what a student would notice: the catalogue lists the lessons, the
3D view draws a moving robot, plot samples stream in, moving the jump-nodes control
with the keyboard is applied by the server and shown, reset rewinds, a server restart
is survived, and the page never talks to anything but the lab server (classrooms are
offline: a CDN reference would break them) nor does anything its Content-Security-Policy
forbids (a violation is reported, and the page would be broken where it happened).

Set ``ADAPTLAB_TEST_URL=http://127.0.0.1:PORT`` to run against a server that is
already running instead of starting one.
"""

from __future__ import annotations

import base64
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from collections.abc import Iterator, Mapping
from pathlib import Path
from urllib.parse import urlsplit

import pytest

pytestmark = pytest.mark.browser

playwright_sync = pytest.importorskip(
    "playwright.sync_api", reason="Playwright for Python is not installed (pip install playwright)"
)

REPO = Path(__file__).resolve().parents[2]
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
LOOPBACK = {"127.0.0.1", "localhost", "::1", "[::1]"}
SERVER_START_TIMEOUT_S = 120.0  # a cold start may compile the numba kernels


# --------------------------------------------------------------------------- server


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _get_json(url: str, timeout: float = 5.0):
    with urllib.request.urlopen(url, timeout=timeout) as res:  # noqa: S310 (loopback only)
        return json.loads(res.read())


class Server:
    """``python -m adaptlab.server.cli serve`` as a subprocess on 127.0.0.1:port, on ``lessons``
    (default the bundled ones), with ``data`` as its data directory when given and
    ``env`` added to (a None value: removed from) its environment. Restartable on the
    same port; ``kill`` is a SIGKILL (a crash)."""

    def __init__(
        self,
        port: int | None = None,
        lessons: str | Path = "lessons",
        data: Path | None = None,
        env: Mapping[str, str | None] | None = None,
    ) -> None:
        self.port = port or _free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.lessons, self.data, self.env = lessons, data, dict(env or {})
        self.proc: subprocess.Popen[bytes] | None = None
        # The server's output, kept out of the repository, shown when it fails to start.
        self.log = Path(tempfile.gettempdir()) / f"adaptlab-browser-server-{self.port}.log"

    def start(self, compiled: bool = True) -> Server:
        """Start and wait until it answers HTTP and, if ``compiled``, until every system's
        first load is done (server/warmup.py)."""
        cmd = [sys.executable, "-m", "adaptlab.server.cli", "serve", "--host", "127.0.0.1",
               "--port", str(self.port), "--lessons", str(self.lessons)]  # fmt: skip
        env = dict(os.environ)
        if self.data is not None:
            env["ADAPTLAB_DATA_DIR"] = str(self.data)
        for key, value in self.env.items():
            if value is None:
                env.pop(key, None)
            else:
                env[key] = value
        with open(self.log, "wb") as log:
            self.proc = subprocess.Popen(
                cmd, cwd=REPO, stdout=log, stderr=subprocess.STDOUT, env=env
            )
        deadline = time.monotonic() + SERVER_START_TIMEOUT_S
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                pytest.fail(f"the server exited with {self.proc.returncode}:\n{self.output()}")
            try:
                # Up, and every system compiled (server/warmup.py): a test's session starts
                # with its hello, not with "preparing".
                status = _get_json(f"{self.url}/api/status", timeout=2.0)
                if not (compiled and status["compiling"]):
                    return self
            except (urllib.error.URLError, ConnectionError, TimeoutError, json.JSONDecodeError):
                pass
            time.sleep(0.25)
        self.stop()
        pytest.fail(
            f"the server was not up with its simulation core loaded within "
            f"{SERVER_START_TIMEOUT_S:.0f} s:\n{self.output()}"
        )

    def kill(self) -> None:
        """SIGKILL: the server dies as in a crash, with no shutdown of its own."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(timeout=10)

    def output(self) -> str:
        try:
            return self.log.read_text(errors="replace")[-4000:]
        except OSError:
            return ""

    def stop(self) -> None:
        if self.proc is None or self.proc.poll() is not None:
            return
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=10)


@pytest.fixture(scope="module")
def base_url() -> Iterator[str]:
    external = os.environ.get("ADAPTLAB_TEST_URL")
    if external:
        yield external.rstrip("/")
        return
    server = Server().start()
    try:
        yield server.url
    finally:
        server.stop()


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.exists():
        pytest.skip(
            f"{CHROMIUM} is missing (apt-get install chromium); "
            "browsers are never downloaded by these tests"
        )
    with playwright_sync.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


# Installed before any page script runs (Playwright's init scripts are not subject to
# the page's CSP): every CSP violation becomes one console line with a known prefix.
_REPORT_CSP_VIOLATIONS_JS = """
document.addEventListener("securitypolicyviolation", (e) => {
  console.warn(`CSP violation: ${e.violatedDirective} blocked ${e.blockedURI || "inline"}`
    + ` at ${e.sourceFile || "?"}:${e.lineNumber} (${(e.sample || "").slice(0, 60)})`);
});
"""


class Watched:
    """A page plus everything it did on the network and in the console."""

    def __init__(self, page) -> None:
        self.page = page
        self.requests: list[str] = []
        self.failed: list[str] = []
        self.bad_responses: list[str] = []
        self.console_errors: list[str] = []
        self.csp_violations: list[str] = []
        self.csp_headers: list[str] = []
        page.add_init_script(_REPORT_CSP_VIOLATIONS_JS)
        page.on("console", self._on_console)
        page.on(
            "response",
            lambda r: (
                r.request.resource_type == "document"
                and self.csp_headers.append(r.headers.get("content-security-policy", ""))
            ),
        )
        page.on("request", lambda r: self.requests.append(r.url))
        page.on("websocket", lambda ws: self.requests.append(ws.url))
        page.on("requestfailed", lambda r: self.failed.append(f"{r.url}: {r.failure}"))
        page.on(
            "response",
            lambda r: r.status >= 400 and self.bad_responses.append(f"{r.status} {r.url}"),
        )
        page.on("console", lambda m: m.type == "error" and self.console_errors.append(m.text))
        page.on("pageerror", lambda e: self.console_errors.append(f"uncaught: {e}"))

    def _on_console(self, message) -> None:
        text = message.text
        # Chromium's own report ("Refused to ... Content Security Policy ...") and ours.
        if text.startswith("CSP violation:") or "Content Security Policy" in text:
            self.csp_violations.append(text)

    def assert_clean(self) -> None:
        """Only loopback was contacted, nothing failed, nothing was logged as an error,
        and the page, served with a Content-Security-Policy, violated none of it."""
        assert self.csp_headers and all("default-src 'self'" in h for h in self.csp_headers), (
            f"a page came without the Content-Security-Policy: {self.csp_headers}"
        )
        assert not self.csp_violations, f"CSP violations: {self.csp_violations}"
        outside = []
        for url in self.requests:
            parts = urlsplit(url)
            if parts.scheme in ("data", "blob", "about"):
                continue
            if parts.hostname not in LOOPBACK:
                outside.append(url)
        assert not outside, f"the page contacted hosts outside loopback: {outside}"
        assert not self.failed, f"failed requests: {self.failed}"
        assert not self.bad_responses, f"error responses: {self.bad_responses}"
        assert not self.console_errors, f"console errors: {self.console_errors}"


@pytest.fixture
def watched(browser) -> Iterator[Watched]:
    context = browser.new_context(viewport={"width": 1366, "height": 768})
    page = context.new_page()
    page.set_default_timeout(20_000)
    try:
        yield Watched(page)
    finally:
        context.close()


# --------------------------------------------------------------------------- helpers


def _paper000_lesson_with_jump_nodes(base_url: str) -> str:
    """The id of a paper-000 lesson that has a ``jump_nodes`` control."""
    lessons = _get_json(f"{base_url}/api/lessons")
    ids = [item["id"] for item in lessons if str(item["id"]).startswith("p000")]
    assert ids, f"no paper-000 lesson in /api/lessons: {[item['id'] for item in lessons]}"
    # Prefer the lesson made for it, then any whose detail lists the control.
    ids.sort(key=lambda i: (i != "p000_jump_nodes", i))
    seen_detail = False
    for lesson_id in ids:
        try:
            detail = _get_json(f"{base_url}/api/lessons/{lesson_id}")
        except (urllib.error.URLError, json.JSONDecodeError):
            continue
        seen_detail = True
        if '"jump_nodes"' in json.dumps(detail):
            return lesson_id
    if not seen_detail:  # no detail endpoint: trust the naming, the page will tell
        return ids[0]
    pytest.fail(f"no paper-000 lesson declares a control with id 'jump_nodes' (looked at {ids})")


# Decode screenshots inside the browser (no imaging library needed on the Python side).
_IMAGE_STATS_JS = """
async ([first, second]) => {
  async function pixels(b64) {
    const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
    const bitmap = await createImageBitmap(new Blob([bytes], {type: "image/png"}));
    const canvas = new OffscreenCanvas(bitmap.width, bitmap.height);
    const ctx = canvas.getContext("2d");
    ctx.drawImage(bitmap, 0, 0);
    return ctx.getImageData(0, 0, bitmap.width, bitmap.height).data;
  }
  const a = await pixels(first), b = await pixels(second);
  const colours = new Set();
  let sum = 0, sum2 = 0, changed = 0;
  const n = a.length / 4;
  for (let i = 0; i < a.length; i += 4) {
    colours.add(((a[i] >> 3) << 10) | ((a[i + 1] >> 3) << 5) | (a[i + 2] >> 3));
    const y = 0.299 * a[i] + 0.587 * a[i + 1] + 0.114 * a[i + 2];
    sum += y; sum2 += y * y;
    const d = Math.max(Math.abs(a[i] - b[i]), Math.abs(a[i + 1] - b[i + 1]),
                       Math.abs(a[i + 2] - b[i + 2]));
    if (d > 24) changed++;
  }
  const mean = sum / n;
  return {colours: colours.size, std: Math.sqrt(Math.max(sum2 / n - mean * mean, 0)), changed};
}
"""


def _adaptlab(page, expr: str):
    return page.evaluate(f"() => window.adaptlab && window.adaptlab.{expr}")


def _open_lesson(w: Watched, base_url: str, lesson_id: str) -> dict:
    page = w.page
    page.goto(f"{base_url}/lessons/{lesson_id}")
    page.wait_for_function("() => window.adaptlab && window.adaptlab.hellos >= 1")
    hello = _adaptlab(page, "hello")
    assert hello["lesson"]["id"] == lesson_id
    return hello


# --------------------------------------------------------------------------- tests


def test_catalogue_lists_lessons_and_links_to_them(watched: Watched, base_url: str) -> None:
    page = watched.page
    lessons = _get_json(f"{base_url}/api/lessons")
    page.goto(f"{base_url}/")
    links = page.locator("[data-testid=catalogue] a")
    links.first.wait_for()
    assert links.count() == len(lessons)
    hrefs = {links.nth(i).get_attribute("href") for i in range(links.count())}
    assert hrefs == {f"/lessons/{item['id']}" for item in lessons}
    for item in lessons:
        card = page.locator(f"[data-lesson='{item['id']}']")
        assert item["title"] in card.inner_text()

    first_p000 = next(item for item in lessons if str(item["id"]).startswith("p000"))
    page.locator(f"[data-lesson='{first_p000['id']}'] a").click()
    page.wait_for_url(f"**/lessons/{first_p000['id']}")
    page.wait_for_function("() => window.adaptlab && window.adaptlab.hellos >= 1")
    assert page.locator("h1").inner_text() == _adaptlab(page, "hello.lesson.title")
    watched.assert_clean()


def test_lesson_page_draws_streams_and_reacts_to_jump_nodes(
    watched: Watched, base_url: str
) -> None:
    page = watched.page
    lesson_id = _paper000_lesson_with_jump_nodes(base_url)
    hello = _open_lesson(watched, base_url, lesson_id)
    lesson = hello["lesson"]

    # Everything on the page comes from hello: title, steps, one plot per entry.
    assert page.locator("h1").inner_text() == lesson["title"]
    assert page.locator("[data-testid=narrative]").inner_text().strip()
    for plot in lesson["plots"]:
        assert page.locator(f"[data-testid='plot-{plot['id']}'] canvas").count() >= 1
    legend = page.locator("[data-testid=run-legend] li")
    assert legend.count() == len(hello["runs"])
    # Math is typeset by KaTeX (served locally), never left as raw dollars.
    first = lesson["steps"][0] if lesson["steps"] else ""
    first_text = first if isinstance(first, str) else json.dumps(first)
    narrative = page.locator("[data-testid=narrative]")
    if "$" in first_text:
        assert narrative.locator(".katex").count() >= 1, "the step's math was not rendered"
    assert "$$" not in narrative.inner_text(), "display math was left unrendered"

    # Play (from the keyboard, as a student without a mouse would).
    page.locator("[data-testid=play]").focus()
    page.keyboard.press("Enter")
    page.wait_for_function(
        "() => window.adaptlab.lastFrame && window.adaptlab.lastFrame.state === 'playing'"
    )

    # Plot data arrives, again and again.
    s0 = _adaptlab(page, "samplesReceived")
    page.wait_for_function(f"() => window.adaptlab.samplesReceived > {s0} + 20")
    f0 = _adaptlab(page, "framesReceived")
    page.wait_for_function(f"() => window.adaptlab.framesReceived > {f0} + 10")
    assert "t = 0.00 s" not in page.locator("[data-testid=sim-time]").inner_text()

    # The 3D canvas draws (not one flat colour) and the robot moves.
    viewer = page.locator("[data-testid=viewer]")
    assert viewer.locator("canvas").count() == 1
    shot1 = base64.b64encode(viewer.screenshot()).decode()
    page.wait_for_timeout(1200)
    shot2 = base64.b64encode(viewer.screenshot()).decode()
    stats = page.evaluate(_IMAGE_STATS_JS, [shot1, shot2])
    assert stats["colours"] >= 20 and stats["std"] > 5, f"the 3D view looks blank: {stats}"
    assert stats["changed"] > 50, f"the robot did not move in 1.2 s of playing: {stats}"

    # The jump-nodes control: keyboard only, then the server's ack is shown.
    spec = next(c for c in lesson["controls"] if c["id"] == "jump_nodes")
    box = page.locator("[data-control=jump_nodes]")
    widget = box.locator("input, select").first
    assert page.locator(f"label[for='{widget.get_attribute('id')}']").count() == 1
    before_text = box.inner_text()
    widget.focus()
    if spec["widget"] == "toggle":
        page.keyboard.press("Space")
    elif spec["widget"] == "select":
        page.keyboard.press("ArrowDown")
    else:
        at_max = spec.get("max") is not None and float(spec["value"]) >= float(spec["max"])
        if spec["widget"] == "number":
            page.keyboard.press("ArrowDown" if at_max else "ArrowUp")
            page.keyboard.press("Tab")  # a number field commits on blur
        else:
            page.keyboard.press("ArrowLeft" if at_max else "ArrowRight")
    page.wait_for_function(
        "() => window.adaptlab.acks.some((a) => a.id === 'jump_nodes')", timeout=10_000
    )
    errors = [e for e in _adaptlab(page, "errors") if e.get("code") != "rate_limited"]
    assert not errors, f"the server refused the change: {errors}"
    ack = next(a for a in _adaptlab(page, "acks") if a["id"] == "jump_nodes")
    assert ack["value"] != spec["value"], f"ack {ack} repeats the old value {spec['value']}"
    page.wait_for_function(
        "() => document.querySelector('[data-control=jump_nodes] .control-status')"
        ".textContent.startsWith('Applied')"
    )
    after_text = box.inner_text()
    assert after_text != before_text, "the page shows nothing new after the change"

    # The error curves keep streaming after the change, with finite numbers.
    s1 = _adaptlab(page, "samplesReceived")
    page.wait_for_function(f"() => window.adaptlab.samplesReceived > {s1} + 10")
    error_plots = [p for p in lesson["plots"] if any(s.split("[")[0] == "e" for s in p["signals"])]
    if error_plots:
        latest = page.evaluate(
            f"() => window.adaptlab.plots.latest({json.dumps(error_plots[0]['id'])})"
        )
        assert latest and any(v is not None for v in latest), f"no error samples drawn: {latest}"

    # Speed: the server runs at the chosen speed and says so in every frame.
    page.locator("[data-testid=speed]").select_option("2")
    page.wait_for_function("() => window.adaptlab.lastFrame.speed === 2")

    # The narrative steps forward and back; every step's math typesets cleanly.
    counter = page.locator("[data-role=step-counter]")
    n_steps = len(lesson["steps"])
    for i in range(n_steps):
        assert counter.inner_text() == f"Step {i + 1} of {n_steps}"
        bad = narrative.locator(".katex-error")
        assert bad.count() == 0, f"step {i + 1}: KaTeX could not parse {bad.first.inner_text()!r}"
        if i + 1 < n_steps:
            page.locator("[data-role=step-next]").click()
    for _ in range(n_steps - 1):
        page.locator("[data-role=step-prev]").click()
    if n_steps:
        assert counter.inner_text() == f"Step 1 of {n_steps}"

    # Reset rewinds the clock and clears the plots.
    t_before = _adaptlab(page, "lastFrame.t")
    page.locator("[data-testid=reset]").click()
    page.wait_for_function(f"() => window.adaptlab.lastFrame.t < {t_before}")

    # Pause stops the clock.
    page.locator("[data-testid=pause]").click()
    page.wait_for_function("() => window.adaptlab.lastFrame.state === 'paused'")
    watched.assert_clean()


def test_bad_value_and_divergence_are_explained_on_the_page(
    watched: Watched, base_url: str
) -> None:
    """An out-of-range number is refused next to its control and nothing else changes;
    an unstable learning rate pauses the run with a banner naming the control to bring back; reset
    recovers. The lesson's number input for E allows up to 1e6 (see the lesson file)."""
    page = watched.page
    _open_lesson(watched, base_url, "p000_jump_nodes")
    page.locator("[data-testid=play]").click()
    page.wait_for_function("() => window.adaptlab.lastFrame && window.adaptlab.lastFrame.t > 0.2")

    box = page.locator("[data-control-input='learning_rate_e']")
    control = page.locator("[data-control='learning_rate_e']")
    box.fill("5000000")
    box.press("Enter")
    page.wait_for_function(
        "() => document.querySelector(\"[data-control='learning_rate_e']\")"
        ".classList.contains('has-error')"
    )
    assert "must be within" in control.inner_text(), control.inner_text()
    frames = _adaptlab(page, "framesReceived")
    page.wait_for_function(f"() => window.adaptlab.framesReceived > {frames + 5}")
    assert page.locator("[data-testid=diverged-banner]").is_hidden()

    # From rest a rate of 1e6 blows up within milliseconds. (Mid-run it depends on the
    # state: with a small filtered error the e-modification keeps the weights bounded.)
    box.fill("1000000")
    box.press("Enter")
    page.wait_for_function(
        "() => window.adaptlab.acks.some((a) => a.id === 'learning_rate_e' && a.value === 1000000)"
    )
    page.locator("[data-testid=reset]").click()
    page.locator("[data-testid=play]").click()
    banner = page.locator("[data-testid=diverged-banner]")
    banner.wait_for(state="visible")
    text = banner.inner_text()
    # It names the lesson's own control that was moved, with its value and the lesson's.
    assert "Bring Learning rate E" in text and "1e+06 now, 35 in the lesson" in text, (
        f"the banner should say which control to bring back: {text!r}"
    )
    page.wait_for_function("() => window.adaptlab.lastFrame.state === 'paused'")

    box.fill("35")
    box.press("Enter")
    page.locator("[data-testid=reset]").click()
    banner.wait_for(state="hidden")
    page.locator("[data-testid=play]").click()
    page.wait_for_function("() => window.adaptlab.lastFrame.state === 'playing'")
    watched.assert_clean()


def test_trail_of_a_moving_robot_is_drawn_and_reset_clears_it(
    watched: Watched, base_url: str
) -> None:
    """Paper 001's robot leaves a trail (its point of interest); reset starts it again."""
    page = watched.page
    hello = _open_lesson(watched, base_url, "p001_race")
    first = hello["runs"][0]["name"]
    body = f"/adaptlab/{first}/point_of_interest"
    page.locator("[data-testid=play]").click()
    page.wait_for_function(f"() => (window.adaptlab.trailPoints()['{body}'] || 0) > 30")
    page.locator("[data-testid=reset]").click()
    page.wait_for_function(f"() => (window.adaptlab.trailPoints()['{body}'] || 0) < 30")
    watched.assert_clean()


def test_every_control_is_labelled_and_reachable_by_keyboard(
    watched: Watched, base_url: str
) -> None:
    page = watched.page
    lesson_id = _paper000_lesson_with_jump_nodes(base_url)
    hello = _open_lesson(watched, base_url, lesson_id)
    reached: set[str] = set()
    for _ in range(200):
        page.keyboard.press("Tab")
        control = page.evaluate(
            "() => document.activeElement && document.activeElement.dataset.controlInput"
        )
        if control:
            reached.add(control)
    declared = {c["id"] for c in hello["lesson"]["controls"]}
    assert declared <= reached, f"not reachable with Tab: {declared - reached}"
    for control_id in declared:
        widget = page.locator(f"[data-control-input='{control_id}']")
        assert page.locator(f"label[for='{widget.get_attribute('id')}']").count() == 1
    watched.assert_clean()


def test_connection_loss_shows_a_banner_and_reconnects(browser) -> None:
    if os.environ.get("ADAPTLAB_TEST_URL"):
        pytest.skip("needs a server of its own to stop and restart")
    server = Server().start()
    context = browser.new_context(viewport={"width": 1366, "height": 768})
    try:
        page = context.new_page()
        page.set_default_timeout(20_000)
        lesson_id = _paper000_lesson_with_jump_nodes(server.url)
        page.goto(f"{server.url}/lessons/{lesson_id}")
        page.wait_for_function("() => window.adaptlab && window.adaptlab.hellos >= 1")
        banner = page.locator("[data-testid=connection-banner]")
        assert banner.is_hidden()

        server.stop()
        banner.wait_for(state="visible")
        assert "Connection lost" in banner.inner_text()

        server = Server(server.port).start()  # same address, as after a restart
        page.wait_for_function("() => window.adaptlab.hellos >= 2", timeout=60_000)
        banner.wait_for(state="hidden")
        assert page.locator("h1").inner_text() == _adaptlab(page, "hello.lesson.title")
    finally:
        context.close()
        server.stop()


_TWENTY_PAGES_JS = """
async (lessonId) => {
  const { LessonConnection } = await import("/static/js/ws.js");
  window.opens = [];
  const url = `ws://${location.host}/ws/${lessonId}`;
  window.pages = Array.from({ length: 20 }, (_, i) => {
    const c = new LessonConnection(url, {
      onMessage() {},
      onOpen() { window.opens.push({ page: i, at: performance.now() }); },
    });
    c.connect();
    return c;
  });
}
"""


def test_twenty_pages_reconnect_spread_over_seconds_after_a_restart(
    browser, monkeypatch
) -> None:
    """The page's own reconnect code (static/js/ws.js), twenty times in one real browser,
    against a real server that is stopped and started again on the same port: the
    twenty reconnects must not arrive at one instant (a class would hammer the server)."""
    if os.environ.get("ADAPTLAB_TEST_URL"):
        pytest.skip("needs a server of its own to stop and restart")
    # Twenty pages of one browser stand for twenty students' computers.
    monkeypatch.setenv("ADAPTLAB_MAX_SESSIONS_PER_CLIENT", "0")
    server = Server().start()
    context = browser.new_context()
    try:
        page = context.new_page()
        page.goto(f"{server.url}/")
        page.evaluate(_TWENTY_PAGES_JS, "p000_jump_nodes")
        page.wait_for_function("() => window.opens.length >= 20", timeout=60_000)
        server.stop()
        server = Server(server.port).start()
        page.wait_for_function("() => window.opens.length >= 40", timeout=90_000)
        again = [o["at"] for o in page.evaluate("() => window.opens")[20:]]
        spread_s = (max(again) - min(again)) / 1000
        assert spread_s >= 1.0, f"the twenty pages came back within {spread_s:.2f} s"
        # and not in one burst: at most a quarter of them within any 100 ms
        again.sort()
        burst = max(sum(1 for t in again if a <= t < a + 100) for a in again)
        assert burst <= 5, f"{burst} of 20 pages reconnected within 100 ms"
    finally:
        context.close()
        server.stop()
