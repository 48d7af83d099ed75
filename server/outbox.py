"""The send queue of one websocket, and the task that drains it.

Why frames merge
----------------
Each connection has an :class:`Outbox`: control messages (hello, scene, ack, error,
diverged) are queued in order; frames are *merged*: a newer frame replaces the poses of
an unsent one and appends its plot samples, so a slow client gets fewer, larger frames
and never holds up the others (the scheduler never waits for a socket). The queue is
bounded whatever the client's speed: at most one frame waits, holding at most
``max_rows`` samples (Settings.max_pending_samples_s of plot time).
"""

from __future__ import annotations

import asyncio
import logging
from collections import deque
from collections.abc import Awaitable, Callable

import numpy as np

from server.protocol import FrameMessage, Samples, ServerMessage, encode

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

    def __init__(self, max_rows: int) -> None:
        self.max_rows = max(1, max_rows)
        self._control: deque[ServerMessage] = deque()
        self._frame: FrameMessage | None = None
        self._wakeup = asyncio.Event()
        self.frames_merged = 0
        self.closed = False

    def put(self, message: ServerMessage) -> None:
        """Queue ``message``; a frame merges with an unsent one."""
        if self.closed:
            return
        if message["type"] == "frame":
            if self._frame is not None:
                self.frames_merged += 1
                message = message.copy()
                message["samples"] = _merge_samples(
                    self._frame["samples"], message["samples"], self.max_rows
                )
                message["poses"] = {**self._frame["poses"], **message["poses"]}
                message["visible"] = {**self._frame["visible"], **message["visible"]}
            self._frame = message
        else:
            if message["type"] == "scene":
                # A new scene means a reset: samples of the old timeline must not be
                # glued in front of the new one.
                self._frame = None
            self._control.append(message)
        self._wakeup.set()

    async def get(self) -> ServerMessage:
        """The next message to send: queued control messages first, then the frame."""
        while True:
            if self._control:
                return self._control.popleft()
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
    while not outbox.closed:
        message = await outbox.get()
        try:
            data = encode(message)
        except ValueError:
            log.error("not sending a %s with a non-finite number", message["type"])
            continue
        await send_text(data.decode())
