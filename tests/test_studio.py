"""The instructor's studio on a real viser server: parameters, stepping, saving (who may
drive it: tests/test_studio_security.py)."""

import socket
import time

import numpy as np
import pytest
import yaml

from adaptlab.server.lesson import load_lesson
from adaptlab.server.simulations import build_simulations
from adaptlab.server.studio import Studio, lesson_key_of
from tests.conftest import LESSONS


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def studio(tmp_path):
    st = Studio(LESSONS / "p000_jump_nodes.yaml", port=_free_port(), lessons_dir=tmp_path)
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
    assert "Saved" in studio.save("saved.yaml")
    lesson = load_lesson(target)
    aug = lesson.experiment.controllers["augmented_nn"]
    assert (aug.jump_nodes, aug.E) == (2, 50.0)
    assert lesson.experiment.friction.joint2.alpha0 == 30.0
    assert yaml.safe_load(target.read_text())["title"] == studio.lesson.title


def _changed_value(control, current):
    """A value of ``control`` different from ``current`` that the page would allow."""
    if control.widget == "toggle":
        return not current
    if control.widget == "select":
        return next(o.value for o in control.options if o.value != current)
    target = control.max if float(np.mean(current)) != control.max else control.min
    return [target] * len(current) if isinstance(current, (list, np.ndarray)) else target


@pytest.mark.parametrize("path", sorted(LESSONS.glob("*.yaml")), ids=lambda p: p.stem)
def test_studio_saves_every_control_of_every_lesson(path, tmp_path):
    """What the instructor changes in the studio, the saved lesson holds: each control of
    the lesson, changed to another allowed value, is in the saved file and in the
    simulation built from it."""
    st = Studio(path, port=_free_port(), lessons_dir=tmp_path)
    try:
        expected = []
        for c in st.lesson.controls:
            for run in [c.target] if c.target else st.lesson.runs:
                if c.path not in st.sims[run].parameters():
                    continue
                value = _changed_value(c, st.sims[run].get(c.path))
                message = st.set(run, c.path, value)
                assert not message.startswith("**Not applied"), f"{c.id} on {run}: {message}"
                expected.append((run, c.path, value))
        assert expected, f"{path.stem}: no control changed"
        target = tmp_path / "saved.yaml"
        message = st.save("saved.yaml")
        assert message.startswith("Saved"), message
    finally:
        st.stop()
    sims = build_simulations(load_lesson(target).experiment)
    for run, param, value in expected:
        got = sims[run].get(param)
        assert np.allclose(got, value) if not isinstance(value, (str, bool)) else got == value, (
            f"{path.stem}: {run} {param} saved as {got}, expected {value}"
        )
