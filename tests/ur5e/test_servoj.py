"""The servoJ model: calibrated delay, closed-form and scipy cross-checks, ramp lag,
velocity cap, monotonicity in look-ahead and gain, stopping, bad arguments."""

import numpy as np
import pytest
import scipy.signal

from drake_duallqr.ur5e.constants import UR5E_JOINT_VELOCITY_LIMITS
from drake_duallqr.ur5e.servoj import (
    SERVO_RATE_PER_GAIN,
    UR_CONTROL_PERIOD,
    ServoJModel,
    servoj_delay,
    step_response_delay,
)

DT = 1.0 / 120.0


def test_delay_at_the_authors_setting_is_34_ms():
    # docs/protocol.md, "Real robot settings": look-ahead 0.03 s adds about 34 ms
    # (Universal_Robots_Client_Library issue 86).
    assert servoj_delay(0.03, 600) == pytest.approx(0.034, abs=1e-12)
    assert step_response_delay(0.03, 600, dt=DT) == pytest.approx(0.034, abs=2e-4)


def test_step_response_is_the_two_lag_closed_form():
    T1, T2 = 0.03, 1.0 / (SERVO_RATE_PER_GAIN * 600)
    model = ServoJModel(np.zeros(6))
    target = np.full(6, 0.01)
    t, y = [], []
    for i in range(60):
        model.step(target, DT, 0.03, 600)
        t.append((i + 1) * DT)
        y.append(model.q / 0.01)
    t = np.asarray(t)[:, None]
    expected = 1.0 - (T1 * np.exp(-t / T1) - T2 * np.exp(-t / T2)) / (T1 - T2)
    np.testing.assert_allclose(np.asarray(y), np.broadcast_to(expected, (60, 6)), atol=1e-12)


def test_matches_scipy_zero_order_hold_discretisation():
    # Independent implementation: the two-lag state space discretised by scipy at 120 Hz.
    la, gain = 0.05, 900.0
    a, k = 1.0 / la, SERVO_RATE_PER_GAIN * gain
    A = np.array([[-a, 0.0], [k, -k]])
    B = np.array([[a], [0.0]])
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, np.eye(2), np.zeros((2, 1))), DT, method="zoh")
    rng = np.random.default_rng(3)
    r = np.cumsum(rng.normal(0.0, 0.002, (200, 6)), axis=0)  # slow: never velocity-limited
    model = ServoJModel(np.zeros(6))
    q_model = np.array([model.step(r[i], DT, la, gain) for i in range(len(r))])
    x = np.zeros((2, 6))
    q_ref = []
    for i in range(len(r)):
        x = Ad @ x + Bd @ r[i][None, :]
        q_ref.append(x[1].copy())
    np.testing.assert_allclose(q_model, np.asarray(q_ref), atol=1e-12)


def test_ramp_is_tracked_with_the_delay_plus_half_a_command_period():
    # A linear filter with unit DC gain lags a ramp by its centroid delay; the 120 Hz
    # staircase of targets adds half a command period on average.
    v = 0.5  # rad/s, well under the limit
    model = ServoJModel(np.zeros(6))
    lags = []
    for i in range(240):
        t = i * DT
        model.step(np.full(6, v * t), DT, 0.03, 600)
        if i >= 120:  # after the transient (many time constants)
            # Average over the command period (the joint moves smoothly between targets).
            lags.append(t + DT - model.q[0] / v)
    assert np.mean(lags) == pytest.approx(servoj_delay() + DT / 2, abs=1e-3)
    assert np.ptp(lags) < 1e-3  # a steady lag


def test_velocity_is_capped_at_the_ur5e_limits_and_the_target_reached():
    model = ServoJModel(np.zeros(6))
    target = np.array([1.0, -1.0, 0.5, 2.0, -0.2, 0.0])
    peak = np.zeros(6)
    for _ in range(240):
        model.step(target, DT)
        peak = np.maximum(peak, np.abs(model.qd))
    assert np.all(peak <= UR5E_JOINT_VELOCITY_LIMITS * (1 + 1e-12))
    assert peak[3] == pytest.approx(np.pi)  # the 2 rad step runs at the limit
    np.testing.assert_allclose(model.q, target, atol=1e-6)


def test_delay_grows_with_lookahead_and_shrinks_with_gain():
    looks = [0.03, 0.05, 0.1, 0.2]
    by_look = [step_response_delay(la, 600, duration=3.0) for la in looks]
    assert np.all(np.diff(by_look) > 0)
    np.testing.assert_allclose(by_look, [servoj_delay(la, 600) for la in looks], atol=5e-4)
    gains = [100, 300, 600, 1200, 2000]
    by_gain = [step_response_delay(0.03, g) for g in gains]
    assert np.all(np.diff(by_gain) < 0)
    np.testing.assert_allclose(by_gain, [servoj_delay(0.03, g) for g in gains], atol=5e-4)


def test_large_step_is_slower_than_the_linear_delay():
    assert step_response_delay(step=1.0) > servoj_delay() + 0.1


def test_response_does_not_depend_on_the_substep():
    coarse, fine = ServoJModel(np.zeros(6)), ServoJModel(np.zeros(6), period=UR_CONTROL_PERIOD / 8)
    for _ in range(30):
        coarse.step(np.full(6, 0.02), DT)
        fine.step(np.full(6, 0.02), DT)
    np.testing.assert_allclose(coarse.q, fine.q, atol=1e-14)


def test_stop_decelerates_to_rest_over_v_squared_over_2a():
    model = ServoJModel(np.zeros(6))
    for _ in range(60):
        model.step(np.full(6, 3.0), DT)  # running at the speed limit
    q0, v0 = model.q.copy(), model.qd.copy()
    model.stop(10.0)
    model.advance(1.0)
    assert model.mode == "idle"
    np.testing.assert_array_equal(model.qd, np.zeros(6))
    np.testing.assert_allclose(model.q - q0, v0**2 / (2 * 10.0), rtol=1e-9)
    before = model.q.copy()
    model.advance(0.5)  # idle: stays
    np.testing.assert_array_equal(model.q, before)


def test_held_target_is_approached_without_overshoot():
    model = ServoJModel(np.zeros(6))
    model.servo(np.full(6, 0.05))
    q = []
    for _ in range(100):
        model.advance(DT)
        q.append(model.q[0])
    assert np.all(np.diff(q) >= 0) and q[-1] <= 0.05 and q[-1] == pytest.approx(0.05, abs=1e-8)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"lookahead_time": 0.01}, "lookahead_time"),
        ({"lookahead_time": 0.5}, "lookahead_time"),
        ({"gain": 50}, "gain"),
        ({"gain": 3000}, "gain"),
        ({"dt": 0.0}, "dt"),
        ({"q": [0.0] * 5}, "6 finite"),
        ({"q": [np.nan] + [0.0] * 5}, "6 finite"),
    ],
)
def test_bad_servoj_arguments_raise_one_clear_error(kwargs, message):
    args = {"q": np.zeros(6), "dt": DT, "lookahead_time": 0.03, "gain": 600.0, **kwargs}
    with pytest.raises(ValueError, match=message):
        ServoJModel(np.zeros(6)).step(args["q"], args["dt"], args["lookahead_time"], args["gain"])


def test_bad_model_settings_raise():
    with pytest.raises(ValueError, match="velocity_limits"):
        ServoJModel(np.zeros(6), velocity_limits=[1.0] * 5)
    with pytest.raises(ValueError, match="deceleration"):
        ServoJModel(np.zeros(6)).stop(0.0)


def test_state_space_is_the_model_while_no_joint_is_velocity_limited():
    # The linear system steps at the plant's 1/1200 s with the target held over each
    # 1/120 s command; ServoJModel advances the same sub-steps.
    from drake_duallqr.ur5e.servoj import servoj_state_space

    h, la, gain = 1.0 / 1200.0, 0.03, 600.0
    A, B, C, D = servoj_state_space(h, la, gain)
    rng = np.random.default_rng(7)
    targets = np.cumsum(rng.normal(0.0, 0.003, (60, 6)), axis=0)
    model = ServoJModel(np.zeros(6))
    x = np.zeros(12)
    for r in targets:
        model.servo(r, la, gain)
        for _ in range(10):
            y = C @ x
            np.testing.assert_allclose(y[:6], model.q, atol=1e-12)
            np.testing.assert_allclose(y[6:], model.qd, atol=1e-12)
            model.advance(h)
            x = A @ x + B @ r
    assert np.all(D == 0.0)
    # Unit DC gain: a held target is reached with zero velocity.
    x_inf = np.linalg.solve(np.eye(12) - A, B @ np.ones(6))
    np.testing.assert_allclose(C @ x_inf, np.r_[np.ones(6), np.zeros(6)], atol=1e-12)


def test_state_space_refuses_bad_settings():
    from drake_duallqr.ur5e.servoj import servoj_state_space

    with pytest.raises(ValueError, match="lookahead_time"):
        servoj_state_space(1e-3, 0.01, 600.0)
    with pytest.raises(ValueError, match="dt"):
        servoj_state_space(0.0, 0.03, 600.0)
    with pytest.raises(ValueError, match="joints"):
        servoj_state_space(1e-3, 0.03, 600.0, n=0)
