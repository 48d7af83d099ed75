"""Two-layer NN, jump-approximation bases and the Sec. 5.3 experiment."""

import math

import numpy as np
import pytest

from adaptlab.sim.approximators.jump_basis import (
    BASIS_IDS,
    MAX_JUMP_NODES,
    jump_activation,
    jump_layer,
    jump_layer_size,
    jump_slot,
)
from adaptlab.sim.approximators.jump_fit import paper_experiment
from adaptlab.sim.approximators.two_layer_nn import param_jacobian, predict


@pytest.mark.parametrize("kind", list(BASIS_IDS))
def test_jump_bases_are_zero_below_and_step_at_zero(kind):
    kid = BASIS_IDS[kind]
    for k in range(4):
        assert jump_activation(kid, k, -1e-9, False) == 0.0
    assert jump_activation(kid, 0, 0.0, False) == 1.0, "phi_0 is the right-continuous step"
    assert jump_activation(kid, 0, 0.0, True) == 0.0, "left-continuous (4.16) is 0 at 0"
    assert jump_activation(kid, 0, 1e-12, True) == 1.0


def test_jump_basis_formulas():
    z = 0.7
    assert jump_activation(BASIS_IDS["polynomial"], 3, z, False) == pytest.approx(z**3 / 6)
    assert jump_activation(BASIS_IDS["sigmoid_jump"], 2, z, False) == pytest.approx(
        (1 - math.exp(-z)) ** 2
    )
    assert jump_activation(BASIS_IDS["sigmoid_ratio"], 2, z, False) == pytest.approx(
        ((1 - math.exp(-z)) / (1 + math.exp(-z))) ** 2
    )
    assert jump_activation(BASIS_IDS["tanh"], 3, z, False) == pytest.approx(math.tanh(z) ** 3)


@pytest.mark.parametrize("kind", list(BASIS_IDS))
@pytest.mark.parametrize("two_sided,left", [(False, False), (True, False), (True, True)])
def test_jump_layer_equals_the_basis_slot_by_slot(kind, two_sided, left):
    kid = BASIS_IDS[kind]
    for qdot in ([0.3, -1.2], [0.0, 2.5], [-0.0, 1e-9]):
        phi = np.zeros(jump_layer_size(2))
        jump_layer(np.array(qdot), 4, True, two_sided, kid, left, phi)
        assert phi[0] == 1.0
        for j in range(2):
            for k in range(MAX_JUMP_NODES):
                for side, sign in ((0, 1.0), (1, -1.0)):
                    want = 0.0
                    if k < 4 and (side == 0 or two_sided):
                        want = jump_activation(kid, k, sign * qdot[j], left)
                    got = phi[jump_slot(j, side, k)]
                    assert got == pytest.approx(want, rel=1e-12, abs=1e-300), (kind, qdot, j, k)


def test_param_jacobian_matches_finite_differences():
    rng = np.random.default_rng(0)
    V, W, x = rng.normal(size=(4, 5)), rng.normal(size=(6, 2)), rng.normal(size=3)
    dW, dV = param_jacobian(x, V, W)
    h = 1e-6
    for a, b in [(0, 0), (3, 1), (5, 0)]:
        Wp = W.copy()
        Wp[a, b] += h
        fd = (predict(x, V, Wp) - predict(x, V, W))[0] / h
        np.testing.assert_allclose(dW[a, :, b], fd, atol=1e-6)
    for a, b in [(0, 0), (2, 4), (3, 2)]:
        Vp = V.copy()
        Vp[a, b] += h
        fd = (predict(x, Vp, W) - predict(x, V, W))[0] / h
        np.testing.assert_allclose(dV[a, b, :], fd, atol=1e-5)


def test_section_5_3_jump_nodes_cut_the_max_error_tenfold():
    out = paper_experiment(iterations=600)
    for case in ("sin_jump_at_-1", "line_jump_at_0"):
        std, aug = out[case]["standard"], out[case]["augmented"]
        assert aug["max_error"] * 10 <= std["max_error"], f"{case}: {std} vs {aug}"
        assert aug["rms_error"] < std["rms_error"]
