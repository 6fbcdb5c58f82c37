"""The servoJ step-response figure's numbers: the centroid delay (closed form on a first
order lag), the model's 34 ms, the simulated arm within a plant step of it."""

import numpy as np
import pytest

from drake_duallqr.experiments.servoj_step import arm_step_response, centroid_delay, model_step_response
from drake_duallqr.ur5e.servoj import servoj_delay


def test_centroid_delay_of_a_first_order_lag_is_its_time_constant():
    t = np.linspace(0.0, 1.0, 100001)
    assert centroid_delay(t, 1.0 - np.exp(-t / 0.03)) == pytest.approx(0.03, rel=1e-6)
    assert centroid_delay(t, np.ones_like(t)) == 0.0


def test_the_model_and_the_arm_behind_it_delay_by_34_ms():
    t, y = model_step_response()
    assert centroid_delay(t, y) == pytest.approx(servoj_delay(), abs=2e-4)
    t, y = arm_step_response(servoj=True)
    assert centroid_delay(t, y) == pytest.approx(
        servoj_delay(), abs=1.0 / 1200.0 + 2e-4
    )  # the filter takes the IK output one step later
    assert y.max() < 1.01
