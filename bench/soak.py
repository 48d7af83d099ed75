"""Soak benchmark: a class for half an hour, and what the server's memory does.

Starts the real server (as bench/load.py does) and keeps ``--sessions`` students on a
lesson for ``--minutes``, each from its own loopback address, changing a control about
every 2 s and pressing reset about every 30 s (a reset must reuse the session's memory).
Every ``--every`` seconds it prints one JSON line: the server's RSS [MiB], the sessions
still open, and over the last interval the lowest and median frames per second of a
student and the lowest simulated seconds per wall second. At the end a summary line:
RSS growth from the first to the last sample [%], dropped sessions (sockets closed by the
server or lost), the lowest fps of any interval.

Targets (issue 14): 100 sessions for 30 minutes, RSS growth <= 5 %, no dropped session,
every client's fps >= 29 throughout.

    python bench/soak.py --sessions 100 --minutes 30 [--lesson p000_jump_nodes]
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import orjson
import websockets

sys.path.insert(0, str(Path(__file__).resolve().parent))
from load import _FRAME_T as FRAME_T  # noqa: E402
from load import (
    REPO,
    free_port,
    rss_mib,
    student_address,
    wait_until_up,
)


class Student:
    """Frames seen per interval, and whether the server kept the session."""

    def __init__(self) -> None:
        self.frames = 0
        self.sim_t = 0.0  # simulated time of the last frame [s]
        self.advanced = 0.0  # simulated seconds played, summed over resets [s]
        self.dropped: str | None = None

    async def run(self, url: str, index: int, control: dict, until: float) -> None:
        rng = random.Random(index)
        try:
            async with websockets.connect(
                url, max_size=2**22, open_timeout=60, local_addr=student_address(index)
            ) as ws:

                async def act() -> None:
                    flip, next_reset = 0, time.monotonic() + rng.uniform(10, 30)
                    while time.monotonic() < until - 1:
                        await asyncio.sleep(rng.uniform(1.0, 3.0))
                        flip ^= 1
                        value = control["min"] if flip else control["max"]
                        await ws.send(orjson.dumps(
                            {"type": "set", "id": control["id"], "value": value}).decode())
                        if time.monotonic() > next_reset:
                            await ws.send('{"type": "reset"}')
                            next_reset = time.monotonic() + rng.uniform(20, 40)  # fmt: skip

                actor = asyncio.create_task(act())
                try:
                    while time.monotonic() < until:
                        text = await asyncio.wait_for(ws.recv(), timeout=10)
                        if text.startswith('{"type":"frame"'):
                            # Not parsed: 3,000 frames/s would make this process, not
                            # the server, the bottleneck (as in bench/load.py).
                            self.frames += 1
                            if '"ended":true' in text:  # the lesson's duration: continue
                                await ws.send('{"type": "play"}')
                            found = FRAME_T.search(text, 0, 200)
                            if found:
                                t = float(found.group(1))
                                if t > self.sim_t:  # a reset rewinds t: not progress
                                    self.advanced += t - self.sim_t
                                self.sim_t = t
                finally:
                    actor.cancel()
                    with contextlib.suppress(asyncio.CancelledError):
                        await actor
        except Exception as exc:  # the server closed or lost the session: a result
            self.dropped = f"{type(exc).__name__}: {exc}"[:200]


async def soak(url: str, control: dict, args, pid: int) -> dict:
    until = time.monotonic() + 60 * args.minutes + 10
    students = [Student() for _ in range(args.sessions)]
    tasks = [
        asyncio.create_task(s.run(url, i, control, until)) for i, s in enumerate(students)
    ]
    await asyncio.sleep(10)  # everyone connected and playing
    samples, lowest_fps = [], float("inf")
    def snapshot() -> tuple:
        return (time.monotonic(), [s.frames for s in students],
                [s.advanced for s in students])  # fmt: skip

    last = snapshot()
    while time.monotonic() < until - args.every:
        await asyncio.sleep(args.every)
        now = time.monotonic()
        wall = now - last[0]
        fps = [(s.frames - f) / wall for s, f in zip(students, last[1], strict=True)]
        speed = [(s.advanced - a) / wall for s, a in zip(students, last[2], strict=True)]
        alive = [i for i, s in enumerate(students) if s.dropped is None]
        speeds = [speed[i] for i in alive]
        sample = {
            "minute": round((now - (until - 60 * args.minutes - 10)) / 60, 2),
            "rss_mib": round(rss_mib(pid), 1),
            "open": len(alive),
            "fps_min": round(min(fps[i] for i in alive), 2) if alive else 0.0,
            "fps_median": round(statistics.median(fps[i] for i in alive), 2) if alive else 0.0,
            "sim_speed_min": round(min(speeds), 3) if speeds else None,
        }
        lowest_fps = min(lowest_fps, sample["fps_min"])
        samples.append(sample)
        print(json.dumps(sample), flush=True)
        last = snapshot()
    await asyncio.gather(*tasks)
    first, final = samples[0]["rss_mib"], samples[-1]["rss_mib"]
    dropped = [s.dropped for s in students if s.dropped is not None]
    return {
        "sessions": args.sessions,
        "minutes": args.minutes,
        "rss_first_mib": first,
        "rss_last_mib": final,
        "rss_growth_pct": round(100 * (final - first) / first, 2),
        "dropped_sessions": len(dropped),
        "dropped_examples": dropped[:3],
        "fps_min_any_interval": lowest_fps,
        "targets_met": {
            "rss_growth<=5%": final <= 1.05 * first,
            "no_dropped_session": not dropped,
            "fps_min>=29": lowest_fps >= 29,
        },
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=100)
    parser.add_argument("--minutes", type=float, default=30.0)
    parser.add_argument("--lesson", default="p000_jump_nodes")
    parser.add_argument("--every", type=float, default=30.0, help="seconds between samples")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    args = parser.parse_args()
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    env = dict(os.environ, ADAPTLAB_WORKERS=str(args.workers),
               ADAPTLAB_MAX_SESSIONS=str(args.sessions + 10),
               ADAPTLAB_DATA_DIR=tempfile.mkdtemp(prefix="adaptlab-soak-"))  # fmt: skip
    log = tempfile.TemporaryFile()  # noqa: SIM115 (closed below)
    server = subprocess.Popen(
        [sys.executable, "-m", "adaptlab.server.cli", "serve", "--port", str(port)],
        cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=log,
    )  # fmt: skip
    try:
        wait_until_up(base, server)
        import httpx

        lesson = httpx.get(f"{base}/api/lessons/{args.lesson}", timeout=30).json()
        control = next(c for c in lesson["controls"] if c["widget"] in ("slider", "number"))
        url = f"ws://127.0.0.1:{port}/ws/{args.lesson}"
        report = asyncio.run(soak(url, control, args, server.pid))
        print(json.dumps(report), flush=True)
        return 0 if all(report["targets_met"].values()) else 1
    finally:
        server.terminate()
        server.wait(timeout=20)
        log.close()


if __name__ == "__main__":
    sys.exit(main())
