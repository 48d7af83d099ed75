"""Admission (server/capacity.py): a server at capacity turns a newcomer away kindly, and
the students already working keep real time.

A real app (TestClient, real-time scheduler) with a small ``capacity``: sessions of the
test lesson are opened until one is refused; then the refusal's wording, /api/status's
figures, the others' pace and a place freed by a leaving student are checked.
"""

from __future__ import annotations

import re
import time

import pytest

from adaptlab.server.capacity import FRAME_COST_S, STUDENT_EQUIVALENT_S
from tests.server.support import LESSON_ID

FULL = re.compile(r"^the lab is full: (\d+) students? (is|are) working; try again in a "
                  r"minute, or ask your instructor$")  # fmt: skip


def open_until_refused(client, connect, limit: int = 6):
    sockets = []
    for _ in range(limit):
        socket = connect(client)
        first = socket.recv(10)
        if first["type"] == "error":
            return sockets, socket, first
        assert first["type"] == "hello", first
        socket.recv_until("frame", 10)
        sockets.append(socket)
    pytest.fail(f"{limit} sessions were admitted: none was refused")


def test_the_session_past_capacity_is_told_the_lab_is_full_and_the_others_keep_real_time(
    make_client, connect
) -> None:
    # What one session of the test lesson costs live (its measured stepping and frames).
    measuring = make_client()
    probe = connect(measuring)
    probe.recv_until("frame", 10)
    time.sleep(1.5)
    measured = measuring.get("/api/status").json()
    predicted = measured["capacity"]["lesson_se"][LESSON_ID]
    frames_se = FRAME_COST_S * 50.0 / STUDENT_EQUIVALENT_S
    assert frames_se < predicted, predicted
    per_session = predicted
    probe.ws.__exit__(None, None, None)

    capacity = 2.6 * per_session  # room for two students
    client = make_client(capacity=capacity)
    status = client.get("/api/status").json()["capacity"]
    assert status["capacity_se"] == capacity and status["used_se"] == 0
    assert LESSON_ID in status["lesson_se"]  # measured by the warm-up
    admitted, refused, error = open_until_refused(client, connect)
    assert 1 <= len(admitted) <= 5, len(admitted)  # about two: the costs are measured live
    assert error["code"] == "lab_full" and error["where"] == "lesson"
    match = FULL.match(error["message"])
    assert match and int(match.group(1)) == len(admitted), error["message"]
    with pytest.raises(AssertionError, match="'code': 1013"):  # closed: "try again later"
        refused.recv(5)

    status = client.get("/api/status").json()
    assert status["sessions"] == len(admitted)
    load = status["capacity"]
    # Refused because one more would not fit (in CPU or in the stepping budget).
    assert (load["used_se"] + load["lesson_se"][LESSON_ID] > capacity
            or load["stepping_share"] > 0.5), load  # fmt: skip

    # The students working keep real time: 2 s of wall time, 2 s simulated.
    first = admitted[0]
    t0, wall0 = first.recv_until("frame")["t"], time.monotonic()
    time.sleep(2.0)
    frame = first.recv_until("frame")
    while frame["t"] - t0 < 1.9 and time.monotonic() - wall0 < 10:
        frame = first.recv_until("frame")
    speed = (frame["t"] - t0) / (time.monotonic() - wall0)
    assert speed > 0.9, f"an admitted session ran at {speed:.2f}x real time"

    # The students leave: a newcomer gets in. (Whom one leaver makes room for depends on
    # costs measured live; an empty lab always admits.)
    for socket in admitted:
        socket.ws.__exit__(None, None, None)
    deadline = time.monotonic() + 5
    while client.get("/api/status").json()["sessions"]:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    again = connect(client)
    welcome = again.recv(10)
    status = client.get("/api/status").json()
    assert welcome["type"] == "hello", (welcome, status["capacity"], status["cpu_cores"],
                                        status["realtime_share_min"])  # fmt: skip
    metrics = client.get("/metrics").text
    assert 'adaptlab_connections_refused_total{reason="lab_full"} 1.0' in metrics
