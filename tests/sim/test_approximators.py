"""Two-layer NN, jump-approximation bases and the Sec. 5.3 experiment."""

import math

import numpy as np
import pytest

from sim.approximators.jump_basis import BASIS_IDS, jump_activation
from sim.approximators.jump_fit import paper_experiment
from sim.approximators.two_layer_nn import param_jacobian, predict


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
