"""Tests for drake_duallqr.estimation.kalman: the bank's fast update against the
one-filter-at-a-time reference, its likelihood against scipy's normal density, and the
frequency estimate on a clean swing."""

import math

import numpy as np
import pytest
import scipy.stats

from drake_duallqr.estimation.kalman import OscillatorBank
from drake_duallqr.estimation.kalman_reference import reference_update
from drake_duallqr.estimation.oscillator import MEASUREMENT, kalman_predict, transition

PERIOD = 1.0 / 120.0
X0 = np.array([0.1, -0.5, 0.6, 0.2, -0.1, math.pi - 0.1])  # yaw swings through +-pi


def swing(t, w=5.4, rng=None):
    """A target swinging at ``w`` along x and in yaw (through +-pi), optionally noisy."""
    x = X0 + np.sin(w * t + 0.3) * np.array([0.1, 0.0, 0.02, 0.0, 0.05, 0.3])
    x[5] = (x[5] + math.pi) % (2 * math.pi) - math.pi
    if rng is not None:
        x = x + rng.normal(0.0, 1e-3, 6)
    return x


def assert_states_close(bank, got, want, rtol=1e-12):
    """Every state entry within ``rtol`` of the largest of its kind (c, s, s_dot, each
    covariance entry over the filters; the likelihoods; w)."""
    g, w = bank.unpack(got), bank.unpack(want)
    for key in ("x", "P"):
        scale = np.max(np.abs(w[key]), axis=(0, 1), keepdims=True)
        worst = np.max(np.abs(g[key] - w[key]) / scale)
        assert worst <= rtol, f"{key}: relative difference {worst:.3g}"
    ell = w["log_likelihood"]
    assert np.max(np.abs(g["log_likelihood"] - ell)) <= rtol * max(1.0, np.max(np.abs(ell)))
    assert g["w"] == pytest.approx(w["w"], rel=rtol)
    assert (g["t_k"], g["initialized"]) == (w["t_k"], w["initialized"])


def measurement_sequence(n=400, seed=0):
    """(t, y) pairs: a noisy swing with a missing coordinate, a whole dropout and a late
    sample (a step longer than the period)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * PERIOD
    t[250:] += 0.3 * PERIOD
    ys = [swing(ti, rng=rng) for ti in t]
    for k in (40, 41, 120):
        ys[k][2] = np.nan
    for k in (200, 201, 202):
        ys[k][:] = np.nan
    ys[300][4] = np.inf
    return list(zip(t, ys))


def test_fast_update_matches_the_reference_step_by_step():
    # The prior covariance ties c and s (c + s = y0 to the measurement noise): condition
    # ~ amplitude_std^2 / measurement_std^2 = 2e5, so H P H' + r cancels 0.2-sized
    # entries to 1e-6 and two orderings of the same sums differ by ~1e-11 in the first
    # steps. The agreement is held to 1e-10 (1e-12 once the filters have settled).
    bank = OscillatorBank(PERIOD, frequency_bounds=(0.5, 20.0), n_frequencies=24, decay_rate=0.05)
    seq = measurement_sequence()
    z = bank.initial_state(seq[0][1], 0.0)
    out = np.empty(bank.state_size)
    for k, (t, y) in enumerate(seq[1:]):
        bank.update(z, y, t, out)
        assert_states_close(bank, out, reference_update(bank, z, y, t), rtol=1e-10 if k < 40 else 1e-12)
        z = out.copy()
    assert bank.unpack(z)["w"] == pytest.approx(5.4, rel=0.05)  # the sequence is informative


def test_fast_and_reference_runs_agree():
    # Run each on its own for 400 steps. A grid filter far below the swing's frequency
    # sees c and s almost only through c + s: along c - s its round-off drifts (1e-8 of
    # |c| here) without reaching anything observable. What the predictor uses agrees:
    # the likelihoods and w_hat, the refined filter, every filter's c + s.
    bank = OscillatorBank(PERIOD, n_frequencies=24)
    seq = measurement_sequence(seed=1)
    z_fast = z_ref = bank.initial_state(seq[0][1], 0.0)
    for t, y in seq[1:]:
        out = np.empty(bank.state_size)
        bank.update(z_fast, y, t, out)
        z_fast, z_ref = out, reference_update(bank, z_ref, y, t)
    g, w = bank.unpack(z_fast), bank.unpack(z_ref)
    assert g["w"] == pytest.approx(w["w"], rel=1e-11)
    ell = w["log_likelihood"]
    assert np.max(np.abs(g["log_likelihood"] - ell)) < 1e-11 * np.max(np.abs(ell))
    for key in ("x", "P"):
        scale = np.max(np.abs(w[key][-1]), axis=0)
        assert np.all(np.abs(g[key][-1] - w[key][-1]) <= 1e-10 * scale)
    y_g, y_w = (st["x"][..., 0] + st["x"][..., 1] for st in (g, w))  # c + s
    assert np.max(np.abs(y_g - y_w)) < 1e-12 * np.max(np.abs(y_w))


def test_uninitialised_state_waits_for_a_finite_measurement():
    bank = OscillatorBank(PERIOD)
    z = bank.initial_state(np.zeros(6), 0.0, initialized=False)
    out = np.empty(bank.state_size)
    y = np.full(6, np.nan)
    bank.update(z, y, 0.5, out)
    np.testing.assert_array_equal(out, z)
    np.testing.assert_array_equal(reference_update(bank, z, y, 0.5), z)
    bank.update(z, X0, 0.6, out)
    np.testing.assert_array_equal(out, bank.initial_state(X0, 0.6))
    est = bank.estimate(out)
    assert est["initialized"] and est["t_k"] == 0.6 and est["w"] == bank.frequency_guess
    np.testing.assert_array_equal(est["c"], X0)


def test_likelihood_of_one_step_is_the_normal_density():
    # From the initial state one update adds, per grid filter, the log density of y under
    # its predicted measurement N(H F x, H (F P F' + Q) H' + r), summed over coordinates,
    # without the constant 0.5 log(2 pi) per coordinate.
    bank = OscillatorBank(PERIOD, n_frequencies=5, frequency_bounds=(1.0, 10.0))
    z = bank.initial_state(X0, 0.0)
    y = X0 + np.array([0.01, -0.02, 0.0, 0.005, 0.03, -0.01])
    out = np.empty(bank.state_size)
    bank.update(z, y, PERIOD, out)
    st = bank.unpack(z)
    for m, w in enumerate(bank.grid):
        total = 0.0
        for i in range(6):
            F, Q = transition(w, PERIOD, 0.0, bank.q_c[i], bank.q_a[i])
            x, P = kalman_predict(st["x"][m, i], st["P"][m, i], F, Q)
            total += scipy.stats.norm.logpdf(
                y[i], MEASUREMENT @ x, math.sqrt(MEASUREMENT @ P @ MEASUREMENT + bank.r[i])
            )
        assert bank.unpack(out)["log_likelihood"][m] == pytest.approx(total + 3.0 * math.log(2.0 * math.pi), rel=1e-10)


@pytest.mark.parametrize("w", [1.0, 5.4])
def test_frequency_estimate_converges_on_a_clean_swing(w):
    bank = OscillatorBank(PERIOD)
    z = bank.initial_state(swing(0.0, w), 0.0)
    out = np.empty(bank.state_size)
    for k in range(1, int(10.0 / PERIOD)):
        bank.update(z, swing(k * PERIOD, w), k * PERIOD, out)
        z, out = out, z
    assert bank.frequency(z) == pytest.approx(w, rel=0.03)
    # The prediction h ahead is the swing h ahead (to the filter's few-mm accuracy).
    t = (int(10.0 / PERIOD) - 1) * PERIOD
    pred = bank.predict(z, swing(t, w), t + 0.5 * PERIOD, 0.045)
    err = pred - swing(t + 0.5 * PERIOD + 0.045, w)
    err[3:] = (err[3:] + math.pi) % (2 * math.pi) - math.pi
    assert np.max(np.abs(err)) < 0.1 * np.max(np.abs(swing(t, w) - swing(t + 0.045, w)))


def test_prediction_is_the_model_flow():
    bank = OscillatorBank(PERIOD)
    st = bank.unpack(bank.initial_state(X0, 1.0))
    st["x"][-1, :, 1] = 0.02  # the refined filter: s = 0.02, s_dot = 0.1
    st["x"][-1, :, 2] = 0.1
    z = bank.pack(st["x"], st["P"], st["log_likelihood"], 2.0, 1.0)
    y = X0 + 0.02
    # Horizon 0 leaves the measurement; h = 0.1 s adds s(h) - s(0) of the oscillator.
    np.testing.assert_array_equal(bank.predict(z, y, 1.0, 0.0), y)
    s_h = 0.02 * math.cos(0.2) + 0.1 * math.sin(0.2) / 2.0
    np.testing.assert_allclose(bank.predict(z, y, 1.0, 0.1), y + (s_h - 0.02), rtol=1e-14)
    # A missing coordinate is the model's c + s(h) instead.
    y_nan = y.copy()
    y_nan[1] = np.nan
    assert bank.predict(z, y_nan, 1.0, 0.1)[1] == pytest.approx(X0[1] + s_h, rel=1e-14)


def test_a_non_finite_step_keeps_the_state():
    bank = OscillatorBank(PERIOD)
    z = bank.initial_state(X0, 0.0)
    out = np.empty(bank.state_size)
    y = np.full(6, 1e300)  # finite, but its squared innovation overflows
    with np.errstate(over="ignore"):
        bank.update(z, y, PERIOD, out)
        np.testing.assert_array_equal(out, z)
        np.testing.assert_array_equal(reference_update(bank, z, y, PERIOD), z)


def test_pack_inverts_unpack():
    bank = OscillatorBank(PERIOD, n_frequencies=4, frequency_bounds=(1.0, 4.0))
    rng = np.random.default_rng(3)
    z = bank.initial_state(X0, 0.0)
    z[:-3] += rng.normal(size=z.size - 3)
    st = bank.unpack(z)
    np.testing.assert_array_equal(bank.pack(**st), z)
    assert st["x"].shape == (5, 6, 3) and st["P"].shape == (5, 6, 3, 3)


def test_constructor_checks():
    with pytest.raises(ValueError, match="n_frequencies"):
        OscillatorBank(PERIOD, n_frequencies=2)
    with pytest.raises(ValueError, match="memory_s"):
        OscillatorBank(PERIOD, memory_s=0.0)
    with pytest.raises(ValueError, match="decay_rate"):
        OscillatorBank(PERIOD, decay_rate=-1.0)
    with pytest.raises(ValueError, match=r"pi / \(2 period_s\)"):
        OscillatorBank(1.0 / 6.0)
    with pytest.raises(ValueError, match="amplitude_std must be finite and > 0"):
        OscillatorBank(PERIOD, amplitude_std=0.0)
