"""The bank's step written the textbook way: one filter and coordinate at a time with the
matrices of :mod:`~drake_duallqr.estimation.oscillator`, to check the fast
:meth:`~drake_duallqr.estimation.kalman.OscillatorBank.update` against (they agree to
round-off, tested to 1e-12); the state layout is the bank's."""

from __future__ import annotations

import numpy as np

from drake_duallqr.estimation.kalman import _TWO_PI, OscillatorBank
from drake_duallqr.estimation.oscillator import MEASUREMENT, kalman_predict, kalman_update, transition

__all__ = ["reference_update"]


def reference_update(bank: OscillatorBank, z, y, t) -> np.ndarray:
    """:meth:`OscillatorBank.update` written one filter and coordinate at a time with the
    textbook matrices of :mod:`~drake_duallqr.estimation.oscillator`; returns the new state.

    The frequency refinement fits a parabola to the three log-likelihoods around the
    grid maximum with ``numpy.polyfit`` in ``log w``.
    """
    y = np.asarray(y, dtype=float)
    finite = np.isfinite(y)
    st = bank.unpack(z)
    if not st["initialized"]:
        return bank.initial_state(y, t) if finite.all() else np.array(z, dtype=float)
    dt = t - st["t_k"]
    ws = list(bank.grid) + [st["w"]]
    x, P = st["x"].copy(), st["P"].copy()
    ell = st["log_likelihood"] * bank.forget
    transitions = [[transition(w, dt, bank.decay_rate, bank.q_c[i], bank.q_a[i]) for i in range(6)] for w in ws]
    y = y.copy()
    for i in range(3, 6):  # angles onto the branch of the refined filter's prediction
        if finite[i]:
            F, _ = transitions[-1][i]
            gap = MEASUREMENT @ F @ x[-1, i] - y[i]
            y[i] += _TWO_PI * np.round(gap / _TWO_PI)
    for m in range(len(ws)):
        for i in range(6):
            F, Q = transitions[m][i]
            x[m, i], P[m, i] = kalman_predict(x[m, i], P[m, i], F, Q)
            if finite[i]:
                x[m, i], P[m, i], nu, S = kalman_update(x[m, i], P[m, i], y[i], MEASUREMENT, bank.r[i])
                if m < bank.n_frequencies:
                    ell[m] -= 0.5 * (nu * nu / S + np.log(S))
    w = st["w"]
    if finite.any():
        j = int(np.argmax(ell))
        w = bank.grid[j]
        if 0 < j < bank.n_frequencies - 1:
            lw = np.log(bank.grid[j - 1 : j + 2])
            A2, A1, _ = np.polyfit(lw - lw[1], ell[j - 1 : j + 2], 2)
            if A2 < 0.0:
                step = lw[2] - lw[1]
                w = float(np.exp(lw[1] + np.clip(-A1 / (2.0 * A2), -0.5 * step, 0.5 * step)))
    new = bank.pack(x, P, ell, w, t)
    return new if np.all(np.isfinite(new)) else np.array(z, dtype=float)
