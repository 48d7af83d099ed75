"""Trails: the scene message tells the page which bodies leave a path and how to draw it."""

import json

from adaptlab.server import scene
from adaptlab.server.lesson import load_lesson
from adaptlab.server.simulations import build_simulations
from tests.conftest import LESSONS


def test_every_moving_robot_of_papers_001_to_004_has_a_trail_template():
    for lesson_file in ("p001_race", "p002_pd_pid_nn", "p003_load_arrives", "p004_push"):
        lesson = load_lesson(LESSONS / f"{lesson_file}.yaml")
        sims = build_simulations(lesson.experiment, lesson.runs)
        trails = scene.trails({run: sim.bodies for run, sim in sims.items()})
        assert len(trails) == len(sims), f"{lesson_file}: one trail per run"
        for trail in trails:
            json.dumps(trail)  # plain JSON, as the page receives it
            assert trail["path"] != trail["body"], "the trail is not a child of the moving body"
            template = trail["template"]
            assert template["type"] == "set_object" and template["path"] == trail["path"]
            position = template["object"]["geometries"][0]["data"]["attributes"]["position"]
            assert position["itemSize"] == 3 and len(position["array"]) == 6
