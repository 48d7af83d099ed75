"""Wire format of the lesson websocket (``/ws/{lesson_id}``), see docs/architecture.md §3.

Incoming text is parsed into small frozen dataclasses; anything else raises
:class:`ProtocolError`, which the session turns into one ``error`` message for that
browser only. Outgoing messages are declared here as TypedDicts (``hello``, ``scene``,
``frame``, ``ack``, ``error``, ``diverged``: :data:`ServerMessage`). They are plain dicts
at run time, so the outbox can merge frames in place and orjson writes their numpy arrays
directly; key order is the order written on the wire. They leave through one function,
:func:`encode`, which refuses to put a non-finite number on the wire: orjson would
silently write ``NaN`` as ``null``, and a plot fed ``null`` draws a gap where the student
should see a divergence report.
"""

from __future__ import annotations

import json
import math
import re
import time
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Final, Literal, NotRequired, TypedDict

import numpy as np
import orjson

ErrorCode = Literal[
    "too_large",  # message over Settings.max_message_bytes
    "bad_json",  # not JSON text
    "too_deep",  # arrays/objects nested deeper than MAX_JSON_DEPTH (refused before parsing)
    "non_finite",  # NaN, Infinity or a number that overflows a double
    "bad_message",  # JSON, but not an object with a string "type"
    "unknown_type",  # "type" is not one of play/pause/reset/speed/set
    "bad_value",  # a field has the wrong type or is missing
    "out_of_range",  # a number outside the declared range, an option not offered
    "unknown_control",  # "set" names a control the lesson does not declare
    "rate_limited",  # more than Settings.max_messages_per_second
    "rejected",  # the simulation refused a value the lesson allowed (ParameterError)
    "diverged",  # "play" after a run diverged: reset first
    "unknown_lesson",  # /ws/{id} with no such lesson
    "broken_lesson",  # the lesson file does not load
    "server_full",  # Settings.max_sessions reached
    "lab_full",  # one more session would slow the others (server/capacity.py)
    "too_many_sessions",  # this client address has Settings.max_sessions_per_client open
    "internal",  # the server failed while stepping the session (a bug); it is paused
    "unknown_task",  # check/hint/answer names a task the lesson does not have
    "task_refused",  # not now: a hint still locked, no answers left, the wrong kind of task
    "run_refused",  # restore: no such run, another lesson or lesson text, too long, broken
]

ORJSON_OPTIONS: Final = orjson.OPT_SERIALIZE_NUMPY

MAX_JSON_DEPTH: Final = 8
"""Deepest nesting of arrays and objects a client message may have. A real message is
one flat object; the limit only stops a crafted one from costing recursion."""


# ---------------------------------------------------------------------------------------
# Server to browser
# ---------------------------------------------------------------------------------------

PlaybackState = Literal["playing", "paused"]


class LessonDescription(TypedDict):
    """``hello.lesson``: what the page renders. ``steps`` and ``plots`` are the lesson's
    models as JSON; each control is its model as JSON plus its current ``value``."""

    id: str
    title: str
    summary: str
    steps: list[dict[str, Any]]
    controls: list[dict[str, Any]]
    plots: list[dict[str, Any]]
    numbers: list[dict[str, Any]]  # the live numbers table (server.lesson.Metric)
    duration: float  # [s] the run pauses here (the student may continue)


class RunDescription(TypedDict):
    """``hello.runs[i]``: one run of the comparison; the first is solid, the others ghosts."""

    name: str
    label: str
    color: str
    ghost: bool


class SignalDescription(TypedDict):
    """``hello.signals[name]``: the column layout of a signal and the runs that have it."""

    width: int
    unit: str
    labels: list[str]
    runs: list[str]


class HelloMessage(TypedDict):
    """Sent once, first."""

    type: Literal["hello"]
    session: str
    lesson: LessonDescription
    runs: list[RunDescription]
    signals: dict[str, SignalDescription]
    dt: float
    frame_hz: float
    plot_hz: float
    state: PlaybackState
    speed: float
    exercise: NotRequired[dict[str, Any]]  # the student and their tasks (server/exercise.py)
    run_log: NotRequired[RunLogMessage]  # the first run's log (later ones: run_log messages)


class SceneMessage(TypedDict):
    """The meshcat viewer commands of the 3D scene and its trails; after hello and reset."""

    type: Literal["scene"]
    commands: list[dict[str, Any]]
    trails: list[dict[str, Any]]


Samples = dict[str, Any]
"""``frame.samples``: ``"t"`` -> (n,) array [s]; each run name -> {signal: (width, n)
array}. Heterogeneous values, hence ``Any``; :mod:`adaptlab.server.outbox` merges them."""


class FrameMessage(TypedDict):
    """Poses now and the plot samples new since the last frame."""

    type: Literal["frame"]
    seq: int
    t: float
    state: PlaybackState
    ended: bool  # paused at the lesson's duration (t == duration); "play" runs on past it
    speed: float
    poses: dict[str, np.ndarray]  # meshcat path -> 16 floats, column-major
    visible: dict[str, bool]  # meshcat path -> shown, for bodies whose visibility changed
    samples: Samples


class AckMessage(TypedDict):
    """A control change was applied: the control's value now, at simulated time ``t``."""

    type: Literal["ack"]
    id: str
    value: Any
    t: float


class ErrorMessage(TypedDict):
    """A refused message (nothing else happened), or a session that stopped."""

    type: Literal["error"]
    code: ErrorCode
    message: str
    where: str


class DivergedMessage(TypedDict):
    """A run diverged at ``t``; the session is paused until reset."""

    type: Literal["diverged"]
    run: str
    t: float
    message: str
    advice: str


class ResultMessage(TypedDict):
    """The server's grade of a task attempt (the page never grades): passed or not, the
    measured value against the goal in words, the points and what is left."""

    type: Literal["result"]
    task: str
    kind: str
    passed: bool
    measured: bool  # False: nothing to grade yet (the run has not reached the window)
    text: str
    points: float
    auto: bool  # checked by the server on its own when the task's time came
    best: bool  # the task is passed (now or before)
    answers_left: NotRequired[int]  # predict/choice: answers still allowed
    hints_available: int  # hints that may be opened now
    saved: bool  # stored in the student's progress (False: no student name given)


class HintMessage(TypedDict):
    """A hint the student opened (``index`` 0-based) and how many are left."""

    type: Literal["hint"]
    task: str
    index: int
    text: str
    left: int
    available: int


class RunLogMessage(TypedDict):
    """The run since the reset, as a run file needs it (server/runs.py completes it with
    the lesson text): after a reset and after applied control changes (throttled)."""

    type: Literal["run_log"]
    lesson_id: str
    lesson_sha256: str  # of the lesson file the session runs ("" if unknown)
    variant_seed: NotRequired[int]  # the student's variant; absent: none (no null on the wire)
    initial: dict[str, Any]  # control id -> value at the reset
    events: list[dict[str, Any]]  # [{row, control, value}] (or {row, path, value})
    dt: float  # [s] t = row * dt


class RunSamplesMessage(TypedDict):
    """Plot samples of a restored run (``frame.samples`` layout), in pieces of at most
    Settings.max_pending_samples_s each: the frames' outbox keeps only that much."""

    type: Literal["run_samples"]
    samples: Samples


class RestoredMessage(TypedDict):
    """A stored run was restored: the session is paused at ``t`` (after its scene, the
    run_samples and the acks of the controls' values; a frame follows)."""

    type: Literal["restored"]
    run: str
    t: float


class PreparingMessage(TypedDict):
    """The lesson's system is still compiling (a first start: server/warmup.py); sent
    before the hello, again every few seconds, until the session starts."""

    type: Literal["preparing"]
    system: str
    seconds: int  # about how long until it is ready [s]


ServerMessage = (
    PreparingMessage
    | HelloMessage
    | SceneMessage
    | FrameMessage
    | AckMessage
    | ErrorMessage
    | DivergedMessage
    | ResultMessage
    | HintMessage
    | RunLogMessage
    | RunSamplesMessage
    | RestoredMessage
)


class ProtocolError(Exception):
    """A client message that is refused; becomes ``{type: "error", code, message, where}``.

    ``where`` names the offending part: a field (``"value"``, ``"id"``, ``"type"``) or
    ``"message"`` for the message as a whole.
    """

    def __init__(self, code: ErrorCode, message: str, where: str = "message") -> None:
        super().__init__(message)
        self.code: ErrorCode = code
        self.message = message
        self.where = where

    def to_message(self) -> ErrorMessage:
        """The ``error`` message sent to the browser."""
        return ErrorMessage(type="error", code=self.code, message=self.message, where=self.where)


@dataclass(frozen=True, slots=True)
class Play:
    """Start or resume real-time stepping."""


@dataclass(frozen=True, slots=True)
class Pause:
    """Stop stepping; the state is kept."""


@dataclass(frozen=True, slots=True)
class Reset:
    """Back to t = 0 with the same seed; control values are kept."""


@dataclass(frozen=True, slots=True)
class SetSpeed:
    """Playback speed ``value`` [x real time], within Settings.min_speed..max_speed."""

    value: float


@dataclass(frozen=True, slots=True)
class SetControl:
    """Change the lesson control ``id`` to ``value`` (validated later, against the lesson)."""

    id: str
    value: bool | int | float | str


@dataclass(frozen=True, slots=True)
class CheckTask:
    """Grade the goal task ``task`` on the run so far."""

    task: str


@dataclass(frozen=True, slots=True)
class OpenHint:
    """Open the next hint of ``task`` (if it is unlocked)."""

    task: str


@dataclass(frozen=True, slots=True)
class Answer:
    """A predict's number (``value``, in the task's unit) or a choice's option ids."""

    task: str
    value: float | None = None
    choice: tuple[str, ...] | None = None


@dataclass(frozen=True, slots=True)
class Restore:
    """Re-run the stored run ``run`` (server/runs.py) and pause at its end."""

    run: str


ClientMessage = (
    Play | Pause | Reset | SetSpeed | SetControl | CheckTask | OpenHint | Answer | Restore
)

_SIMPLE: Final[dict[str, type[Play] | type[Pause] | type[Reset]]] = {
    "play": Play,
    "pause": Pause,
    "reset": Reset,
}
_KNOWN_TYPES: Final = ("play", "pause", "reset", "speed", "set", "check", "hint", "answer",
                       "restore")  # fmt: skip
_RUN_ID: Final = re.compile(r"[0-9a-f]{16}")


def _contains_non_finite(value: Any) -> bool:
    if isinstance(value, float):
        return not math.isfinite(value)
    if isinstance(value, dict):
        return any(_contains_non_finite(v) for v in value.values())
    if isinstance(value, list):
        return any(_contains_non_finite(v) for v in value)
    return False


_JSON_STRING: Final = re.compile(rb'"[^"\\]*(?:\\.[^"\\]*)*"', re.DOTALL)
_BRACKETS_ONLY: Final = (
    bytes.maketrans(b"{}", b"[]"),
    bytes(c for c in range(256) if c not in b"[]{}"),
)


def too_deep(raw: bytes, limit: int = MAX_JSON_DEPTH) -> bool:
    """Whether the JSON text ``raw`` nests arrays/objects deeper than ``limit``.

    A scan before parsing, at C speed: strings are dropped, everything but brackets is
    deleted and ``{}`` written as ``[]``; then each pass removes every innermost ``[]``
    (one level). A ``[]`` left after ``limit`` passes was nested deeper. Unbalanced
    brackets are left to the parser, which calls them ``bad_json``.
    """
    if raw.count(b"[") + raw.count(b"{") <= limit:
        return False
    text = _JSON_STRING.sub(b"", raw).translate(*_BRACKETS_ONLY)
    for _ in range(limit):
        shorter = text.replace(b"[]", b"")
        if len(shorter) == len(text):
            return False
        text = shorter
    return b"[]" in text


def _loads(raw: str | bytes) -> Any:
    """Parse JSON text; say ``non_finite`` rather than ``bad_json`` where that is the cause."""
    try:
        return orjson.loads(raw)
    except orjson.JSONDecodeError as exc:
        # orjson refuses NaN/Infinity and overflowing numbers as invalid JSON. The
        # permissive stdlib parser tells those apart from plain garbage, so the student's
        # page can say what was wrong. Only reached on the error path, on <= 4 KiB.
        try:
            lenient = json.loads(raw)
        except (ValueError, RecursionError):
            raise ProtocolError("bad_json", f"not valid JSON: {exc}") from None
        if _contains_non_finite(lenient):
            raise ProtocolError(
                "non_finite", "numbers must be finite (no NaN or Infinity)", "value"
            ) from None
        raise ProtocolError("bad_json", f"not valid JSON: {exc}") from None


def _finite_number(value: Any, where: str) -> float:
    # bool is an int subclass in Python; true is not a speed.
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ProtocolError("bad_value", f"{where} must be a number, not {value!r}", where)
    number = float(value)
    if not math.isfinite(number):
        raise ProtocolError("non_finite", f"{where} must be finite, not {value!r}", where)
    return number


def parse_client_message(
    raw: str | bytes,
    *,
    max_bytes: int = 4096,
    max_depth: int = MAX_JSON_DEPTH,
    min_speed: float = 0.25,
    max_speed: float = 10.0,
) -> ClientMessage:
    """Parse one websocket text message from the browser.

    Parameters
    ----------
    raw : the text (or bytes) as received.
    max_bytes : largest accepted size [bytes, UTF-8].
    max_depth : deepest accepted nesting of arrays/objects (checked before parsing).
    min_speed, max_speed : accepted range of ``speed`` [x real time].

    Raises
    ------
    ProtocolError : with the code of the first problem found.
    """
    encoded = raw.encode("utf-8", "surrogatepass") if isinstance(raw, str) else raw
    size = len(encoded)
    if size > max_bytes:
        raise ProtocolError("too_large", f"message is {size} bytes; the limit is {max_bytes}")
    if too_deep(encoded, max_depth):
        raise ProtocolError(
            "too_deep",
            f"arrays/objects may nest at most {max_depth} deep; a message is one flat object",
        )
    data = _loads(raw)
    if not isinstance(data, dict):
        raise ProtocolError("bad_message", "a message must be a JSON object with a 'type'")
    kind = data.get("type")
    if not isinstance(kind, str):
        raise ProtocolError("bad_message", "a message needs a string 'type'", "type")
    if kind in _SIMPLE:
        return _SIMPLE[kind]()
    if kind == "speed":
        if "value" not in data:
            raise ProtocolError("bad_value", "speed needs a 'value'", "value")
        speed = _finite_number(data["value"], "value")
        if not min_speed <= speed <= max_speed:
            raise ProtocolError(
                "out_of_range",
                f"speed must be within {min_speed}..{max_speed}, not {speed}",
                "value",
            )
        return SetSpeed(speed)
    if kind == "set":
        control_id = data.get("id")
        if not isinstance(control_id, str) or not control_id:
            raise ProtocolError("bad_value", "set needs a control 'id' (a string)", "id")
        if "value" not in data:
            raise ProtocolError("bad_value", f"set {control_id!r} needs a 'value'", "value")
        value = data["value"]
        if isinstance(value, bool | str):
            return SetControl(control_id, value)
        if isinstance(value, int | float):
            _finite_number(value, "value")
            return SetControl(control_id, value)
        raise ProtocolError(
            "bad_value", f"value must be a number, true/false or a string, not {value!r}", "value"
        )
    if kind in ("check", "hint", "answer"):
        return _task_message(kind, data)
    if kind == "restore":
        run = data.get("run")
        if not isinstance(run, str) or not _RUN_ID.fullmatch(run):
            raise ProtocolError("bad_value", "restore needs a 'run' id (16 hex digits)", "run")
        return Restore(run)
    known = ", ".join(_KNOWN_TYPES)
    raise ProtocolError(
        "unknown_type", f"unknown message type {kind[:40]!r}; known: {known}", "type"
    )


def _task_message(kind: str, data: dict[str, Any]) -> CheckTask | OpenHint | Answer:
    task = data.get("task")
    if not isinstance(task, str) or not 0 < len(task) <= 40:
        raise ProtocolError("bad_value", f"{kind} needs a 'task' id (a short string)", "task")
    if kind == "check":
        return CheckTask(task)
    if kind == "hint":
        return OpenHint(task)
    if "choice" in data:
        choice = data["choice"]
        if (
            not isinstance(choice, list)
            or len(choice) > 10
            or not all(isinstance(c, str) and 0 < len(c) <= 40 for c in choice)
        ):
            raise ProtocolError(
                "bad_value", "choice must be a list of at most 10 option ids", "choice"
            )
        return Answer(task, choice=tuple(choice))
    if "value" not in data:
        raise ProtocolError("bad_value", "answer needs a 'value' or a 'choice'", "value")
    return Answer(task, value=_finite_number(data["value"], "value"))


class RateLimiter:
    """At most ``limit`` messages in any window of ``window_s`` seconds (sliding window).

    ``allow()`` is O(1) amortised; the deque never holds more than ``limit`` stamps, so a
    flood costs no memory.
    """

    def __init__(self, limit: int, window_s: float = 1.0) -> None:
        self.limit = limit
        self.window_s = window_s
        self._stamps: deque[float] = deque()
        self._warned_until = -math.inf

    def allow(self, now: float | None = None) -> bool:
        """Count one message at ``now`` [s, monotonic]; False when over the limit."""
        now = time.monotonic() if now is None else now
        while self._stamps and now - self._stamps[0] >= self.window_s:
            self._stamps.popleft()
        if len(self._stamps) >= self.limit:
            return False
        self._stamps.append(now)
        return True

    def should_report(self, now: float | None = None) -> bool:
        """True once per window while flooding: one ``rate_limited`` error per second,
        not one per dropped message, so the server never amplifies a flood."""
        now = time.monotonic() if now is None else now
        if now < self._warned_until:
            return False
        self._warned_until = now + self.window_s
        return True


class NonFiniteError(ValueError):
    """An outgoing message held NaN or infinity; it was not sent."""


def _check_finite(value: Any, where: str) -> None:
    if isinstance(value, float):
        if not math.isfinite(value):
            raise NonFiniteError(f"non-finite number at {where}")
    elif isinstance(value, dict):
        for key, item in value.items():
            _check_finite(item, f"{where}.{key}")
    elif isinstance(value, list | tuple):
        for index, item in enumerate(value):
            _check_finite(item, f"{where}[{index}]")
    elif isinstance(value, np.ndarray):
        if value.dtype.kind in "fc" and not np.isfinite(value).all():
            raise NonFiniteError(f"non-finite number in array at {where}")
    elif isinstance(value, np.floating) and not np.isfinite(value):
        raise NonFiniteError(f"non-finite number at {where}")


def encode(message: ServerMessage) -> bytes:
    """JSON bytes of an outgoing websocket message; raises NonFiniteError rather than
    send NaN/inf. Every server-to-browser message goes through here."""
    return finite_json(message, message["type"])


def finite_json(value: Mapping[str, Any], where: str) -> bytes:
    """JSON bytes of ``value``; raises NonFiniteError rather than write NaN/inf (used for
    websocket messages and for the headless-run download).

    Arrays are written by orjson directly (C-contiguous float64 or int), which is what
    keeps a frame for 100 clients cheap. orjson writes every NaN and infinity (Python or
    numpy) as ``null``, so the check runs on the bytes that would go out: no ``null``
    means nothing non-finite, whatever the message held. Only a message with a ``null``
    (a legitimate None, or a non-finite number) pays for the walk over its values.
    """
    data = orjson.dumps(value, option=ORJSON_OPTIONS)
    if b"null" in data:
        _check_finite(value, where)
    return data


def to_jsonable(value: Any) -> Any:
    """A parameter value as JSON: numpy scalars to Python, arrays to (nested) lists."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    return value
