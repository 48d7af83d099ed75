"""The send queue of one websocket, and the task that drains it.

Why frames merge
----------------
Each connection has an :class:`Outbox`: control messages (hello, scene, ack, error,
diverged) are queued in order; frames are *merged*: a newer frame replaces the poses of
an unsent one and appends its plot samples, so a slow client gets fewer, larger frames
and never holds up the others (the scheduler never waits for a socket). The queue is
bounded whatever the client's speed or behaviour:

* at most one frame waits, holding at most ``max_rows`` samples
  (Settings.max_pending_samples_s of plot time);
* at most one ``scene`` waits: a newer one (another reset) replaces it, and with it the
  ``diverged`` report and frame of the timeline it ended;
* at most one ``ack`` per control waits (the newest value is what the page must show);
* at most ``max_errors`` errors wait; further ones are counted and reported in the
  next error that is sent ("and N more");
* anything else (hello, result, hint) at most ``max_control`` messages in all; a client
  that lets more pile up is not reading, and :attr:`Outbox.overflowed` tells the server
  to close it. So does :meth:`Outbox.stalled_for`: how long one send has been waiting
  for the client's TCP window.

Frames sent, merged and dropped (an unsent frame a new scene replaced, or one not
finite) are counted for /metrics (server/metrics.py).
"""

from __future__ import annotations

import asyncio
import logging
from collections import deque
from collections.abc import Awaitable, Callable
from typing import TYPE_CHECKING

import numpy as np

from adaptlab.server.metrics import counted
from adaptlab.server.protocol import FrameMessage, Samples, ServerMessage, encode

if TYPE_CHECKING:
    from adaptlab.server.metrics import Metrics

log = logging.getLogger("adaptlab.outbox")


def _merge_samples(old: Samples, new: Samples, max_rows: int) -> Samples:
    """Samples of two consecutive frames as one; keeps at most the newest ``max_rows``."""
    merged: Samples = {"t": np.concatenate([old["t"], new["t"]])[-max_rows:]}
    for run, signals in new.items():
        if run == "t":
            continue
        before = old.get(run, {})
        merged[run] = {
            name: np.ascontiguousarray(
                np.concatenate([before[name], data], axis=1)[:, -max_rows:]
                if name in before
                else data
            )
            for name, data in signals.items()
        }
    return merged


class Outbox:
    """Messages waiting for one websocket. Used on the event loop thread only.

    Control messages keep their order; at most one frame waits, newer frames being
    merged into it (poses replaced, samples appended up to ``max_rows``), so the queue
    is bounded whatever the client's speed.
    """

    def __init__(
        self,
        max_rows: int,
        max_control: int = 200,
        max_errors: int = 10,
        metrics: Metrics | None = None,
    ) -> None:
        self.max_rows = max(1, max_rows)
        self.max_control = max(1, max_control)
        self.max_errors = max(1, max_errors)
        self._control: deque[ServerMessage] = deque()
        self._frame: FrameMessage | None = None
        self._wakeup = asyncio.Event()
        self.frames_merged = 0
        self.errors_dropped = 0
        self.overflowed = False
        self.closed = False
        self._sending_since: float | None = None  # loop time at which a send began
        # Bound once: a frame costs one call each, no label lookup (server/metrics.py).
        self.count_sent = counted(metrics, "frames_sent")
        self.count_merged = counted(metrics, "frames_merged")
        self.count_dropped = counted(metrics, "frames_dropped")

    def put(self, message: ServerMessage) -> None:
        """Queue ``message``; a frame merges with an unsent one."""
        if self.closed:
            return
        if message["type"] == "frame":
            if self._frame is not None:
                self.frames_merged += 1
                self.count_merged()
                message = message.copy()
                message["samples"] = _merge_samples(
                    self._frame["samples"], message["samples"], self.max_rows
                )
                message["poses"] = {**self._frame["poses"], **message["poses"]}
                message["visible"] = {**self._frame["visible"], **message["visible"]}
            self._frame = message
        else:
            self._put_control(message)
        self._wakeup.set()

    def _put_control(self, message: ServerMessage) -> None:
        kind = message["type"]
        if kind == "scene":
            # A new scene means a reset: samples of the old timeline must not be glued in
            # front of the new one, and an unsent scene or divergence of it is stale.
            if self._frame is not None:
                self._frame = None
                self.count_dropped()
            self._drop(lambda m: m["type"] in ("scene", "diverged"))
        elif kind == "ack":
            control = message.get("id")
            self._drop(lambda m: m["type"] == "ack" and m.get("id") == control)
        elif kind == "error" and sum(m["type"] == "error" for m in self._control) >= (
            self.max_errors
        ):
            self.errors_dropped += 1
            return
        if len(self._control) >= self.max_control:
            self.overflowed = True  # the client is not reading: the server closes it
            return
        self._control.append(message)

    def _drop(self, stale: Callable[[ServerMessage], bool]) -> None:
        if any(stale(m) for m in self._control):
            self._control = deque(m for m in self._control if not stale(m))

    def stalled_for(self, now: float) -> float:
        """[s] how long the send in progress has waited (0 when none is)."""
        return 0.0 if self._sending_since is None else now - self._sending_since

    async def get(self) -> ServerMessage:
        """The next message to send: queued control messages first, then the frame."""
        while True:
            if self._control:
                message = self._control.popleft()
                if message["type"] == "error" and self.errors_dropped:
                    message = message.copy()
                    message["message"] += f" (and {self.errors_dropped} more errors like it)"
                    self.errors_dropped = 0
                return message
            if self._frame is not None:
                frame, self._frame = self._frame, None
                return frame
            self._wakeup.clear()
            await self._wakeup.wait()

    def close(self) -> None:
        """Drop everything; later puts are ignored."""
        self.closed = True
        self._control.clear()
        self._frame = None


async def pump(outbox: Outbox, send_text: Callable[[str], Awaitable[object]]) -> None:
    """Send ``outbox`` over the websocket until it is closed or this task is cancelled.

    A message that fails the finite check is logged and skipped, never sent.
    """
    loop = asyncio.get_running_loop()
    while not outbox.closed:
        message = await outbox.get()
        try:
            data = encode(message)
        except ValueError:
            log.error("not sending a %s with a non-finite number", message["type"])
            if message["type"] == "frame":
                outbox.count_dropped()
            continue
        outbox._sending_since = loop.time()
        try:
            await send_text(data.decode())
        finally:
            outbox._sending_since = None
        if message["type"] == "frame":
            outbox.count_sent()
