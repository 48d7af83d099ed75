"""Constants and helpers shared by the server tests."""

import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import uvicorn

from adaptlab.server.settings import Settings

FIXTURE_LESSON = Path(__file__).parent / "lessons" / "arm_test.yaml"
"""A lesson written for these tests: every widget kind, three runs, e-modification off."""
LESSON_ID = FIXTURE_LESSON.stem


def make_settings(lessons_dir: Path, **overrides: Any) -> Settings:
    """Test-sized settings: 50 Hz frames keep the waits short, and the app serves once
    its warm-up is done (a session's first message is then always its hello; the
    "preparing" path has its own tests: tests/server/test_warmup.py)."""
    values: dict[str, Any] = {"lessons_dir": lessons_dir, "frame_hz": 50.0, "plot_hz": 100.0,
                              "warm_up_in_background": False}  # fmt: skip
    values.update(overrides)
    return Settings(**values)


@contextmanager
def serve_on_loopback(app: Any, send_buffer: int | None = None) -> Iterator[int]:
    """Run ``app`` under uvicorn on a free 127.0.0.1 port in a thread; yields the port.
    ``send_buffer`` [bytes] sets SO_SNDBUF of the listening socket (accepted sockets
    inherit it), so a client that stops reading fills its TCP window quickly."""
    listener = socket.socket()
    if send_buffer is not None:
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, send_buffer)
    listener.bind(("127.0.0.1", 0))
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [listener]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started:
        assert time.monotonic() < deadline, "uvicorn did not start"
        time.sleep(0.05)
    try:
        yield listener.getsockname()[1]
    finally:
        server.should_exit = True
        thread.join(timeout=10)
        listener.close()
