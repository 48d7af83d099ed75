"""Golden rollouts: the first 2 s of every lesson and controller agree with the
recorded ones to 1e-12 (relative to each signal's scale). Regenerate with
``python -m tests.golden.make_golden`` only in a commit that says why."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.golden.make_golden import GOLDEN, rollouts

RTOL = 1e-12


@pytest.fixture(scope="module")
def current():
    return rollouts()


@pytest.fixture(scope="module")
def recorded():
    return json.loads(GOLDEN.read_text())


def test_same_lessons_and_controllers(current, recorded):
    assert {k: sorted(v) for k, v in current.items()} == {
        k: sorted(v) for k, v in recorded.items()
    }


def test_rollouts_unchanged(current, recorded):
    bad = []
    for lesson, runs in recorded.items():
        for run, signals in runs.items():
            now = current.get(lesson, {}).get(run, {})
            for sig, want in signals.items():
                got = now.get(sig)
                if got is None:
                    bad.append(f"{lesson}/{run}: signal {sig} is gone")
                    continue
                want_a, got_a = np.asarray(want), np.asarray(got)
                if want_a.shape != got_a.shape:
                    bad.append(f"{lesson}/{run}/{sig}: shape {got_a.shape} != {want_a.shape}")
                    continue
                scale = max(1.0, float(np.max(np.abs(want_a), initial=0.0)))
                err = float(np.max(np.abs(got_a - want_a), initial=0.0))
                if err > RTOL * scale:
                    bad.append(f"{lesson}/{run}/{sig}: differs by {err:.3g} (scale {scale:.3g})")
            extra = sorted(set(now) - set(signals))
            if extra:
                bad.append(f"{lesson}/{run}: new signals {extra} (regenerate and say why)")
    assert not bad, "golden rollouts changed:\n" + "\n".join(bad)
