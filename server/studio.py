"""The instructor's studio: ``adaptlab studio LESSON`` (viser).

A local authoring tool: the lesson's runs live in a viser 3D scene, every parameter of
every run is exposed in the GUI (numbers, sliders, checkboxes, dropdowns), with play,
pause, reset and a live error plot; "Save lesson" writes the chosen values into a new
lesson YAML, validated before it is written, so what the instructor tried is what the
students get.
"""

from __future__ import annotations

import copy
import math
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from server.lesson import LessonError, load_lesson, parse_lesson
from server.simulations import build_simulations
from sim.simulate import Parameter, ParameterError, Simulation

FRAME_HZ = 30.0
PLOT_WINDOW_S = 10.0


def lesson_key_of(path: str, run: str) -> list[str]:
    """Lesson YAML key path of a simulation parameter path of ``run``.

    controller.X -> experiment.controllers.<run>.X; anything else a.b -> experiment.a.b.
    """
    parts = path.split(".")
    if parts[0] == "controller":
        return ["experiment", "controllers", run, *parts[1:]]
    return ["experiment", *parts]


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return [float(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def edited_lesson(raw: dict, changes: dict[tuple[str, str], Any]) -> dict:
    """A copy of the raw lesson data with (run, parameter path) -> value applied."""
    data = copy.deepcopy(raw)
    for (run, path), value in changes.items():
        keys = lesson_key_of(path, run)
        cur = data
        for k in keys[:-1]:
            cur = cur.setdefault(k, {})
        cur[keys[-1]] = _plain(value)
    return data


class Studio:
    """Simulations of one lesson plus the viser GUI that edits them."""

    def __init__(self, lesson_path: Path, host: str = "127.0.0.1", port: int = 8080) -> None:
        import viser

        self.lesson_path = Path(lesson_path)
        self.lesson = load_lesson(self.lesson_path)
        self.raw = yaml.safe_load(self.lesson_path.read_text(encoding="utf-8"))
        # Save the experiment in full (defaults spelled out) so that a changed key inside
        # a block the file left to its defaults still yields a complete, valid block.
        self.raw["experiment"] = self.lesson.experiment.model_dump(mode="json", exclude_none=True)
        self.sims: dict[str, Simulation] = build_simulations(self.lesson.experiment,
                                                             self.lesson.runs)
        self.changes: dict[tuple[str, str], Any] = {}
        self.playing = False
        self.speed = 1.0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self._handles: dict[str, list[Any]] = {}
        self._history: list[np.ndarray] = []
        self._build_scene()
        self._build_gui()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    # -- scene ----------------------------------------------------------------------
    def _build_scene(self) -> None:
        scene = self.server.scene
        scene.add_grid("/floor", width=6.0, height=6.0, position=(0.0, 0.0, 0.0))
        for i, (run, sim) in enumerate(self.sims.items()):
            opacity = 1.0 if i == 0 else 0.35
            handles = []
            for body in sim.bodies:
                h: Any
                name = f"/{run}/{body.name}"
                rgb = ((body.color >> 16) & 255, (body.color >> 8) & 255, body.color & 255)
                op = min(opacity, body.opacity)
                if body.shape == "box":
                    h = scene.add_box(name, color=rgb, dimensions=np.asarray(body.size), opacity=op)
                elif body.shape == "cylinder":  # along z in viser as in sim
                    h = scene.add_cylinder(name, radius=body.size[0], height=body.size[1],
                                           color=rgb, opacity=op)
                elif body.shape == "sphere":
                    h = scene.add_icosphere(name, radius=body.size[0], color=rgb, opacity=op)
                else:
                    pts = np.asarray(body.points, dtype=np.float32)
                    segs = np.stack([pts[:-1], pts[1:]], axis=1)
                    h = scene.add_line_segments(name, segs, colors=rgb, thickness=0.01)
                handles.append(h)
            self._handles[run] = handles
        self._update_poses()

    def _update_poses(self) -> None:
        import viser.transforms as vtf

        for run, sim in self.sims.items():
            poses, shown = sim.body_poses(), sim.body_visibility()
            for h, T, on in zip(self._handles[run], poses, shown, strict=True):
                h.position = tuple(T[:3, 3])
                h.wxyz = tuple(vtf.SO3.from_matrix(T[:3, :3]).wxyz)
                h.visible = bool(on)

    # -- GUI ------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        gui.add_markdown(f"**{self.lesson.title}**\n\n{self.lesson.summary}")
        self.status = gui.add_markdown("paused at t = 0.000 s")
        play = gui.add_button("Play / pause")
        play.on_click(lambda _: self.toggle_play())
        reset = gui.add_button("Reset")
        reset.on_click(lambda _: self.reset())
        speed = gui.add_slider("Speed", min=0.25, max=10.0, step=0.25, initial_value=1.0)
        speed.on_update(lambda _: setattr(self, "speed", float(speed.value)))
        self.plot = gui.add_uplot(
            data=(np.zeros(1),) + tuple(np.zeros(1) for _ in self.sims),
            series=self._series(),
            title="Tracking error norm", aspect=1.6)
        self.message = gui.add_markdown("")
        for run, sim in self.sims.items():
            with gui.add_folder(f"Parameters: {run}", expand_by_default=False):
                for p in sim.parameters().values():
                    self._add_input(run, p)
        with gui.add_folder("Save"):
            target = gui.add_text("File", initial_value=str(self._default_target()))
            save = gui.add_button("Save lesson")
            save.on_click(lambda _: self._report(self.save(Path(target.value))))

    def _series(self) -> Any:
        """uPlot series: time, then the error norm of each run."""
        runs = zip(self.sims, _COLOURS, strict=False)
        return ({"label": "t"},) + tuple({"label": f"|e| {r}", "stroke": c} for r, c in runs)

    def _add_input(self, run: str, p: Parameter) -> None:
        gui = self.server.gui
        value = p.value
        hint = f"{p.doc} [{p.unit}]" if p.unit else p.doc
        h: Any
        if p.kind == "bool":
            h = gui.add_checkbox(p.path, initial_value=bool(value), hint=hint)
        elif p.kind == "choice":
            h = gui.add_dropdown(p.path, p.choices, initial_value=value, hint=hint)
        elif p.kind == "int":
            h = gui.add_slider(p.path, min=int(p.lo), max=int(p.hi), step=1,
                               initial_value=int(value), hint=hint)
        elif p.kind == "vector" and p.width == 2:
            h = gui.add_vector2(p.path, initial_value=np.asarray(value, dtype=float), hint=hint)
        elif p.kind == "vector":
            return  # no widget for longer vectors; edit the YAML
        else:
            h = gui.add_number(p.path, initial_value=float(value),
                               min=p.lo if math.isfinite(p.lo) else None,
                               max=p.hi if math.isfinite(p.hi) else None, hint=hint)
        def apply(_: Any, h: Any = h) -> None:
            self._report(self.set(run, p.path, h.value))

        h.on_update(apply)

    def _report(self, text: str) -> None:
        self.message.content = text

    # -- behaviour ------------------------------------------------------------------
    def set(self, run: str, path: str, value: Any) -> str:
        """Apply a parameter to one run between two steps; returns a message for the GUI."""
        if isinstance(value, tuple):
            value = list(value)
        with self._lock:
            try:
                self.sims[run].set(path, value)
            except ParameterError as exc:
                return f"**Not applied:** {exc}"
            self.changes[(run, path)] = self.sims[run].get(path)
        return f"{run}: {path} = {value}"

    def toggle_play(self) -> None:
        self.playing = not self.playing

    def reset(self) -> None:
        with self._lock:
            for sim in self.sims.values():
                sim.reset()
            self._history.clear()
            self._update_poses()

    def _default_target(self) -> Path:
        return self.lesson_path.with_name(self.lesson_path.stem + "_studio.yaml")

    def save(self, target: Path) -> str:
        """Write the lesson with the changed parameters; refuses values the schema refuses."""
        data = edited_lesson(self.raw, self.changes)
        text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
        try:
            parse_lesson(text, str(target))
        except LessonError as exc:
            return f"**Not saved**, the lesson would be invalid:\n\n{exc}"
        target.write_text(f"# Saved by adaptlab studio from {self.lesson_path.name}\n" + text,
                          encoding="utf-8")
        return f"Saved {target} ({len(self.changes)} changed parameters)"

    def _loop(self) -> None:
        last = time.perf_counter()
        while not self._stop.is_set():
            time.sleep(1.0 / FRAME_HZ)
            now = time.perf_counter()
            elapsed, last = now - last, now
            if not self.playing:
                continue
            with self._lock:
                errors = []
                for sim in self.sims.values():
                    n = int(round(self.speed * min(elapsed, 0.2) / sim.dt))
                    block = sim.step(n)
                    e = block[:, sim.signals["e"].start : sim.signals["e"].start
                              + sim.signals["e"].width] if len(block) else np.zeros((0, 1))
                    errors.append(np.linalg.norm(e, axis=1)[-1:] if len(e) else [np.nan])
                    if sim.diverged is not None:
                        self.playing = False
                        self._report(f"**{sim.name} diverged:** {sim.diverged.message} "
                                     f"{sim.diverged.advice}")
                t = next(iter(self.sims.values())).t
                self._history.append(np.array([t, *[float(x[0]) for x in errors]]))
                self._history = [h for h in self._history if h[0] >= t - PLOT_WINDOW_S]
                self._update_poses()
            hist = np.array(self._history)
            self.plot.data = tuple(np.ascontiguousarray(hist[:, i]) for i in range(hist.shape[1]))
            self.status.content = f"{'playing' if self.playing else 'paused'} at t = {t:.3f} s"

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self.server.stop()


_COLOURS = ("#2563eb", "#d97706", "#059669", "#dc2626")


def run_studio(lesson: Path, host: str = "127.0.0.1", port: int = 8080) -> None:
    studio = Studio(lesson, host, port)
    studio.start()
    print(f"adaptlab studio: {lesson} on http://{host}:{port} (Ctrl-C to stop)")
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass
    finally:
        studio.stop()
