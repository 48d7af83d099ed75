"""What a curious class cannot abuse: response headers, URL paths and websocket origins.

:class:`SecurityMiddleware` (plain ASGI, so streaming responses and websockets pass
through untouched) does two things before the routes see a request:

* a URL path holding a NUL or another control character is answered ``400`` (a
  websocket handshake with one is refused), so no route ever hands such a path to the
  file system, where it would raise instead of answering 404;
* every HTTP response gets :data:`SECURITY_HEADERS`: a strict Content-Security-Policy
  (everything from this server only, no inline script, no framing), ``nosniff``, no
  referrer. No CORS header is ever sent, so other sites cannot read the API.

:func:`origin_allowed` is the websocket's Origin rule (docs/architecture.md §3): a
browser always sends ``Origin`` on a websocket handshake, and a page of another site
(a student's own page opened in the same browser) must not drive a lab session.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable
from typing import Final
from urllib.parse import urlsplit

from starlette.types import ASGIApp, Message, Receive, Scope, Send

CONTENT_SECURITY_POLICY: Final = "; ".join(
    [
        "default-src 'self'",
        "script-src 'self'",  # no inline script, no eval: every script is a file of ours
        # Styles cannot run code, and the pages need inline ones: the meshcat bundle
        # injects a <style> element (dat.gui's CSS; without it the viewer throws before it
        # draws) and KaTeX's rendered math carries style="" attributes.
        "style-src 'self' 'unsafe-inline'",
        "img-src 'self' data:",  # dat.gui's CSS draws its folder arrows from data: GIFs
        "font-src 'self'",  # KaTeX's fonts, from /vendor/katex/fonts/
        "connect-src 'self'",  # the API and the lesson websocket (same host, ws: or wss:)
        "object-src 'none'",
        "base-uri 'none'",
        "form-action 'self'",
        "frame-ancestors 'none'",
    ]
)

SECURITY_HEADERS: Final[tuple[tuple[bytes, bytes], ...]] = (
    (b"content-security-policy", CONTENT_SECURITY_POLICY.encode()),
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"no-referrer"),
    (b"cross-origin-opener-policy", b"same-origin"),
    (b"cross-origin-resource-policy", b"same-origin"),
)
"""Added to every HTTP response (lower-case names, as ASGI carries them)."""

_CONTROL: Final = re.compile(r"[\x00-\x1f\x7f]")


class SecurityMiddleware:
    """Refuse control characters in URL paths; add :data:`SECURITY_HEADERS`.

    ``on_refused`` is called once per refused path (server/metrics.py counts them).
    """

    def __init__(self, app: ASGIApp, on_refused: Callable[[], None] | None = None) -> None:
        self.app = app
        self.on_refused = on_refused

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        kind = scope["type"]
        if kind not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        if _CONTROL.search(scope.get("path", "")):
            if self.on_refused is not None:
                self.on_refused()
            if kind == "websocket":
                # Before accept: the server answers the handshake with 403.
                await send({"type": "websocket.close", "code": 1008, "reason": "invalid path"})
                return
            await _send_headers(send)(
                {
                    "type": "http.response.start",
                    "status": 400,
                    "headers": [(b"content-type", b"text/plain; charset=utf-8")],
                }
            )
            await send({"type": "http.response.body", "body": b"invalid characters in the path\n"})
            return
        if kind == "http":
            send = _send_headers(send)
        await self.app(scope, receive, send)


def _send_headers(send: Send) -> Send:
    async def with_headers(message: Message) -> None:
        if message["type"] == "http.response.start":
            names = {name.lower() for name, _ in message.get("headers", [])}
            extra = [(name, value) for name, value in SECURITY_HEADERS if name not in names]
            message = {**message, "headers": [*message.get("headers", []), *extra]}
        await send(message)

    return with_headers


def _host_port(value: str) -> str:
    """``scheme://host:port`` or ``host:port`` -> ``host:port``, lower-case."""
    value = value.strip().lower()
    if "://" in value:
        return urlsplit(value).netloc
    return value.rstrip("/")


def origin_allowed(origin: str | None, host: str | None, allowed: Iterable[str] = ()) -> bool:
    """May a websocket handshake with this ``Origin`` header go ahead?

    No Origin (not a browser: tests, scripts, bench/load.py): yes. Otherwise its
    host:port must be the request's ``Host`` (the page was served by this server) or one
    of ``allowed`` (``ADAPTLAB_ALLOWED_ORIGINS``, e.g. behind a reverse proxy that
    rewrites Host). The scheme is not compared: a TLS proxy in front changes it.
    """
    if origin is None:
        return True
    claimed = _host_port(origin)
    if not claimed or claimed == "null":
        return False
    if host is not None and claimed == _host_port(host):
        return True
    return any(claimed == _host_port(entry) for entry in allowed)


def client_address(peer: str | None, forwarded_for: str | None, trusted: Iterable[str]) -> str:
    """Who a connection is for the per-client limits (server/scheduler.py).

    The peer address, unless the peer is one of the ``trusted`` proxies
    (``ADAPTLAB_TRUSTED_PROXIES``): then the right-most address of ``X-Forwarded-For``
    that is not itself a trusted proxy (the left part of that header is whatever the
    client wrote, so it is never believed).
    """
    trusted = set(trusted)
    address = peer or "unknown"
    if address not in trusted or not forwarded_for:
        return address
    hops = [hop.strip() for hop in forwarded_for.split(",") if hop.strip()]
    for hop in reversed(hops[-20:]):
        if hop not in trusted:
            return hop[:64]
    return address
