"""Tests of drake_duallqr.systems.target_predictor."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from drake_duallqr.estimation.kalman import OscillatorBank
from drake_duallqr.poses import wrap_angle
from drake_duallqr.systems.latency import add_pose_delay
from drake_duallqr.systems.oscillating_apple import OscillatingApple, oscillating_pose
from drake_duallqr.systems.target_predictor import TargetPredictor

LATENCY = 0.045
DELAY_PERIOD = 1.0 / 1200.0
PERIOD = 1.0 / 120.0  # the grasp preset's control period
LOG_PERIOD = 1.0 / 60.0
X_DEFAULT = np.array([0.1, -0.5, 0.6, 0.2, -0.1, 1.5])


def _pose_error(a, b):
    e = np.asarray(a) - np.asarray(b)
    e[..., 3:] = wrap_angle(e[..., 3:])
    return e


def _rms(e):
    return float(np.sqrt(np.mean(np.sum(e**2, axis=-1))))


def _simulate(t_end=16.0, **oscillation):
    """OscillatingApple -> 45 ms delay -> TargetPredictor(horizon = latency); logs of the
    true, delayed and predicted poses and the frequency estimate."""
    b = DiagramBuilder()
    apple = b.AddSystem(OscillatingApple(X_DEFAULT, **oscillation))
    delay = add_pose_delay(b, LATENCY, DELAY_PERIOD)
    predictor = b.AddSystem(TargetPredictor(LATENCY, PERIOD))
    b.Connect(apple.get_x_WT_output_port(), delay.get_input_port())
    b.Connect(delay.get_output_port(), predictor.get_x_WT_measured_input_port())
    logs = {}
    for name, port, size in (
        ("true", apple.get_x_WT_output_port(), 6),
        ("delayed", delay.get_output_port(), 6),
        ("predicted", predictor.get_x_WT_predicted_output_port(), 6),
        ("frequency", predictor.get_frequency_output_port(), 1),
    ):
        logs[name] = b.AddSystem(VectorLogSink(size, LOG_PERIOD))
        b.Connect(port, logs[name].get_input_port())
    diagram = b.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    # As Rig.run: the delay's register and then the filters start at the pose at t = 0
    # (their initialization events, in that order).
    simulator.Initialize()
    x0 = oscillating_pose(0.0, X_DEFAULT, **oscillation)
    assert predictor.estimate(predictor.GetMyContextFromRoot(context))["initialized"]
    np.testing.assert_allclose(predictor.estimate(predictor.GetMyContextFromRoot(context))["c"], x0, atol=1e-15)
    simulator.AdvanceTo(t_end)
    out = {name: sink.FindLog(context).data().T for name, sink in logs.items()}
    out["t"] = logs["true"].FindLog(context).sample_times()
    return out


def _settled_errors(log, t0=8.0):
    m = log["t"] >= t0
    return _rms(_pose_error(log["delayed"][m], log["true"][m])), _rms(_pose_error(log["predicted"][m], log["true"][m]))


@pytest.fixture(scope="module")
def slow_swing():
    """The paper's oscillation: 0.1 m along the target's own x at w = 1 rad/s."""
    return _simulate(axis="x", amplitude=0.1, frequency=1.0, phase=0.3)


@pytest.fixture(scope="module")
def pendulum_swing():
    """Pendulum-like: w = 5.4 rad/s, position and pitch together, decaying (tau 12 s)."""
    return _simulate(axis="x", amplitude=0.1, frequency=5.4, phase=0.3, decay_tau=12.0, axis2="pitch", amplitude2=0.3)


def _stepper(predictor, x0, t0=0.0):
    """A Context of ``predictor`` alone, initialised at ``x0``, and a function that feeds
    one measurement and applies one periodic update."""
    context = predictor.CreateDefaultContext()
    context.SetTime(t0)
    predictor.initialize(context, x0)

    def step(y, t):
        context.SetTime(t)
        predictor.get_x_WT_measured_input_port().FixValue(context, np.asarray(y, dtype=float))
        context.SetDiscreteState(predictor.EvalUniquePeriodicDiscreteUpdate(context).get_vector().get_value())

    return context, step


def test_the_initialization_event_starts_the_filters_at_the_measurement():
    predictor = TargetPredictor(LATENCY, PERIOD)
    x0 = np.array([0.4, -0.1, 0.5, 0.1, -0.2, 0.3])
    context = predictor.CreateDefaultContext()
    default = context.get_discrete_state_vector().CopyToVector()
    predictor.get_x_WT_measured_input_port().FixValue(context, np.full(6, np.nan))
    predictor.ExecuteInitializationEvents(context)  # nothing known yet: left uninitialised
    np.testing.assert_array_equal(context.get_discrete_state_vector().get_value(), default)
    context.SetTime(0.0)
    predictor.get_x_WT_measured_input_port().FixValue(context, x0)
    predicted_before = predictor.get_x_WT_predicted_output_port().Eval(context).copy()
    predictor.ExecuteInitializationEvents(context)
    np.testing.assert_array_equal(
        context.get_discrete_state_vector().get_value(), predictor.bank.initial_state(x0, 0.0)
    )
    # No oscillation before or after: the prediction is the measurement, bit for bit.
    np.testing.assert_array_equal(predictor.get_x_WT_predicted_output_port().Eval(context), x0)
    np.testing.assert_array_equal(predicted_before, x0)


def test_state_and_outputs_are_the_banks():
    """The system holds the bank's state in its Context: its updates and outputs are
    the kernel's, number for number, and its parameters reach the kernel."""
    predictor = TargetPredictor(LATENCY, PERIOD, n_frequencies=12, frequency_bounds=(0.5, 12.0), decay_rate=0.1)
    bank = OscillatorBank(PERIOD, n_frequencies=12, frequency_bounds=(0.5, 12.0), decay_rate=0.1)
    x0 = oscillating_pose(-LATENCY, X_DEFAULT, "x", 0.1, 5.4, 0.3)
    context, step = _stepper(predictor, x0)
    z = bank.initial_state(x0, 0.0)
    out = np.empty(bank.state_size)
    for k in range(60):
        t = k * PERIOD
        y = oscillating_pose(t - LATENCY, X_DEFAULT, "x", 0.1, 5.4, 0.3)
        step(y, t)
        bank.update(z, y, t, out)
        z, out = out, z
        np.testing.assert_array_equal(context.get_discrete_state(0).get_value(), z)
        context.SetTime(t + 0.5 * PERIOD)
        np.testing.assert_array_equal(
            predictor.get_x_WT_predicted_output_port().Eval(context), bank.predict(z, y, t + 0.5 * PERIOD, LATENCY)
        )
        assert predictor.get_frequency_output_port().Eval(context)[0] == bank.frequency(z)


def test_horizon_zero_is_an_exact_pass_through():
    predictor = TargetPredictor(0.0, PERIOD)
    rng = np.random.default_rng(0)
    context, step = _stepper(predictor, np.zeros(6))
    for k in range(50):
        y = rng.normal(size=6)
        step(y, k * PERIOD)
        context.SetTime((k + 0.5) * PERIOD)
        np.testing.assert_array_equal(predictor.get_x_WT_predicted_output_port().Eval(context), y)
    assert predictor.HasDirectFeedthrough(0, 0)


def test_static_target_is_predicted_exactly_where_it_is():
    x = np.array([0.4, -0.3, 0.7, 3.1, -0.2, -3.1])  # angles near the +-pi wrap
    b = DiagramBuilder()
    source = b.AddSystem(ConstantVectorSource(x))
    predictor = b.AddSystem(TargetPredictor(LATENCY, PERIOD))
    b.Connect(source.get_output_port(), predictor.get_x_WT_measured_input_port())
    diagram = b.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    pc = predictor.GetMyContextFromRoot(context)
    # Not initialised: the first measurement initialises the filters.
    for t in (0.0, 0.3 * PERIOD, 1.0, 2.5 + 0.5 * PERIOD, 4.0):
        simulator.AdvanceTo(t)
        np.testing.assert_array_equal(predictor.get_x_WT_predicted_output_port().Eval(pc), x)
    est = predictor.estimate(pc)
    assert est["initialized"]
    np.testing.assert_array_equal(est["s"], 0.0)
    np.testing.assert_array_equal(est["s_dot"], 0.0)


def test_prediction_beats_the_delay_at_the_papers_frequency(slow_swing):
    delayed, predicted = _settled_errors(slow_swing)
    # 0.1 m at 1 rad/s over 45 ms: the delay alone is ~3 mm RMS off the true pose.
    assert 2.5e-3 < delayed < 4e-3
    assert predicted < 0.5 * delayed
    assert predicted < 0.1 * delayed  # measured 0.018


def test_prediction_beats_the_delay_at_the_pendulums_frequency(pendulum_swing):
    delayed, predicted = _settled_errors(pendulum_swing)
    assert predicted < 0.5 * delayed
    assert predicted < 0.15 * delayed  # measured 0.022


@pytest.mark.parametrize("name, w", [("slow_swing", 1.0), ("pendulum_swing", 5.4)])
def test_frequency_estimate_converges(name, w, request):
    log = request.getfixturevalue(name)
    w_hat = log["frequency"][log["t"] >= 8.0, 0]
    assert np.all(np.abs(w_hat - w) < 0.1 * w)
    assert abs(np.median(w_hat) - w) < 0.03 * w


def test_no_oscillation_and_dropouts_hold_the_estimate():
    w, a = 5.4, 0.1

    def x_true(t):
        return X_DEFAULT + a * np.sin(w * t) * np.array([1.0, 0.0, 0.0, 0.0, 2.0, 0.0])

    predictor = TargetPredictor(LATENCY, PERIOD)
    context, step = _stepper(predictor, x_true(-LATENCY))
    n = int(round(3.0 / PERIOD))
    for k in range(n):
        step(x_true(k * PERIOD - LATENCY), k * PERIOD)
    before = predictor.estimate(context)
    # A dropout of the whole pose: finite output, the swing continues from the model.
    for k in range(n, n + 12):
        step(np.full(6, np.nan), k * PERIOD)
        y = predictor.get_x_WT_predicted_output_port().Eval(context)
        assert np.all(np.isfinite(y))
        t = k * PERIOD
        assert np.max(np.abs(_pose_error(y, x_true(t)))) < 2e-3  # 0.1 s without data (measured 0.4 mm)
    after = predictor.estimate(context)
    assert after["w"] == before["w"]
    # One coordinate missing: it alone comes from the model, the others pass through.
    k = n + 12
    y = x_true(k * PERIOD - LATENCY)
    y[2] = np.nan
    step(y, k * PERIOD)
    out = predictor.get_x_WT_predicted_output_port().Eval(context)
    assert np.all(np.isfinite(out))
    assert abs(out[2] - X_DEFAULT[2]) < 1e-6  # z does not move
    assert np.max(np.abs(_pose_error(out, x_true(k * PERIOD)))) < 2e-3  # x and pitch predicted
    # A static target after a NaN: never predicted to move.
    static = TargetPredictor(LATENCY, PERIOD)
    sc, sstep = _stepper(static, X_DEFAULT)
    for k, y in enumerate([X_DEFAULT, X_DEFAULT, np.full(6, np.nan), X_DEFAULT]):
        sstep(y, k * PERIOD)
        np.testing.assert_array_equal(static.get_x_WT_predicted_output_port().Eval(sc), X_DEFAULT)


def test_angles_across_the_wrap():
    """Yaw swinging through +-pi: the prediction follows the true angle on the short way."""
    x_def = np.array([0.3, 0.2, 0.5, 0.0, 0.0, np.pi - 0.05])
    predictor = TargetPredictor(LATENCY, PERIOD)

    def x_true(t):
        return oscillating_pose(t, x_def, "yaw", 0.3, 2.0, 0.0)

    context, step = _stepper(predictor, x_true(-LATENCY))
    err_delay, err_pred = [], []
    for k in range(int(round(6.0 / PERIOD))):
        t = k * PERIOD
        step(x_true(t - LATENCY), t)
        if t >= 3.0:
            out = predictor.get_x_WT_predicted_output_port().Eval(context)
            err_pred.append(_pose_error(out, x_true(t)))
            err_delay.append(_pose_error(x_true(t - LATENCY), x_true(t)))
            assert abs(out[5]) <= np.pi + 0.1  # stays by the measurement's range
    assert _rms(np.array(err_pred)) < 0.1 * _rms(np.array(err_delay))


def test_constructor_checks():
    with pytest.raises(ValueError, match="horizon_s"):
        TargetPredictor(-0.01, PERIOD)
    with pytest.raises(ValueError, match="period_s"):
        TargetPredictor(LATENCY, 0.0)
    with pytest.raises(ValueError, match=r"pi / \(2 period_s\)"):
        TargetPredictor(LATENCY, 1.0 / 6.0)  # default w_max = 30 rad/s is too fast for 6 Hz
    TargetPredictor(LATENCY, 1.0 / 6.0, frequency_bounds=(0.3, 9.0))
    with pytest.raises(ValueError, match="frequency_bounds"):
        TargetPredictor(LATENCY, PERIOD, frequency_bounds=(2.0, 1.0))
    with pytest.raises(ValueError, match=r"shape \(6,\)"):
        TargetPredictor(LATENCY, PERIOD, measurement_std=np.ones(5))
    with pytest.raises(ValueError, match="frequency_guess"):
        TargetPredictor(LATENCY, PERIOD, frequency_guess=100.0)
    predictor = TargetPredictor(LATENCY, PERIOD)
    with pytest.raises(ValueError, match="x0"):
        predictor.initialize(predictor.CreateDefaultContext(), np.zeros(5))
