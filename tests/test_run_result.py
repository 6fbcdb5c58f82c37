"""RunResult.explain_status: one line saying why a run did not end ok, from its log."""

import numpy as np

from drake_duallqr.protocol import START_Q
from drake_duallqr.run_result import STUCK_POSITION_M, RunResult, explain_status
from drake_duallqr.scenario import Run, preset
from drake_duallqr.ur5e import constants as U


def _result(status, lag_m=0.0, q=None, metrics=None):
    t = np.arange(0.0, 2.0, 1.0 / 30.0)
    n = len(t)
    x_WE = np.zeros((n, 6))
    desired = x_WE.copy()
    desired[n // 2 :, 0] = lag_m  # the tool falls behind from t = 1 s on
    q = np.tile(START_Q, (n, 1)) if q is None else q
    metrics = {"ik_error_max_m": lag_m, "held_steps": 0} if metrics is None else metrics
    zeros = np.zeros((n, 6))
    return RunResult(preset("paper"), Run(), t, x_WE, zeros, zeros, desired, zeros, zeros, metrics, status, 0.0, q=q)


def test_an_ok_run_needs_no_explanation():
    assert explain_status(_result("ok")) == ""


def test_ik_stuck_says_when_by_how_much_and_what_to_try():
    line = explain_status(_result("ik_stuck", lag_m=0.034))  # from t = 1 s; 1.10 s is the first settled sample (6 Hz)
    assert line.startswith(
        "ik_stuck: the tool first fell more than 2 cm behind its command at t = 1.10 s (at most 3.4 cm)"
    )
    assert "no joint at a limit" in line and "try a larger rho" in line and "\n" not in line
    assert STUCK_POSITION_M == 0.02


def test_ik_stuck_names_the_joint_at_its_limit_or_near_a_singular_configuration():
    t = np.arange(0.0, 2.0, 1.0 / 30.0)
    q = np.tile(START_Q, (len(t), 1))
    q[:, 3] = -(U.UR5E_POSITION_LIMIT - 0.01)  # wrist 1 at its position limit
    assert "wrist 1 at its position limit" in explain_status(_result("ik_stuck", 0.05, q))
    q = np.tile(START_Q, (len(t), 1))
    q[:, 0] = 0.99 * U.UR5E_VELOCITY_LIMIT * t  # the shoulder turning at its speed limit
    q[:, 1] = 0.99 * U.UR5E_VELOCITY_LIMIT * t
    assert "shoulder pan and shoulder lift at their speed limits" in explain_status(_result("ik_stuck", 0.05, q))
    q = np.tile(START_Q, (len(t), 1))
    q[:, 4] = 0.02  # wrist 2 near 0: the wrist singularity
    assert "the wrist near a singular configuration" in explain_status(_result("ik_stuck", 0.05, q))


def test_other_statuses_explain_themselves():
    assert explain_status(_result("nan")).startswith("nan: the tool pose or the command became NaN")
    held = _result("target_nan", metrics={"held_steps": 3})
    assert (
        explain_status(held)
        == "target_nan: the target pose was not finite at 3 control steps; the arm held its last command there"
    )
