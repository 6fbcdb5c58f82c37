"""Tests of drake_duallqr.systems.oscillating_apple."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from drake_duallqr.poses import relative_pose, rpy_to_matrix
from drake_duallqr.systems.oscillating_apple import (
    PARAMETER_NAMES,
    OscillatingApple,
    oscillating_pose,
)

X_DEFAULT = np.array([0.45, -0.12, 0.31, 0.05, -0.1, 1.46])


@pytest.fixture(scope="module")
def apple():
    system = OscillatingApple()
    return system, system.CreateDefaultContext()


def _eval(system, context, t):
    context.SetTime(t)
    return system.get_x_WT_output_port().Eval(context)


def test_parameter_layout():
    assert len(PARAMETER_NAMES) == len(set(PARAMETER_NAMES)) == 14


def test_ports_and_no_state(apple):
    system, context = apple
    assert system.num_input_ports() == 0
    assert system.num_output_ports() == 1
    assert system.get_output_port(0).get_name() == "x_WT"
    assert system.get_x_WT_output_port().size() == 6
    assert context.num_continuous_states() == 0
    assert context.num_discrete_state_groups() == 0
    assert context.num_numeric_parameter_groups() == 1


def test_translation_along_own_x(apple):
    system, context = apple
    system.set_oscillation(context, X_DEFAULT, axis="x", amplitude=0.1)
    x = _eval(system, context, np.pi / 2)
    R = rpy_to_matrix(X_DEFAULT[3:])
    np.testing.assert_allclose(x[:3], X_DEFAULT[:3] + 0.1 * R[:, 0], atol=1e-12)
    np.testing.assert_allclose(x[3:], X_DEFAULT[3:], atol=1e-12)
    # not along the world x axis (yaw 1.46 turns own x nearly onto world y)
    assert abs(x[1] - X_DEFAULT[1]) > 0.09
    # and zero at t = 0, negative half a period later
    np.testing.assert_allclose(_eval(system, context, 0.0), X_DEFAULT, atol=1e-12)
    np.testing.assert_allclose(_eval(system, context, 3 * np.pi / 2)[:3], X_DEFAULT[:3] - 0.1 * R[:, 0], atol=1e-12)


def test_roll_about_own_x(apple):
    system, context = apple
    a = 0.3
    system.set_oscillation(context, X_DEFAULT, axis="roll", amplitude=a)
    x = _eval(system, context, np.pi / 2)
    np.testing.assert_allclose(x[:3], X_DEFAULT[:3], atol=1e-12)
    d = relative_pose(X_DEFAULT, x)  # disturbance in the target's own frame
    np.testing.assert_allclose(d, [0, 0, 0, a, 0, 0], atol=1e-12)
    # cross-check with Drake: X_WT = X_default * RotX(a)
    X = RigidTransform(RollPitchYaw(X_DEFAULT[3:]), X_DEFAULT[:3]) @ RigidTransform(RollPitchYaw(a, 0, 0), np.zeros(3))
    np.testing.assert_allclose(x[3:], RollPitchYaw(X.rotation()).vector(), atol=1e-12)


@pytest.mark.parametrize("axis, index", [("y", 1), ("z", 2), ("pitch", 4), ("yaw", 5)])
def test_each_axis_in_own_frame(apple, axis, index):
    system, context = apple
    system.set_oscillation(context, X_DEFAULT, axis=axis, amplitude=0.2, phase=0.4)
    t = 1.1
    expected = np.zeros(6)
    expected[index] = 0.2 * np.sin(t + 0.4)
    np.testing.assert_allclose(relative_pose(X_DEFAULT, _eval(system, context, t)), expected, atol=1e-12)


def test_decay_halves_amplitude(apple):
    system, context = apple
    tau = 3.0
    t_half = tau * np.log(2.0)
    # Compare sine peaks: phase pi/2 and w chosen so that w * t_half = 2 pi.
    system.set_oscillation(
        context, X_DEFAULT, axis="z", amplitude=0.1, decay_tau=tau, phase=np.pi / 2, frequency=2 * np.pi / t_half
    )
    d0 = relative_pose(X_DEFAULT, _eval(system, context, 0.0))[2]
    d1 = relative_pose(X_DEFAULT, _eval(system, context, t_half))[2]
    assert d0 == pytest.approx(0.1, abs=1e-12)
    assert d1 == pytest.approx(0.05, abs=1e-12)


def test_none_is_default(apple):
    system, context = apple
    system.set_oscillation(context, X_DEFAULT, axis="none", amplitude=0.5)
    for t in (0.0, 0.7, 12.3):
        np.testing.assert_allclose(_eval(system, context, t), X_DEFAULT, atol=1e-12)


def test_two_axes_position_and_orientation(apple):
    system, context = apple
    system.set_oscillation(context, X_DEFAULT, axis="x", amplitude=0.10, axis2="pitch", amplitude2=0.30)
    t = np.pi / 2
    d = relative_pose(X_DEFAULT, _eval(system, context, t))
    np.testing.assert_allclose(d, [0.10, 0, 0, 0, 0.30, 0], atol=1e-12)
    # phase2 defaults to phase; an explicit phase2 of pi flips the second one
    system.set_oscillation(context, X_DEFAULT, axis="x", amplitude=0.10, axis2="pitch", amplitude2=0.30, phase2=np.pi)
    d = relative_pose(X_DEFAULT, _eval(system, context, t))
    np.testing.assert_allclose(d, [0.10, 0, 0, 0, -0.30, 0], atol=1e-12)


def test_parameters_per_context_and_cache_invalidation():
    system = OscillatingApple(X_DEFAULT, axis="y", amplitude=0.1)
    c1 = system.CreateDefaultContext()
    c2 = system.CreateDefaultContext()
    x_before = _eval(system, c1, 1.0).copy()
    system.set_oscillation(c1, X_DEFAULT, axis="none")
    np.testing.assert_allclose(_eval(system, c1, 1.0), X_DEFAULT, atol=1e-12)
    np.testing.assert_allclose(_eval(system, c2, 1.0), x_before, atol=1e-12)
    assert not np.allclose(x_before, X_DEFAULT)


def test_pure_function_vectorised_matches_system(apple):
    system, context = apple
    kw = dict(axis="yaw", amplitude=0.45, frequency=1.0, phase=0.1, decay_tau=10.0, axis2="z", amplitude2=0.05)
    system.set_oscillation(context, X_DEFAULT, **kw)
    t = np.linspace(0.0, 10.0, 17)
    xs = oscillating_pose(t, X_DEFAULT, **kw)
    assert xs.shape == (17, 6)
    for ti, xi in zip(t, xs):
        np.testing.assert_allclose(_eval(system, context, ti), xi, atol=1e-12)
    assert oscillating_pose(t.reshape(1, 17), X_DEFAULT, **kw).shape == (1, 17, 6)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(axis="w"),
        dict(axis="X2"),
        dict(axis=3),
        dict(axis="x", amplitude=-0.1),
        dict(axis="x", amplitude=np.nan),
        dict(axis="x", amplitude=np.inf),
        dict(axis="x", amplitude=0.1, frequency=-1.0),
        dict(axis="x", amplitude=0.1, phase=np.inf),
        dict(axis="x", amplitude=0.1, decay_tau=0.0),
        dict(axis="x", amplitude=0.1, decay_tau=np.nan),
        dict(axis="x", amplitude=0.1, axis2="x", amplitude2=0.1),
        dict(axis="x", amplitude=0.1, axis2="pitch", amplitude2=-0.3),
    ],
)
def test_bad_settings_raise(apple, kwargs):
    system, context = apple
    system.set_oscillation(context, X_DEFAULT, axis="none")
    before = system.get_parameters(context)
    with pytest.raises(ValueError):
        system.set_oscillation(context, X_DEFAULT, **kwargs)
    np.testing.assert_array_equal(system.get_parameters(context), before)


def test_bad_default_pose_raises(apple):
    system, context = apple
    with pytest.raises(ValueError, match="shape"):
        system.set_oscillation(context, np.zeros(5))
    with pytest.raises(ValueError, match="finite"):
        system.set_oscillation(context, [0, 0, np.nan, 0, 0, 0])
    with pytest.raises(ValueError):
        OscillatingApple(X_DEFAULT, axis="sideways")
