"""Tests for drake_duallqr.estimation.oscillator: the model's flow and noise against
independent integrals, the textbook Kalman steps on closed forms."""

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from drake_duallqr.estimation.oscillator import (
    MEASUREMENT,
    kalman_predict,
    kalman_update,
    oscillator_flow,
    oscillator_flow_scalar,
    process_noise,
    transition,
)


@pytest.mark.parametrize(
    "w, tau, sigma", [(1.0, 1 / 6, 0.0), (5.4, 1 / 120, 1 / 12), (30.0, 0.05, 2.0), (0.3, 3.0, 0.1)]
)
def test_flow_is_the_matrix_exponential(w, tau, sigma):
    # s_ddot = -2 sigma s_dot - (w^2 + sigma^2) s as a first-order system.
    Ac = np.array([[0.0, 1.0], [-(w * w + sigma * sigma), -2.0 * sigma]])
    a, b, c, d = oscillator_flow(w, tau, sigma)
    np.testing.assert_allclose([[a, b], [c, d]], scipy.linalg.expm(Ac * tau), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(oscillator_flow_scalar(w, tau, sigma), (a, b, c, d), rtol=1e-14, atol=1e-16)


def test_flow_is_vectorised_over_frequencies():
    w = np.geomspace(0.3, 30.0, 5)
    a, b, c, d = oscillator_flow(w, 0.01, 0.2)
    for i, wi in enumerate(w):
        np.testing.assert_array_equal([a[i], b[i], c[i], d[i]], oscillator_flow(wi, 0.01, 0.2))


def test_process_noise_is_the_white_noise_acceleration_integral():
    # Q = int_0^tau e^{A s} G q G' e^{A' s} ds for the double integrator A = [[0, 1], [0, 0]],
    # G = [0, 1]': e^{A s} G = [s, 1].
    q_a, tau = 0.3, 0.2
    Q, _ = scipy.integrate.quad_vec(lambda s: q_a * np.outer([s, 1.0], [s, 1.0]), 0.0, tau)
    n_cc, n_ss, n_sd, n_dd = process_noise(2.0, q_a, tau)
    np.testing.assert_allclose([[n_ss, n_sd], [n_sd, n_dd]], Q, rtol=1e-12)
    assert n_cc == 2.0 * tau  # random walk of the offset


def test_transition_blocks():
    F, Q = transition(2.0, 0.1, 0.5, 1e-6, 1e-4)
    a, b, c, d = oscillator_flow(2.0, 0.1, 0.5)
    np.testing.assert_array_equal(F, [[1, 0, 0], [0, a, b], [0, c, d]])
    np.testing.assert_array_equal(Q, Q.T)
    assert Q[0, 1] == Q[0, 2] == 0.0 and Q[0, 0] == 1e-6 * 0.1


def test_kalman_steps_closed_forms():
    # Scalar: prior N(0, 1), y = 1 with r = 1: K = 1/2, posterior N(1/2, 1/2), S = 2.
    x, P, nu, S = kalman_update(np.zeros(1), np.eye(1), 1.0, np.ones(1), 1.0)
    assert (x[0], P[0, 0], nu, S) == (0.5, 0.5, 1.0, 2.0)
    # 3-D: the covariance update equals the information form inv(inv(P) + H'H / r).
    rng = np.random.default_rng(0)
    L = rng.normal(size=(3, 3))
    P = L @ L.T + np.eye(3)
    x, P1, nu, S = kalman_update(np.ones(3), P, 0.3, MEASUREMENT, 0.01)
    np.testing.assert_allclose(
        P1, np.linalg.inv(np.linalg.inv(P) + np.outer(MEASUREMENT, MEASUREMENT) / 0.01), rtol=1e-9
    )
    assert nu == pytest.approx(0.3 - 2.0) and S == pytest.approx(MEASUREMENT @ P @ MEASUREMENT + 0.01)
    F, Q = transition(1.0, 0.1, 0.0, 1e-6, 1e-4)
    xp, Pp = kalman_predict(x, P, F, Q)
    np.testing.assert_allclose(xp, F @ x)
    np.testing.assert_allclose(Pp, F @ P @ F.T + Q)
