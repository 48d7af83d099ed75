"""Units of the server: settings validators, message parsing, encoding, scene, outbox."""

from __future__ import annotations

import asyncio
import math
from pathlib import Path

import numpy as np
import orjson
import pytest
from pydantic import ValidationError

from adaptlab.server.outbox import Outbox
from adaptlab.server.page import plotted_signal_names
from adaptlab.server.protocol import (
    NonFiniteError,
    Pause,
    Play,
    ProtocolError,
    RateLimiter,
    Reset,
    SetControl,
    SetSpeed,
    encode,
    parse_client_message,
)
from adaptlab.server.scene import GHOST_OPACITY, column_major, scene_commands
from adaptlab.server.settings import Settings
from adaptlab.sim.simulate import Body

# -- settings ---------------------------------------------------------------------------


def test_settings_read_the_adaptlab_environment(monkeypatch, lessons_dir: Path) -> None:
    monkeypatch.setenv("ADAPTLAB_FRAME_HZ", "60")
    monkeypatch.setenv("ADAPTLAB_LESSONS_DIR", str(lessons_dir))
    settings = Settings()
    assert settings.frame_hz == 60.0
    assert settings.lessons_dir == lessons_dir.resolve()
    assert settings.schema_file == lessons_dir.resolve() / "lesson.schema.json"
    assert settings.meshcat_dist_dir is not None
    assert (settings.meshcat_dist_dir / "main.min.js").is_file()


def test_settings_defaults_are_the_documented_ones(lessons_dir: Path) -> None:
    settings = Settings(lessons_dir=lessons_dir)
    assert (settings.host, settings.port) == ("127.0.0.1", 8000)
    assert (settings.frame_hz, settings.plot_hz) == (30.0, 100.0)
    assert settings.max_message_bytes == 4096
    assert settings.max_messages_per_second == 50
    assert (settings.min_speed, settings.max_speed) == (0.25, 10.0)
    repo = Path(__file__).resolve().parents[2]
    assert settings.node_modules_dir == repo / "node_modules"
    assert Settings().lessons_dir == repo / "lessons"


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("frame_hz", 0, "frame_hz must be within 1..120"),
        ("frame_hz", 1000, "frame_hz must be within 1..120"),
        ("plot_hz", 1e5, "plot_hz must be within"),
        ("max_message_bytes", 10_000_000, "max_message_bytes must be within 256..65536"),
        ("max_messages_per_second", 0, "max_messages_per_second must be within"),
        ("max_speed", 1000, "speeds must satisfy"),
        ("min_speed", 0, "speeds must satisfy"),
        ("host", "http://0.0.0.0", "host must be an IP address"),
        ("port", 70000, "less than or equal to 65535"),
        ("lessons_dir", "/no/such/dir", "is not a directory"),
        ("tick_budget", 1.0, "tick_budget must be within"),
        ("max_run_duration_s", -1, "max_run_duration_s must be within"),
    ],
)
def test_settings_refuse_unsafe_values(lessons_dir: Path, field: str, value, words: str) -> None:
    values = {"lessons_dir": lessons_dir, field: value}
    with pytest.raises(ValidationError) as info:
        Settings(**values)
    assert words in str(info.value)


def test_settings_refuse_unknown_keys(lessons_dir: Path) -> None:
    with pytest.raises(ValidationError, match="frame_rate"):
        Settings(lessons_dir=lessons_dir, frame_rate=30)


# -- parsing ----------------------------------------------------------------------------


def test_good_messages_parse_to_typed_values() -> None:
    assert parse_client_message('{"type": "play"}') == Play()
    assert parse_client_message(b'{"type": "pause"}') == Pause()
    assert parse_client_message('{"type": "reset", "extra": 1}') == Reset()
    assert parse_client_message('{"type": "speed", "value": 2}') == SetSpeed(2.0)
    assert parse_client_message('{"type": "set", "id": "kv", "value": 3.5}') == SetControl(
        "kv", 3.5
    )
    assert parse_client_message('{"type": "set", "id": "t", "value": false}') == SetControl(
        "t", False
    )


@pytest.mark.parametrize(
    ("text", "code"),
    [
        ("", "bad_json"),
        ("nul", "bad_json"),
        ('"play"', "bad_message"),
        ('{"type": 3}', "bad_message"),
        ('{"type": "PLAY"}', "unknown_type"),
        ('{"type": "speed", "value": -Infinity}', "non_finite"),
        ('{"type": "speed", "value": 1e400}', "non_finite"),
        ('{"type": "speed", "value": null}', "bad_value"),
        ('{"type": "speed", "value": 10.01}', "out_of_range"),
        ('{"type": "set", "id": "", "value": 1}', "bad_value"),
        ('{"type": "set", "id": 5, "value": 1}', "bad_value"),
        ('{"type": "set", "id": "kv", "value": {"a": 1}}', "bad_value"),
    ],
)
def test_bad_messages_raise_with_a_code(text: str, code: str) -> None:
    with pytest.raises(ProtocolError) as info:
        parse_client_message(text)
    assert info.value.code == code
    message = info.value.to_message()
    assert message["type"] == "error" and message["code"] == code and message["where"]


def test_the_size_limit_counts_utf8_bytes() -> None:
    text = '{"type": "set", "id": "kv", "value": "' + "é" * 30 + '"}'
    assert len(text) < 80 < len(text.encode())
    parse_client_message(text, max_bytes=len(text.encode()))
    with pytest.raises(ProtocolError) as info:
        parse_client_message(text, max_bytes=80)
    assert info.value.code == "too_large"


def test_rate_limiter_allows_the_limit_per_sliding_second() -> None:
    limiter = RateLimiter(limit=5)
    assert [limiter.allow(0.1 * i) for i in range(7)] == [True] * 5 + [False, False]
    assert limiter.allow(1.0)  # the message at t = 0 left the window
    assert limiter.should_report(0.5) and not limiter.should_report(0.9)
    assert limiter.should_report(1.6)


# -- encoding ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "bad",
    [math.nan, math.inf, [1.0, -math.inf], {"a": np.float64("nan")}, np.array([0.0, np.nan])],
)
def test_encode_refuses_non_finite_numbers(bad) -> None:
    with pytest.raises(NonFiniteError):
        encode({"type": "frame", "x": bad})


def test_encode_writes_numpy_arrays_and_allows_none() -> None:
    data = encode({"type": "hello", "a": np.arange(3.0), "b": None, "c": np.float64(2.5)})
    assert orjson.loads(data) == {"type": "hello", "a": [0.0, 1.0, 2.0], "b": None, "c": 2.5}


# -- scene ------------------------------------------------------------------------------

BODIES = [
    Body("link", "box", (1.0, 0.1, 0.1), 0x3B82F6),
    Body("joint", "cylinder", (0.05, 0.2), 0x111111),
    Body("mass", "sphere", (0.1,), 0xFF0000),
    Body("path", "line", (), 0x00FF00, points=((0, 0, 0), (1, 0, 0), (1, 1, 0))),
]


def test_scene_commands_are_plain_json_with_one_subtree_per_run() -> None:
    commands = scene_commands({"first": BODIES, "ghost": BODIES})
    assert orjson.loads(orjson.dumps(commands)) == commands  # no bytes, no numpy
    assert commands[0] == {"type": "delete", "path": "/adaptlab"}
    objects = {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}
    assert set(objects) == {f"/adaptlab/{r}/{b.name}" for r in ("first", "ghost") for b in BODIES}
    box = objects["/adaptlab/first/link"]
    assert box["geometries"][0] == {**box["geometries"][0], "type": "BoxGeometry", "width": 1.0}
    cylinder = objects["/adaptlab/first/joint"]["geometries"][0]
    assert (cylinder["type"], cylinder["radiusTop"], cylinder["height"]) == (
        "CylinderGeometry",
        0.05,
        0.2,
    )
    line = objects["/adaptlab/first/path"]["geometries"][0]
    assert line["data"]["attributes"]["position"]["array"] == [0, 0, 0, 1, 0, 0, 1, 1, 0]
    solid = objects["/adaptlab/first/link"]["materials"][0]
    ghost = objects["/adaptlab/ghost/link"]["materials"][0]
    assert (solid["opacity"], solid["transparent"]) == (1.0, False)
    assert (ghost["opacity"], ghost["transparent"]) == (GHOST_OPACITY, True)
    assert solid["color"] == 0x3B82F6


def test_poses_go_out_column_major() -> None:
    pose = np.eye(4)
    pose[:3, 3] = (1.0, 2.0, 3.0)
    flat = column_major(pose[None])
    assert flat.shape == (1, 16) and flat.flags.c_contiguous
    assert flat[0, 12:15].tolist() == [1.0, 2.0, 3.0]  # translation is the last column


def test_plotted_signals_follow_the_plots_and_their_runs() -> None:
    class Plot:
        def __init__(self, signals, runs=None):
            self.signals, self.runs = signals, runs

    wanted = plotted_signal_names([Plot(["e[0]", "e[1]"]), Plot(["norm_W1"], ["nn"])], ["nn", "pd"])
    assert wanted == {"nn": ["e", "norm_W1"], "pd": ["e"]}


# -- outbox -----------------------------------------------------------------------------


def _frame(seq: int, t: list[float], pose: float, visible: dict | None = None) -> dict:
    return {
        "type": "frame",
        "seq": seq,
        "t": t[-1] if t else 0.0,
        "poses": {"/a": np.full(16, pose)},
        "visible": visible or {},
        "samples": {"t": np.array(t), "run": {"e": np.array([t])}},
    }


def test_a_slow_client_gets_one_merged_frame_and_every_control_message() -> None:
    async def scenario() -> list[dict]:
        outbox = Outbox(max_rows=5)
        outbox.put(_frame(1, [0.0, 0.01], 1.0, {"/load": False, "/arrow": False}))
        outbox.put({"type": "ack", "id": "kv"})
        outbox.put(_frame(2, [0.02], 2.0, {"/load": True}))
        outbox.put({"type": "error", "code": "bad_json"})
        outbox.put(_frame(3, [0.03, 0.04, 0.05, 0.06], 3.0))
        got = [await outbox.get() for _ in range(3)]
        assert outbox.frames_merged == 2
        return got

    ack, error, frame = asyncio.run(scenario())
    assert (ack["type"], error["type"], frame["seq"]) == ("ack", "error", 3)
    # Newest poses; samples of all three frames, capped at the newest max_rows.
    assert frame["poses"]["/a"][0] == 3.0
    # Visibility changes of merged frames are kept, the newest winning.
    assert frame["visible"] == {"/load": True, "/arrow": False}
    assert frame["samples"]["t"].tolist() == [0.02, 0.03, 0.04, 0.05, 0.06]
    assert frame["samples"]["run"]["e"].tolist() == [[0.02, 0.03, 0.04, 0.05, 0.06]]


def test_a_new_scene_drops_the_frame_of_the_old_timeline() -> None:
    async def scenario() -> list[dict]:
        outbox = Outbox(max_rows=100)
        outbox.put(_frame(1, [5.0], 1.0))
        outbox.put({"type": "scene", "commands": []})
        outbox.put(_frame(2, [0.0], 2.0))
        return [await outbox.get() for _ in range(2)]

    scene, frame = asyncio.run(scenario())
    assert scene["type"] == "scene"
    assert frame["samples"]["t"].tolist() == [0.0]


def test_fair_shares_keep_cheap_sessions_whole_and_slow_the_costly_first():
    from adaptlab.server.scheduler import fair_shares

    assert fair_shares({"a": 1.0, "b": 2.0}, 10.0) == {"a": 1.0, "b": 1.0}
    shares = fair_shares({"cheap": 1.0, "also": 1.0, "costly": 10.0}, 6.0)
    assert shares["cheap"] == shares["also"] == 1.0
    assert abs(shares["costly"] * 10.0 - 4.0) < 1e-12  # what is left of the budget
    equal = fair_shares({"a": 4.0, "b": 4.0}, 4.0)
    assert equal == {"a": 0.5, "b": 0.5}


def test_the_commands_of_one_tick_are_merged():
    from types import SimpleNamespace

    from adaptlab.server.session import _Command, merged

    kv, ki = SimpleNamespace(id="kv"), SimpleNamespace(id="ki")
    commands = [
        _Command("set", 1, kv), _Command("check", "early"), _Command("reset"),
        _Command("set", 2, ki), _Command("set", 3, kv), _Command("reset"),
        _Command("speed", 2.0), _Command("pause"), _Command("play"), _Command("hint", "late"),
    ]  # fmt: skip
    out = merged(commands)
    assert [(c.kind, c.value) for c in out] == [
        ("check", "early"), ("reset", None), ("set", 2), ("set", 3), ("speed", 2.0),
        ("play", None), ("hint", "late"),
    ]  # fmt: skip


def test_an_outbox_holds_one_scene_one_ack_per_control_and_few_errors():
    import asyncio

    from adaptlab.server.outbox import Outbox

    async def scenario():
        box = Outbox(10, max_control=50, max_errors=3)
        for i in range(1000):  # a client that resets and sets without reading
            box.put({"type": "scene", "commands": [], "trails": []})
            box.put({"type": "diverged", "run": "a", "t": 1.0, "message": "", "advice": ""})
            box.put({"type": "ack", "id": "kv", "value": i, "t": 0.0})
            box.put({"type": "ack", "id": "ki", "value": i, "t": 0.0})
            box.put({"type": "error", "code": "rate_limited", "message": "slow", "where": "x"})
        queued = [await box.get() for _ in range(len(box._control))]
        assert [m["type"] for m in queued].count("scene") == 1
        acks = [m for m in queued if m["type"] == "ack"]
        assert sorted((a["id"], a["value"]) for a in acks) == [("ki", 999), ("kv", 999)]
        errors = [m for m in queued if m["type"] == "error"]
        assert len(errors) == 3 and "and 997 more errors like it" in errors[0]["message"]
        assert not box.overflowed
        for _ in range(60):  # results the page never takes
            box.put({"type": "hint", "task": "t", "index": 0, "text": "", "left": 0,
                     "available": 0})  # fmt: skip
        assert box.overflowed

    asyncio.run(scenario())


def test_divergence_advice_names_only_the_controls_the_student_moved():
    from adaptlab.server.lesson import load_lesson
    from adaptlab.server.page import Page
    from adaptlab.server.simulations import build_simulations
    from tests.conftest import LESSONS

    lesson = load_lesson(LESSONS / "p000_jump_nodes.yaml")
    sims = build_simulations(lesson.experiment, lesson.runs)
    page = Page("p000_jump_nodes", lesson, sims)
    start = {cid: page.control_value(c) for cid, c in page.controls.items()}
    sims["augmented_nn"].set("controller.E", 1e6)
    advice = page.divergence_advice(
        "augmented_nn", ["controller.E", "controller.S", "controller.Kv"], start
    )
    assert advice.startswith("Bring Learning rate E of the jump layer (1e+06 now, 35 in")
    assert "Kv" not in advice  # not a control of this lesson
    # A suspect the student did not move, or none of the lesson's: the model's own advice.
    assert page.divergence_advice("augmented_nn", ["controller.S", "controller.Kv"], start) is None
    assert page.divergence_advice("augmented_nn", [], start) is None
