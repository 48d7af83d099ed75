"""Fixtures for the server tests: a real app on a temporary lessons directory.

Nothing of ours is mocked: the sessions run the real ``sim`` core through the real
``build_simulations``; only the lesson directory and a few rates are test-sized.
"""

from __future__ import annotations

import contextlib
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import anyio
import orjson
import pytest
from fastapi.testclient import TestClient
from starlette.testclient import WebSocketTestSession

from adaptlab.server.app import create_app
from tests.server.support import FIXTURE_LESSON, LESSON_ID, make_settings


@pytest.fixture
def lessons_dir(tmp_path: Path) -> Path:
    """A lessons directory holding only the test lesson."""
    directory = tmp_path / "lessons"
    directory.mkdir()
    shutil.copy(FIXTURE_LESSON, directory / FIXTURE_LESSON.name)
    return directory


@pytest.fixture
def make_client(lessons_dir: Path) -> Iterator[Callable[..., TestClient]]:
    """``make_client(**settings)`` -> a started TestClient (lifespan run), closed after."""
    clients: list[TestClient] = []

    def factory(**overrides: Any) -> TestClient:
        client = TestClient(create_app(make_settings(lessons_dir, **overrides)))
        client.__enter__()
        clients.append(client)
        return client

    yield factory
    for client in clients:
        client.__exit__(None, None, None)


class Socket:
    """A lesson websocket with receive timeouts and a record of every raw message.

    Every message is parsed with orjson, which rejects NaN/Infinity: a non-finite
    number on the wire fails the test at once.
    """

    def __init__(self, ws: WebSocketTestSession) -> None:
        self.ws = ws
        self.raw: list[str] = []

    def recv(self, timeout: float = 5.0) -> dict[str, Any]:
        """The next server message; fails the test after ``timeout`` seconds."""

        async def receive() -> Any:
            with anyio.fail_after(timeout):
                # The public receive() has no timeout; a hung server would hang CI.
                return await self.ws._send_rx.receive()

        message = self.ws.portal.call(receive)
        assert message["type"] == "websocket.send", f"socket closed: {message}"
        text = message["text"]
        self.raw.append(text)
        return orjson.loads(text)

    def recv_until(self, kind: str, timeout: float = 5.0, limit: int = 2000) -> dict[str, Any]:
        """Receive until a message of type ``kind``; returns it."""
        for _ in range(limit):
            message = self.recv(timeout)
            if message["type"] == kind:
                return message
        raise AssertionError(f"no {kind!r} message within {limit} messages")

    def collect(self, kind: str, count: int, timeout: float = 5.0) -> list[dict[str, Any]]:
        """The next ``count`` messages of type ``kind`` (others are skipped)."""
        return [self.recv_until(kind, timeout) for _ in range(count)]

    def send(self, message: dict[str, Any]) -> None:
        self.ws.send_text(orjson.dumps(message).decode())

    def send_text(self, text: str) -> None:
        self.ws.send_text(text)


@pytest.fixture
def connect() -> Iterator[Callable[[TestClient, str], Socket]]:
    """``connect(client, lesson_id)`` -> Socket after hello and scene; closed after."""
    opened: list[WebSocketTestSession] = []

    def factory(client: TestClient, lesson_id: str = LESSON_ID) -> Socket:
        ws = client.websocket_connect(f"/ws/{lesson_id}")
        ws.__enter__()
        opened.append(ws)
        return Socket(ws)

    yield factory
    for ws in reversed(opened):
        # A test may have closed it already, or the server may have refused it.
        with contextlib.suppress(Exception):
            ws.__exit__(None, None, None)
