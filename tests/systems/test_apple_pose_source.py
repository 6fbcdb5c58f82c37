"""ApplePoseSource over a replayed pose log and the pendulum (simulated clock): the
sampled pose, its age, and nothing before the first pose."""

import math

import numpy as np
import pandas as pd
import pytest
from pydrake.systems.analysis import Simulator

from drake_duallqr.drivers.apple_sources import PendulumApple, ReplayApple
from drake_duallqr.drivers.clocks import SimulatedClock
from drake_duallqr.systems.apple_pose_source import ApplePoseSource

H = 1.0 / 120.0


def _advance(system, context, clock, t, offset):
    """Step through the sampling instants up to ``t`` with the clock at each of them."""
    simulator = Simulator(system, context)
    k = 0
    while k * H + offset <= t:
        clock.sleep_until(k * H + offset)
        simulator.AdvanceTo(k * H + offset + 1e-6)
        k += 1
    return (k - 1) * H + offset  # the last sampling instant


def test_a_replayed_log_is_sampled_with_its_age(tmp_path):
    t = np.arange(0.0, 1.0, 0.1)
    x = np.column_stack([0.5 + t, -0.2 * t, np.full_like(t, 0.3), np.zeros_like(t), np.zeros_like(t), 0.1 * t])
    path = tmp_path / "poses.csv"
    pd.DataFrame(np.column_stack([10.0 + t, x]), columns=["t", "x", "y", "z", "roll", "pitch", "yaw"]).to_csv(
        path, index=False
    )
    clock = SimulatedClock()
    source = ReplayApple(path, clock=clock)
    system = ApplePoseSource(source, H, offset=0.0)
    context = system.CreateDefaultContext()
    assert np.all(np.isnan(system.get_x_WT_output_port().Eval(context)))
    assert system.get_age_output_port().Eval(context)[0] == math.inf
    source.start()
    t_sample = _advance(system, context, clock, 0.35, 0.0)
    np.testing.assert_allclose(system.get_x_WT_output_port().Eval(context), x[3])  # the log's row at t = 0.3
    assert system.get_age_output_port().Eval(context)[0] == pytest.approx(t_sample - 0.3, abs=1e-9)


def test_the_pendulum_is_sampled_at_its_stream_rate_and_latency():
    clock = SimulatedClock()
    rest = np.array([0.5, -0.1, 0.4, 0.0, 0.0, 1.4])
    source = PendulumApple(rest, 0.3, rate=120.0, latency=0.011, clock=clock)
    system = ApplePoseSource(source, H, offset=H - 1e-4)
    context = system.CreateDefaultContext()
    source.start()
    system.set_first_pose(context, None)
    t_sample = _advance(system, context, clock, 1.0, H - 1e-4)
    pose = source.latest()
    stamp = math.floor((t_sample - 0.011) * 120.0 + 1e-9) / 120.0
    np.testing.assert_allclose(system.get_x_WT_output_port().Eval(context), source.pose_at(stamp), atol=1e-12)
    assert system.get_age_output_port().Eval(context)[0] == pytest.approx(t_sample - stamp, abs=1e-9)
    assert 0.011 <= pose.age < 0.011 + 1.0 / 120.0 + 1e-9


def test_bad_periods_are_refused():
    with pytest.raises(ValueError, match="period"):
        ApplePoseSource(None, 0.0)
    with pytest.raises(ValueError, match="offset"):
        ApplePoseSource(None, H, offset=H)


def test_the_initialization_event_starts_from_the_first_pose_parameter():
    clock = SimulatedClock()
    source = PendulumApple(np.array([0.5, -0.1, 0.4, 0.0, 0.0, 1.4]), 0.3, rate=120.0, latency=0.011, clock=clock)
    system = ApplePoseSource(source, H)
    context = system.CreateDefaultContext()
    source.start()
    clock.sleep_until(0.05)
    pose = source.latest()
    system.set_first_pose(context, pose)
    assert np.all(np.isnan(system.get_x_WT_output_port().Eval(context)))  # the state: not yet
    system.ExecuteInitializationEvents(context)
    np.testing.assert_array_equal(system.get_x_WT_output_port().Eval(context), pose.x_WT)
    assert system.get_age_output_port().Eval(context)[0] == pose.age
    system.set_first_pose(context, None)  # no pose: NaN and an infinite age again
    system.ExecuteInitializationEvents(context)
    assert np.all(np.isnan(system.get_x_WT_output_port().Eval(context)))
    assert system.get_age_output_port().Eval(context)[0] == math.inf
