"""Live sessions over the lesson websocket, against the real simulation core."""

from __future__ import annotations

import gc
import time
import weakref

import numpy as np
import pytest

from adaptlab.server.lesson import load_lesson
from adaptlab.server.simulations import build_simulations
from adaptlab.sim.simulate import run
from tests.server.support import FIXTURE_LESSON, LESSON_ID

RUNS = ["augmented_nn", "standard_nn", "pd"]


def _series(frames: list[dict], run: str, signal: str, column: int = 0) -> dict[float, float]:
    """{t: value} of one streamed signal column over ``frames``; t rounded to 1 us."""
    values: dict[float, float] = {}
    for frame in frames:
        samples = frame["samples"]
        for t, value in zip(samples["t"], samples[run][signal][column], strict=True):
            values[round(t, 6)] = value
    return values


def _reference(run_name: str, duration: float, **settings: float) -> dict[float, np.ndarray]:
    """{t: e row} of a headless run of the fixture lesson (the ground truth)."""
    lesson = load_lesson(FIXTURE_LESSON)
    sim = build_simulations(lesson.experiment, [run_name])[run_name]
    for path, value in settings.items():
        sim.set(path, value)
    result = run(sim, duration)
    return {round(t, 6): row for t, row in zip(result.t, result.signals["e"], strict=True)}


def test_hello_scene_then_frames_whose_time_advances(make_client, connect) -> None:
    socket = connect(make_client())
    hello = socket.recv()
    assert hello["type"] == "hello"
    assert hello["lesson"]["id"] == LESSON_ID
    assert [r["name"] for r in hello["runs"]] == RUNS
    assert [r["ghost"] for r in hello["runs"]] == [False, True, True]
    assert hello["dt"] == 0.001 and hello["frame_hz"] == 50.0 and hello["plot_hz"] == 100.0
    assert hello["signals"]["e"] == {
        "width": 2,
        "unit": "rad",
        "labels": ["joint 1", "joint 2"],
        "runs": RUNS,
    }
    controls = {c["id"]: c for c in hello["lesson"]["controls"]}
    assert controls["kv"]["value"] == 20.0  # the paper's Kv, read from the simulation
    assert controls["two_sided"]["value"] is False
    assert controls["jump_basis"]["value"] == "sigmoid_jump"
    assert hello["state"] == "playing" and hello["speed"] == 1.0

    scene = socket.recv()
    assert scene["type"] == "scene"
    paths = {c["path"] for c in scene["commands"] if c["type"] == "set_object"}
    assert "/adaptlab/augmented_nn/link1" in paths and "/adaptlab/pd/mass2" in paths

    frames = socket.collect("frame", 12)
    times = [f["t"] for f in frames]
    assert all(b > a for a, b in zip(times[1:], times[2:], strict=False)), times
    assert times[-1] > 0.1
    # The first frame places every body; later ones only what moved.
    assert len(frames[0]["poses"]) == 3 * 7
    assert all(len(matrix) == 16 for f in frames for matrix in f["poses"].values())
    # Only plotted signals are streamed: e, tau everywhere, the weight norm on the NNs.
    last = frames[-1]["samples"]
    assert set(last) == {"t", *RUNS}
    assert set(last["augmented_nn"]) == {"e", "tau", "norm_W1"}
    assert set(last["pd"]) == {"e", "tau"}
    # Samples are decimated to plot_hz on the simulation's clock: every 10 ms.
    t = np.concatenate([f["samples"]["t"] for f in frames])
    np.testing.assert_allclose(np.diff(t), 0.01, atol=1e-9)


def test_streamed_samples_equal_a_headless_run(make_client, connect) -> None:
    socket = connect(make_client())
    socket.send({"type": "speed", "value": 10})
    frames = socket.collect("frame", 15)
    streamed = _series(frames, "standard_nn", "e", 1)
    reference = _reference("standard_nn", 8.0)
    assert len(streamed) > 20
    for t, value in streamed.items():
        assert value == reference[t][1], f"e[1] at t = {t} s differs from the headless run"


def test_a_control_change_alters_only_its_own_session(make_client, connect) -> None:
    client = make_client()
    changed, untouched = connect(client), connect(client)
    for socket in (changed, untouched):
        socket.recv_until("scene")
        socket.send({"type": "speed", "value": 5})
    changed.send({"type": "set", "id": "kv", "value": 150})
    ack = changed.recv_until("ack")
    assert ack["id"] == "kv" and ack["value"] == 150.0
    t_change = ack["t"]
    after_ack = changed.collect("frame", 10)
    other = untouched.collect("frame", 25)

    reference = _reference("pd", 8.0)
    changed_e = _series(after_ack, "pd", "e")
    later = [t for t in changed_e if t > t_change + 0.05]
    assert later, "no samples after the change"
    # Kv = 150 instead of 20 pulls the error visibly away from the unchanged run.
    assert max(abs(changed_e[t] - reference[t][0]) for t in later) > 1e-3
    # The other session streams exactly the unchanged simulation.
    other_e = _series(other, "pd", "e")
    assert len(other_e) > 20
    assert all(other_e[t] == reference[t][0] for t in other_e)


def test_a_targeted_control_changes_only_its_run(make_client, connect) -> None:
    socket = connect(make_client(start_playing=False))
    socket.recv_until("frame")
    socket.send({"type": "set", "id": "kv_pd", "value": 80})
    assert socket.recv_until("ack")["value"] == 80.0
    socket.send({"type": "set", "id": "two_sided", "value": True})
    assert socket.recv_until("ack")["value"] is True
    socket.send({"type": "set", "id": "jump_basis", "value": "polynomial"})
    assert socket.recv_until("ack")["value"] == "polynomial"
    socket.send({"type": "speed", "value": 10})
    socket.send({"type": "play"})
    frames = socket.collect("frame", 8)
    assert frames[-1]["state"] == "playing"
    reference_pd = _reference("pd", 8.0, **{"controller.Kv": 80.0})
    reference_nn = _reference("standard_nn", 8.0)
    pd_e = _series(frames, "pd", "e")
    nn_e = _series(frames, "standard_nn", "e")
    assert pd_e and all(pd_e[t] == reference_pd[t][0] for t in pd_e)
    assert nn_e and all(nn_e[t] == reference_nn[t][0] for t in nn_e)


def test_pause_play_reset_and_speed(make_client, connect) -> None:
    socket = connect(make_client())
    socket.collect("frame", 3)
    socket.send({"type": "pause"})
    paused = socket.recv_until("frame")
    while paused["state"] != "paused":
        paused = socket.recv_until("frame")
    # While paused a change is answered at once and time stands still.
    socket.send({"type": "speed", "value": 2})
    frame = socket.recv_until("frame", timeout=1.0)
    assert frame["state"] == "paused" and frame["speed"] == 2.0 and frame["t"] == paused["t"]
    socket.send({"type": "play"})
    playing = socket.collect("frame", 10)
    assert playing[-1]["state"] == "playing" and playing[-1]["t"] > paused["t"]
    # Twice the speed: simulated time runs about twice as fast as the wall clock.
    rate = (playing[-1]["t"] - playing[1]["t"]) / ((len(playing) - 2) / 50.0)
    assert 1.0 < rate < 3.0, rate
    socket.send({"type": "reset"})
    scene = socket.recv_until("scene")
    assert scene["commands"][0] == {"type": "delete", "path": "/adaptlab"}
    after = socket.recv_until("frame")
    assert after["t"] < 0.1
    assert len(after["poses"]) == 3 * 7, "after a reset every pose is sent again"


def test_a_paused_session_does_not_stream(make_client, connect) -> None:
    socket = connect(make_client(start_playing=False))
    socket.recv_until("frame")
    with pytest.raises(TimeoutError):
        socket.recv(timeout=0.3)


BAD_MESSAGES = [
    ("{not json", "bad_json", "message"),
    ("[1, 2]", "bad_message", "message"),
    ('{"value": 1}', "bad_message", "type"),
    ('{"type": "explode"}', "unknown_type", "type"),
    ('{"type": "set", "id": "kv", "value": "' + "x" * 5000 + '"}', "too_large", "message"),
    ('{"type": "speed", "value": "fast"}', "bad_value", "value"),
    ('{"type": "speed"}', "bad_value", "value"),
    ('{"type": "speed", "value": 11}', "out_of_range", "value"),
    ('{"type": "speed", "value": 0.1}', "out_of_range", "value"),
    ('{"type": "speed", "value": NaN}', "non_finite", "value"),
    ('{"type": "set", "id": "kv", "value": Infinity}', "non_finite", "value"),
    ('{"type": "set", "id": "kv", "value": 1e999}', "non_finite", "value"),
    ('{"type": "set", "id": "kv", "value": 1000}', "out_of_range", "value"),
    ('{"type": "set", "id": "kv", "value": -1}', "out_of_range", "value"),
    ('{"type": "set", "id": "kv", "value": "20"}', "bad_value", "value"),
    ('{"type": "set", "id": "kv", "value": true}', "bad_value", "value"),
    ('{"type": "set", "id": "kv", "value": [1, 2]}', "bad_value", "value"),
    ('{"type": "set", "id": "two_sided", "value": 1}', "bad_value", "value"),
    ('{"type": "set", "id": "jump_basis", "value": "quadratic"}', "out_of_range", "value"),
    ('{"type": "set", "id": "no_such_control", "value": 1}', "unknown_control", "id"),
    ('{"type": "set", "value": 1}', "bad_value", "id"),
]


def test_every_bad_message_gets_an_error_and_the_session_carries_on(make_client, connect) -> None:
    client = make_client(start_playing=False)
    socket, bystander = connect(client), connect(client)
    socket.recv_until("frame")
    bystander.recv_until("frame")
    for index, (text, code, where) in enumerate(BAD_MESSAGES):
        socket.send_text(text)
        error = socket.recv(timeout=2.0)
        assert error["type"] == "error", (text[:60], error)
        assert (error["code"], error["where"]) == (code, where), (text[:60], error)
        assert error["message"]
        # Nothing else happened: the next message answers the next good command.
        socket.send({"type": "speed", "value": 1 + index % 2})
        frame = socket.recv(timeout=2.0)
        assert frame["type"] == "frame" and frame["speed"] == 1 + index % 2, text[:60]
    # Bytes instead of text are treated like text, and still validated.
    socket.ws.send_bytes(b"\xff\xfe")
    assert socket.recv()["code"] == "bad_json"
    # The other session saw none of it and still works.
    bystander.send({"type": "set", "id": "kv", "value": 30})
    assert bystander.recv_until("ack")["value"] == 30.0
    assert client.get("/api/lessons").status_code == 200


def test_a_message_flood_is_rate_limited_per_session(make_client, connect) -> None:
    client = make_client(start_playing=False, max_messages_per_second=20)
    socket, bystander = connect(client), connect(client)
    socket.recv_until("frame")
    bystander.recv_until("frame")
    for _ in range(40):
        socket.send({"type": "speed", "value": 2})
    messages = []
    try:
        while True:
            messages.append(socket.recv(timeout=0.4))
    except TimeoutError:
        pass
    errors = [m for m in messages if m["type"] == "error"]
    assert [e["code"] for e in errors] == ["rate_limited"], "one error per second, not per message"
    assert any(m["type"] == "frame" for m in messages), "the allowed messages were answered"
    # The bystander is not limited by its neighbour's flood.
    bystander.send({"type": "speed", "value": 4})
    assert bystander.recv_until("frame")["speed"] == 4.0
    time.sleep(1.05)
    socket.send({"type": "speed", "value": 3})
    frame = socket.recv_until("frame")
    while frame["speed"] != 3.0:
        frame = socket.recv_until("frame")


def test_a_huge_learning_rate_diverges_and_nothing_non_finite_is_sent(make_client, connect) -> None:
    client = make_client()
    socket, bystander = connect(client), connect(client)
    socket.recv_until("scene")
    for control in ("learning_rate", "learning_rate_t", "learning_rate_e"):
        socket.send({"type": "set", "id": control, "value": 10000})
    socket.send({"type": "speed", "value": 10})
    diverged = socket.recv_until("diverged", timeout=10.0)
    assert diverged["run"] in ("augmented_nn", "standard_nn")
    assert 0 < diverged["t"] < 20
    # The advice names this lesson's own controls, the moved ones with their values.
    assert diverged["advice"].startswith("Bring Learning rate")
    assert "(10000 now," in diverged["advice"] and "in the lesson)" in diverged["advice"]
    assert diverged["message"]
    # Paused; play is refused until a reset.
    frame = socket.recv_until("frame")
    assert frame["state"] == "paused"
    socket.send({"type": "play"})
    assert socket.recv_until("error")["code"] == "diverged"
    socket.send({"type": "reset"})
    socket.recv_until("scene")
    socket.send({"type": "play"})
    assert socket.recv_until("frame")["t"] < 1.0
    # orjson.loads in Socket.recv already refused NaN/Infinity; also check the text.
    for text in socket.raw:
        assert "NaN" not in text and "Infinity" not in text and "null" not in text
    # The bystander kept streaming through all of it.
    assert bystander.collect("frame", 3)[-1]["state"] == "playing"


def test_closing_the_socket_frees_the_session(make_client) -> None:
    client = make_client()
    hub = client.app.state.hub
    with client.websocket_connect(f"/ws/{LESSON_ID}") as ws:
        assert ws.receive_json()["type"] == "hello"
        session = next(iter(hub.sessions.values()))
        sims = [weakref.ref(sim) for sim in session.sims.values()]
        del session
    deadline = time.monotonic() + 3.0
    while hub.sessions and time.monotonic() < deadline:
        time.sleep(0.02)
    assert not hub.sessions
    time.sleep(0.1)  # let the worker finish a tick that may still hold the session
    gc.collect()
    assert all(ref() is None for ref in sims), "the simulations of a closed session stay alive"


def test_unknown_and_broken_lessons_are_refused_politely(make_client, connect, lessons_dir) -> None:
    (lessons_dir / "broken.yaml").write_text("title: 3\nexperiment: {}\n", encoding="utf-8")
    client = make_client()
    with client.websocket_connect("/ws/nope") as ws:
        assert ws.receive_json()["code"] == "unknown_lesson"
    with client.websocket_connect("/ws/broken") as ws:
        error = ws.receive_json()
        assert error["code"] == "broken_lesson" and "experiment" in error["message"]
    assert connect(client).recv()["type"] == "hello"


def test_sessions_beyond_the_limit_are_refused(make_client, connect) -> None:
    client = make_client(max_sessions=1)
    first = connect(client)
    assert first.recv()["type"] == "hello"
    with client.websocket_connect(f"/ws/{LESSON_ID}") as ws:
        assert ws.receive_json()["code"] == "server_full"
    assert first.recv_until("frame")["type"] == "frame"


def test_manual_ticks_step_deterministically(make_client, connect) -> None:
    client = make_client(autostart_scheduler=False)
    socket = connect(client)
    socket.recv_until("frame")
    hub = client.app.state.hub
    client.portal.call(hub.tick)  # first tick: no wall time has passed yet
    time.sleep(0.05)
    client.portal.call(hub.tick)
    frame = socket.recv_until("frame")
    while frame["t"] == 0:
        frame = socket.recv_until("frame")
    assert 0.0 < frame["t"] <= 0.1 + 1e-9  # at most max_catchup_s per tick
    assert hub.status()["ticks"] == 2
