"""Every bundled lesson opens a live session that streams finite frames."""

from __future__ import annotations

from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from adaptlab.server.app import create_app
from tests.server.support import make_settings

LESSONS = Path(__file__).resolve().parents[2] / "lessons"
BUNDLED = sorted(p.stem for p in LESSONS.glob("*.yaml"))


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(make_settings(LESSONS))) as client:
        yield client


@pytest.mark.parametrize("lesson_id", BUNDLED)
def test_a_bundled_lesson_streams(client, connect, lesson_id: str) -> None:
    socket = connect(client, lesson_id)
    hello = socket.recv(timeout=30.0)  # the first session of a system may load numba code
    assert hello["type"] == "hello", hello
    scene = socket.recv()
    assert scene["type"] == "scene" and len(scene["commands"]) > 1
    socket.send({"type": "speed", "value": 4})
    frames = socket.collect("frame", 8)
    assert frames[-1]["t"] > frames[0]["t"]
    plotted = {s.split("[")[0] for p in hello["lesson"]["plots"] for s in p["signals"]}
    plotted |= {row["signal"].split("[")[0] for row in hello["lesson"]["numbers"]}
    run = hello["runs"][0]["name"]
    streamed = set().union(*(f["samples"].get(run, {}) for f in frames))
    assert streamed <= plotted and streamed, (streamed, plotted)
    slider = next((c for c in hello["lesson"]["controls"] if c["widget"] == "slider"), None)
    if slider is not None:
        socket.send({"type": "set", "id": slider["id"], "value": slider["min"]})
        reply = socket.recv_until("ack")
        assert reply["id"] == slider["id"]
