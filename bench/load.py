"""Load benchmark: a whole class of students on one server.

Starts the real server (``python -m adaptlab.server.cli serve``) on a free loopback port, opens
``--clients`` concurrent lesson websockets from this (second) process with asyncio and
the ``websockets`` library, as a browser would (permessage-deflate on), and prints JSON:

* frames per second received per client (min, median) and inter-frame gap p50/p99 [ms];
* control-change-to-visible latency [ms]: a ``set`` is sent, and the time runs until
  the first frame after its ``ack`` (the frame that shows the change) arrives;
* time to first frame [ms] after the socket opened;
* server CPU [cores] from /proc/<pid>/stat (utime + stime) over the measured window,
  and server RSS [MiB] at the end;
* page weight: bytes on the wire (gzip) of the lesson page and every asset it loads;
* the server's own view (/api/status): tick time and the share of real time granted.

Targets on the 2-core reference machine: 100 clients, every client >= 29 fps, p99 gap
<= 80 ms, latency p95 <= 50 ms, server CPU <= 1.6 cores, and every client's simulation
at >= 0.95x real time (``sim_speed``: simulated seconds per wall second between the
first and last measured frame; the server slows all sessions alike when overloaded).

Loopback only, bounded: it stops by itself after ``--seconds`` (+ start-up).

    python bench/load.py --clients 100 --seconds 20
    python bench/load.py --all       # every bundled lesson; writes docs/capacity.md
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import gzip
import json
import os
import random
import re
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import orjson
import websockets

REPO = Path(__file__).resolve().parents[1]
CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
PAGE_SIZE = os.sysconf("SC_PAGE_SIZE")


def free_port() -> int:
    """A free TCP port on the loopback interface."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def process_tree(pid: int) -> list[int]:
    """``pid`` and all its descendants (uvicorn workers are children of the server)."""
    found, queue = [], [pid]
    while queue:
        current = queue.pop()
        found.append(current)
        for task in Path(f"/proc/{current}/task").glob("*"):
            with contextlib.suppress(OSError):
                queue.extend(int(c) for c in (task / "children").read_text().split())
    return found


def cpu_seconds(pid: int) -> float:
    """utime + stime of ``pid`` and its descendants [s] (Linux /proc)."""
    total = 0.0
    for member in process_tree(pid):
        with contextlib.suppress(OSError):
            fields = Path(f"/proc/{member}/stat").read_text().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / CLOCK_TICKS
    return total


def rss_mib(pid: int) -> float:
    """Resident set size of ``pid`` and its descendants [MiB]."""
    total = 0
    for member in process_tree(pid):
        with contextlib.suppress(OSError):
            total += int(Path(f"/proc/{member}/statm").read_text().split()[1])
    return total * PAGE_SIZE / 2**20


def percentile(values: list[float], q: float) -> float:
    """The q-th percentile (0..100), nearest rank; NaN-free: 0.0 for no values."""
    if not values:
        return 0.0
    ordered = sorted(values)
    rank = min(len(ordered) - 1, max(0, round(q / 100 * (len(ordered) - 1))))
    return ordered[rank]


@dataclass
class ClientStats:
    """What one simulated student saw."""

    connect_s: float = 0.0
    first_frame_s: float | None = None
    frame_times: list[float] = field(default_factory=list)
    frame_bytes: int = 0
    latencies: list[float] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    # (wall time, simulated time) of the first and last measured frame: the scheduler
    # slows every simulation alike when the server is overloaded, so fps alone can hide
    # an overloaded class; simulated seconds per wall second cannot.
    sim_clock: list[tuple[float, float]] = field(default_factory=list)


async def student(
    url: str,
    control: dict[str, Any] | None,
    start: float,
    measure_from: float,
    stop: float,
    set_every_s: float,
    seed: int,
) -> ClientStats:
    """One browser: receive frames until ``stop``; change a control at random moments
    (about every ``set_every_s``), independent of the frame clock as a student's click."""
    stats = ClientStats()
    rng = random.Random(seed)
    await asyncio.sleep(max(0.0, start - time.perf_counter()))
    opened = time.perf_counter()
    in_flight: dict[str, Any] = {"sent": None, "acked": False}

    async def change_controls(ws: Any) -> None:
        values = _control_values(control)
        flip = 0
        while True:
            await asyncio.sleep(set_every_s * (0.5 + rng.random()))
            now = time.perf_counter()
            if now >= stop - 0.2:
                return
            if control is None or now < measure_from or in_flight["sent"] is not None:
                continue
            flip ^= 1
            message = {"type": "set", "id": control["id"], "value": values[flip]}
            in_flight["sent"], in_flight["acked"] = time.perf_counter(), False
            await ws.send(orjson.dumps(message).decode())

    try:
        # Each student from an address of their own, as in a classroom (the server limits
        # sessions per address: ADAPTLAB_MAX_SESSIONS_PER_CLIENT).
        async with websockets.connect(
            url, max_size=2**22, open_timeout=30, local_addr=student_address(seed)
        ) as ws:
            stats.connect_s = time.perf_counter() - opened
            changer = asyncio.create_task(change_controls(ws))
            try:
                while True:
                    left = stop - time.perf_counter()
                    if left <= 0:
                        break
                    try:
                        text = await asyncio.wait_for(ws.recv(), timeout=min(left, 1.0))
                    except TimeoutError:
                        continue
                    arrived = time.perf_counter()
                    # orjson writes "type" first: classify a frame without parsing it.
                    if text.startswith('{"type":"frame"'):
                        if '"ended":true' in text:  # the lesson's duration: a student
                            await ws.send('{"type": "play"}')  # presses Continue
                        if stats.first_frame_s is None:
                            stats.first_frame_s = arrived - opened
                        if arrived >= measure_from:
                            stats.frame_times.append(arrived)
                            stats.frame_bytes += len(text)
                            t_sim = _FRAME_T.search(text, 0, 200)
                            if t_sim:
                                point = (arrived, float(t_sim.group(1)))
                                if stats.sim_clock:
                                    stats.sim_clock[1:] = [point]
                                else:
                                    stats.sim_clock.append(point)
                        if in_flight["acked"] and in_flight["sent"] is not None:
                            stats.latencies.append(arrived - in_flight["sent"])
                            in_flight["sent"] = None
                        continue
                    message = orjson.loads(text)
                    if message["type"] == "ack" and in_flight["sent"] is not None:
                        in_flight["acked"] = True
                    elif message["type"] == "error":
                        stats.errors.append(message["code"])
                        in_flight["sent"] = None
            finally:
                changer.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await changer
    except Exception as exc:  # a refused or dropped socket is a result, not a crash
        stats.errors.append(f"{type(exc).__name__}: {exc}")
    return stats


def student_address(index: int) -> tuple[str, int]:
    """The loopback address (127.0.0.0/8) of the ``index``-th simulated student."""
    return (f"127.0.{1 + index // 250}.{1 + index % 250}", 0)


def _control_values(control: dict[str, Any] | None) -> tuple[Any, Any]:
    """Two valid values to alternate between."""
    if control is None:
        return (None, None)
    if control["widget"] == "toggle":
        return (True, False)
    if control["widget"] == "select":
        options = [o["value"] for o in control["options"]]
        return (options[0], options[-1])
    lo, hi = float(control["min"]), float(control["max"])
    step = control.get("step") or (hi - lo) / 100
    a = lo + round((hi - lo) * 0.25 / step) * step
    b = lo + round((hi - lo) * 0.75 / step) * step
    return (a, b)


# ---------------------------------------------------------------------------------------
# Page weight
# ---------------------------------------------------------------------------------------

_HTML_ASSET = re.compile(r'<(?:script|link)[^>]+(?:src|href)="(/[^"]+)"')
_JS_IMPORT = re.compile(
    r'(?:import|export)[^"\';]*?from\s*["\'](/[^"\']+|\.{1,2}/[^"\']+)["\']'
    r'|import\s*["\'](/[^"\']+|\.{1,2}/[^"\']+)["\']'
)
_CSS_IMPORT = re.compile(r'@import\s+(?:url\()?["\']?([^"\')\s;]+)')


def page_weight(base: str, lesson_id: str) -> dict[str, Any]:
    """Wire bytes (gzip) of the lesson page, its scripts, styles, CSS and JS module
    imports, plus the lesson JSON the page fetches. Fonts are fetched by the browser only
    when a glyph needs them and are not counted."""
    seen: dict[str, int] = {}
    queue = [f"/lessons/{lesson_id}", f"/api/lessons/{lesson_id}"]
    with httpx.Client(base_url=base, headers={"Accept-Encoding": "gzip"}, timeout=30) as client:
        while queue:
            path = queue.pop()
            if path in seen:
                continue
            with client.stream("GET", path) as response:
                raw = b"".join(response.iter_raw())
                status = response.status_code
                encoding = response.headers.get("content-encoding")
            seen[path] = len(raw) if status == 200 else -status
            if status != 200:
                continue
            text = (gzip.decompress(raw) if encoding == "gzip" else raw).decode("utf-8", "replace")
            if path.startswith("/lessons/"):
                queue.extend(_HTML_ASSET.findall(text))
            elif path.endswith((".js", ".mjs")):
                queue.extend(_join(path, a or b) for a, b in _JS_IMPORT.findall(text))
            elif path.endswith(".css"):
                queue.extend(_join(path, target) for target in _CSS_IMPORT.findall(text))
    return {
        "page_bytes_gzip": sum(size for size in seen.values() if size > 0),
        "page_requests": len(seen),
        "page_missing": {path: -size for path, size in seen.items() if size < 0},
    }


def _join(current: str, target: str) -> str:
    if target.startswith("/"):
        return target
    parts = current.split("/")[:-1]
    for piece in target.split("/"):
        if piece == "..":
            parts.pop()
        elif piece != ".":
            parts.append(piece)
    return "/".join(parts)


# ---------------------------------------------------------------------------------------
# Main
# ---------------------------------------------------------------------------------------


def heaviest_lesson(base: str, paper: str = "000") -> dict[str, Any]:
    """The paper's lesson with the most simulation work per second (runs / dt)."""
    with httpx.Client(base_url=base, timeout=30) as client:
        lessons = [e for e in client.get("/api/lessons").json() if not e.get("broken")]
        best, best_load = None, -1.0
        for entry in lessons:
            if str(entry.get("paper", "")) != paper:
                continue
            lesson = client.get(f"/api/lessons/{entry['id']}").json()
            load = len(lesson["runs"]) / lesson["experiment"]["dt"]
            if load > best_load:
                best, best_load = lesson, load
    if best is None:
        raise SystemExit(f"no working lesson of paper {paper} on the server")
    return best


def wait_until_up(base: str, process: subprocess.Popen[bytes], timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise SystemExit(f"the server exited with {process.returncode}")
        # Up, and its simulation core loaded in every worker (server/warmup.py): each
        # request reaches one worker, so ten answers in a row must say so.
        with contextlib.suppress(httpx.HTTPError, KeyError, ValueError):
            answers = [httpx.get(f"{base}/api/status", timeout=2).json() for _ in range(10)]
            if not any(answer["compiling"] for answer in answers):
                return
        time.sleep(0.2)
    raise SystemExit("the server did not come up")


async def run_clients(
    ws_base: str,
    lesson: dict[str, Any],
    clients: int,
    seconds: float,
    set_every_s: float,
    ramp_s: float,
    warm_s: float,
) -> tuple[list[ClientStats], float, float]:
    controls = [c for c in lesson["controls"] if c["widget"] in ("slider", "number", "toggle")]
    control = controls[0] if controls else None
    now = time.perf_counter()
    measure_from = now + ramp_s + warm_s
    stop = measure_from + seconds
    tasks = [
        student(
            f"{ws_base}/ws/{lesson['id']}",
            control,
            now + ramp_s * i / max(1, clients),
            measure_from,
            stop,
            set_every_s,
            seed=i,
        )
        for i in range(clients)
    ]
    results = await asyncio.gather(*tasks)
    return list(results), measure_from, stop


_FRAME_T = re.compile(r'"t":(-?[0-9.eE+-]+)')


def summarize(stats: list[ClientStats], seconds: float) -> dict[str, Any]:
    """Figures over the *admitted* clients (those that got frames); a client the server
    turned away (``lab_full``: server/capacity.py) is counted in ``refused``."""
    refused = sum("lab_full" in s.errors for s in stats)
    admitted = [s for s in stats if s.frame_times]
    fps, gaps, latencies, first, sim_speed = [], [], [], [], []
    for s in admitted:
        if len(s.sim_clock) == 2 and s.sim_clock[1][0] > s.sim_clock[0][0]:
            (w0, t0), (w1, t1) = s.sim_clock
            sim_speed.append((t1 - t0) / (w1 - w0))
        times = s.frame_times
        fps.append((len(times) - 1) / (times[-1] - times[0]) if len(times) > 2 else 0.0)
        gaps.extend(1000 * (b - a) for a, b in zip(times, times[1:], strict=False))
        latencies.extend(1000 * x for x in s.latencies)
        if s.first_frame_s is not None:
            first.append(1000 * s.first_frame_s)
    frames = sum(len(s.frame_times) for s in admitted)
    errors: dict[str, int] = {}
    for s in stats:
        for e in s.errors:
            errors[e] = errors.get(e, 0) + 1
    return {
        "admitted": len(admitted),
        "refused": refused,
        "fps_min": round(min(fps), 2) if fps else 0.0,
        "fps_median": round(statistics.median(fps), 2) if fps else 0.0,
        "gap_ms_p50": round(percentile(gaps, 50), 2),
        "gap_ms_p99": round(percentile(gaps, 99), 2),
        "gap_ms_max": round(max(gaps), 2) if gaps else 0.0,
        "latency_ms_p50": round(percentile(latencies, 50), 2),
        "latency_ms_p95": round(percentile(latencies, 95), 2),
        "latency_samples": len(latencies),
        "first_frame_ms_median": round(statistics.median(first), 1) if first else None,
        "first_frame_ms_max": round(max(first), 1) if first else None,
        "frame_bytes_mean": round(sum(s.frame_bytes for s in admitted) / max(1, frames)),
        "client_errors": errors,
        "sim_speed_min": round(min(sim_speed), 3) if sim_speed else 0.0,
        "sim_speed_median": round(statistics.median(sim_speed), 3) if sim_speed else 0.0,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--clients", type=int, default=100)
    parser.add_argument("--seconds", type=float, default=20.0, help="measured window [s]")
    parser.add_argument("--lesson", default=None, help="lesson id (default: heaviest of 000)")
    parser.add_argument("--all", action="store_true",
                        help="every bundled lesson in turn (a server each); writes --table")
    parser.add_argument("--table", type=Path, default=REPO / "docs" / "capacity.md",
                        help="the Markdown table --all writes")  # fmt: skip
    parser.add_argument("--set-every", type=float, default=1.0, help="control change period [s]")
    parser.add_argument("--ramp", type=float, default=3.0, help="connect clients over [s]")
    parser.add_argument("--warm", type=float, default=2.0, help="settle before measuring [s]")
    parser.add_argument("--port", type=int, default=0, help="server port (default: a free one)")
    parser.add_argument(
        "--workers",
        type=int,
        default=min(2, os.cpu_count() or 1),
        help="server processes (ADAPTLAB_WORKERS; the Dockerfile uses 2)",
    )
    parser.add_argument(
        "--env", action="append", default=[], metavar="ADAPTLAB_X=V", help="server setting"
    )
    args = parser.parse_args(argv)
    if not (1 <= args.clients <= 1000 and 0 < args.seconds <= 600):
        parser.error("--clients must be 1..1000 and --seconds 0..600")
    if not args.all:
        print(json.dumps(run_one(args, args.lesson), indent=2))
        return 0
    reports = []
    for lesson_id in sorted(p.stem for p in (REPO / "lessons").glob("*.yaml")):
        report = run_one(args, lesson_id)
        print(json.dumps({k: report[k] for k in TABLE_COLUMNS}), flush=True)
        reports.append(report)
    args.table.write_text(capacity_table(reports, args))
    print(f"wrote {args.table}", file=sys.stderr)
    return 0


TABLE_COLUMNS = ("lesson", "admitted", "refused", "fps_min", "gap_ms_p99", "latency_ms_p95",
                 "server_cpu_cores", "server_rss_mib", "sim_speed_min")  # fmt: skip


def capacity_table(reports: list[dict[str, Any]], args: argparse.Namespace) -> str:
    """docs/capacity.md: one row per lesson, the targets, and how it was measured."""
    head = ["lesson", "admitted", "turned away", "fps min", "gap p99 [ms]",
            "latency p95 [ms]", "CPU [cores]", "RSS [MiB]", "sim speed min",
            "targets met"]  # fmt: skip
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in reports:
        missed = [name for name, ok in r["targets_met"].items() if not ok]
        rows.append("| " + " | ".join([
            f"`{r['lesson']}`", str(r["admitted"]), str(r["refused"]), f"{r['fps_min']:.1f}",
            f"{r['gap_ms_p99']:.0f}", f"{r['latency_ms_p95']:.0f}",
            f"{r['server_cpu_cores']:.2f}", f"{r['server_rss_mib']:.0f}",
            f"{r['sim_speed_min']:.2f}", "all" if not missed else "missed: " + ", ".join(missed),
        ]) + " |")  # fmt: skip
    return CAPACITY_DOC.format(
        clients=args.clients, seconds=args.seconds, workers=args.workers,
        cores=os.cpu_count(), date=time.strftime("%Y-%m-%d"), table="\n".join(rows),
    )  # fmt: skip


CAPACITY_DOC = """# Capacity: a class of {clients} on every bundled lesson

Written by `python bench/load.py --all --clients {clients} --seconds {seconds:g}` on
{date}: for each bundled lesson in turn, a fresh server ({workers} workers, the
Dockerfile's setting) on a {cores}-core machine, {clients} simulated students connecting
over 3 s from their own loopback addresses, each changing a control about once a
second, measured over {seconds:g} s. Figures are over the students the server admitted;
the others were told the lab is full (server/capacity.py), so that the admitted keep
real time instead of the whole class slowing down.

Targets: every admitted student >= 29 frames/s and >= 0.95x real time, p99 frame gap
<= 80 ms, control-to-visible latency p95 <= 50 ms, server CPU <= 1.6 cores, and all
{clients} admitted. The machine is shared and noisy: figures move by ~10% between runs.

{table}

A lesson that turns students away costs more per session than 1/{clients} of the server:
its cost in student equivalents is in `/api/status` (`capacity.lesson_se`).
"""


def run_one(args: argparse.Namespace, lesson_id: str | None) -> dict[str, Any]:
    """One server, ``args.clients`` students on ``lesson_id`` (None: the heaviest
    paper-000 lesson): the report."""
    port = args.port or free_port()
    base, ws_base = f"http://127.0.0.1:{port}", f"ws://127.0.0.1:{port}"
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env["ADAPTLAB_MAX_SESSIONS"] = str(max(args.clients + 10, 200))
    env["ADAPTLAB_WORKERS"] = str(args.workers)
    for item in args.env:
        key, _, value = item.partition("=")
        env[key] = value
    # A file, not a pipe: a full pipe would block the server's logging mid-benchmark.
    log = tempfile.TemporaryFile()  # noqa: SIM115 (closed in the finally below)
    server = subprocess.Popen(
        [sys.executable, "-m", "adaptlab.server.cli", "serve",
         "--host", "127.0.0.1", "--port", str(port)],
        cwd=REPO,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=log,
    )
    try:
        wait_until_up(base, server)
        lesson = (
            heaviest_lesson(base)
            if lesson_id is None
            else httpx.get(f"{base}/api/lessons/{lesson_id}", timeout=30).json()
        )
        weight = page_weight(base, lesson["id"])
        cpu_box: dict[str, float] = {}

        async def measured() -> tuple[list[ClientStats], float, float]:
            async def sample_cpu(at: float, key: str) -> None:
                await asyncio.sleep(max(0.0, at - time.perf_counter()))
                cpu_box[key] = cpu_seconds(server.pid)
                cpu_box[key + "_wall"] = time.perf_counter()

            start = time.perf_counter()
            measure_from = start + args.ramp + args.warm
            stop = measure_from + args.seconds
            cpu_tasks = [
                asyncio.create_task(sample_cpu(measure_from, "start")),
                asyncio.create_task(sample_cpu(stop - 0.05, "stop")),
            ]
            result = await run_clients(
                ws_base, lesson, args.clients, args.seconds, args.set_every, args.ramp, args.warm
            )
            await asyncio.gather(*cpu_tasks)
            return result

        stats, _, _ = asyncio.run(measured())
        cpu = (cpu_box["stop"] - cpu_box["start"]) / (cpu_box["stop_wall"] - cpu_box["start_wall"])
        status = httpx.get(f"{base}/api/status", timeout=10).json()
        report = {
            "lesson": lesson["id"],
            "runs_per_session": len(lesson["runs"]),
            "dt_s": lesson["experiment"]["dt"],
            "clients": args.clients,
            "server_workers": args.workers,
            "seconds": args.seconds,
            **summarize(stats, args.seconds),
            "server_cpu_cores": round(cpu, 3),
            "server_rss_mib": round(rss_mib(server.pid), 1),
            "bench_cpu_cores": None,
            **weight,
            "server_status": status,
            "machine_cores": os.cpu_count(),
        }
        own = os.times()
        report["bench_cpu_cores"] = round(
            (own.user + own.system) / max(1e-9, time.perf_counter() - _T0), 3
        )
        targets = {
            "all_admitted": report["admitted"] == args.clients,
            "fps_min>=29": report["fps_min"] >= 29,
            "gap_p99<=80ms": report["gap_ms_p99"] <= 80,
            "latency_p95<=50ms": report["latency_ms_p95"] <= 50,
            "server_cpu<=1.6": report["server_cpu_cores"] <= 1.6,
            # every student's simulation keeps real time (1.0 = simulated s per wall s)
            "sim_speed_min>=0.95": report["sim_speed_min"] >= 0.95,
        }
        report["targets_met"] = targets
        return report
    finally:
        server.terminate()
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            server.kill()
        log.seek(0)
        lines = log.read().decode(errors="replace").splitlines()
        log.close()
        problems = [line for line in lines if "Traceback" in line or "ERROR" in line]
        if problems:
            print(f"server log: {len(problems)} error lines, first: {problems[0]}", file=sys.stderr)


_T0 = time.perf_counter()

if __name__ == "__main__":
    sys.exit(main())
