"""The target predictor's bank of Kalman filters over a grid of frequencies.

Model
-----
Every pose coordinate ``i`` (positions and sxyz angles) is an offset plus a damped
sinusoid, all at ONE angular frequency ``w`` (the target swings as one body); given
``w`` the model is linear and the six coordinates are independent: per coordinate a
Kalman filter on ``(c, s, s_dot)`` (:mod:`drake_duallqr.estimation.oscillator`).

Frequency: a bank of such filters on a log-spaced grid of ``n_frequencies`` values of
``w`` in ``frequency_bounds`` runs in parallel; each accumulates the log-likelihood of
its innovations, pooled over the six coordinates (the shared ``w``), with an exponential
memory of ``memory_s``. The estimate ``w_hat`` is the grid maximum refined by a parabola
through it and its neighbours (in ``log w``). One more filter of the same kind runs at
``w_hat`` itself (its ``w`` follows the estimate every step, the flow over a step using
the estimate from before it; ``(s, s_dot)`` are physical, so a change of ``w`` does not
disturb them) and makes the prediction.

Why a bank and not an extended Kalman filter on ``[c, s, s_dot, w]``: that EKF was built
first. It tracks well once locked, but from a wrong initial ``w`` its frequency
collapsed onto the lower bound (where the oscillator degenerates into a drifting
offset) in 2 of 6 noise seeds at 1 mm / 1 mrad of measurement noise and in most at
3 mm. Every filter of the bank is linear, its likelihood exact, and nothing can diverge.

Prediction ``h`` ahead, from the refined filter's estimate made at ``t_k`` and the current
measurement ``y(t)``: ``x_pred(t) = y(t) + [s(t - t_k + h) - s(t - t_k)]`` (model flow from
``t_k``): only the oscillation's change over the horizon comes from the model.

Robustness: a non-finite measured coordinate is skipped by every filter (no update, no
likelihood); a step whose result is not finite leaves the state as it was. Angles: before
each update the measured angles are moved by multiples of 2 pi onto the branch of the
refined filter's predicted measurement (as ``np.unwrap`` would).

State vector (:attr:`OscillatorBank.state_size`): for ``M = n_frequencies + 1`` filters
(the grid, then the refined one) and 6 coordinates, 9 rows of ``M * 6`` (member-major):
``c, s, s_dot`` and the covariance entries ``cc, cs, cd, ss, sd, dd``; then the grid's
log-likelihoods (``n_frequencies``), ``w_hat``, ``t_k`` (time of the last update) and
``initialized`` (0/1).

* :meth:`OscillatorBank.update` is the per-step fast path: every filter and coordinate at
  once as ``(M, 6)`` arrays, covariance entry by entry;
* :func:`~drake_duallqr.estimation.kalman_reference.reference_update` is the same step
  written one filter at a time with the textbook matrices of
  :mod:`~drake_duallqr.estimation.oscillator`; they agree to round-off (tested to 1e-12).
"""

from __future__ import annotations

import math

import numpy as np

from drake_duallqr.estimation.oscillator import oscillator_flow, oscillator_flow_scalar, process_noise

__all__ = ["OscillatorBank"]

_TWO_PI = 2.0 * math.pi
# Rows of the filter block: state, then the 6 entries of each 3x3 covariance.
_C, _S, _D, _PCC, _PCS, _PCD, _PSS, _PSD, _PDD = range(9)
# (row, column) of each stored covariance entry in the 3x3 P of (c, s, s_dot).
_P_ENTRIES = {_PCC: (0, 0), _PCS: (0, 1), _PCD: (0, 2), _PSS: (1, 1), _PSD: (1, 2), _PDD: (2, 2)}


def _per_coordinate(name, value) -> np.ndarray:
    """A scalar or (6,) positive finite value -> (6,) array."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        a = np.full(6, float(a))
    if a.shape != (6,):
        raise ValueError(f"{name} must be a scalar or have shape (6,), got shape {a.shape}")
    if not np.all(np.isfinite(a)) or np.any(a <= 0.0):
        raise ValueError(f"{name} must be finite and > 0, got {a}")
    return a


def _positive(name, value, allow_zero=False) -> float:
    value = float(value)
    if not math.isfinite(value) or value < 0.0 or (value == 0.0 and not allow_zero):
        raise ValueError(f"{name} must be finite and {'>=' if allow_zero else '>'} 0, got {value}")
    return value


def _coefficients(a, b, c, d):
    """The 13 step coefficients: the flow (4) and ``F P F^T`` for the (s, s_dot) block
    (9): ``a^2, 2ab, b^2, ac, ad + bc, bd, c^2, 2cd, d^2``."""
    return (a, b, c, d, a * a, 2.0 * a * b, b * b, a * c, a * d + b * c, b * d, c * c, 2.0 * c * d, d * d)


class OscillatorBank:
    """The bank's constants, its state layout and its per-step update and prediction.

    Parameters
    ----------
    period_s : nominal update period (s), > 0.
    frequency_bounds : (w_min, w_max) rad/s of the grid, ``0 < w_min < w_max`` and
        ``w_max * period_s < pi / 2`` (well below the sampling's Nyquist limit).
    n_frequencies : grid size, >= 3.
    frequency_guess : ``w_hat`` before the likelihoods have spoken (rad/s), in the bounds;
        default the grid's geometric centre.
    memory_s : time constant of the likelihoods' exponential forgetting (s), > 0.
    decay_rate : known amplitude decay rate ``sigma = 1 / tau`` (1/s), >= 0.
    measurement_std : scalar or (6,), standard deviation of one measurement (m, rad).
    amplitude_std : scalar or (6,), prior standard deviation of the oscillation amplitude
        (m, rad); the prior of ``s_dot`` is ``amplitude_std * w``.
    offset_noise : scalar or (6,), random-walk density of the offset ``c`` (unit / sqrt(s)).
    acceleration_noise : scalar or (6,), white-noise acceleration density on ``s``
        (unit / s / sqrt(s)): how fast amplitude and phase may change.
    """

    def __init__(
        self,
        period_s,
        *,
        frequency_bounds=(0.3, 30.0),
        n_frequencies=48,
        frequency_guess=None,
        memory_s=5.0,
        decay_rate=0.0,
        measurement_std=1e-3,
        amplitude_std=(0.15, 0.15, 0.15, 0.45, 0.45, 0.45),
        offset_noise=1e-3,
        acceleration_noise=1e-2,
    ):
        self.period_s = self._dt = _positive("period_s", period_s)
        w_min, w_max = (float(b) for b in frequency_bounds)
        if not (math.isfinite(w_max) and 0.0 < w_min < w_max):
            raise ValueError(f"frequency_bounds must satisfy 0 < w_min < w_max < inf, got ({w_min}, {w_max})")
        if w_max * self._dt >= 0.5 * math.pi:
            raise ValueError(
                f"frequency_bounds w_max = {w_max} rad/s must be below pi / (2 period_s) = "
                f"{0.5 * math.pi / self._dt:.4g} rad/s for period_s = {self._dt} s"
            )
        if int(n_frequencies) != n_frequencies or n_frequencies < 3:
            raise ValueError(f"n_frequencies must be an integer >= 3, got {n_frequencies!r}")
        G = int(n_frequencies)
        self.grid = np.geomspace(w_min, w_max, G)
        self.grid.setflags(write=False)
        self._log_step = math.log(self.grid[1] / self.grid[0])
        w0 = math.sqrt(w_min * w_max) if frequency_guess is None else float(frequency_guess)
        if not w_min <= w0 <= w_max:
            raise ValueError(f"frequency_guess must be in frequency_bounds [{w_min}, {w_max}], got {w0}")
        self.frequency_guess = w0
        self.forget = math.exp(-self._dt / _positive("memory_s", memory_s))
        self.decay_rate = self._sigma = _positive("decay_rate", decay_rate, allow_zero=True)
        r2 = _per_coordinate("measurement_std", measurement_std) ** 2
        a2 = _per_coordinate("amplitude_std", amplitude_std) ** 2
        # Squared densities per coordinate (6,), for the reference and for reading.
        self.r = r2
        self.q_c = _per_coordinate("offset_noise", offset_noise) ** 2
        self.q_a = _per_coordinate("acceleration_noise", acceleration_noise) ** 2

        # Everything a step needs is fixed here; the update only multiplies and adds
        # (M, 6) arrays: filter (the grid, then the refined one) x coordinate.
        self.n_frequencies, self.n_filters = G, G + 1
        self._G, self._M = G, G + 1
        n = self._M * 6
        self._n = n
        self._r = np.tile(r2, (self._M, 1))
        self._q_c, self._q_a = np.tile(self.q_c, (self._M, 1)), np.tile(self.q_a, (self._M, 1))
        self._q_nominal = process_noise(self._q_c, self._q_a, self._dt)
        self._half = np.full(6, 0.5)
        # Step coefficients (13, M, 6) at the nominal period; the refined filter's row is
        # rewritten every step (its w follows the estimate).
        self._grid_and_guess = np.r_[self.grid, w0]
        self._coef_nominal = np.repeat(
            np.array(_coefficients(*oscillator_flow(self._grid_and_guess, self._dt, self._sigma)))[:, :, None],
            6,
            axis=2,
        )
        # Prior given a first measurement y0 = c + s with s unknown: c = y0 - s.
        w_all = np.repeat(self._grid_and_guess, 6)
        a2_all = np.tile(a2, self._M)
        P0 = np.zeros((6, n))
        P0[_PCC - 3] = a2_all + self._r.ravel()
        P0[_PCS - 3] = -a2_all
        P0[_PSS - 3] = a2_all
        P0[_PDD - 3] = a2_all * w_all**2
        self._P0 = P0
        self._i_ell = slice(9 * n, 9 * n + G)
        self._i_w = 9 * n + G
        self._i_tk = self._i_w + 1
        self._i_init = self._i_w + 2
        self.state_size = self._i_init + 1

    # ------------------------------------------------------------------ state

    def initial_state(self, x0, t, initialized=True) -> np.ndarray:
        """State (state_size,) with every filter at the measurement ``x0`` (6,) at time ``t``:
        ``c = x0``, no oscillation (``s = s_dot = 0``) with the prior amplitude variance,
        likelihoods zero, ``w_hat = frequency_guess``; ``initialized`` False marks a state
        the first finite measurement will replace."""
        z = np.zeros(self.state_size)
        n = self._n
        z[:n] = np.tile(x0, self._M)
        z[3 * n : 9 * n] = self._P0.ravel()
        z[self._i_w] = self.frequency_guess
        z[self._i_tk] = t
        z[self._i_init] = float(initialized)
        return z

    def frequency(self, z) -> float:
        """The estimate ``w_hat`` (rad/s) in state ``z``."""
        return z[self._i_w]

    def unpack(self, z) -> dict:
        """The state's parts: ``x (M, 6, 3)`` (``c, s, s_dot``), ``P (M, 6, 3, 3)``,
        ``log_likelihood (G,)``, ``w``, ``t_k``, ``initialized``; filters: grid, refined."""
        X = np.asarray(z[: 9 * self._n]).reshape(9, self._M, 6)
        x = np.moveaxis(X[:3], 0, -1).copy()
        P = np.empty((self._M, 6, 3, 3))
        for row, (i, j) in _P_ENTRIES.items():
            P[..., i, j] = P[..., j, i] = X[row]
        return dict(
            x=x,
            P=P,
            log_likelihood=np.array(z[self._i_ell]),
            w=float(z[self._i_w]),
            t_k=float(z[self._i_tk]),
            initialized=bool(z[self._i_init]),
        )

    def pack(self, x, P, log_likelihood, w, t_k, initialized=True) -> np.ndarray:
        """Inverse of :meth:`unpack` (``P``'s upper triangle is stored)."""
        z = np.empty(self.state_size)
        X = z[: 9 * self._n].reshape(9, self._M, 6)
        X[:3] = np.moveaxis(np.asarray(x, dtype=float), -1, 0)
        for row, (i, j) in _P_ENTRIES.items():
            X[row] = P[..., i, j]
        z[self._i_ell] = log_likelihood
        z[self._i_w], z[self._i_tk], z[self._i_init] = w, t_k, float(initialized)
        return z

    def estimate(self, z) -> dict:
        """The refined filter's estimate: ``c, s, s_dot, amplitude`` (6,) (amplitude
        ``hypot(s, s_dot / w)``), ``w``, the grid's ``log_likelihood`` (G,), ``t_k`` and
        ``initialized``."""
        n, w = self._n, float(z[self._i_w])
        c, s, sd = (np.array(z[k * n + n - 6 : k * n + n]) for k in (_C, _S, _D))
        return dict(
            c=c,
            s=s,
            s_dot=sd,
            amplitude=np.hypot(s, sd / w),
            w=w,
            log_likelihood=np.array(z[self._i_ell]),
            t_k=float(z[self._i_tk]),
            initialized=bool(z[self._i_init]),
        )

    # ------------------------------------------------------------------ maths

    def update(self, z, y, t, out) -> None:
        """One step at time ``t`` with measurement ``y`` (6,): write the new state into ``out``.

        ``z`` is the current state (state_size,); ``out`` a writable array of the same
        size, not ``z`` itself. An uninitialised state is initialised by the first fully
        finite measurement."""
        finite = np.isfinite(y)
        all_finite = bool(finite.all())
        if z[self._i_init] == 0.0:
            out[:] = self.initial_state(y, t) if all_finite else z
            return
        M, n = self._M, self._n
        X = z[: 9 * n].reshape(9, M, 6)
        dt = t - z[self._i_tk]
        w_hat = float(z[self._i_w])

        # --- time update over dt: exact flow of (s, s_dot), F P F^T entry by entry;
        # arrays (M, 6): filter (grid..., refined) x coordinate
        if dt == self._dt:
            k = self._coef_nominal.copy()
            q_cc, q_ss, q_sd, q_dd = self._q_nominal
        else:
            k = np.repeat(
                np.array(_coefficients(*oscillator_flow(self._grid_and_guess, dt, self._sigma)))[:, :, None], 6, axis=2
            )
            q_cc, q_ss, q_sd, q_dd = process_noise(self._q_c, self._q_a, dt)
        k[:, -1, :] = np.array(_coefficients(*oscillator_flow_scalar(w_hat, dt, self._sigma)))[:, None]
        a, b, c, d, aa, ab2, bb, ac, adbc, bd, cc, cd2, dd = k
        s, sd = X[_S], X[_D]
        pcs, pcd, pss, psd, pdd = X[_PCS], X[_PCD], X[_PSS], X[_PSD], X[_PDD]
        c0 = X[_C].copy()
        s1 = a * s + b * sd
        d1 = c * s + d * sd
        pcc1 = X[_PCC] + q_cc
        pcs1 = a * pcs + b * pcd
        pcd1 = c * pcs + d * pcd
        pss1 = aa * pss + ab2 * psd + bb * pdd + q_ss
        psd1 = ac * pss + adbc * psd + bd * pdd + q_sd
        pdd1 = cc * pss + cd2 * psd + dd * pdd + q_dd
        ell = z[self._i_ell] * self.forget

        # --- measurement update, y = c + s, every filter and coordinate at once
        if all_finite or finite.any():
            yf = y if all_finite else np.where(finite, y, 0.0)
            # Angles: y onto the branch of the refined filter's estimate (as np.unwrap
            # would), so every filter sees a continuous signal.
            gap = c0[-1, 3:] + s1[-1, 3:] - yf[3:]
            if gap.max() > math.pi or gap.min() < -math.pi:
                yf = yf.copy()
                yf[3:] += _TWO_PI * np.round(gap * (1.0 / _TWO_PI))
            nu = yf - c0 - s1
            g_c = pcc1 + pcs1  # P H^T
            g_s = pcs1 + pss1
            g_d = pcd1 + psd1
            S = g_c + g_s + self._r
            if not all_finite:
                # A missing coordinate: no update (zero gain) and no likelihood.
                keep = finite.astype(float)
                nu *= keep
                g_c, g_s, g_d = g_c * keep, g_s * keep, g_d * keep
            inv_S = 1.0 / S
            k_nu = nu * inv_S
            c0 += g_c * k_nu
            s1 += g_s * k_nu
            d1 += g_d * k_nu
            g_cS, g_sS = g_c * inv_S, g_s * inv_S
            pcc1 -= g_cS * g_c
            pcs1 -= g_cS * g_s
            pcd1 -= g_cS * g_d
            pss1 -= g_sS * g_s
            psd1 -= g_sS * g_d
            pdd1 -= g_d * inv_S * g_d
            # Log-likelihood of the innovations, pooled over the coordinates (shared w).
            nll = nu * k_nu + np.log(S)
            if not all_finite:
                nll *= keep
            ell -= nll[:-1] @ self._half  # 0.5 * sum over the coordinates

            # --- w_hat: the grid maximum refined by a parabola in log w
            j = int(np.argmax(ell))
            w_hat = self.grid[j]
            if 0 < j < self._G - 1:
                lm, l0, lp = ell[j - 1], ell[j], ell[j + 1]
                curv = lm - 2.0 * l0 + lp
                if curv < 0.0:
                    w_hat *= math.exp(self._log_step * min(max(0.5 * (lm - lp) / curv, -0.5), 0.5))

        Y = out[: 9 * n].reshape(9, M, 6)
        Y[_C], Y[_S], Y[_D] = c0, s1, d1
        Y[_PCC], Y[_PCS], Y[_PCD], Y[_PSS], Y[_PSD], Y[_PDD] = pcc1, pcs1, pcd1, pss1, psd1, pdd1
        out[self._i_ell] = ell
        out[self._i_w], out[self._i_tk], out[self._i_init] = w_hat, t, 1.0
        if not math.isfinite(out.sum()):  # NaN and inf propagate through the sum
            out[:] = z  # keep the last estimate rather than poison the state

    def predict(self, z, y, t, horizon_s) -> np.ndarray:
        """The pose (6,) predicted ``horizon_s`` ahead of the measurement ``y`` (6,) at time ``t``.

        ``y + [s(t - t_k + h) - s(t - t_k)]`` from the refined filter; a non-finite
        coordinate of ``y`` is the model's own ``c + s(t - t_k + h)`` instead (angles
        near Drake's range), so a dropout keeps the swing going."""
        n = self._n
        s, sd = z[2 * n - 6 : 2 * n], z[3 * n - 6 : 3 * n]  # the refined filter
        tau = t - z[self._i_tk]
        w = float(z[self._i_w])
        a0, b0, _, _ = oscillator_flow_scalar(w, tau, self._sigma)
        a1, b1, _, _ = oscillator_flow_scalar(w, tau + horizon_s, self._sigma)
        delta = (a1 - a0) * s + (b1 - b0) * sd
        if np.isfinite(y).all():
            return y + delta
        model = z[n - 6 : n] + a1 * s + b1 * sd
        model[3:] -= _TWO_PI * np.round(model[3:] * (1.0 / _TWO_PI))  # near Drake's angle range
        return np.where(np.isfinite(y), y + delta, model)
