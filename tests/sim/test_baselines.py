"""The compiled kernel against its plain numpy twin (same equations, same scheme)."""

import numpy as np
import pytest

from adaptlab.sim.simulate import run
from adaptlab.sim.systems.arm_friction import ArmFrictionSimulation
from adaptlab.sim.systems.arm_friction_numpy import run_numpy_loop


@pytest.mark.parametrize("kind,nodes", [("pd", 0), ("nn", 0), ("nn", 3)])
def test_compiled_kernel_matches_numpy_loop(kind, nodes):
    def make():
        values = {"controller.jump_nodes": nodes, "controller.fast_bias": nodes > 0}
        return ArmFrictionSimulation(kind, controller=kind, values=values if kind == "nn" else {})

    q_fast = run(make(), 1.5).signals["q"]
    q_ref = run_numpy_loop(make(), 1.5)
    np.testing.assert_allclose(q_fast, q_ref, atol=1e-9, err_msg=f"{kind}/{nodes} nodes")
