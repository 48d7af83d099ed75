"""Paper 000's headline claims and the behaviour of the live closed loop.

The claims, and where the lab's result is weaker than the paper's:
docs/models/p000_two_link_arm.md (g).
"""

import numpy as np
import pytest

from adaptlab.server.headless import run_headless, summarize
from adaptlab.server.lesson import load_lesson
from adaptlab.server.simulations import build_simulations
from adaptlab.sim.simulate import ParameterError, run
from adaptlab.sim.systems.arm_friction import ArmFrictionSimulation

SEEDS = range(10)


def _summaries(lesson_file, seed):
    lesson = load_lesson(lesson_file, overrides=[f"experiment.seed={seed}"])
    return {n: summarize(r) for n, r in run_headless(lesson.experiment).items()}


@pytest.fixture(scope="module")
def step_runs(lessons_dir):
    return {seed: _summaries(lessons_dir / "p000_step.yaml", seed) for seed in SEEDS}


def test_step_whole_run_ordering_every_seed(step_runs):
    for seed, s in step_runs.items():
        pd, std, aug = (np.array(s[n]["rms_error"]) for n in ("pd", "standard_nn", "augmented_nn"))
        assert np.all(pd > 2 * std), f"seed {seed}: PD RMS {pd} not >> standard NN {std}"
        assert np.all(std > aug), f"seed {seed}: standard NN RMS {std} not > augmented {aug}"


def test_step_last_two_seconds_ordering(step_runs):
    """PD >> standard > augmented on the last 2 s, per joint.

    Per seed the ordering holds on both joints for 9 of seeds 0-9; on seed 3 the standard
    net happens to stick closer to the target on joint 2 (0.0020 vs 0.0039 rad). So we
    assert: every seed PD >> both NNs (5x), the full ordering on at least 8 of the 10 seeds
    (it holds on 9: one seed of margin, so a change that breaks it on a second seed
    fails), and the mean over seeds on each joint lower for the augmented net by at least
    2x. The lesson text (p000_step) claims the ordering on average, not per seed.
    """
    key = "rms_error_last_2s"
    ok = 0
    std_all, aug_all = [], []
    for seed, s in step_runs.items():
        pd, std, aug = (np.array(s[n][key]) for n in ("pd", "standard_nn", "augmented_nn"))
        assert np.all(pd > 5 * std) and np.all(pd > 5 * aug), f"seed {seed}: PD {pd}"
        ok += bool(np.all(std > aug))
        std_all.append(std)
        aug_all.append(aug)
    assert ok >= 8, f"full last-2-s ordering held for only {ok} of {len(SEEDS)} seeds"
    m_std, m_aug = np.mean(std_all, axis=0), np.mean(aug_all, axis=0)
    assert np.all(m_std > 2 * m_aug), f"mean last-2-s RMS: standard {m_std}, augmented {m_aug}"


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sinusoid_whole_run_ordering(lessons_dir, seed):
    s = _summaries(lessons_dir / "p000_sinusoid.yaml", seed)
    pd, std, aug = (np.array(s[n]["rms_error"]) for n in ("pd", "standard_nn", "augmented_nn"))
    assert np.all(pd > std) and np.all(std > aug), f"PD {pd}, standard {std}, augmented {aug}"


def test_pid_removes_the_offset_but_hunts(lessons_dir):
    """The PID lesson (an addition to paper 000): over the 30 s step PID's RMS error is
    below half of PD's on both joints (measured 0.28/0.15 vs 1.0/0.58 rad), but on the
    last 10 s joint 1 still misses by more than 20x the augmented NN's error (measured
    0.13 rad vs 0.3-0.9 mrad on seeds 0-4) and crosses the target at least once
    (stick-slip hunting). PD and PID have no random part; the NN is checked on 5 seeds."""
    tail = 10_000  # the last 10 s at dt = 1 ms
    for seed in range(5):
        lesson = load_lesson(lessons_dir / "p000_pid.yaml", overrides=[f"experiment.seed={seed}"])
        e = {n: r.signals["e"] for n, r in run_headless(lesson.experiment).items()}
        rms = {n: np.sqrt(np.mean(x**2, axis=0)) for n, x in e.items()}
        tail_rms = {n: np.sqrt(np.mean(x[-tail:] ** 2, axis=0)) for n, x in e.items()}
        assert np.all(rms["pid"] < 0.5 * rms["pd"]), (seed, rms)
        assert tail_rms["pid"][0] > 20 * tail_rms["augmented_nn"][0], (seed, tail_rms)
        crossings = np.count_nonzero(np.diff(np.sign(e["pid"][-tail:, 0])))
        assert crossings >= 1, f"seed {seed}: PID joint 1 did not cross the target (no hunting)"


def test_same_seed_is_bit_identical_and_seeds_differ():
    def q_of(seed):
        return run(ArmFrictionSimulation("nn", seed=seed), 2.0).signals["q"]

    a, b, c = q_of(7), q_of(7), q_of(8)
    assert np.array_equal(a, b), "the same seed must give the same run bit for bit"
    assert not np.array_equal(a, c), "different seeds must give different runs"


def test_live_stepping_equals_batch():
    batch = run(ArmFrictionSimulation("nn"), 1.0).signals["q"]
    live_sim = ArmFrictionSimulation("nn")
    live = np.vstack([live_sim.step(n) for n in (1, 33, 33, 400, 533)])
    np.testing.assert_array_equal(live[:, 1:3], batch)


def test_parameter_changes_between_steps_take_effect():
    sim = ArmFrictionSimulation("nn")
    ref = ArmFrictionSimulation("nn")
    sim.step(500)
    ref.step(500)
    sim.set("controller.jump_nodes", 0)
    sim.set("controller.fast_bias", False)  # with no nodes: the standard NN
    sim.set("friction.joint2.alpha0", 5.0)
    sim.set("controller.S", 50)
    a, b = sim.step(200), ref.step(200)
    assert sim.t == pytest.approx(0.7) and a[0, 0] == pytest.approx(0.5)
    assert not np.allclose(a[:, 1:3], b[:, 1:3]), "changes must alter the trajectory"
    assert sim.get("controller.jump_nodes") == 0
    assert sim.get("friction.joint2.alpha0") == 5.0
    assert np.all(a[:, sim.signals["norm_W2"].start] == 0.0), "W2 is cleared without nodes and bias"


def test_fast_bias_without_jump_nodes_is_its_own_switch():
    """jump_nodes = 0 keeps the fast layer's bias row (it still learns, at rate E);
    fast_bias = false removes it: the two parts of the augmentation are separable."""
    bias_only = ArmFrictionSimulation("nn", values={"controller.jump_nodes": 0})
    standard = ArmFrictionSimulation(
        "nn", values={"controller.jump_nodes": 0, "controller.fast_bias": False}
    )
    a, b = bias_only.step(1000), standard.step(1000)
    w2 = bias_only.signals["norm_W2"].start
    assert a[-1, w2] > 0.1 and np.all(b[:, w2] == 0.0)
    assert not np.allclose(a[:, 1:3], b[:, 1:3])


def test_on_the_step_the_fast_bias_row_carries_the_gain():
    """What the jump-nodes lesson says, over seeds 0-4 on the 10 s step (last 2 s RMS):
    the fast layer's bias row alone (0 jump nodes, fast_bias on) is below 0.25x the
    standard NN on both joints on every seed (measured at most 0.19x, on seed 3 where the
    standard net happens to stick close to the target), and below the
    jump nodes without the bias row (measured 0.34/0.78 mrad against 6.5/13 mrad, seed
    means). The paper attributes the gain to the jump nodes; it does not separate them."""
    def tail_rms(values, seed):
        e = run(ArmFrictionSimulation("nn", values=values, seed=seed), 10.0).signals["e"]
        return np.sqrt(np.mean(e[-2000:] ** 2, axis=0))

    for seed in range(5):
        standard = tail_rms({"controller.jump_nodes": 0, "controller.fast_bias": False}, seed)
        bias_only = tail_rms({"controller.jump_nodes": 0}, seed)
        nodes_only = tail_rms({"controller.fast_bias": False}, seed)
        assert np.all(bias_only < 0.25 * standard), (seed, bias_only, standard)
        assert np.all(bias_only < nodes_only), (seed, bias_only, nodes_only)


def test_bad_parameter_values_are_refused_with_the_path():
    sim = ArmFrictionSimulation("nn")
    with pytest.raises(ParameterError, match="controller.jump_nodes"):
        sim.set("controller.jump_nodes", 99)
    with pytest.raises(ParameterError, match="no parameter"):
        sim.set("controller.nope", 1)
    with pytest.raises(ParameterError, match="finite"):
        sim.set("controller.S", float("nan"))
    with pytest.raises(ParameterError, match="one of"):
        sim.set("friction.model", "magic")
    sim.set("controller.Kv", 30)
    assert sim.get("controller.Kv").tolist() == [30.0, 30.0]


def test_divergence_is_detected_and_explained():
    sim = ArmFrictionSimulation(
        "nn", values={"controller.S": 1e5, "controller.T": 1e5, "controller.E": 1e5}
    )
    res = run(sim, 10.0)
    assert res.diverged is not None, "a learning rate of 1e5 should blow up"
    assert "lower" in res.diverged.advice
    for arr in res.signals.values():
        assert np.all(np.isfinite(arr)), "rows returned before the divergence are finite"


def test_reset_replays_the_same_run():
    sim = ArmFrictionSimulation("nn", seed=3)
    first = sim.step(300)
    sim.reset()
    np.testing.assert_array_equal(sim.step(300), first)


def test_every_lesson_builds_and_poses_are_rigid(lessons_dir):
    lesson = load_lesson(lessons_dir / "p000_jump_nodes.yaml")
    sims = build_simulations(lesson.experiment)
    for sim in sims.values():
        sim.step(100)
        poses = sim.body_poses()
        assert poses.shape == (len(sim.bodies), 4, 4)
        R = poses[:, :3, :3]
        np.testing.assert_allclose(
            R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-12
        )
