"""The 3D scene: every run in its legend colour, ghosts outlined, the view's own ground.

What is checked is what a student would see: a run's links are drawn in the colour its
legend and curves use; hardware (motors, wheels, pedestals) and references keep one
look in every run; a ghost run carries an outline just outside each of its links, so
two arms in the same place are still two; a trail is drawn in its run's colour.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from adaptlab.server import scene
from adaptlab.server.lesson import load_lesson
from adaptlab.server.page import RUN_COLORS, Page
from adaptlab.server.simulations import build_simulations
from adaptlab.sim.simulate import Body
from tests.conftest import LESSONS

LINK = Body("link", "box", (1.0, 0.1, 0.1), 0x3B82F6)
MASS = Body("mass", "sphere", (0.1,), 0x1E40AF)  # darker than mid: a shade of the run colour
MOTOR = Body("motor", "cylinder", (0.05, 0.2), 0x1F2937)
PEDESTAL = Body("pedestal", "box", (0.3, 0.3, 0.5), 0x555B66)
BEAM = Body("beam", "box", (0.12, 0.006, 0.05), 0xC0C7D1)  # light grey, yet the link itself
TARGET = Body("target", "sphere", (0.02,), 0x22C55E, opacity=0.5)
PATH = Body("path", "line", (), 0x1565C0, points=((0, 0, 0), (1, 0, 0), (1, 1, 0)))
TIP = Body("tip", "sphere", (0.03,), 0xF59E0B, trail=True)
BODIES = [LINK, MASS, MOTOR, PEDESTAL, BEAM, TARGET, PATH, TIP]
COLORS = {"first": "#1f77b4", "second": "#d62728"}


def _objects(commands: list[dict]) -> dict[str, dict]:
    return {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}


def test_each_run_takes_its_colour_on_its_links_and_keeps_hardware_and_references_neutral():
    objects = _objects(scene.scene_commands({"first": BODIES, "second": BODIES}, COLORS))
    for run, color in COLORS.items():
        run_color = int(color[1:], 16)

        def drawn(body: Body, run: str = run) -> int:
            return objects[f"/adaptlab/{run}/{body.name}"]["materials"][0]["color"]

        assert drawn(LINK) == drawn(BEAM) == drawn(TIP) == run_color, f"{run}: links not in {color}"
        r, g, b = (run_color >> 16) & 255, (run_color >> 8) & 255, run_color & 255
        shade = drawn(MASS)
        assert shade != run_color and shade == (
            round(r * scene.DARK_SHADE) << 16 | round(g * scene.DARK_SHADE) << 8
            | round(b * scene.DARK_SHADE)
        ), f"{run}: a dark part is not a darker shade of the run colour"  # fmt: skip
        assert (drawn(MOTOR), drawn(PEDESTAL)) == (MOTOR.color, PEDESTAL.color)
        assert drawn(TARGET) == drawn(PATH) == scene.REFERENCE_COLOR


def test_without_run_colours_the_bodies_keep_their_own():
    objects = _objects(scene.scene_commands({"first": BODIES}))
    for body in BODIES:
        assert objects[f"/adaptlab/first/{body.name}"]["materials"][0]["color"] == body.color


def test_a_ghost_is_outlined_in_its_run_colour_outside_its_body_and_yields_to_the_solid():
    objects = _objects(scene.scene_commands({"first": BODIES, "second": BODIES}, COLORS))
    for body in (LINK, BEAM, MASS, TIP):
        ghost = objects[f"/adaptlab/second/{body.name}"]
        (child,) = ghost["object"]["children"]
        assert child["type"] == "LineSegments"
        line_material = next(m for m in ghost["materials"] if m["uuid"] == child["material"])
        assert (line_material["color"], line_material["opacity"]) == (0xD62728, 1.0)
        fill = ghost["materials"][0]
        assert fill["polygonOffset"] and fill["polygonOffsetFactor"] > 0, (
            "a ghost's faces must sit behind the solid run's where both coincide"
        )
        assert "children" not in objects[f"/adaptlab/first/{body.name}"]["object"], (
            "the solid run needs no outline"
        )
    for body in (MOTOR, PEDESTAL, TARGET):
        assert "children" not in objects[f"/adaptlab/second/{body.name}"]["object"], body.name


def test_two_ghosts_in_the_same_place_have_outlines_apart():
    """Coincident outlines would show only the one drawn last: each ghost has its own gap."""
    objects = _objects(scene.scene_commands({r: [LINK] for r in ("a", "b", "c")}))
    assert all("children" not in o["object"] for o in objects.values()), "no colours, no outline"
    colors = {"a": "#1f77b4", "b": "#d62728", "c": "#2ca02c"}
    objects = _objects(scene.scene_commands({r: [LINK] for r in colors}, colors))
    reach = {}
    for run in ("b", "c"):
        obj = objects[f"/adaptlab/{run}/link"]
        (child,) = obj["object"]["children"]
        geometry = next(g for g in obj["geometries"] if g["uuid"] == child["geometry"])
        reach[run] = max(abs(x) for x in geometry["data"]["attributes"]["position"]["array"])
    assert reach["c"] - reach["b"] == pytest.approx(scene.OUTLINE_GAP, abs=1e-6)
    assert reach["b"] == pytest.approx(LINK.size[0] / 2 + scene.OUTLINE_GAP, abs=1e-6)


@pytest.mark.parametrize("body", [LINK, MOTOR, MASS], ids=lambda b: b.shape)
def test_an_outline_lies_the_gap_outside_its_body(body: Body):
    points = scene.outline_segments(body)
    assert points.shape[1] == 3 and len(points) % 2 == 0
    gap = scene.OUTLINE_GAP
    if body.shape == "box":
        assert len(points) == 24, "a box has 12 edges"
        half = np.asarray(body.size) / 2 + gap
        # every end point is a corner of the grown box
        np.testing.assert_allclose(np.abs(points), np.broadcast_to(half, points.shape))
    elif body.shape == "cylinder":  # meshcat's cylinder stands along y
        radius, half_height = body.size[0] + gap, body.size[1] / 2 + gap
        np.testing.assert_allclose(np.hypot(points[:, 0], points[:, 2]), radius)
        np.testing.assert_allclose(np.abs(points[:, 1]), half_height)
    else:
        np.testing.assert_allclose(np.linalg.norm(points, axis=1), body.size[0] + gap)


def test_trails_are_drawn_in_the_run_colour_a_ghost_trail_nearly_opaque():
    trails = {t["body"]: t for t in scene.trails({"first": BODIES, "second": BODIES}, COLORS)}
    first = trails["/adaptlab/first/tip"]["template"]["object"]["materials"][0]
    second = trails["/adaptlab/second/tip"]["template"]["object"]["materials"][0]
    assert (first["color"], first["opacity"]) == (0x1F77B4, 1.0)
    assert (second["color"], second["opacity"]) == (0xD62728, scene.TRAIL_GHOST_OPACITY)
    assert trails["/adaptlab/second/tip"]["path"].startswith("/adaptlab/second/"), (
        "a trail lives under its run, so hiding the run hides it"
    )


def test_the_view_has_a_light_ground_and_no_rgb_axes():
    commands = scene.scene_commands({"first": BODIES}, COLORS)
    props = {
        (c["path"], c["property"]): c["value"] for c in commands if c["type"] == "set_property"
    }
    assert props[("/Axes", "visible")] is False, "red/green/blue axes would read as runs"
    assert props[("/Grid", "visible")] is True
    top, bottom = props[("/Background", "top_color")], props[("/Background", "bottom_color")]
    assert min(top) > 0.9 and min(bottom) > 0.7, "the ground must be light for dark paths"


def test_the_page_scene_draws_every_run_in_its_legend_colour():
    lesson = load_lesson(LESSONS / "p000_pid.yaml")
    sims = build_simulations(lesson.experiment, lesson.runs)
    page = Page("p000_pid", lesson, sims)
    message = page.scene()
    objects = _objects(message["commands"])
    trails = {t["body"]: t for t in message["trails"]}
    for index, run in enumerate(page.runs):
        assert run.color == RUN_COLORS[index]
        legend = int(run.color[1:], 16)
        for link in ("link1", "link2"):
            assert objects[f"/adaptlab/{run.name}/{link}"]["materials"][0]["color"] == legend
        trail = trails[f"/adaptlab/{run.name}/mass2"]["template"]["object"]["materials"][0]
        assert trail["color"] == legend, f"{run.name}'s trail is not in its legend colour"


def test_the_flexible_link_bends_visibly_at_the_default_exaggeration():
    """Paper 002's beam bends by a few mm at the tip; the view draws the bending
    ``view.exaggeration`` times. At the default, the drawn tip must leave the hub's line
    by at least 5 % of the beam's length for most of the 0.05 sin(pi t) run of the
    lesson (measured after the first second): 10 times gave ~3 %, a bow of ~4 px."""
    lesson = load_lesson(LESSONS / "p002_pd_pid_nn.yaml")
    sims = build_simulations(lesson.experiment, lesson.runs)
    for run, sim in sims.items():
        assert sim.get("view.exaggeration") == 25.0, "the lesson should show the default"
        names = [b.name for b in sim.bodies]
        hub, tip = names.index("hub"), names.index("tip")
        length = sim.plant.length
        offsets = []
        for _ in range(int(round(4.0 / sim.dt)) // 20):
            sim.step(20)
            assert sim.diverged is None, f"{run} diverged: {sim.diverged}"
            if sim.t < 1.0:
                continue
            poses = sim.body_poses()
            local = poses[hub, :3, :3].T @ (poses[tip, :3, 3] - poses[hub, :3, 3])
            offsets.append(abs(local[1]) / length)
        median = float(np.median(offsets))
        assert median >= 0.05, (
            f"{run}: the drawn tip leaves the hub's line by {100 * median:.1f} % of the "
            "beam's length (median over 1-4 s); the bending does not show"
        )
        assert math.isfinite(median) and median < 0.5, f"{run}: drawn bending absurd ({median})"
