"""Statistics of the report: Tukey HSD p-values, compact letter display, t-intervals.

Definitions are in the package docstring (:mod:`drake_duallqr.experiments.report`,
"Tukey groups" and "Confidence bars"). Pure numpy/scipy.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import stats

__all__ = ["ALPHA", "BOUNDS", "tukey_pvalues", "compact_letter_display", "curve_stats"]

#: Significance level of the Tukey HSD tests.
ALPHA = 0.05


def tukey_pvalues(samples):
    """Pairwise Tukey HSD (Tukey-Kramer for unequal sizes) p-values.

    Parameters
    ----------
    samples : sequence of k 1-D arrays.

    Returns
    -------
    numpy.ndarray
        (k, k) symmetric p-values, ones on the diagonal. With no degrees of freedom
        for the error (at most one value per sample, or an empty sample) nothing is
        testable and all p-values are 1. With zero pooled variance, where scipy gives
        NaN, a pair counts as different (0) when its means differ and as not different
        (1) when they are equal: replicates without spread make any difference certain.
    """
    samples = [np.asarray(s, dtype=float) for s in samples]
    k = len(samples)
    means = np.array([s.mean() if s.size else np.nan for s in samples])
    if k < 2 or any(s.size == 0 for s in samples) or sum(s.size for s in samples) <= k:
        return np.ones((k, k))
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        if all(s.size > 1 for s in samples):
            p = np.array(stats.tukey_hsd(*samples).pvalue, dtype=float)
        else:  # scipy refuses single-value samples; the pooled variance still serves
            p = _tukey_kramer_pvalues(samples)
    same = np.isclose(means[:, None], means[None, :], rtol=0.0, atol=1e-12)
    p = np.where(np.isnan(p), np.where(same, 1.0, 0.0), p)
    np.fill_diagonal(p, 1.0)
    return p


def _tukey_kramer_pvalues(samples):
    """Tukey-Kramer p-values from the studentized range (what scipy's tukey_hsd computes).

    ``q_ij = |m_i - m_j| / sqrt(MSE / 2 (1/n_i + 1/n_j))``, ``p = P(Q(k, N - k) > q)``,
    MSE the pooled within-sample variance; NaN where MSE is zero.
    """
    k = len(samples)
    n = np.array([s.size for s in samples], dtype=float)
    m = np.array([s.mean() for s in samples])
    dof = n.sum() - k
    mse = sum(((s - s.mean()) ** 2).sum() for s in samples) / dof
    se = np.sqrt(mse / 2.0 * (1.0 / n[:, None] + 1.0 / n[None, :]))
    q = np.abs(m[:, None] - m[None, :]) / se
    return np.where(mse > 0, stats.studentized_range.sf(q, k, dof), np.nan)


def compact_letter_display(means, pvalues, alpha=ALPHA, higher_is_better=True):
    """Compact letter display of pairwise tests (Piepho's insert-and-absorb).

    Two items share a letter exactly when their test is not significant (p >= alpha).
    Letters are assigned in order of the best item of each letter group, so the best
    mean always carries ``a``.

    Parameters
    ----------
    means : (k,) item means.
    pvalues : (k, k) symmetric pairwise p-values.
    alpha : significance level.
    higher_is_better : True for accuracy, False for distances.

    Returns
    -------
    list of str
        Letters per item, in the input order, e.g. ``["a", "ab", "b"]``.
    """
    means = np.asarray(means, dtype=float)
    p = np.asarray(pvalues, dtype=float)
    k = means.size
    if p.shape != (k, k):
        raise ValueError(f"pvalues must have shape ({k}, {k}) for {k} means, got {p.shape}")
    if k == 0:
        return []
    key = -means if higher_is_better else means
    rank = np.empty(k, dtype=int)
    rank[np.argsort(key, kind="stable")] = np.arange(k)
    columns = [frozenset(range(k))]
    for i in range(k):
        for j in range(i + 1, k):
            if not p[i, j] < alpha:
                continue
            # Insert: every letter group holding both i and j splits in two ...
            split = []
            for c in columns:
                split.extend((c - {j}, c - {i}) if i in c and j in c else (c,))
            # ... absorb: drop groups contained in another (the split creates such).
            unique = list(dict.fromkeys(split))
            columns = [c for c in unique if not any(c < o for o in unique)]
    # Letter order: by the best-ranked member, then the next, so "a" holds the best item.
    columns.sort(key=lambda c: sorted(rank[i] for i in c))
    letters = [""] * k
    for letter, c in zip("abcdefghijklmnopqrstuvwxyz", columns):
        for i in c:
            letters[i] += letter
    return letters


#: Where each metric lives: accuracy is a fraction, the distances are lengths.
BOUNDS = {"accuracy": (0.0, 1.0)}
DISTANCE_BOUNDS = (0.0, np.inf)


def curve_stats(df, column):
    """Mean and 95 % t-interval of one metric per method, oscillation group and rho.

    Parameters
    ----------
    df : usable runs with ``controller``, ``oscillation``, ``rho`` and ``column``.
    column : results column, e.g. ``"accuracy"``.

    Returns
    -------
    pandas.DataFrame
        Columns ``controller, oscillation, rho, n, mean, sd, ci95, lo, hi`` (``ci95`` is
        the half width ``t(0.975, n - 1) sd / sqrt(n)``; NaN when n < 2; ``lo`` / ``hi``
        the interval cut to the metric's range, :data:`BOUNDS`: accuracy in [0, 1], a
        distance >= 0, so a small sample's interval never claims an impossible value),
        sorted by those keys.
    """
    d = df[np.isfinite(df[column].to_numpy(dtype=float))]
    g = d.groupby(["controller", "oscillation", "rho"])[column]
    out = g.agg(n="count", mean="mean", sd="std").reset_index()
    n = out["n"].to_numpy(dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = stats.t.ppf(0.975, np.where(n > 1, n - 1, np.nan))
        out["ci95"] = t * out["sd"].to_numpy() / np.sqrt(n)
    low, high = BOUNDS.get(column, DISTANCE_BOUNDS)
    half = out["ci95"].fillna(0.0).to_numpy()
    out["lo"] = np.clip(out["mean"].to_numpy() - half, low, high)
    out["hi"] = np.clip(out["mean"].to_numpy() + half, low, high)
    return out.sort_values(["controller", "oscillation", "rho"]).reset_index(drop=True)
