"""The instructor's studio: ``adaptlab studio LESSON`` (viser).

A local authoring tool: the lesson's runs live in a viser 3D scene, every parameter of
every run is exposed in the GUI (numbers, sliders, checkboxes, dropdowns), with play,
pause, reset and a live error plot; "Save lesson" writes the chosen values into a new
lesson YAML, validated before it is written, so what the instructor tried is what the
students get.

Only the instructor drives it. A page of another site open in the same browser can
reach a server on loopback, so loopback alone protects nothing:

- It binds 127.0.0.1 unless told otherwise, and another interface only with
  ``allow_remote`` (``--allow-remote``): :func:`check_bind_host`.
- A websocket handshake whose ``Origin`` is not the studio's own address is answered
  403 before the websocket opens, so no message of it is ever read. viser has no hook
  for that: it calls ``websockets.asyncio.server.serve`` with its own
  ``process_request`` (the static file server) and no ``origins``. While our
  ``ViserServer`` starts, that one function is replaced (under a lock, restored at once)
  by a wrapper that puts :meth:`_Gate.process_request` in front of viser's; if viser
  ever starts its server some other way the studio refuses to start.
- Every change and the save need the instructor token (``ADAPTLAB_INSTRUCTOR_TOKEN`` or a
  new random one per start). viser's page drops the page's query string when it opens
  its websocket (``getDefaultServerFromUrl`` in its ``App.tsx``), so ``?token=`` cannot
  ride on the handshake. Instead the HTTP request for ``/?token=...`` is answered with a
  redirect to ``/`` that sets an HttpOnly, SameSite=Strict cookie, which the page's
  websocket then carries; a browser without it gets a locked panel with a token field.
- The GUI is built per client (``client.gui``), never on the shared ``server.gui``:
  viser routes a client's GUI message only to its own elements, so a locked client
  neither sees nor reaches the controls, whatever uuids it sends. Every callback checks
  once more that the client is unlocked.
- "Save lesson" takes a bare file name inside the lessons directory and never replaces
  a file unless "Overwrite" is ticked: :func:`lesson_file_name_problem`, :meth:`Studio.save`.
"""

from __future__ import annotations

import asyncio
import contextlib
import contextvars
import copy
import functools
import hmac
import http.cookies
import ipaddress
import logging
import math
import os
import secrets
import tempfile
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import parse_qsl, urlsplit

import numpy as np
import yaml

from adaptlab.server.lesson import LessonError, load_lesson, parse_lesson
from adaptlab.server.simulations import build_simulations
from adaptlab.sim.simulate import Parameter, ParameterError, Simulation

FRAME_HZ = 30.0
PLOT_WINDOW_S = 10.0
TOKEN_FAILURE_WINDOW_S = 60.0
"""Wrong tokens are counted over this window (``studio_token_failures_per_minute``)."""


_REMEMBERED_ORIGINS = 256
"""Refused origins logged once each; beyond this many, new ones are no longer logged
(a page cycling through invented origins must not grow the set without end)."""

log = logging.getLogger("adaptlab.studio")


class StudioError(Exception):
    """The studio cannot start as asked; the message says why and what to do."""


def lesson_key_of(path: str, run: str) -> list[str]:
    """Lesson YAML key path of a simulation parameter path of ``run``.

    controller.X -> experiment.controllers.<run>.X; anything else a.b -> experiment.a.b.
    """
    parts = path.split(".")
    if parts[0] == "controller":
        return ["experiment", "controllers", run, *parts[1:]]
    return ["experiment", *parts]


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return [float(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def edited_lesson(raw: dict, changes: dict[tuple[str, str], Any]) -> dict:
    """A copy of the raw lesson data with (run, parameter path) -> value applied."""
    data = copy.deepcopy(raw)
    for (run, path), value in changes.items():
        keys = lesson_key_of(path, run)
        cur = data
        for k in keys[:-1]:
            cur = cur.setdefault(k, {})
        cur[keys[-1]] = _plain(value)
    return data


# -- who may connect and drive it -------------------------------------------------------


def _is_loopback(host: str) -> bool:
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_bind_host(host: str, allow_remote: bool) -> None:
    """Refuse an interface other than loopback unless ``allow_remote``.

    Raises StudioError with the message the command line prints.
    """
    if _is_loopback(host) or allow_remote:
        return
    raise StudioError(
        f"adaptlab studio: --host {host} is not a loopback address: the studio would "
        f"accept connections from other machines, and whoever has the instructor token "
        f"could change the simulation and write lessons. Keep the default 127.0.0.1, or "
        f"pass --allow-remote to bind {host} anyway."
    )


def _host_port(netloc: str, scheme: str) -> tuple[str, int] | None:
    """(lower-case host, port) of ``host[:port]``, the port defaulting by scheme."""
    try:
        parts = urlsplit(f"{scheme}://{netloc}")
        port = parts.port
    except ValueError:
        return None
    if not parts.hostname or parts.username is not None or parts.path:
        return None
    if port is None:
        port = {"http": 80, "https": 443}.get(scheme)
    return None if port is None else (parts.hostname.lower(), port)


def _origin_host_port(origin: str) -> tuple[str, int] | None:
    scheme, sep, rest = origin.partition("://")
    if not sep or scheme.lower() not in ("http", "https"):
        return None  # "null" (a sandboxed frame, a file:// page) and anything odd
    return _host_port(rest, scheme.lower())


def _single_header(headers: Any, name: str) -> str | None:
    """The one value of header ``name``; None if absent; "" (never valid) if repeated."""
    values = headers.get_all(name)
    if not values:
        return None
    return values[0] if len(values) == 1 else ""


_UNLOCKED_BY_COOKIE: contextvars.ContextVar[bool] = contextvars.ContextVar(
    "adaptlab_studio_unlocked_by_cookie", default=False
)
"""Set by the handshake check in the task of one websocket connection; viser runs that
connection's handler, and the connect callbacks it dispatches, in tasks descended from
it, so the studio's connect callback reads what the handshake found."""


class _Gate:
    """The instructor token, the wrong-token limit and the handshake checks."""

    def __init__(self, token: str, bound_host: str, allow_remote: bool,
                 failures_per_minute: int) -> None:  # fmt: skip
        self.token = token
        self.bound_host = bound_host.lower().strip("[]")
        self.allow_remote = allow_remote
        self.failures_per_minute = max(1, int(failures_per_minute))
        self._cookie_value = secrets.token_urlsafe(32)  # per start; not the token itself
        self._failures: deque[float] = deque()
        self._lock = threading.Lock()
        self._logged_origins: set[str] = set()

    # -- the token -----------------------------------------------------------------
    def check_token(self, presented: str) -> str | None:
        """None if ``presented`` is the token, else the reason it is refused."""
        now = time.monotonic()
        with self._lock:
            while self._failures and now - self._failures[0] >= TOKEN_FAILURE_WINDOW_S:
                self._failures.popleft()
            if len(self._failures) >= self.failures_per_minute:
                wait = TOKEN_FAILURE_WINDOW_S - (now - self._failures[0])
                return (f"Too many wrong tokens in the last minute: unlocking is refused "
                        f"for {math.ceil(wait)} s more.")  # fmt: skip
            given = str(presented).strip().encode("utf-8", "replace")
            if hmac.compare_digest(given, self.token.encode("utf-8")):
                return None
            self._failures.append(now)
            return (f"Wrong token ({len(self._failures)} of the {self.failures_per_minute} "
                    f"wrong tokens allowed per minute).")

    @staticmethod
    def cookie_name(port: int) -> str:
        return f"adaptlab_studio_{port}"  # cookies ignore ports; two studios must not clash

    def _has_cookie(self, request: Any, port: int) -> bool:
        name = self.cookie_name(port)
        for header in request.headers.get_all("Cookie"):
            jar: http.cookies.SimpleCookie = http.cookies.SimpleCookie()
            try:
                jar.load(header)
            except http.cookies.CookieError:
                continue
            morsel = jar.get(name)
            if morsel is not None and hmac.compare_digest(
                morsel.value.encode("utf-8", "replace"), self._cookie_value.encode()
            ):
                return True
        return False

    # -- the handshake -------------------------------------------------------------
    def origin_refusal(self, request: Any, port: int) -> str | None:
        """None if a websocket with this request's Origin may open, else why not.

        No Origin (a script, a test) is allowed: only browsers send one, and only a
        browser can be made to connect by another site's page. A browser's must name
        this studio: a loopback name or the bound address with the studio's port, or
        (with allow_remote) the address the browser used, i.e. the Host header.
        """
        origin = _single_header(request.headers, "Origin")
        if origin is None:
            return None
        parsed = _origin_host_port(origin)
        if parsed is not None:
            host, origin_port = parsed
            if origin_port == port and (_is_loopback(host) or host == self.bound_host):
                return None
            host_header = _single_header(request.headers, "Host")
            if (self.allow_remote and host_header
                    and _host_port(host_header, "http") == parsed):  # fmt: skip
                return None
        if len(self._logged_origins) < _REMEMBERED_ORIGINS and origin not in self._logged_origins:
            self._logged_origins.add(origin)
            log.warning("studio: refused a websocket from origin %r (not this studio)", origin)
        return f"origin not allowed: {origin[:200]}"

    def process_request(self, inner: Callable[..., Any] | None) -> Callable[..., Any]:
        """A websockets ``process_request`` that runs the checks, then viser's ``inner``."""

        def process_request(connection: Any, request: Any) -> Any:
            port = int(connection.local_address[1])
            upgrade = ",".join(request.headers.get_all("Upgrade")).lower()
            if "websocket" in upgrade:
                refusal = self.origin_refusal(request, port)
                if refusal is not None:
                    return _hardened(connection.respond(403, refusal + "\n"))
                _UNLOCKED_BY_COOKIE.set(self._has_cookie(request, port))
                return inner(connection, request) if inner is not None else None
            redirect = self._token_in_url(connection, request, port)
            if redirect is not None:
                return redirect
            response = inner(connection, request) if inner is not None else None
            return _hardened(response)

        return process_request

    def _token_in_url(self, connection: Any, request: Any, port: int) -> Any:
        """``GET /?token=T``: 303 to ``/`` with the cookie if T is right, 403 if wrong;
        None (serve the page as usual) without a token or for another site's request."""
        tokens = [v for k, v in parse_qsl(urlsplit(request.path).query) if k == "token"]
        if not tokens:
            return None
        # A link followed from another site says so (Sec-Fetch-Site: cross-site); its
        # token is neither tried nor counted, so such a page cannot use up the
        # wrong-token allowance and lock the instructor out.
        site = _single_header(request.headers, "Sec-Fetch-Site")
        if site not in (None, "none", "same-origin"):
            return None
        problem = self.check_token(tokens[0])
        if problem is not None:
            return _hardened(connection.respond(
                403, f"{problem} The studio makes a new token at every start: open the "
                f"address it printed last, or open / and type the token into the panel.\n"))
        response = connection.respond(303, "Unlocked; continue at /\n")
        response.headers["Location"] = "/"
        response.headers["Set-Cookie"] = (
            f"{self.cookie_name(port)}={self._cookie_value}; Path=/; HttpOnly; SameSite=Strict"
        )
        response.headers["Cache-Control"] = "no-store"
        return _hardened(response)


def _hardened(response: Any) -> Any:
    """The studio's pages may not be framed (a hidden frame could take the instructor's
    clicks) nor leak their address."""
    if response is None or not hasattr(response, "headers"):
        return response
    response.headers["X-Frame-Options"] = "DENY"
    response.headers["Content-Security-Policy"] = "frame-ancestors 'none'"
    response.headers["Referrer-Policy"] = "no-referrer"
    response.headers["X-Content-Type-Options"] = "nosniff"
    return response


_SERVE_LOCK = threading.Lock()


@contextlib.contextmanager
def _websockets_serve_through(gate: _Gate) -> Iterator[list[bool]]:
    """While viser starts its server, put ``gate`` in front of its ``process_request``.

    viser's ``WebsockServer`` calls ``websockets.asyncio.server.serve(...)`` on its own
    thread while ``ViserServer.__init__`` waits for it, so the replacement is needed
    only for the duration of that call. Yields a list that holds True once the wrapper
    was used.
    """
    import websockets.asyncio.server as ws_server

    real_serve = ws_server.serve
    used: list[bool] = []

    def serve(handler: Any, *args: Any, process_request: Any = None, **kwargs: Any) -> Any:
        used.append(True)
        return real_serve(handler, *args, process_request=gate.process_request(process_request),
                          **kwargs)  # fmt: skip

    with _SERVE_LOCK:
        ws_server.serve = serve  # type: ignore[assignment, misc]
        try:
            yield used
        finally:
            ws_server.serve = real_serve  # type: ignore[misc]


# -- saving -------------------------------------------------------------------------------


def lesson_file_name_problem(name: str, max_chars: int) -> str | None:
    """None if ``name`` is a plain lesson file name (``my_lesson.yaml``), else why not."""
    if not name:
        return "Give a file name, e.g. my_lesson.yaml."
    if any(ord(c) < 32 or ord(c) == 127 for c in name):
        return "The file name contains a control character (NUL, newline, ...)."
    if "/" in name or "\\" in name or ":" in name:
        return ("Give a file name only, without a folder or drive: the lesson is saved in "
                "the lessons directory.")
    if ".." in name:
        return "The file name may not contain '..'."
    if name.startswith("."):
        return "The file name may not start with '.'."
    if len(name) > max_chars:
        return f"The file name is longer than {max_chars} characters."
    if not name.endswith(".yaml") or name == ".yaml":
        return "The file name must end in .yaml (the lab reads lessons/*.yaml)."
    return None


# -- the studio ---------------------------------------------------------------------------


@dataclass
class _LockPanel:
    """What a client that has not shown the token sees."""

    widgets: list[Any]
    token: Any
    message: Any


@dataclass
class _Panel:
    """One unlocked client's controls."""

    client_id: int
    status: Any
    plot: Any
    message: Any
    file_name: Any
    overwrite: Any
    inputs: dict[tuple[str, str], Any] = field(default_factory=dict)


class Studio:
    """Simulations of one lesson plus the viser GUI that edits them.

    ``lessons_dir`` is where "Save lesson" writes (default: the lesson's own directory);
    ``settings`` is a ``server.settings.Settings`` (default: from the environment).
    """

    def __init__(self, lesson_path: Path, host: str = "127.0.0.1", port: int = 8080, *,
                 allow_remote: bool = False, lessons_dir: Path | None = None,
                 settings: Any = None) -> None:  # fmt: skip
        check_bind_host(host, allow_remote)
        if settings is None:
            from adaptlab.server.settings import Settings

            settings = Settings()
        import viser
        import viser._messages as viser_messages

        self.lesson_path = Path(lesson_path)
        self.lessons_dir = Path(lessons_dir if lessons_dir is not None
                                else self.lesson_path.parent).resolve()  # fmt: skip
        self.max_file_name_chars = settings.studio_max_file_name_chars
        self.lesson = load_lesson(self.lesson_path)
        self.raw = yaml.safe_load(self.lesson_path.read_text(encoding="utf-8"))
        # Save the experiment in full (defaults spelled out) so that a changed key inside
        # a block the file left to its defaults still yields a complete, valid block.
        self.raw["experiment"] = self.lesson.experiment.model_dump(mode="json", exclude_none=True)
        self.sims: dict[str, Simulation] = build_simulations(self.lesson.experiment,
                                                             self.lesson.runs)
        self.changes: dict[tuple[str, str], Any] = {}
        self.playing = False
        self.speed = 1.0
        self._lock = threading.Lock()
        self._stop = threading.Event()

        configured = settings.instructor_token
        self.token_from_settings = bool(configured)
        self.token: str = configured or secrets.token_urlsafe(24)
        self._gate = _Gate(self.token, host, allow_remote,
                           settings.studio_token_failures_per_minute)
        self._clients_lock = threading.Lock()
        self._locked: dict[int, _LockPanel] = {}
        self._panels: dict[int, _Panel] = {}

        with _websockets_serve_through(self._gate) as used:
            self.server = viser.ViserServer(host=host, port=port, verbose=False)
        if not used:
            self.server.stop()
            raise StudioError(
                "adaptlab studio: this viser version does not start its server through "
                "websockets.asyncio.server.serve, so the studio cannot check the Origin of "
                "a connection; it does not start without that check."
            )
        # Any client could ask viser to open a public share tunnel to this server.
        with contextlib.suppress(AttributeError, AssertionError, KeyError):
            self.server._websock_server.unregister_handler(viser_messages.ShareUrlRequest)
        self.host, self.port = host, self.server.get_port()
        self._handles: dict[str, list[Any]] = {}
        self._history: list[np.ndarray] = []
        self._build_scene()
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)
        self._thread = threading.Thread(target=self._loop, daemon=True)

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.host in ("0.0.0.0", "::") else self.host
        host = f"[{host}]" if ":" in host else host
        return f"http://{host}:{self.port}/"

    @property
    def instructor_url(self) -> str:
        """The address that unlocks the studio (it holds the token: do not share it)."""
        return f"{self.url}?token={self.token}"

    # -- scene ----------------------------------------------------------------------
    def _build_scene(self) -> None:
        scene = self.server.scene
        scene.add_grid("/floor", width=6.0, height=6.0, position=(0.0, 0.0, 0.0))
        for i, (run, sim) in enumerate(self.sims.items()):
            opacity = 1.0 if i == 0 else 0.35
            handles = []
            for body in sim.bodies:
                h: Any
                name = f"/{run}/{body.name}"
                rgb = ((body.color >> 16) & 255, (body.color >> 8) & 255, body.color & 255)
                op = min(opacity, body.opacity)
                if body.shape == "box":
                    h = scene.add_box(name, color=rgb, dimensions=np.asarray(body.size), opacity=op)
                elif body.shape == "cylinder":  # along z in viser as in sim
                    h = scene.add_cylinder(name, radius=body.size[0], height=body.size[1],
                                           color=rgb, opacity=op)
                elif body.shape == "sphere":
                    h = scene.add_icosphere(name, radius=body.size[0], color=rgb, opacity=op)
                else:
                    pts = np.asarray(body.points, dtype=np.float32)
                    segs = np.stack([pts[:-1], pts[1:]], axis=1)
                    h = scene.add_line_segments(name, segs, colors=rgb, thickness=0.01)
                handles.append(h)
            self._handles[run] = handles
        self._update_poses()

    def _update_poses(self) -> None:
        import viser.transforms as vtf

        for run, sim in self.sims.items():
            poses, shown = sim.body_poses(), sim.body_visibility()
            for h, T, on in zip(self._handles[run], poses, shown, strict=True):
                h.position = tuple(T[:3, 3])
                h.wxyz = tuple(vtf.SO3.from_matrix(T[:3, :3]).wxyz)
                h.visible = bool(on)

    # -- clients --------------------------------------------------------------------
    async def _on_connect(self, client: Any) -> None:
        # Async, so that it runs in the connection's own task and can read what the
        # handshake found; the GUI is then built on a thread, as viser expects.
        unlocked = _UNLOCKED_BY_COOKIE.get()
        await asyncio.to_thread(self._attach, client, unlocked)

    def _attach(self, client: Any, unlocked: bool) -> None:
        if unlocked:
            self._build_panel(client)
        else:
            self._build_lock(client)

    def _on_disconnect(self, client: Any) -> None:
        with self._clients_lock:
            self._locked.pop(client.client_id, None)
            self._panels.pop(client.client_id, None)

    def _build_lock(self, client: Any) -> None:
        gui = client.gui
        intro = gui.add_markdown(
            "**The studio is locked.** Open the address the studio printed when it "
            "started, or type the instructor token here."
        )
        token = gui.add_text("Instructor token", initial_value="")
        unlock = gui.add_button("Unlock")
        message = gui.add_markdown("")
        lock = _LockPanel([intro, token, unlock, message], token, message)
        with self._clients_lock:
            self._locked[client.client_id] = lock
        unlock.on_click(lambda event: self._try_unlock(client, event))

    def _try_unlock(self, client: Any, event: Any) -> None:
        if event.client_id != client.client_id:
            return
        with self._clients_lock:
            lock = self._locked.get(client.client_id)
        if lock is None:
            return
        presented = str(lock.token.value)
        lock.token.value = ""  # never left on the page
        problem = self._gate.check_token(presented)
        if problem is not None:
            lock.message.content = f"**Not unlocked:** {problem}"
            return
        with self._clients_lock:
            if self._locked.pop(client.client_id, None) is None:
                return
        for widget in lock.widgets:
            widget.remove()
        self._build_panel(client)

    def _allowed(self, event: Any, panel: _Panel) -> bool:
        """A change counts only from the unlocked client that owns ``panel``; a value the
        server itself assigns (client_id None) is not a change."""
        if event.client_id is None or event.client_id != panel.client_id:
            return False
        with self._clients_lock:
            return self._panels.get(panel.client_id) is panel

    def _build_panel(self, client: Any) -> None:
        gui = client.gui
        gui.add_markdown(f"**{self.lesson.title}**\n\n{self.lesson.summary}")
        status = gui.add_markdown(self._status_text())
        play = gui.add_button("Play / pause")
        reset = gui.add_button("Reset")
        speed = gui.add_slider("Speed", min=0.25, max=10.0, step=0.25, initial_value=self.speed)
        plot = gui.add_uplot(
            data=(np.zeros(1),) + tuple(np.zeros(1) for _ in self.sims),
            series=self._series(),
            title="Tracking error norm", aspect=1.6)
        message = gui.add_markdown("")
        inputs: dict[tuple[str, str], Any] = {}
        for run, sim in self.sims.items():
            with gui.add_folder(f"Parameters: {run}", expand_by_default=False):
                for p in sim.parameters().values():
                    h = self._add_input(gui, p)
                    if h is not None:
                        inputs[(run, p.path)] = h
        with gui.add_folder("Save"):
            file_name = gui.add_text("File name", initial_value=self._default_name(),
                                     hint=f"saved in {self.lessons_dir}")
            overwrite = gui.add_checkbox("Overwrite an existing file", initial_value=False)
            save = gui.add_button("Save lesson")
        panel = _Panel(client.client_id, status, plot, message, file_name, overwrite, inputs)

        def guarded(action: Callable[[], Any]) -> Callable[[Any], None]:
            def callback(event: Any) -> None:
                if self._allowed(event, panel):
                    action()

            return callback

        play.on_click(guarded(self.toggle_play))
        reset.on_click(guarded(self.reset))
        speed.on_update(guarded(lambda: setattr(self, "speed", float(speed.value))))
        save.on_click(guarded(lambda: self._save_from(panel)))
        for (run, path), h in inputs.items():
            h.on_update(guarded(functools.partial(self._apply_input, panel, run, path, h)))
        with self._clients_lock:
            self._panels[client.client_id] = panel

    def _series(self) -> Any:
        """uPlot series: time, then the error norm of each run."""
        runs = zip(self.sims, _COLOURS, strict=False)
        return ({"label": "t"},) + tuple({"label": f"|e| {r}", "stroke": c} for r, c in runs)

    @staticmethod
    def _add_input(gui: Any, p: Parameter) -> Any:
        value = p.value
        hint = f"{p.doc} [{p.unit}]" if p.unit else p.doc
        if p.kind == "bool":
            return gui.add_checkbox(p.path, initial_value=bool(value), hint=hint)
        if p.kind == "choice":
            return gui.add_dropdown(p.path, p.choices, initial_value=value, hint=hint)
        if p.kind == "int":
            return gui.add_slider(p.path, min=int(p.lo), max=int(p.hi), step=1,
                                  initial_value=int(value), hint=hint)  # fmt: skip
        if p.kind == "vector" and p.width == 2:
            return gui.add_vector2(p.path, initial_value=np.asarray(value, dtype=float), hint=hint)
        if p.kind == "vector":
            return None  # no widget for longer vectors; edit the YAML
        return gui.add_number(p.path, initial_value=float(value),
                              min=p.lo if math.isfinite(p.lo) else None,
                              max=p.hi if math.isfinite(p.hi) else None, hint=hint)  # fmt: skip

    def _panels_now(self) -> list[_Panel]:
        with self._clients_lock:
            return list(self._panels.values())

    def _apply_input(self, panel: _Panel, run: str, path: str, handle: Any) -> None:
        text = self.set(run, path, handle.value)
        panel.message.content = text
        if text.startswith("**Not applied"):
            return
        shown = _plain(self.sims[run].get(path))
        for other in self._panels_now():  # the instructor's other tabs show it too
            h = other.inputs.get((run, path))
            if other is not panel and h is not None:
                with contextlib.suppress(TypeError, ValueError):
                    h.value = np.asarray(shown, dtype=float) if isinstance(shown, list) else shown

    def _save_from(self, panel: _Panel) -> None:
        panel.message.content = self.save(str(panel.file_name.value),
                                          overwrite=bool(panel.overwrite.value))  # fmt: skip
        panel.overwrite.value = False  # each overwrite is ticked for itself

    def _report(self, text: str) -> None:
        for panel in self._panels_now():
            panel.message.content = text

    # -- behaviour ------------------------------------------------------------------
    def set(self, run: str, path: str, value: Any) -> str:
        """Apply a parameter to one run between two steps; returns a message for the GUI."""
        if isinstance(value, tuple):
            value = list(value)
        with self._lock:
            try:
                self.sims[run].set(path, value)
            except ParameterError as exc:
                return f"**Not applied:** {exc}"
            self.changes[(run, path)] = self.sims[run].get(path)
        return f"{run}: {path} = {value}"

    def toggle_play(self) -> None:
        self.playing = not self.playing

    def reset(self) -> None:
        with self._lock:
            for sim in self.sims.values():
                sim.reset()
            self._history.clear()
            self._update_poses()

    def _default_name(self) -> str:
        return self.lesson_path.stem + "_studio.yaml"

    def save(self, name: str, overwrite: bool = False) -> str:
        """Write the lesson with the changed parameters as ``lessons_dir/name``.

        Returns the message for the GUI. Refuses a name that is not a plain file name
        (:func:`lesson_file_name_problem`), an existing file unless ``overwrite``, and
        values the lesson schema refuses. Never follows a symbolic link at the target.
        """
        problem = lesson_file_name_problem(name, self.max_file_name_chars)
        if problem is not None:
            return f"**Not saved:** {name[:120]!r}: {problem}"
        target = self.lessons_dir / name
        if target.resolve().parent != self.lessons_dir:  # belt and braces
            return f"**Not saved:** {name} would be outside {self.lessons_dir}."
        data = edited_lesson(self.raw, self.changes)
        text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
        try:
            parse_lesson(text, name)
        except LessonError as exc:
            return f"**Not saved**, the lesson would be invalid:\n\n{exc}"
        body = (f"# Saved by adaptlab studio from {self.lesson_path.name}\n" + text).encode()
        try:
            if overwrite:
                _replace(target, body)
            else:
                _create(target, body)
        except FileExistsError:
            return (f"**Not saved:** {name} already exists in {self.lessons_dir}. Tick "
                    f"'Overwrite an existing file' to replace it, or choose another name.")
        except OSError as exc:
            return f"**Not saved:** {name}: {exc.strerror or exc}"
        return f"Saved {target} ({len(self.changes)} changed parameters)"

    def _status_text(self) -> str:
        t = next(iter(self.sims.values())).t
        return f"{'playing' if self.playing else 'paused'} at t = {t:.3f} s"

    def _loop(self) -> None:
        last = time.perf_counter()
        while not self._stop.is_set():
            time.sleep(1.0 / FRAME_HZ)
            now = time.perf_counter()
            elapsed, last = now - last, now
            if not self.playing:
                continue
            with self._lock:
                errors = []
                for sim in self.sims.values():
                    n = int(round(self.speed * min(elapsed, 0.2) / sim.dt))
                    block = sim.step(n)
                    e = block[:, sim.signals["e"].start : sim.signals["e"].start
                              + sim.signals["e"].width] if len(block) else np.zeros((0, 1))
                    errors.append(np.linalg.norm(e, axis=1)[-1:] if len(e) else [np.nan])
                    if sim.diverged is not None:
                        self.playing = False
                        self._report(f"**{sim.name} diverged:** {sim.diverged.message} "
                                     f"{sim.diverged.advice}")
                t = next(iter(self.sims.values())).t
                self._history.append(np.array([t, *[float(x[0]) for x in errors]]))
                self._history = [h for h in self._history if h[0] >= t - PLOT_WINDOW_S]
                self._update_poses()
            hist = np.array(self._history)
            data = tuple(np.ascontiguousarray(hist[:, i]) for i in range(hist.shape[1]))
            status = self._status_text()
            for panel in self._panels_now():
                panel.plot.data = data
                panel.status.content = status

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self.server.stop()


def _create(target: Path, body: bytes) -> None:
    """Write a new file; FileExistsError if anything (a file, a link) has the name."""
    fd = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644)
    with os.fdopen(fd, "wb") as f:
        f.write(body)


def _replace(target: Path, body: bytes) -> None:
    """Replace ``target`` atomically; a link there is replaced, not followed."""
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=".studio-", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(body)
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


_COLOURS = ("#2563eb", "#d97706", "#059669", "#dc2626")


def run_studio(lesson: Path, host: str = "127.0.0.1", port: int = 8080, *,
               allow_remote: bool = False, lessons_dir: Path | None = None,
               settings: Any = None) -> None:  # fmt: skip
    studio = Studio(lesson, host, port, allow_remote=allow_remote, lessons_dir=lessons_dir,
                    settings=settings)  # fmt: skip
    studio.start()
    print(f"adaptlab studio: {lesson}; lessons are saved in {studio.lessons_dir}")
    if studio.token_from_settings:
        print(f"Open {studio.url}?token=<ADAPTLAB_INSTRUCTOR_TOKEN> (Ctrl-C to stop)")
    else:
        print(f"Open {studio.instructor_url} (Ctrl-C to stop)")
        print("That address holds the instructor token, new at every start: do not share it.")
    if allow_remote and not _is_loopback(host):
        print(f"Warning: bound to {host}: other machines can reach the studio; every change "
              f"still needs the instructor token.")
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        studio.stop()
