"""A run file as one self-contained HTML page that opens from disk, offline, for ever.

``adaptlab export RUN.json --out run.html`` (and ``POST /api/export``) regenerate the
run (server/runfile.py) and write one HTML file that needs no server and no network: the
lesson's title, the run's control changes, the 3D animation with play/pause and a time
slider, every plot of the lesson (a PNG button each) and its numbers table, each run in
its colour. ``--out signals.csv|.json`` writes every signal instead, in the one layout
of server/headless.py.

What is inside the HTML file, and why
-------------------------------------
* **The live page's own code.** The viewer, the plots and the numbers table are
  static/js/viewer.js, plots.js, numbers.js, plot_buffer.js and plot_format.js, fed the
  run as the websocket would feed them (one ``hello``, one ``scene``, then frames), so
  an exported run looks like the lesson page and cannot drift from it. They are ES
  modules, and a page opened from ``file://`` cannot import a sibling file, so
  :func:`bundle_modules` wraps each in a function scope and turns its imports into
  reads of the others' exports (it refuses an import or export it does not know, so a
  new form fails the tests instead of the students). static/export/export.js is the
  player; static/export/template.html and export.css are the page around it.
* **The meshcat viewer bundle** (from the installed meshcat package, 0.85 MB) is
  inlined, not three.js alone: three.js is not installed here (only inside that
  bundle), so its size could not be measured without a new dependency, and the scene
  commands of server/scene.py are meshcat commands that three.js alone would need a
  second scene loader for. uPlot's IIFE build (51 kB) is inlined for the plots.
* **The numbers are small.** Poses are sampled at ``fps`` (30 Hz), rounded as the live
  frames round them (server/session.POSE_DECIMALS: 10 um, far below a pixel), the
  constant bottom row of each 4x4 left out, and a body that never moves is written once.
  Plot samples are decimated to ``plot_hz`` (100 Hz, the live page's rate) and written
  with 7 significant digits (float32 precision). A 20 s run of paper 000 is 2.0 MB
  (1.0 MB of data), exported in about a second.
* **Nothing is fetched.** A ``Content-Security-Policy`` meta tag (``default-src
  'none'``) makes the browser itself refuse any request the file could make; every
  ``</`` inside an inlined script is escaped so it cannot close the element early.

The regeneration is ``grading.advance`` with a chunk ending at every exported frame,
where the poses are read; the signals are the same numbers bit for bit as a replay's
(tests/server/test_export.py checks it).
"""

from __future__ import annotations

import html
import json
import re
import threading
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from fastapi import APIRouter, HTTPException, Request
from starlette.responses import Response

from adaptlab.server import scene
from adaptlab.server.grading import advance, prepare
from adaptlab.server.runfile import MAX_FILE_BYTES, RunFile, RunFileError, parse_run_file, replay
from adaptlab.server.session import POSE_DECIMALS

if TYPE_CHECKING:
    from adaptlab.server.page import Page
    from adaptlab.server.settings import Settings
    from adaptlab.sim.simulate import Simulation

REPO = Path(__file__).resolve().parents[1]
STATIC = REPO / "static"
EXPORT_DIR = STATIC / "export"

DEFAULT_FPS = 30.0
"""[Hz] Poses per simulated second in an exported animation (the live page's frame rate)."""
PLOT_HZ = 100.0
"""[Hz] Plot samples per simulated second (the live page's ``plot_hz``)."""
SIGNAL_DIGITS = 7
"""Significant digits of a plotted sample: float32 precision (2^-24 ~ 6e-8 relative)."""
MAX_ROUTE_SECONDS = 600.0
"""[s] Longest run ``POST /api/export`` turns into a page (~40 MB of HTML for paper 000);
the command line has no limit."""

MODULES = ("js/plot_format.js", "js/plot_buffer.js", "js/numbers.js", "js/viewer.js",
           "js/plots.js", "export/export.js")  # fmt: skip
"""The ES modules of the exported page under static/, each after those it imports."""
STYLES = ("css/lab.css", "css/viewer.css", "css/plots.css", "export/export.css")
UPLOT_JS, UPLOT_CSS = "uplot/dist/uPlot.iife.min.js", "uplot/dist/uPlot.min.css"

CSP = ("default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; "
       "img-src data: blob:; font-src data:; connect-src 'none'; base-uri 'none'; "
       "form-action 'none'")  # fmt: skip
"""The exported page's policy: inline code and data: images only, no request at all."""


# ---------------------------------------------------------------------------------------
# Regenerating the run: poses at the frames, plot samples
# ---------------------------------------------------------------------------------------
@dataclass
class Recording:
    """What the exported page plays: the runs' poses at ``frame_t`` and their plotted
    signals at ``sample_t``, regenerated from a run file.

    ``poses[path]``: (n_frames, 16) column-major world transforms [m] of one body
    (meshcat's convention); ``visible[path]``: (n_frames,) bool; ``samples[run][signal]``:
    (n_samples, width) SI values; ``diverged``: why the runs stopped early, or None.
    """

    frame_t: np.ndarray
    poses: dict[str, np.ndarray]
    visible: dict[str, np.ndarray]
    sample_t: np.ndarray
    samples: dict[str, dict[str, np.ndarray]]
    diverged: str | None
    rows: int  # steps simulated


def record_frames(run: RunFile, fps: float = DEFAULT_FPS, plot_hz: float = PLOT_HZ
                  ) -> tuple[Recording, Page, dict[str, Simulation]]:  # fmt: skip
    """Step the run file's live runs from t = 0 to its end as a session would (its
    variant, initial values and timed changes), reading the poses every ``1/fps`` s and
    keeping every ``1/(plot_hz dt)``-th row of the plotted signals. Returns the recording,
    the page (at the run's start: built before any step) and the simulations (at the end)."""
    if not (0 < fps <= 240):
        raise ValueError(f"fps: expected frames per second in (0, 240], got {fps}")
    assert run.lesson is not None
    sims, page = prepare(run.lesson, run.variant, run.initial)
    dt, end = run.dt, run.end_row
    every = max(1, round(1.0 / (plot_hz * dt)))
    frame_rows = sorted({min(end, round(k / (fps * dt))) for k in range(int(end * dt * fps) + 2)})
    pending = sorted(run.changes, key=lambda e: e["row"])
    wanted = {r.name: r.signals for r in page.runs}
    kept: dict[str, list[np.ndarray]] = {name: [] for name in sims}
    paths = {name: scene.pose_paths(name, sim.bodies) for name, sim in sims.items()}
    pose_rows: dict[str, list[np.ndarray]] = {name: [] for name in sims}
    shown_rows: dict[str, list[np.ndarray]] = {name: [] for name in sims}
    frame_t: list[float] = []

    def snapshot(row: int) -> None:
        frame_t.append(row * dt)
        for name, sim in sims.items():
            world = scene.column_major(scene.meshcat_poses(sim.bodies, sim.body_poses()))
            matrices = np.round(world, POSE_DECIMALS)
            if not np.isfinite(matrices).all():  # a diverged arm keeps its last pose
                matrices = pose_rows[name][-1] if pose_rows[name] else np.nan_to_num(matrices)
            pose_rows[name].append(matrices)
            shown_rows[name].append(np.asarray(sim.body_visibility(), dtype=bool))

    stops = set(frame_rows[1:])

    def keep(blocks: Mapping[str, np.ndarray], first_row: int, finite: int) -> None:
        first = (-first_row) % every  # the block's first row that is a multiple of `every`
        for name, block in blocks.items():
            kept[name].append(block[first:finite:every])
        n = min(block.shape[0] for block in blocks.values())
        if finite == n and first_row + finite in stops:
            snapshot(first_row + finite)

    snapshot(0)
    row, diverged = advance(sims, page, end * dt, pending, keep, sorted(stops))
    poses: dict[str, np.ndarray] = {}
    visible: dict[str, np.ndarray] = {}
    for name in sims:
        stacked = np.stack(pose_rows[name])  # (frames, bodies, 16)
        shown = np.stack(shown_rows[name])  # (frames, bodies)
        for index, path in enumerate(paths[name]):
            poses[path] = stacked[:, index]
            visible[path] = shown[:, index]
    samples: dict[str, dict[str, np.ndarray]] = {}
    sample_t = np.empty(0)
    for name, sim in sims.items():
        rows_of = np.concatenate(kept[name]) if kept[name] else np.empty((0, sim.n_columns))
        sample_t = rows_of[:, 0]
        samples[name] = {s: rows_of[:, sim.signals[s].start : sim.signals[s].start
                                    + sim.signals[s].width] for s in wanted[name]}  # fmt: skip
    recording = Recording(np.asarray(frame_t), poses, visible, sample_t, samples, diverged, row)
    return recording, page, sims


# ---------------------------------------------------------------------------------------
# The page's data: hello, scene, changes, frames, samples (compact JSON)
# ---------------------------------------------------------------------------------------
def change_list(run: RunFile, page: Page) -> list[dict[str, Any]]:
    """The run's control changes for the reader: ``{t [s], label, value, unit}`` each, a
    lesson control by its label, a parameter path by itself; play/pause/speed left out."""
    out = []
    for event in run.changes:
        control = page.controls.get(event.get("control", ""))
        value = event["value"]
        if control is not None and control.options:
            value = next((o.label for o in control.options if o.value == value), value)
        out.append({
            "t": event["row"] * run.dt,
            "label": control.label if control is not None else str(event.get("path")),
            "value": value,
            "unit": (control.unit or "") if control is not None else "",
        })  # fmt: skip
    return out


def payload(run: RunFile, fps: float = DEFAULT_FPS, plot_hz: float = PLOT_HZ) -> dict[str, Any]:
    """Everything the exported page shows, as JSON-ready data (numpy arrays as leaves,
    written compactly by :func:`compact_json`)."""
    from adaptlab.server.classroom import package_version

    recording, page, sims = record_frames(run, fps, plot_hz)
    first = next(iter(sims.values()))
    hello = page.hello(session="export", dt=first.dt, frame_hz=fps, plot_hz=plot_hz,
                       state="paused", speed=1.0)  # fmt: skip
    poses, static = {}, []
    for path, matrices in recording.poses.items():
        # Column-major: entries 3, 7, 11 are the bottom row (0, 0, 0), 15 is 1.
        affine = matrices[:, [0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14]]
        if (affine == affine[0]).all():
            static.append(path)
            affine = affine[:1]
        poses[path] = affine.ravel()  # 12 numbers per frame, frame after frame
    visible = {path: _switches(shown) for path, shown in recording.visible.items()}
    samples: dict[str, Any] = {"t": recording.sample_t}
    for name, signals in recording.samples.items():
        samples[name] = {signal: values.T for signal, values in signals.items()}
    return {
        "format": "adaptlab-export/1",
        "version": package_version(),
        "recorded_with": run.version,
        "lesson": {"id": run.lesson_id, "sha256": run.lesson_sha256},
        "hello": hello,
        "scene": page.scene(),
        "changes": change_list(run, page),
        "end_t": recording.rows * run.dt,
        "diverged": recording.diverged,
        "frames": {"t": recording.frame_t, "poses": poses, "static": static, "visible": visible},
        "samples": samples,
    }


def _switches(shown: np.ndarray) -> list[list[int | bool]]:
    """(n_frames,) bool -> [[frame, shown], ...] at frame 0 and wherever it changes."""
    changes = np.flatnonzero(shown[1:] != shown[:-1]) + 1
    return [[0, bool(shown[0])]] + [[int(i), bool(shown[i])] for i in changes]


def compact_json(value: Any, key: str = "") -> str:
    """JSON text of ``value`` with every float array written short: pose arrays
    (under ``poses``) rounded to POSE_DECIMALS decimals, others with SIGNAL_DIGITS
    significant digits. Raises ValueError on a non-finite number (never written)."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "fc" and not np.isfinite(value).all():
            raise ValueError(f"{key or 'a value'}: a non-finite number cannot go into the page")
        if value.dtype == bool or value.dtype.kind in "iu":
            return json.dumps(value.tolist(), separators=(",", ":"))
        text = _pose_number if key == "poses" else _signal_number
        return _nested(value, text)
    if isinstance(value, Mapping):
        inner = key if key == "poses" else ""
        return "{" + ",".join(json.dumps(str(k)) + ":" + compact_json(v, inner or str(k))
                              for k, v in value.items()) + "}"  # fmt: skip
    if isinstance(value, list | tuple):
        return "[" + ",".join(compact_json(v, key) for v in value) + "]"
    if isinstance(value, np.generic):
        value = value.item()
    return json.dumps(value, separators=(",", ":"), allow_nan=False)


def _nested(array: np.ndarray, text: Any) -> str:
    if array.ndim <= 1:
        return "[" + ",".join(map(text, np.atleast_1d(array).tolist())) + "]"
    return "[" + ",".join(_nested(row, text) for row in array) + "]"


def _signal_number(x: float) -> str:
    return f"{x:.{SIGNAL_DIGITS}g}"


def _pose_number(x: float) -> str:
    text = f"{x:.{POSE_DECIMALS}f}".rstrip("0").rstrip(".")
    return "0" if text in ("", "-0") else text


# ---------------------------------------------------------------------------------------
# The page: template, inlined styles and scripts
# ---------------------------------------------------------------------------------------
_IMPORT = re.compile(r'^import\s+(?:\{([^}]*)\}|(\w+))\s+from\s+"([^"]+)";\s*$', re.M)
_EXPORT_DECL = re.compile(r"^export\s+((?:async\s+)?(?:function\*?|class|const|let))\s+", re.M)
_EXPORT_DECL_NAMES = re.compile(
    r"^export\s+(?:async\s+)?(?:function\*?|class|const|let)\s+(\w+)", re.M)
_EXPORT_LIST = re.compile(r"^export\s*\{([^}]*)\};?\s*$", re.M)
_GLOBALS = {"uPlot": "window.uPlot"}
"""Default imports from a vendored library, read from the global its IIFE build defines."""


def bundle_modules(sources: Iterable[tuple[str, str]]) -> str:
    """ES modules ``(name, text)`` (each after the modules it imports) as one classic
    script: each module becomes a function scope whose exports the later ones read.

    Only the forms these modules use are known: ``import {a, b as c} from "./x.js"``,
    ``import uPlot from "..."`` (a global, :data:`_GLOBALS`), ``export function|class|
    const|let NAME`` and ``export { a, b }``; anything else with ``import``/``export``
    at the start of a line is refused (ValueError naming the module and the line)."""
    out = ['"use strict";', "const __modules = {};"]
    for name, text in sources:
        base = name.rsplit("/", 1)[-1]

        def imported(match: re.Match[str], module: str = name) -> str:
            names, default, source = match.groups()
            if default is not None:
                if default not in _GLOBALS:
                    raise ValueError(f"{module}: default import {default!r} from {source}: "
                                     f"unknown (known: {', '.join(_GLOBALS)})")  # fmt: skip
                return f"const {default} = {_GLOBALS[default]};"
            target = source.rsplit("/", 1)[-1]
            pairs = [p.strip().split(" as ") for p in names.split(",") if p.strip()]
            fields = ", ".join(p[0].strip() if len(p) == 1 else f"{p[0].strip()}: {p[1].strip()}"
                               for p in pairs)  # fmt: skip
            return f'const {{ {fields} }} = __module("{target}", "{module}");'

        text = _IMPORT.sub(imported, text)
        exports = _EXPORT_DECL_NAMES.findall(text)
        exports += [n.strip() for group in _EXPORT_LIST.findall(text)
                    for n in group.split(",") if n.strip()]  # fmt: skip
        text = _EXPORT_LIST.sub("", _EXPORT_DECL.sub(r"\1 ", text))
        for number, line in enumerate(text.splitlines(), 1):
            if re.match(r"\s*(import|export)\b", line):
                raise ValueError(f"{name}:{number}: an import or export the export bundle "
                                 f"does not know: {line.strip()[:80]}")  # fmt: skip
        out.append(f'__modules["{base}"] = (() => {{\n{text}\nreturn {{ {", ".join(exports)} }};'
                   "\n})();")  # fmt: skip
    helper = ("function __module(name, from) {\n  const m = __modules[name];\n"
              '  if (!m) throw new Error(`${from} imports ${name}, which is not bundled`);\n'
              "  return m;\n}")  # fmt: skip
    out.insert(2, helper)
    return "\n".join(out)


def _script_safe(text: str, what: str) -> str:
    """Code or CSS that cannot end the inline <script> or <style> it is put in: every
    ``</`` becomes ``<\\/`` (the same text in a JS string, regex or comment). ``<!--``
    could make the HTML parser skip the closing tag: refused (ValueError), none of the
    inlined files has one."""
    if "<!--" in text:
        raise ValueError(f"{what} contains '<!--', which an inline script cannot hold")
    return text.replace("</", "<\\/")


def _json_safe(text: str) -> str:
    """JSON text for an inline <script type="application/json">: every ``<`` (only ever
    inside a JSON string) written as the escape ``\\u003c``."""
    return text.replace("<", "\\u003c")


def _vendor_paths(settings: Settings | None) -> tuple[Path, Path]:
    """(node_modules, meshcat viewer dist) of ``settings`` or of the installed packages."""
    from adaptlab.server.settings import REPO_ROOT, _installed_meshcat_dist

    modules = settings.node_modules_dir if settings is not None else REPO_ROOT / "node_modules"
    dist = settings.meshcat_dist_dir if settings is not None else None
    return modules, dist or _installed_meshcat_dist()


def render_html(data: Mapping[str, Any], settings: Settings | None = None) -> str:
    """The exported page for :func:`payload` ``data``: the template with every style,
    library, script and the data inlined."""
    modules, dist = _vendor_paths(settings)
    missing = [p for p in (modules / UPLOT_JS, dist / "main.min.js") if not p.is_file()]
    if missing:
        raise FileNotFoundError(f"cannot inline {', '.join(map(str, missing))} (run `npm ci`; "
                                "is the meshcat package installed?)")  # fmt: skip
    css = "\n".join([(modules / UPLOT_CSS).read_text()]
                    + [(STATIC / name).read_text() for name in STYLES])  # fmt: skip
    app = bundle_modules((name, (STATIC / name).read_text()) for name in MODULES)
    title = data["hello"]["lesson"]["title"]
    parts = {
        "CSP": html.escape(CSP, quote=True),
        "TITLE": html.escape(title),
        "STYLE": _script_safe(css, "the styles"),
        "MESHCAT": _script_safe((dist / "main.min.js").read_text(), "main.min.js"),
        "UPLOT": _script_safe((modules / UPLOT_JS).read_text(), UPLOT_JS),
        "DATA": _json_safe(compact_json(data)),
        "APP": _script_safe(app, "the page's scripts"),
    }
    template = (EXPORT_DIR / "template.html").read_text()
    # One pass, so a placeholder-like text inside an inlined file is never replaced.
    return re.sub(r"\{\{(\w+)\}\}", lambda m: parts[m.group(1)] if m.group(1) in parts
                  else m.group(0), template)  # fmt: skip


def export_html(run: RunFile, fps: float = DEFAULT_FPS, settings: Settings | None = None) -> str:
    """The run file ``run`` as one self-contained offline HTML page."""
    return render_html(payload(run, fps), settings)


@dataclass(frozen=True)
class Written:
    """What :func:`export_run` wrote: the file, its size [bytes], the wall time [s]."""

    path: Path
    size: int
    seconds: float


def export_run(run: RunFile, out: Path, fps: float = DEFAULT_FPS) -> Written:
    """Write ``run`` to ``out``: the HTML page for ``.html``/``.htm``, every signal for
    ``.csv``/``.json`` (server/headless.write_signals, the layout of ``adaptlab replay``)."""
    from adaptlab.server.headless import write_signals

    start = time.perf_counter()
    suffix = out.suffix.lower()
    if suffix in (".html", ".htm"):
        out.write_text(export_html(run, fps), encoding="utf-8")
    elif suffix in (".csv", ".json"):
        write_signals(replay(run), out)
    else:
        raise ValueError(f"{out}: expected a .html, .csv or .json file name")
    return Written(out, out.stat().st_size, time.perf_counter() - start)


# ---------------------------------------------------------------------------------------
# POST /api/export
# ---------------------------------------------------------------------------------------
def export_router(settings: Settings) -> APIRouter:
    """``POST /api/export``: a run file in the body -> its exported page as a download.

    422 with the run file's problems (``where: message`` each); 413 for a body over the
    run-file limit or a run over :data:`MAX_ROUTE_SECONDS`; 429 while another export is
    being written (one at a time per process: it is a few CPU-seconds of simulation and
    text that the live sessions of the same process share)."""
    router = APIRouter()
    busy = threading.Lock()

    @router.post("/api/export")
    async def export(request: Request) -> Response:
        body = bytearray()
        async for chunk in request.stream():
            body += chunk
            if len(body) > MAX_FILE_BYTES:
                raise HTTPException(413, f"a run file is at most {MAX_FILE_BYTES // 1024} kB")
        from starlette.concurrency import run_in_threadpool

        if not busy.acquire(blocking=False):
            raise HTTPException(429, "another export is being written; try again in a few "
                                "seconds", headers={"Retry-After": "5"})  # fmt: skip
        try:
            return await run_in_threadpool(_export_response, bytes(body), settings)
        finally:
            busy.release()

    return router


def _export_response(body: bytes, settings: Settings) -> Response:
    try:
        run = parse_run_file(body, "run file")
    except RunFileError as exc:
        problems = [f"{where}: {message}" for where, message in exc.problems]
        detail = {"message": "not a valid run file", "problems": problems}
        raise HTTPException(422, detail) from None
    seconds = run.end_row * run.dt
    if seconds > MAX_ROUTE_SECONDS:
        limit = f"at most {MAX_ROUTE_SECONDS:g} s (`adaptlab export` has no limit)"
        raise HTTPException(413, f"the run is {seconds:g} s long; the server exports {limit}")
    page = export_html(run, settings=settings)
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", run.lesson_id)[:80] or "run"
    disposition = f'attachment; filename="{name}-run.html"'
    return Response(page.encode("utf-8"), media_type="text/html; charset=utf-8",
                    headers={"Content-Disposition": disposition})
