"""Constants shared by the server tests."""

from pathlib import Path
from typing import Any

from server.settings import Settings

FIXTURE_LESSON = Path(__file__).parent / "lessons" / "arm_test.yaml"
"""A lesson written for these tests: every widget kind, three runs, e-modification off."""
LESSON_ID = FIXTURE_LESSON.stem


def make_settings(lessons_dir: Path, **overrides: Any) -> Settings:
    """Test-sized settings: 50 Hz frames keep the waits short."""
    values: dict[str, Any] = {"lessons_dir": lessons_dir, "frame_hz": 50.0, "plot_hz": 100.0}
    values.update(overrides)
    return Settings(**values)
