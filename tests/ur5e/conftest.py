"""Shared fixture of the UR5e tests: the shared arm-only plant, its model instance and a
Context of the module's own."""

import pytest

from drake_duallqr.ur5e.plant import arm_plant


@pytest.fixture(scope="module")
def arm():
    """``(plant, instance, context)``: ``arm_plant()``, its ``ur5e`` instance, a Context."""
    plant = arm_plant()
    return plant, plant.GetModelInstanceByName("ur5e"), plant.CreateDefaultContext()
