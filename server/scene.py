"""meshcat viewer commands for the 3D view of a session.

The browser runs the meshcat viewer bundle (served from the installed ``meshcat``
package) and feeds it the commands built here over the lesson websocket: one
``set_object`` per body, once, then per frame only 16 floats per body.

Scene tree: ``/adaptlab/<run>/<body>``. The first run is drawn solid; the others
("ghosts") are semi-transparent so a comparison reads as one arm shadowed by others.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import meshcat.geometry as g
import numpy as np
from meshcat.commands import Delete, SetObject, SetProperty
from meshcat.path import Path

from sim.linalg import Y_TO_Z

ROOT = "adaptlab"
GHOST_OPACITY = 0.35
"""Opacity of every run but the first: enough to follow, not enough to hide the first."""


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


def _line(body: BodyLike, ghost: bool) -> dict[str, Any]:
    """``set_object`` of a polyline. meshcat packs vertex arrays as msgpack binary, which
    JSON cannot carry; three.js' loader also takes a plain list, so the packed array is
    replaced by the same float32 numbers as a list."""
    points = np.asarray(getattr(body, "points", ()), dtype=np.float32).reshape(-1, 3)
    geometry = g.PointsGeometry(points.T)
    material = g.LineBasicMaterial(
        color=_color(body.color),
        opacity=_opacity(body, ghost),
        transparent=ghost or _opacity(body, False) < 1.0,
    )
    lowered = SetObject(g.Line(geometry, material)).lower()
    for geometry_data in lowered["object"]["geometries"]:
        position = geometry_data["data"]["attributes"]["position"]
        position["array"] = [float(x) for x in points.ravel()]
    return lowered


TRAIL_SUFFIX = "__trail"


def trails(runs: Mapping[str, Sequence[BodyLike]]) -> list[dict[str, Any]]:
    """What the page needs to draw the trail of every body marked ``trail``: the body's
    pose path (whose translation it records), the trail's own path (at the world frame,
    so it does not move with the body) and a ``set_object`` template of a two-point
    line in the body's colour; the page replaces the template's positions with the
    recorded ones. Ghost runs get ghost trails."""
    out = []
    for index, (run, bodies) in enumerate(runs.items()):
        for body in bodies:
            if not getattr(body, "trail", False):
                continue
            path = Path((ROOT, run, body.name + TRAIL_SUFFIX))
            stub = _TrailStub(body.name + TRAIL_SUFFIX, body.color, getattr(body, "opacity", 1.0))
            template = _line(stub, ghost=index > 0)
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


def _opacity(body: BodyLike, ghost: bool) -> float:
    own = float(getattr(body, "opacity", 1.0) or 1.0)
    return own * GHOST_OPACITY if ghost else own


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


def scene_commands(runs: Mapping[str, Sequence[BodyLike]]) -> list[dict[str, Any]]:
    """Viewer commands that (re)build the scene for ``runs`` {run name: bodies}.

    The first run in ``runs`` is solid, the others are ghosts. Starts with a
    ``delete`` of the whole subtree, so sending it again after a reset is idempotent.
    """
    commands: list[dict[str, Any]] = [Delete(Path((ROOT,))).lower()]
    for index, (run, bodies) in enumerate(runs.items()):
        ghost = index > 0
        for body in bodies:
            path = Path((ROOT, run, body.name))
            if body.shape == "line":
                lowered = _line(body, ghost)
                lowered["path"] = path.lower()
            else:
                opacity = _opacity(body, ghost)
                material = g.MeshLambertMaterial(
                    color=_color(body.color),
                    opacity=opacity,
                    # depthWrite off keeps a ghost from hiding the solid arm behind it.
                    transparent=opacity < 1.0,
                    depthWrite=opacity >= 1.0,
                )
                lowered = SetObject(_geometry(body), material, path).lower()
            commands.append(_plain(lowered))
    # The viewer ships with a floor grid and axes; make sure both are on.
    commands.append(SetProperty("visible", True, Path(("Grid",))).lower())
    commands.append(SetProperty("visible", True, Path(("Axes",))).lower())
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
