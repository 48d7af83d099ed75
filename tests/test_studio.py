"""The instructor's studio on a real viser server: parameters, stepping, saving."""

import socket
import time

import pytest
import yaml

from server.lesson import load_lesson
from server.studio import Studio, lesson_key_of
from tests.conftest import LESSONS


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def studio():
    st = Studio(LESSONS / "p000_jump_nodes.yaml", port=_free_port())
    st.start()
    yield st
    st.stop()


def test_key_mapping():
    assert lesson_key_of("controller.E", "aug") == ["experiment", "controllers", "aug", "E"]
    assert lesson_key_of("friction.joint1.alpha0", "aug") == [
        "experiment", "friction", "joint1", "alpha0"]


def test_studio_steps_applies_and_saves(studio, tmp_path):
    studio.toggle_play()
    deadline = time.monotonic() + 20.0  # generous: the machine may be busy
    while studio.sims["augmented_nn"].t <= 0.1 and time.monotonic() < deadline:
        time.sleep(0.05)
    t = studio.sims["augmented_nn"].t
    assert t > 0.1, f"the studio should be simulating in real time, t = {t}"
    assert "Not applied" in studio.set("augmented_nn", "controller.jump_nodes", 42)
    assert "jump_nodes" in studio.set("augmented_nn", "controller.jump_nodes", 2)
    studio.set("augmented_nn", "controller.E", 50.0)
    studio.set("standard_nn", "friction.joint2.alpha0", 30.0)
    target = tmp_path / "saved.yaml"
    assert "Saved" in studio.save(target)
    lesson = load_lesson(target)
    aug = lesson.experiment.controllers["augmented_nn"]
    assert (aug.jump_nodes, aug.E) == (2, 50.0)
    assert lesson.experiment.friction.joint2.alpha0 == 30.0
    assert yaml.safe_load(target.read_text())["title"] == studio.lesson.title
