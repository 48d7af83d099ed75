"""The app under uvicorn on a loopback port, with real TCP websockets.

What TestClient cannot show: a browser that stops reading (a frozen tab) must not slow
the others, and its backlog must stay bounded (frames merged, not queued).
"""

from __future__ import annotations

import socket
import time
from collections.abc import Iterator
from pathlib import Path

import orjson
import pytest
from websockets.sync.client import connect

from adaptlab.server.app import create_app
from tests.server.support import LESSON_ID, make_settings, serve_on_loopback


@pytest.fixture
def live_server(lessons_dir: Path) -> Iterator[tuple[str, object]]:
    """(ws base url, app) of a uvicorn server running in a thread.

    The listening socket has a small send buffer (accepted sockets inherit it), so a
    client that stops reading fills its TCP window in a second instead of megabytes later.
    """
    app = create_app(make_settings(lessons_dir, frame_hz=50.0))
    with serve_on_loopback(app, send_buffer=8192) as port:
        yield f"ws://127.0.0.1:{port}", app


def test_a_client_that_stops_reading_does_not_slow_the_others(live_server) -> None:
    base, app = live_server
    # A tiny receive buffer makes the frozen client's TCP window close within a second.
    frozen_sock = socket.socket()
    frozen_sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    frozen_sock.connect(("127.0.0.1", int(base.rsplit(":", 1)[1])))
    # max_queue=1: the library's reader thread stops reading after one unread message.
    with connect(
        f"{base}/ws/{LESSON_ID}", sock=frozen_sock, max_size=None, max_queue=1, close_timeout=1
    ) as frozen:
        frozen.send(orjson.dumps({"type": "speed", "value": 10}).decode())
        with connect(f"{base}/ws/{LESSON_ID}", max_size=None, close_timeout=1) as reader:
            arrivals = []
            started = time.monotonic()
            while time.monotonic() - started < 4.0:
                message = reader.recv(timeout=2.0)
                if message.startswith('{"type":"frame"'):
                    arrivals.append(time.monotonic())
            steady = [t for t in arrivals if t - started > 1.0]
            fps = (len(steady) - 1) / (steady[-1] - steady[0])
            assert fps > 40, f"the reading client got {fps:.1f} fps at 50 Hz beside a frozen one"
            hub = app.state.hub
            frozen_session = next(s for s in hub.sessions.values() if s.outbox.frames_merged > 0)
            # Its backlog is one merged frame holding at most max_pending_samples_s of samples.
            backlog = frozen_session.outbox._frame
            assert backlog is not None
            assert backlog["samples"]["t"].shape[0] <= frozen_session.max_rows
        # Reading again, the frozen client gets the merged frame, newest first.
        latest = None
        for _ in range(200):
            message = frozen.recv(timeout=5.0)
            if message.startswith('{"type":"frame"'):
                latest = orjson.loads(message)
                if latest["seq"] > 0 and len(latest["samples"]["t"]) > 100:
                    break
        assert latest is not None and len(latest["samples"]["t"]) > 100
