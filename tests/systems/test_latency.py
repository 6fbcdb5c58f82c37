"""Tests of drake_duallqr.systems.latency."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import DiscreteTimeDelay, PassThrough, Sine

from drake_duallqr.systems.latency import PoseDelay, add_pose_delay, delay_steps

PERIOD = 1.0 / 1200.0
LATENCY = 0.045
AMPLITUDE = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
OMEGA = np.array([1.0, 2.0, 3.0, 5.0, 7.0, 11.0])
PHASE = np.array([0.0, 0.3, 0.6, 0.9, 1.2, 1.5])
X0 = np.array([1.0, -2.0, 3.0, -0.1, 0.2, -0.3])


def _signal(t):
    return AMPLITUDE * np.sin(OMEGA * t + PHASE)


def _delayed_sine(latency_s=LATENCY):
    builder = DiagramBuilder()
    source = builder.AddSystem(Sine(AMPLITUDE, OMEGA, PHASE))
    delay = add_pose_delay(builder, latency_s, PERIOD, size=6, name="apple_delay")
    builder.Connect(source.get_output_port(0), delay.get_input_port())
    diagram = builder.Build()
    return diagram, delay


def test_delay_steps():
    assert delay_steps(0.045, 1 / 1200) == 54
    assert delay_steps(0.0, 1 / 1200) == 0
    assert delay_steps(0.05, 1 / 120) == 6
    with pytest.raises(ValueError, match=r"0\.0451.*not an integer multiple.*54"):
        delay_steps(0.0451, 1 / 1200)
    for latency, period in [(-0.01, 0.001), (np.nan, 0.001), (0.01, 0.0), (0.01, -1.0)]:
        with pytest.raises(ValueError):
            delay_steps(latency, period)


def test_buffer_layout():
    diagram, delay = _delayed_sine()
    assert isinstance(delay, PoseDelay)
    assert delay.get_name() == "apple_delay"
    context = delay.CreateDefaultContext()
    # (N + 1) samples of the 6-vector
    assert context.num_discrete_state_groups() == 1
    assert context.get_discrete_state(0).size() == (54 + 1) * 6
    # The initialization event fills the register with the input: a constant history.
    delay.get_u_input_port().FixValue(context, X0)
    delay.ExecuteInitializationEvents(context)
    np.testing.assert_array_equal(context.get_discrete_state(0).value(), np.tile(X0, 55))
    np.testing.assert_array_equal(delay.get_y_output_port().Eval(context), X0)
    assert not delay.HasDirectFeedthrough(0, 0)
    with pytest.raises(ValueError, match="steps >= 1"):
        PoseDelay(PERIOD, 0, 6)


def _delay_and_drakes(latency_s, period_s):
    """A PoseDelay and Drake's DiscreteTimeDelay of the same sine."""
    builder = DiagramBuilder()
    source = builder.AddSystem(Sine(AMPLITUDE, OMEGA, PHASE))
    delay = add_pose_delay(builder, latency_s, period_s, size=6)
    reference = builder.AddSystem(DiscreteTimeDelay(period_s, delay_steps(latency_s, period_s), 6))
    for d in (delay, reference):
        builder.Connect(source.get_output_port(0), d.get_input_port())
    return builder.Build(), source, delay, reference


def test_the_delay_is_drakes_discrete_time_delay_bit_for_bit():
    # Drake's DiscreteTimeDelay, its register filled by hand with what the PoseDelay's
    # initialization event fills its own with: the two outputs agree at every instant.
    diagram, source, delay, reference = _delay_and_drakes(0.0125, 1 / 240)
    context = diagram.CreateDefaultContext()
    simulator = Simulator(diagram, context)
    simulator.Initialize()
    x0 = source.get_output_port(0).Eval(source.GetMyContextFromRoot(context))
    reference.GetMyMutableContextFromRoot(context).SetDiscreteState(np.tile(x0, 4))
    for k in range(40):
        simulator.AdvanceTo(k * 0.5 / 240)
        y = delay.get_output_port().Eval(delay.GetMyContextFromRoot(context))
        np.testing.assert_array_equal(y, reference.get_output_port().Eval(reference.GetMyContextFromRoot(context)))


def test_output_is_input_delayed_by_45_ms_and_starts_at_the_input_at_initialization():
    diagram, delay = _delayed_sine()
    context = diagram.CreateDefaultContext()
    delay_context = delay.GetMyMutableContextFromRoot(context)
    simulator = Simulator(diagram, context)
    simulator.Initialize()
    x0 = _signal(0.0)
    n = 54
    # sample mid-period, away from the update instants
    for k in [0, 1, 20, 53, 54, 55, 100, 300, 1199]:
        t = (k + 0.5) * PERIOD
        simulator.AdvanceTo(t)
        y = delay.get_output_port().Eval(delay_context)
        if k < n:
            assert t < LATENCY
            np.testing.assert_allclose(y, x0, atol=1e-15)
        else:
            # exactly the sample taken N periods earlier ...
            np.testing.assert_allclose(y, _signal((k - n) * PERIOD), atol=1e-12)
            # ... i.e. the input at t - 45 ms up to the half-period sampling offset
            slope = np.abs(AMPLITUDE * OMEGA)
            assert np.all(np.abs(y - _signal(t - LATENCY)) <= slope * PERIOD)


def test_zero_latency_is_pass_through():
    diagram, delay = _delayed_sine(0.0)
    assert isinstance(delay, PassThrough)
    context = diagram.CreateDefaultContext()
    delay_context = delay.GetMyMutableContextFromRoot(context)
    context.SetTime(0.37)
    np.testing.assert_allclose(delay.get_output_port().Eval(delay_context), _signal(0.37), atol=1e-12)
