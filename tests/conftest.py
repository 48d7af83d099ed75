"""Shared fixtures: paths of the repository; every server a test starts keeps its data
(database, cookie key) in a temporary directory, never in the user's own."""

import os
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LESSONS = ROOT / "lessons"

# Before any Settings() is built, and inherited by the servers tests start as processes.
os.environ.setdefault("ADAPTLAB_DATA_DIR", tempfile.mkdtemp(prefix="adaptlab-test-data-"))


@pytest.fixture(scope="session")
def lessons_dir() -> Path:
    return LESSONS
