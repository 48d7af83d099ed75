"""meshcat viewer commands for the 3D view of a session.

The browser runs the meshcat viewer bundle (served from the installed ``meshcat``
package) and feeds it the commands built here over the lesson websocket: one
``set_object`` per body, once, then per frame only 16 floats per body.

Scene tree: ``/adaptlab/<run>/<body>``, so that hiding ``/adaptlab/<run>`` hides a run
with its trails. A run is drawn in its plot colour (``RunInfo.color``): the legend, the
curves and the robot in 3D are one colour (:func:`body_color` says which parts keep
their own). The first run is drawn solid; the others ("ghosts") are semi-transparent
with an outline in their colour, drawn just outside the body and behind the solid run
where the two coincide, so two arms that converge are still two.
"""

from __future__ import annotations

import colorsys
import math
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import meshcat.geometry as g
import numpy as np
from meshcat.commands import Delete, SetObject, SetProperty
from meshcat.path import Path

from adaptlab.sim.linalg import Y_TO_Z

ROOT = "adaptlab"
GHOST_OPACITY = 0.35
"""Opacity of every run but the first: enough to follow, not enough to hide the first."""

OUTLINE_GAP = 0.007
"""[m] The n-th ghost's outline is drawn n times this far outside its body: outside the
solid body it coincides with (so the solid's faces do not cover it), and outside the
other ghosts' outlines (two coincident outlines would show only the last drawn): 2-3 px
apart in a view of 2 m across (700 px), close enough to read as the body's edge."""

GHOST_DEPTH_OFFSET = 2.0
"""polygonOffset factor and units of a ghost's faces: pushed behind a solid face they
coincide with, so a converged arm shows the solid colour inside the ghost's outline
rather than a speckled mix of both (z-fighting)."""

TRAIL_GHOST_OPACITY = 0.75
"""A ghost's trail: a line is thin (browsers draw 1 px, whatever linewidth says), so it
stays nearly opaque to be read on the floor; its colour tells the run."""

REFERENCE_COLOR = 0x334155
"""What a run should do (a desired point, a reference path or ray) when runs are
coloured: one dark neutral, so that a colour in the view always means a run."""

DARK_SHADE = 0.62
"""Brightness factor of the run colour for the parts a sim draws darker than its links
(masses, a tip, a link of a darker colour): link and mass stay apart by shade."""

BACKGROUND = ((0.97, 0.98, 0.99), (0.80, 0.83, 0.87))
"""Top and bottom colour (RGB in 0..1) of the view: a light ground, on which coloured
runs, trails and the dark reference paths stand out (meshcat's own is dark blue)."""

_CIRCLE_SEGMENTS = 24


class BodyLike(Protocol):
    """``sim.simulate.Body``: shape box (lx, ly, lz) | cylinder (radius, length along z)
    | sphere (radius,) | line (polyline through ``points`` (N, 3) in the body frame);
    sizes [m]; colour 0xRRGGBB; ``opacity`` in (0, 1] (optional). Read-only, as Body's
    fields are (it is frozen)."""

    @property
    def name(self) -> str: ...

    @property
    def shape(self) -> str: ...

    @property
    def size(self) -> Sequence[float]: ...

    @property
    def color(self) -> int: ...


def body_path(run: str, body: str) -> str:
    """The meshcat path of one body of one run, e.g. ``/adaptlab/pd/link1``."""
    return Path((ROOT, run, body)).lower()


def _geometry(body: BodyLike) -> g.Geometry:
    size = [float(s) for s in body.size]
    if body.shape == "box":
        return g.Box(size[:3])
    if body.shape == "cylinder":
        # meshcat (three.js) cylinders have their axis along y; meshcat_poses turns
        # Body's z axis onto it.
        return g.Cylinder(height=size[1], radius=size[0])
    if body.shape == "sphere":
        return g.Sphere(size[0])
    raise ValueError(f"body {body.name!r}: unknown shape {body.shape!r} (box|cylinder|sphere|line)")


def _color(color: Any) -> int:
    if isinstance(color, str):
        return int(color.lstrip("#"), 16)
    if isinstance(color, Sequence):
        r, gr, b = (int(round(255 * float(c))) if float(c) <= 1 else int(c) for c in color[:3])
        return (r << 16) | (gr << 8) | b
    return int(color)


def _rgb(color: int) -> tuple[float, float, float]:
    return ((color >> 16) & 0xFF) / 255, ((color >> 8) & 0xFF) / 255, (color & 0xFF) / 255


def _shaded(color: int, factor: float) -> int:
    r, gr, b = (min(255, int(round(255 * c * factor))) for c in _rgb(color))
    return (r << 16) | (gr << 8) | b


def is_reference(body: BodyLike) -> bool:
    """A body that shows what a run should do rather than the robot: the sims draw
    desired points, reference paths and rays translucent or as lines."""
    return body.shape == "line" or float(getattr(body, "opacity", 1.0) or 1.0) < 1.0


def is_mechanics(body: BodyLike) -> bool:
    """A part the sims draw dark or mid grey: motors, joints, wheels, hubs, pedestals,
    castors. Such parts keep their own colour in every run: they read as hardware, and
    the run's colour stays on what differs between runs (links, loads, tips)."""
    lightness, saturation = _lightness_saturation(_color(body.color))
    return lightness < 0.3 or (saturation < 0.2 and lightness < 0.7)


def _lightness_saturation(color: int) -> tuple[float, float]:
    """HLS lightness and HSV saturation (0..1) of 0xRRGGBB."""
    rgb = _rgb(color)
    lightness = colorsys.rgb_to_hls(*rgb)[1]
    saturation = colorsys.rgb_to_hsv(*rgb)[1]
    return lightness, saturation


def body_color(body: BodyLike, run_color: Any | None) -> int:
    """The colour of ``body`` in a run drawn in ``run_color`` (None: the sim's own).

    References take :data:`REFERENCE_COLOR` and mechanics (:func:`is_mechanics`) keep
    their own; every other part takes the run colour itself, or a darker shade of it
    (:data:`DARK_SHADE`) when the sim drew it darker than mid (HLS lightness < 0.45:
    the masses of paper 000's arm, paper 003's tip), so neighbouring parts stay apart.
    """
    own = _color(body.color)
    if run_color is None:
        return own
    if is_reference(body):
        return REFERENCE_COLOR
    if is_mechanics(body):
        return own
    run = _color(run_color)
    return _shaded(run, DARK_SHADE) if _lightness_saturation(own)[0] < 0.45 else run


def _opacity(body: BodyLike, ghost: bool) -> float:
    own = float(getattr(body, "opacity", 1.0) or 1.0)
    return own * GHOST_OPACITY if ghost else own


def _polyline(kind: type[g.Object], points: np.ndarray, material: g.Material) -> dict[str, Any]:
    """``set_object`` of a Line or LineSegments through ``points`` (N, 3). meshcat packs
    vertex arrays as msgpack binary, which JSON cannot carry; three.js' loader also takes
    a plain list, so the packed array is replaced by the same float32 numbers as a list."""
    points = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    lowered = SetObject(kind(g.PointsGeometry(points.T), material)).lower()
    for geometry_data in lowered["object"]["geometries"]:
        position = geometry_data["data"]["attributes"]["position"]
        position["array"] = [float(x) for x in points.ravel()]
    return lowered


def _line(body: BodyLike, ghost: bool, color: int | None = None, opacity: float | None = None
          ) -> dict[str, Any]:  # fmt: skip
    """``set_object`` of a line body (a reference path, a trail) in ``color`` (default
    its own) and ``opacity`` (default its own, times the ghost opacity for a ghost)."""
    alpha = _opacity(body, ghost) if opacity is None else opacity
    material = g.LineBasicMaterial(
        color=_color(body.color) if color is None else color,
        opacity=alpha,
        transparent=alpha < 1.0,
        linewidth=2.0,  # honoured where the platform draws wide lines; 1 px elsewhere
    )
    points = np.asarray(getattr(body, "points", ()), dtype=np.float32)
    return _polyline(g.Line, points, material)


def outline_segments(body: BodyLike, gap: float = OUTLINE_GAP) -> np.ndarray:
    """(2k, 3) end points of the k segments outlining a box, cylinder or sphere ``gap``
    [m] outside it, in meshcat's object frame (a cylinder's axis along y): a box's 12
    edges; a cylinder's two rims and four sides; a sphere's three great circles."""
    size = [float(s) for s in body.size]
    if body.shape == "box":
        hx, hy, hz = (s / 2 + gap for s in size[:3])
        corners = np.array([(x, y, z) for x in (-hx, hx) for y in (-hy, hy) for z in (-hz, hz)])
        edges = [(i, j) for i in range(8) for j in range(i + 1, 8)
                 if bin(i ^ j).count("1") == 1]  # fmt: skip
        return np.array([corners[k] for edge in edges for k in edge])
    angles = np.linspace(0.0, 2 * math.pi, _CIRCLE_SEGMENTS + 1)
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    pairs = np.stack([ring[:-1], ring[1:]], axis=1).reshape(-1, 2)  # (2 segments, 2)
    zeros = np.zeros((pairs.shape[0], 1))
    if body.shape == "cylinder":
        r, h = size[0] + gap, size[1] / 2 + gap
        rims = [np.hstack([r * pairs[:, :1], np.full_like(zeros, y), r * pairs[:, 1:]])
                for y in (-h, h)]  # fmt: skip
        sides = [(r * c, y, r * s) for c, s in ring[: _CIRCLE_SEGMENTS : _CIRCLE_SEGMENTS // 4]
                 for y in (-h, h)]  # fmt: skip
        return np.vstack([*rims, np.array(sides)])
    if body.shape == "sphere":
        r = size[0] + gap
        a, b = r * pairs[:, :1], r * pairs[:, 1:]
        return np.vstack([np.hstack([a, b, zeros]), np.hstack([a, zeros, b]),
                          np.hstack([zeros, a, b])])  # fmt: skip
    raise ValueError(f"body {body.name!r}: no outline for shape {body.shape!r}")


def _with_outline(lowered: dict[str, Any], body: BodyLike, color: int, gap: float
                  ) -> dict[str, Any]:  # fmt: skip
    """``lowered`` (a solid's set_object) with its outline ``gap`` [m] outside it as a
    child object, so the outline follows the body's pose and the body keeps one path."""
    material = g.LineBasicMaterial(color=color, opacity=1.0, transparent=False)
    outline = _polyline(g.LineSegments, outline_segments(body, gap), material)["object"]
    obj = lowered["object"]
    obj["geometries"].extend(outline["geometries"])
    obj["materials"].extend(outline["materials"])
    child = dict(outline["object"], name="outline")
    obj["object"].setdefault("children", []).append(child)
    return lowered


TRAIL_SUFFIX = "__trail"


def trails(
    runs: Mapping[str, Sequence[BodyLike]], colors: Mapping[str, Any] | None = None
) -> list[dict[str, Any]]:
    """What the page needs to draw the trail of every body marked ``trail``: the body's
    pose path (whose translation it records), the trail's own path (at the world frame,
    so it does not move with the body, but under the run, so it hides with it) and a
    ``set_object`` template of a two-point line in the run's colour ``colors[run]``
    (default: the body's own); the page replaces the template's positions with the
    recorded ones. Ghost runs get ghost trails."""
    out = []
    for index, (run, bodies) in enumerate(runs.items()):
        run_color = (colors or {}).get(run)
        for body in bodies:
            if not getattr(body, "trail", False):
                continue
            path = Path((ROOT, run, body.name + TRAIL_SUFFIX))
            stub = _TrailStub(body.name + TRAIL_SUFFIX, body.color, getattr(body, "opacity", 1.0))
            ghost = index > 0
            template = _line(
                stub,
                ghost,
                color=None if run_color is None else _color(run_color),
                opacity=(TRAIL_GHOST_OPACITY if ghost else 1.0) * stub.opacity,
            )
            template["path"] = path.lower()
            out.append({"body": body_path(run, body.name), "path": path.lower(),
                        "template": _plain(template)})  # fmt: skip
    return out


class _TrailStub:
    """A line body with two placeholder points: the shape of a trail's set_object."""

    shape = "line"
    size: Sequence[float] = ()
    points = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    def __init__(self, name: str, color: int, opacity: float) -> None:
        self.name, self.color, self.opacity = name, color, opacity


def _plain(value: Any) -> Any:
    """The lowered dict with every numpy value turned into Python (for orjson / JSON)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, bytes | bytearray):
        raise TypeError("a scene command holds bytes; it cannot go out as JSON")
    return value


def _solid(body: BodyLike, ghost: bool, color: int, outline: int | None, gap: float = OUTLINE_GAP
           ) -> dict[str, Any]:  # fmt: skip
    """``set_object`` of a box, cylinder or sphere in ``color``; a ghost's faces sit
    behind a solid face they coincide with; ``outline``: the colour of its edges ``gap``
    [m] outside it (None: none)."""
    opacity = _opacity(body, ghost)
    material = g.MeshLambertMaterial(
        color=color,
        opacity=opacity,
        # depthWrite off keeps a ghost from hiding the solid arm behind it.
        transparent=opacity < 1.0,
        depthWrite=opacity >= 1.0,
        **({"polygonOffset": True, "polygonOffsetFactor": GHOST_DEPTH_OFFSET,
            "polygonOffsetUnits": GHOST_DEPTH_OFFSET} if ghost else {}),
    )  # fmt: skip
    lowered = SetObject(_geometry(body), material).lower()
    return lowered if outline is None else _with_outline(lowered, body, outline, gap)


def scene_commands(
    runs: Mapping[str, Sequence[BodyLike]], colors: Mapping[str, Any] | None = None
) -> list[dict[str, Any]]:
    """Viewer commands that (re)build the scene for ``runs`` {run name: bodies}, each
    run in its colour ``colors[run]`` ("#rrggbb" or 0xRRGGBB; a run without one keeps
    the sims' own colours).

    The first run in ``runs`` is solid, the others are ghosts, outlined in their colour.
    Starts with a ``delete`` of the whole subtree, so sending it again after a reset is
    idempotent.
    """
    commands: list[dict[str, Any]] = [Delete(Path((ROOT,))).lower()]
    for index, (run, bodies) in enumerate(runs.items()):
        ghost = index > 0
        run_color = (colors or {}).get(run)
        for body in bodies:
            color = body_color(body, run_color)
            if body.shape == "line":
                lowered = _line(body, ghost, color=color)
            else:
                # A ghost's own parts are outlined in the run colour itself (a mass's
                # darker shade would read as a dark line); references and mechanics are
                # the same in every run and stay plain.
                outlined = ghost and run_color is not None and not (
                    is_reference(body) or is_mechanics(body)
                )
                lowered = _solid(body, ghost, color, _color(run_color) if outlined else None,
                                 gap=index * OUTLINE_GAP)  # fmt: skip
            lowered["path"] = Path((ROOT, run, body.name)).lower()
            commands.append(_plain(lowered))
    # The viewer's floor grid on a light ground. Its axes stay off: red, green and blue
    # arrows at the origin would read as three runs.
    commands.append(SetProperty("visible", True, Path(("Grid",))).lower())
    commands.append(SetProperty("visible", False, Path(("Axes",))).lower())
    for name, rgb in zip(("top_color", "bottom_color"), BACKGROUND, strict=True):
        commands.append(SetProperty(name, list(rgb), Path(("Background",))).lower())
    return commands


def pose_paths(run: str, bodies: Sequence[BodyLike]) -> list[str]:
    """Meshcat paths of ``bodies`` of ``run``, in the order of ``sim.body_poses()``."""
    return [body_path(run, body.name) for body in bodies]


def meshcat_poses(bodies: Sequence[BodyLike], poses: np.ndarray) -> np.ndarray:
    """(n, 4, 4) body poses in sim's convention -> the transforms meshcat needs: a
    cylinder's axis is its body's z (sim) but its object's y (meshcat), so its pose is
    followed by the +90 deg turn about x that maps y onto z. The one conversion from
    sim's geometry to meshcat's."""
    out = np.array(poses, dtype=np.float64)
    cylinders = [i for i, b in enumerate(bodies) if b.shape == "cylinder"]
    if cylinders:
        out[cylinders] = out[cylinders] @ Y_TO_Z
    return out


def column_major(poses: np.ndarray) -> np.ndarray:
    """(n, 4, 4) world transforms -> (n, 16) C-contiguous, each row column-major
    (three.js ``Matrix4.fromArray`` order, as meshcat's ``set_transform`` expects)."""
    poses = np.asarray(poses, dtype=np.float64)
    return np.ascontiguousarray(poses.transpose(0, 2, 1).reshape(poses.shape[0], 16))
