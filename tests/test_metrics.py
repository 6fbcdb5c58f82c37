"""Closed-form checks of drake_duallqr.metrics."""

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drake_duallqr.metrics import (
    LIMITS,
    RunMetrics,
    accurate_mask,
    compute_metrics,
    final_approach_accuracy,
    final_approach_mask,
    path_distance,
    time_to_grasp,
)
from drake_duallqr.poses import compose_pose, relative_pose


def poses_with_y(y):
    """(n, 6) poses at the target origin except for the given y."""
    x = np.zeros((len(y), 6))
    x[:, 1] = y
    return x


# --- final approach -------------------------------------------------------------------


def test_final_approach_is_last_stretch_only():
    y = [0.3, 0.04, 0.02, 0.2, 0.1, 0.04, 0.01, 0.0, -0.01, 0.2]
    expected = [0, 0, 0, 0, 0, 1, 1, 1, 1, 0]
    np.testing.assert_array_equal(final_approach_mask(poses_with_y(y)), np.array(expected, bool))


def test_final_approach_reaching_the_end_and_start():
    np.testing.assert_array_equal(final_approach_mask(poses_with_y([0.1, 0.01, 0.0])), [0, 1, 1])
    np.testing.assert_array_equal(final_approach_mask(poses_with_y([0.0, 0.01, 0.1])), [1, 1, 0])
    np.testing.assert_array_equal(final_approach_mask(poses_with_y([0.0, -0.01])), [1, 1])


def test_never_close_gives_empty_final_approach_and_zero_accuracy():
    x = poses_with_y([0.5, 0.3, 0.1, 0.06])
    assert not final_approach_mask(x).any()
    assert final_approach_accuracy(x) == (0.0, 0)


def test_boundary_y_is_outside():
    y = [0.1, 0.05, -0.05, 0.049999, 0.05]
    np.testing.assert_array_equal(final_approach_mask(poses_with_y(y)), [0, 0, 0, 1, 0])
    assert final_approach_accuracy(poses_with_y([0.05, -0.05])) == (0.0, 0)


# --- accuracy -------------------------------------------------------------------------


def test_accuracy_known_counts():
    # 2 far samples (inaccurate, outside the approach) then 10 in the final approach,
    # 3 of which violate one limit each.
    x = poses_with_y([0.3, 0.2] + [0.01] * 10)
    x[0, 0] = 1.0
    x[1, 3] = 1.0
    x[4, 0] = 0.031
    x[7, 2] = -0.11
    x[9, 5] = 0.08
    accuracy, n_final = final_approach_accuracy(x)
    assert n_final == 10
    assert accuracy == pytest.approx(0.7, abs=1e-15)


@pytest.mark.parametrize("name,axis", [("x", 0), ("z", 2), ("roll", 3), ("pitch", 4), ("yaw", 5)])
def test_each_limit_is_inclusive(name, axis):
    limit = LIMITS[name]
    x = np.zeros((4, 6))
    x[0, axis] = limit  # on the limit: accurate
    x[1, axis] = -limit
    x[2, axis] = limit * 1.001  # just over: not accurate
    x[3, axis] = -limit * 1.001
    np.testing.assert_array_equal(accurate_mask(x), [1, 1, 0, 0])


def test_each_limit_on_its_own_axis():
    # 0.08 is over the x (0.03) and angle (0.07) limits but under the z limit (0.10);
    # 0.05 is over x only. Each row tests one axis alone.
    x = np.zeros((10, 6))
    for row, axis in enumerate([0, 2, 3, 4, 5]):
        x[row, axis] = 0.08
        x[5 + row, axis] = 0.05
    np.testing.assert_array_equal(accurate_mask(x), [0, 1, 0, 0, 0, 0, 1, 1, 1, 1])
    # All limits reached at once is still accurate.
    at_limits = np.array([[0.03, 9.0, -0.10, 0.07, -0.07, 0.07]])
    assert accurate_mask(at_limits)[0]


def test_y_is_not_limited_and_angles_are_wrapped():
    x = np.zeros((2, 6))
    x[0, 1] = 10.0
    x[1, 5] = 2 * np.pi + 0.01  # an unwrapped log: 0.01 rad from aligned
    np.testing.assert_array_equal(accurate_mask(x), [1, 1])


# --- distance -------------------------------------------------------------------------


def test_straight_line_translation():
    n = 11
    x = np.zeros((n, 6))
    direction = np.array([1.0, -2.0, 2.0]) / 3.0
    x[:, :3] = np.linspace(0.0, 0.6, n)[:, None] * direction
    for variant in ("angle", "chord"):
        translation, rotation = path_distance(x, variant)
        assert translation == pytest.approx(0.6, rel=1e-12)
        assert rotation == 0.0


def test_back_and_forth_counts_both_ways():
    x = np.zeros((3, 6))
    x[1, 0] = 0.2
    assert path_distance(x)[0] == pytest.approx(0.4, rel=1e-12)


def test_pure_yaw_rotation_angle_and_chord():
    increments = np.array([0.1, 0.25, 0.05, 0.4, 0.2])
    x = np.zeros((len(increments) + 1, 6))
    x[1:, 5] = np.cumsum(increments)
    x[:, 5] = (x[:, 5] + np.pi) % (2 * np.pi) - np.pi  # wrapping must not matter
    translation, angle = path_distance(x, "angle")
    assert translation == 0.0
    assert angle == pytest.approx(increments.sum(), rel=1e-9)
    # Unit quaternions a rotation theta apart: |q1 - q2|^2 = 2 - 2 cos(theta/2).
    _, chord = path_distance(x, "chord")
    assert chord == pytest.approx(np.sum(2 * np.sin(increments / 4)), rel=1e-9)


def test_rotation_across_pi_takes_the_short_way():
    # yaw pi - 0.1 -> -pi + 0.1 is 0.2 rad, and the quaternions flip sign in between.
    x = np.zeros((2, 6))
    x[0, 5] = np.pi - 0.1
    x[1, 5] = -np.pi + 0.1
    assert path_distance(x, "angle")[1] == pytest.approx(0.2, rel=1e-9)
    assert path_distance(x, "chord")[1] == pytest.approx(2 * np.sin(0.05), rel=1e-9)


def test_quaternion_sign_does_not_matter(monkeypatch):
    import drake_duallqr.metrics as metrics

    rng = np.random.default_rng(0)
    x = np.zeros((20, 6))
    x[:, 3:] = np.cumsum(rng.normal(scale=0.3, size=(20, 3)), axis=0)
    reference = {v: path_distance(x, v) for v in ("angle", "chord")}
    flips = np.where(rng.random(20) < 0.5, -1.0, 1.0)[:, None]
    original = metrics.rotation_to_quaternion
    monkeypatch.setattr(metrics, "rotation_to_quaternion", lambda R: flips * original(R))
    for variant, (translation, rotation) in reference.items():
        assert path_distance(x, variant) == pytest.approx((translation, rotation), rel=1e-12)


def test_angle_variant_matches_scipy_relative_rotation():
    rng = np.random.default_rng(1)
    x = np.zeros((30, 6))
    x[:, 3:] = np.cumsum(rng.normal(scale=0.2, size=(30, 3)), axis=0)
    x[:, 4] = np.clip(x[:, 4], -1.4, 1.4)  # stay away from gimbal lock
    r = Rotation.from_euler("xyz", x[:, 3:])  # scipy's lower-case xyz = static sxyz
    expected = np.sum((r[:-1].inv() * r[1:]).magnitude())
    assert path_distance(x, "angle")[1] == pytest.approx(expected, rel=1e-9)


# --- time to grasp --------------------------------------------------------------------


def test_time_to_grasp_first_true():
    t = np.arange(6) * 0.5
    assert time_to_grasp(t, [0, 0, 0, 1, 0, 1]) == 1.5


def test_time_to_grasp_none_gives_duration():
    t = np.arange(6) * 0.5
    assert time_to_grasp(t, np.zeros(6, bool)) == 2.5


def test_time_to_grasp_measured_from_first_sample():
    t = 10.0 + np.arange(4)
    assert time_to_grasp(t, [0, 1, 1, 1]) == 1.0
    assert time_to_grasp(t, [0, 0, 0, 0]) == 3.0


# --- end to end -----------------------------------------------------------------------


def synthetic_run():
    """Straight approach along -y of a static target, with a known
    yaw turn and an x offset that leaves the limits for part of the final approach."""
    n = 101
    t = np.linspace(0.0, 10.0, n)
    # y = 0.5025 - 0.005 i: clear of the 0.05 boundary, |y| < 0.05 for i >= 91.
    y = np.linspace(0.5025, 0.0025, n)
    x_TE = np.zeros((n, 6))
    x_TE[:, 1] = y
    x_TE[:, 5] = np.linspace(0.3, 0.0, n)  # 0.003 rad per step, |yaw| <= 0.03 at the end
    x_TE[91:94, 0] = 0.04  # 3 of the 10 final-approach samples out in x
    # A static target at the paper's central goal pose (plus some roll): distances are
    # invariant to a fixed frame, so the closed forms below hold for x_WE too.
    x_WT = np.array([0.22, 0.27, -0.26, 0.2, 0.0, 1.46])
    x_WE = compose_pose(x_WT, x_TE)
    np.testing.assert_allclose(relative_pose(x_WT, x_WE), x_TE, atol=1e-12)
    return t, x_WE, x_TE


def test_compute_metrics_end_to_end():
    t, x_WE, x_TE = synthetic_run()
    grasped = t >= 9.5
    m = compute_metrics(t, x_WE, x_TE, grasped)
    assert isinstance(m, RunMetrics)
    assert m.n_final == 10
    assert m.accuracy == pytest.approx(0.7)
    # 100 steps of 0.005 in y; the steps into and out of the x offset are diagonal.
    expected_translation = 98 * 0.005 + 2 * np.hypot(0.005, 0.04)
    assert m.translation_m == pytest.approx(expected_translation, rel=1e-9)
    assert m.rotation_rad == pytest.approx(0.3, rel=1e-9)
    assert m.rotation_chord == pytest.approx(100 * 2 * np.sin(0.003 / 4), rel=1e-9)
    assert m.translation_chord_m == m.translation_m
    assert m.success is True
    assert m.time_to_grasp_s == pytest.approx(9.5)
    d = m.as_dict()
    assert set(d) == {
        "accuracy",
        "n_final",
        "translation_m",
        "rotation_rad",
        "translation_chord_m",
        "rotation_chord",
        "success",
        "time_to_grasp_s",
    }
    assert d["n_final"] == 10


def test_compute_metrics_without_gripper():
    t, x_WE, x_TE = synthetic_run()
    m = compute_metrics(t, x_WE, x_TE)
    assert m.success is None
    assert m.time_to_grasp_s == pytest.approx(10.0)
    m = compute_metrics(t, x_WE, x_TE, np.zeros(t.size, bool))
    assert m.success is False
    assert m.time_to_grasp_s == pytest.approx(10.0)


def test_run_metrics_is_frozen():
    t, x_WE, x_TE = synthetic_run()
    m = compute_metrics(t, x_WE, x_TE)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.accuracy = 1.0


# --- bad input ------------------------------------------------------------------------


def test_bad_shapes_raise():
    with pytest.raises(ValueError, match=r"\(n, 6\).*\(4, 5\)"):
        final_approach_mask(np.zeros((4, 5)))
    with pytest.raises(ValueError, match="x_WE"):
        path_distance(np.zeros(6))
    with pytest.raises(ValueError, match="variant"):
        path_distance(np.zeros((2, 6)), "quat")
    with pytest.raises(ValueError, match="grasped"):
        time_to_grasp(np.arange(3.0), [True, False])
    t, x_WE, x_TE = synthetic_run()
    with pytest.raises(ValueError, match="lengths differ"):
        compute_metrics(t[:-1], x_WE, x_TE)
    with pytest.raises(ValueError, match="lengths differ"):
        compute_metrics(t, x_WE, x_TE[:-1])


def test_nan_raises():
    x = np.zeros((3, 6))
    x[1, 4] = np.nan
    for f in (final_approach_mask, accurate_mask, final_approach_accuracy, path_distance):
        with pytest.raises(ValueError, match="non-finite"):
            f(x)
    with pytest.raises(ValueError, match="non-finite"):
        time_to_grasp([0.0, np.nan, 2.0], [0, 0, 1])
    with pytest.raises(ValueError, match="non-finite"):
        time_to_grasp([0.0, 1.0, 2.0], [0.0, np.nan, 1.0])
    with pytest.raises(ValueError, match="non-decreasing"):
        time_to_grasp([0.0, 2.0, 1.0], [0, 0, 1])
