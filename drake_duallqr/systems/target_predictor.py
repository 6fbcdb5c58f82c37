"""TargetPredictor: latency compensation for the measured target pose.

The paper's Discussion names the ~45 ms of motion-capture + arm latency as a cause of
lost accuracy in the grasping experiment and proposes a predictor of the fruit's future
pose. This system sits AFTER the measurement delay and predicts the target pose
``horizon_s`` ahead (the configured latency, optionally plus a control period).

Model
-----
Every pose coordinate ``i`` (positions and sxyz angles) is an offset plus a damped
sinusoid, all at ONE angular frequency ``w`` (the target swings as one body)::

    x_i(t) = c_i + s_i(t),   s_i_ddot = -2 sigma s_i_dot - (w^2 + sigma^2) s_i

i.e. ``s_i = exp(-sigma t) a_i sin(w t + phi_i)``, with a known decay rate ``sigma >= 0``
(0 by default; process noise absorbs a slow decay). Given ``w`` the model is linear, and
the six coordinates are independent: per coordinate a Kalman filter on ``(c, s, s_dot)``
(offset random walk, white-noise acceleration, measurement ``y = c + s``; the
``(s, s_dot)`` transition is the exact flow over a step).

Frequency: a bank of such filters on a log-spaced grid of ``n_frequencies`` values of
``w`` in ``frequency_bounds`` runs in parallel; each accumulates the log-likelihood of
its innovations, pooled over the six coordinates (the shared ``w``), with an exponential
memory of ``memory_s``. The estimate ``w_hat`` is the grid maximum refined by a parabola
through it and its neighbours (in ``log w``). One more filter of the same kind runs at
``w_hat`` itself (its ``w`` follows the estimate every step; ``(s, s_dot)`` are physical,
so a change of ``w`` does not disturb them) and makes the prediction.

Why a bank and not an extended Kalman filter on ``[c, s, s_dot, w]``: that EKF was built
first. It tracks well once locked, but from a wrong initial ``w`` its frequency
collapsed onto the lower bound (where the oscillator degenerates into a drifting
offset) in 2 of 6 noise seeds at 1 mm / 1 mrad of measurement noise and in most at
3 mm. Every filter of the bank is linear, its likelihood exact, and nothing can diverge;
the cost is the same order (all filters are updated at once as (M, 6) arrays).

Prediction
----------
With the refined filter's estimate made at ``t_k`` and the current measurement
``y(t)``::

    x_pred(t) = y(t) + [s(t - t_k + h) - s(t - t_k)]   (model flow from t_k)

only the oscillation's *change* over the horizon comes from the model; the current
measurement supplies the rest. Hence ``horizon_s = 0`` is an exact pass-through, a target
whose estimated oscillation is zero (static, ``a = 0``) is predicted exactly at its
measurement, and an error in the offset ``c`` never reaches the output. The output
reads the input (direct feedthrough) and the state's own time stamp ``t_k``, so it is
right whether or not this system's update at the current instant has been applied yet
(systems updating at the same instant read the pre-update state).

Robustness: a non-finite measured coordinate is skipped by every filter (no update, no
likelihood) and its output is the model's own prediction ``c + s`` (a dropout keeps the
swing going); a non-finite update leaves the state as it was. Angles: before each
update the measured angles are moved by multiples of 2 pi onto the branch of the
refined filter's estimate (as ``np.unwrap`` would), so the filters see a continuous
signal through +-pi; the output, the measurement plus a small change, stays in the
measurement's range. Without oscillation the likelihoods carry no information about
``w`` and the ``frequency`` output is meaningless; the prediction is still the
measurement.

Ports and state
---------------
Input ports:
    x_WT_measured (6): measured (delayed) target pose vector.
Output ports:
    x_WT_predicted (6): the target pose predicted ``horizon_s`` ahead.
    frequency (1): the estimate ``w_hat`` (rad/s), for logging.
State (one discrete group of :attr:`TargetPredictor.state_size`, updated every
``period_s`` from t = 0): for ``M = n_frequencies + 1`` filters (the grid, then the
refined one) and 6 coordinates, 9 rows of ``M * 6`` (member-major): ``c, s, s_dot`` and
the covariance entries ``cc, cs, cd, ss, sd, dd``; then the grid's log-likelihoods
(``n_frequencies``), ``w_hat``, ``t_k`` (time of the last update) and ``initialized``
(0/1). Before :meth:`TargetPredictor.initialize` the first finite measurement initialises
it.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

__all__ = ["TargetPredictor"]

_TWO_PI = 2.0 * math.pi
# Rows of the filter block: state, then the 6 entries of each 3x3 covariance.
_C, _S, _D, _PCC, _PCS, _PCD, _PSS, _PSD, _PDD = range(9)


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


def _flow(w, tau, sigma):
    """Exact flow ``[[a, b], [c, d]]`` of ``(s, s_dot)`` over ``tau`` at frequency ``w``
    (scalars or arrays) and decay rate ``sigma``."""
    e = np.exp(-sigma * tau)
    C, S = np.cos(w * tau), np.sin(w * tau)
    Sw = S / w
    return e * (C + sigma * Sw), e * Sw, -e * (w * S + sigma * sigma * Sw), e * (C - sigma * Sw)


def _flow_scalar(w, tau, sigma):
    """:func:`_flow` for Python floats (math, no array overhead)."""
    e = math.exp(-sigma * tau)
    C, S = math.cos(w * tau), math.sin(w * tau)
    Sw = S / w
    return e * (C + sigma * Sw), e * Sw, -e * (w * S + sigma * sigma * Sw), e * (C - sigma * Sw)


def _coefficients(a, b, c, d):
    """The 13 step coefficients: the flow (4) and ``F P F^T`` for the (s, s_dot) block
    (9): ``a^2, 2ab, b^2, ac, ad + bc, bd, c^2, 2cd, d^2``."""
    return (a, b, c, d, a * a, 2.0 * a * b, b * b, a * c, a * d + b * c, b * d, c * c, 2.0 * c * d, d * d)


class TargetPredictor(LeafSystem):
    """Predicts the target pose ``horizon_s`` ahead of its delayed measurement.

    See the module docstring for the model, the frequency bank, the prediction and the
    state layout.

    Input ports:
        x_WT_measured (6): measured target pose vector (after the latency).
    Output ports:
        x_WT_predicted (6): predicted target pose vector ``horizon_s`` ahead.
        frequency (1): estimated angular frequency of the oscillation (rad/s).

    Parameters
    ----------
    horizon_s : prediction horizon (s), >= 0; 0 is an exact pass-through.
    period_s : filter update period (s), > 0 (e.g. the control period).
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
    offset_noise : scalar or (6,), random-walk density of the offset ``c``
        (unit / sqrt(s)).
    acceleration_noise : scalar or (6,), white-noise acceleration density on ``s``
        (unit / s / sqrt(s)): how fast amplitude and phase may change.
    """

    def __init__(
        self,
        horizon_s: float,
        period_s: float,
        *,
        frequency_bounds=(0.3, 30.0),
        n_frequencies: int = 48,
        frequency_guess: float | None = None,
        memory_s: float = 5.0,
        decay_rate: float = 0.0,
        measurement_std=1e-3,
        amplitude_std=(0.15, 0.15, 0.15, 0.45, 0.45, 0.45),
        offset_noise=1e-3,
        acceleration_noise=1e-2,
    ):
        super().__init__()
        self._h = _positive("horizon_s", horizon_s, allow_zero=True)
        self._dt = _positive("period_s", period_s)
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
        self._grid = np.geomspace(w_min, w_max, G)
        self._log_step = math.log(self._grid[1] / self._grid[0])
        w0 = math.sqrt(w_min * w_max) if frequency_guess is None else float(frequency_guess)
        if not w_min <= w0 <= w_max:
            raise ValueError(f"frequency_guess must be in frequency_bounds [{w_min}, {w_max}], got {w0}")
        self._w0 = w0
        self._forget = math.exp(-self._dt / _positive("memory_s", memory_s))
        self._sigma = _positive("decay_rate", decay_rate, allow_zero=True)
        r2 = _per_coordinate("measurement_std", measurement_std) ** 2
        a2 = _per_coordinate("amplitude_std", amplitude_std) ** 2
        q_c = _per_coordinate("offset_noise", offset_noise) ** 2
        q_a = _per_coordinate("acceleration_noise", acceleration_noise) ** 2

        # Everything a step needs is fixed here; the update only multiplies and adds
        # (M, 6) arrays: filter (the grid, then the refined one) x coordinate.
        self._G, self._M = G, G + 1
        n = self._M * 6
        self._n = n
        self._r = np.tile(r2, (self._M, 1))
        self._q_c, self._q_a = np.tile(q_c, (self._M, 1)), np.tile(q_a, (self._M, 1))
        self._q_nominal = self._process_noise(self._dt)
        self._half = np.full(6, 0.5)
        # Step coefficients (13, M, 6) at the nominal period; the refined filter's row is
        # rewritten every step (its w follows the estimate).
        self._grid_and_guess = np.r_[self._grid, w0]
        self._coef_nominal = np.repeat(np.array(_coefficients(*_flow(self._grid_and_guess, self._dt, self._sigma)))[:, :, None], 6, axis=2)
        # Prior given a first measurement y0 = c + s with s unknown: c = y0 - s.
        w_all = np.repeat(np.r_[self._grid, w0], 6)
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

        default = self._initial_state(np.zeros(6), 0.0)
        default[self._i_init] = 0.0
        self._state_index = self.DeclareDiscreteState(default)
        self._x_port = self.DeclareVectorInputPort("x_WT_measured", 6)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._dt, offset_sec=0.0, update=self._update)
        deps = {self._x_port.ticket()} if self._h == 0.0 else {self._x_port.ticket(), self.xd_ticket(), self.time_ticket()}
        self._pred_port = self.DeclareVectorOutputPort("x_WT_predicted", 6, self._calc_predicted, prerequisites_of_calc=deps)
        self._w_port = self.DeclareVectorOutputPort("frequency", 1, self._calc_frequency, prerequisites_of_calc={self.xd_ticket()})

    # ------------------------------------------------------------------ ports

    def get_input_port_measured(self):
        return self._x_port

    def get_output_port_predicted(self):
        return self._pred_port

    def get_output_port_frequency(self):
        return self._w_port

    @property
    def horizon_s(self) -> float:
        return self._h

    @property
    def period_s(self) -> float:
        return self._dt

    @property
    def frequency_grid(self) -> np.ndarray:
        """The bank's grid of ``w`` (rad/s), (n_frequencies,)."""
        return self._grid.copy()

    # ------------------------------------------------------------------ state

    def initialize(self, context, x0) -> None:
        """Start every filter at the measurement ``x0`` (6,) at ``context``'s time.

        ``c = x0``, no oscillation (``s = s_dot = 0``) with the prior amplitude variance,
        likelihoods zero, ``w_hat = frequency_guess``. ``context`` is this system's own.
        """
        x0 = np.asarray(x0, dtype=float).ravel()
        if x0.shape != (6,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"x0 must be a finite pose vector of shape (6,), got {x0}")
        context.get_mutable_discrete_state(self._state_index).set_value(self._initial_state(x0, context.get_time()))

    def _initial_state(self, x0, t) -> np.ndarray:
        z = np.zeros(self.state_size)
        n = self._n
        z[:n] = np.tile(x0, self._M)
        z[3 * n:9 * n] = self._P0.ravel()
        z[self._i_w] = self._w0
        z[self._i_tk] = t
        z[self._i_init] = 1.0
        return z

    def estimate(self, context) -> dict:
        """The refined filter's estimate in ``context``: ``c, s, s_dot, amplitude`` (6,)
        (amplitude ``hypot(s, s_dot / w)``), ``w``, the grid's ``log_likelihood``
        (n_frequencies,), ``t_k`` and ``initialized``."""
        z = context.get_discrete_state(self._state_index).get_value()
        n, w = self._n, float(z[self._i_w])
        c, s, sd = (z[k * n + n - 6:k * n + n].copy() for k in (_C, _S, _D))
        return dict(c=c, s=s, s_dot=sd, amplitude=np.hypot(s, sd / w), w=w,
                    log_likelihood=z[self._i_ell].copy(), t_k=float(z[self._i_tk]),
                    initialized=bool(z[self._i_init]))

    # ------------------------------------------------------------------ maths

    def _process_noise(self, dt):
        """Per-step noise added to ``cc, ss, sd, dd``: random walk of c, white-noise
        acceleration of (s, s_dot)."""
        qa = self._q_a
        return self._q_c * dt, qa * (dt**3 / 3.0), qa * (dt * dt / 2.0), qa * dt

    def _update(self, context, discrete_state):
        z = context.get_discrete_state(self._state_index).get_value()
        y = self._x_port.Eval(context)
        t = context.get_time()
        finite = np.isfinite(y)
        all_finite = bool(finite.all())
        if z[self._i_init] == 0.0:
            if all_finite:
                discrete_state.get_mutable_vector(self._state_index).set_value(self._initial_state(y, t))
            return
        M, n = self._M, self._n
        X = z[:9 * n].reshape(9, M, 6)
        dt = t - z[self._i_tk]
        w_hat = float(z[self._i_w])

        # --- time update over dt: exact flow of (s, s_dot), F P F^T entry by entry;
        # arrays (M, 6): filter (grid..., refined) x coordinate
        if dt == self._dt:
            k = self._coef_nominal.copy()
            q_cc, q_ss, q_sd, q_dd = self._q_nominal
        else:
            k = np.repeat(np.array(_coefficients(*_flow(self._grid_and_guess, dt, self._sigma)))[:, :, None], 6, axis=2)
            q_cc, q_ss, q_sd, q_dd = self._process_noise(dt)
        k[:, -1, :] = np.array(_coefficients(*_flow_scalar(w_hat, dt, self._sigma)))[:, None]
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
        ell = z[self._i_ell] * self._forget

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
            w_hat = self._grid[j]
            if 0 < j < self._G - 1:
                lm, l0, lp = ell[j - 1], ell[j], ell[j + 1]
                curv = lm - 2.0 * l0 + lp
                if curv < 0.0:
                    w_hat *= math.exp(self._log_step * min(max(0.5 * (lm - lp) / curv, -0.5), 0.5))

        out = discrete_state.get_mutable_vector(self._state_index).get_mutable_value()
        Y = out[:9 * n].reshape(9, M, 6)
        Y[_C], Y[_S], Y[_D] = c0, s1, d1
        Y[_PCC], Y[_PCS], Y[_PCD], Y[_PSS], Y[_PSD], Y[_PDD] = pcc1, pcs1, pcd1, pss1, psd1, pdd1
        out[self._i_ell] = ell
        out[self._i_w], out[self._i_tk], out[self._i_init] = w_hat, t, 1.0
        if not math.isfinite(out.sum()):  # NaN and inf propagate through the sum
            out[:] = z  # keep the last estimate rather than poison the state

    def _calc_predicted(self, context, output: BasicVector):
        y = self._x_port.Eval(context)
        if self._h == 0.0:
            output.SetFromVector(y)
            return
        z = context.get_discrete_state(self._state_index).get_value()
        n = self._n
        s, sd = z[2 * n - 6:2 * n], z[3 * n - 6:3 * n]  # the refined filter
        tau = context.get_time() - z[self._i_tk]
        w = float(z[self._i_w])
        a0, b0, _, _ = _flow_scalar(w, tau, self._sigma)
        a1, b1, _, _ = _flow_scalar(w, tau + self._h, self._sigma)
        delta = (a1 - a0) * s + (b1 - b0) * sd
        if np.isfinite(y).all():
            output.SetFromVector(y + delta)
        else:
            model = z[n - 6:n] + a1 * s + b1 * sd
            model[3:] -= _TWO_PI * np.round(model[3:] * (1.0 / _TWO_PI))  # near Drake's angle range
            output.SetFromVector(np.where(np.isfinite(y), y + delta, model))

    def _calc_frequency(self, context, output: BasicVector):
        output.SetAtIndex(0, context.get_discrete_state(self._state_index).get_value()[self._i_w])
