"""The lesson side of each system (``experiment.system`` in a lesson): one module per
system with its pydantic experiment model and its builder.

Each module defines a pydantic experiment model whose ``system`` field is a Literal
and whose ``controllers`` is a mapping name -> controller spec (defaults, ranges and
descriptions from the system's parameter table, sim/parameters.py), plus
``build(experiment, name) -> sim.simulate.Simulation``.  To add a paper, write its
module and add one line to ``SYSTEMS``; its model page, with the sources of the table's
values, is ``docs/models/pNNN_<name>.md`` (the index: docs/models/README.md).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Annotated, Any, Union

from pydantic import Field

from adaptlab.server.systems import (
    dd_arm,
    flexible_link,
    mobile_manipulator,
    two_link_arm,
    unicycle,
)
from adaptlab.sim.simulate import Simulation

#: experiment model -> builder; the model's `system` Literal is the key in lesson files.
SYSTEMS: dict[type, Callable[[Any, str], Simulation]] = {
    two_link_arm.ArmExperiment: two_link_arm.build,
    flexible_link.FlexibleLinkExperiment: flexible_link.build,
    unicycle.UnicycleExperiment: unicycle.build,
    dd_arm.DDArmExperiment: dd_arm.build,
    mobile_manipulator.MobileManipulatorExperiment: mobile_manipulator.build,
}

if TYPE_CHECKING:  # the union is built at run time from SYSTEMS
    Experiment = Any
else:
    Experiment = Annotated[Union[tuple(SYSTEMS)], Field(discriminator="system")]  # noqa: UP007
