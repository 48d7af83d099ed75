"""Shared fixtures: paths of the repository."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LESSONS = ROOT / "lessons"


@pytest.fixture(scope="session")
def lessons_dir() -> Path:
    return LESSONS
