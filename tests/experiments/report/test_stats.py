"""Tukey HSD p-values, compact letter display and t-intervals (report.stats)."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from drake_duallqr.experiments.report.stats import (
    _tukey_kramer_pvalues,
    compact_letter_display,
    curve_stats,
    tukey_pvalues,
)
from drake_duallqr.experiments.results import add_oscillation


def test_letters_for_a_distance_lowest_is_best(sample):
    samples = [sample(m, 0.1, 50, seed=i) for i, m in enumerate((0.0, 0.03, 3.0))]
    p = tukey_pvalues(samples)
    assert p[0, 1] > 0.05 and p[0, 2] < 1e-6 and p[1, 2] < 1e-6
    means = [s.mean() for s in samples]
    assert compact_letter_display(means, p, higher_is_better=False) == ["a", "a", "b"]
    # For a score the high mean is best and gets "a".
    assert compact_letter_display(means, p, higher_is_better=True) == ["b", "b", "a"]


def test_letters_for_a_chain(sample):
    samples = [sample(m, 0.1, 50, seed=i) for i, m in enumerate((0.0, 0.035, 0.07))]
    p = tukey_pvalues(samples)
    assert p[0, 1] > 0.05 and p[1, 2] > 0.05 and p[0, 2] < 0.05
    means = [s.mean() for s in samples]
    assert compact_letter_display(means, p, higher_is_better=False) == ["a", "ab", "b"]
    # Input order does not matter; the best (lowest) keeps "a".
    assert compact_letter_display(means[::-1], p[::-1, ::-1], higher_is_better=False) == ["b", "ab", "a"]


def test_tukey_pvalues_match_scipy(sample):
    samples = [sample(m, 0.2, n, seed=i) for i, (m, n) in enumerate(((1.0, 12), (1.1, 8), (1.5, 5)))]
    expected = stats.tukey_hsd(*samples).pvalue
    np.testing.assert_allclose(tukey_pvalues(samples), expected)
    # The fallback for single-value samples is the same Tukey-Kramer test.
    np.testing.assert_allclose(_tukey_kramer_pvalues(samples), expected, rtol=1e-6, atol=1e-9)


def test_tukey_kramer_two_groups_is_the_pooled_t_test(sample):
    # With k = 2 the studentized range is sqrt(2) |t|: Tukey's p is the two-sided t-test's.
    a, b = sample(0.0, 1.0, 9, seed=4), sample(0.8, 1.3, 6, seed=5)
    t = stats.ttest_ind(a, b, equal_var=True)
    np.testing.assert_allclose(_tukey_kramer_pvalues([a, b])[0, 1], t.pvalue, rtol=1e-6)


def test_letters_from_a_pvalue_matrix():
    means = [4.0, 3.0, 2.0, 1.0]
    p = np.ones((4, 4))
    for i, j in ((0, 2), (0, 3), (1, 3)):
        p[i, j] = p[j, i] = 0.001
    assert compact_letter_display(means, p) == ["a", "ab", "bc", "c"]
    assert compact_letter_display(means, np.ones((4, 4))) == ["a"] * 4
    different = np.zeros((4, 4))
    np.fill_diagonal(different, 1.0)
    assert compact_letter_display(means, different) == ["a", "b", "c", "d"]
    assert compact_letter_display([], np.ones((0, 0))) == []
    with pytest.raises(ValueError, match=r"pvalues must have shape \(3, 3\) for 3 means, got \(2, 2\)"):
        compact_letter_display([1.0, 2.0, 3.0], np.ones((2, 2)))


def test_letters_share_exactly_when_not_significant():
    rng = np.random.default_rng(3)
    for _ in range(300):
        k = int(rng.integers(2, 7))
        p = rng.choice([0.001, 0.5], size=(k, k))
        p = np.triu(p, 1) + np.triu(p, 1).T + np.eye(k)
        means = rng.normal(size=k)
        letters = compact_letter_display(means, p)
        for i in range(k):
            for j in range(i + 1, k):
                assert bool(set(letters[i]) & set(letters[j])) == (p[i, j] >= 0.05), (p, letters)
        assert "a" in letters[int(np.argmax(means))]


def test_tukey_pvalues_without_spread_or_replicates(sample):
    p = tukey_pvalues([np.ones(5), np.ones(5), np.full(5, 2.0)])
    np.testing.assert_array_equal(p, [[1, 1, 0], [1, 1, 0], [0, 0, 1]])
    # One value per method: no error variance, so no pair can be called different.
    np.testing.assert_array_equal(tukey_pvalues([[0.1], [0.5], [0.9]]), np.ones((3, 3)))
    assert compact_letter_display([0.1, 0.5, 0.9], np.ones((3, 3))) == ["a", "a", "a"]
    # One method with a single value is still compared through the pooled variance.
    p = tukey_pvalues([[5.0], sample(0.0, 0.1, 10), sample(0.01, 0.1, 10, seed=1)])
    assert p[0, 1] < 1e-6 and p[1, 2] > 0.5


def test_curve_stats_t_interval(synthetic):
    df = add_oscillation(synthetic())
    c = curve_stats(df, "translation_m")
    row = c[(c.controller == "dual") & (c.oscillation == "high, position") & (c.rho == 0.0)].iloc[0]
    v = df[(df.controller == "dual") & (df.oscillation == "high, position") & (df.rho == 0.0)]["translation_m"]
    assert row["n"] == 6
    assert row["ci95"] == pytest.approx(stats.t.ppf(0.975, 5) * v.std() / math.sqrt(6))
    # scipy's own interval of the mean agrees.
    lo, hi = stats.t.interval(0.95, 5, loc=v.mean(), scale=stats.sem(v))
    assert row["ci95"] == pytest.approx((hi - lo) / 2)
    one = curve_stats(df.iloc[:1], "translation_m")
    assert one["n"].iloc[0] == 1 and np.isnan(one["ci95"].iloc[0])


def test_curve_stats_intervals_stay_inside_each_metrics_range():
    # Two runs, accuracies 1.0 and 0.5: the t-interval (12.7 sd / sqrt 2) crosses both 0 and 1.
    df = pd.DataFrame(
        {
            "controller": ["dual", "dual"],
            "oscillation": ["high, orientation"] * 2,
            "rho": [0.0, 0.0],
            "accuracy": [1.0, 0.5],
            "translation_m": [0.01, 0.5],
        }
    )
    acc = curve_stats(df, "accuracy").iloc[0]
    assert acc["mean"] - acc["ci95"] < 0.0 and acc["mean"] + acc["ci95"] > 1.0  # the raw interval
    assert (acc["lo"], acc["hi"]) == (0.0, 1.0)
    dist = curve_stats(df, "translation_m").iloc[0]
    assert dist["lo"] == 0.0 and dist["hi"] == pytest.approx(dist["mean"] + dist["ci95"])
    # Far from the bounds the cut interval is the t-interval.
    wide = pd.DataFrame({**df.iloc[:1].to_dict("list"), "accuracy": [0.5]})
    wide = pd.concat([wide, wide.assign(accuracy=0.52)], ignore_index=True)
    row = curve_stats(wide, "accuracy").iloc[0]
    assert row["lo"] >= 0.0 and row["hi"] <= 1.0
    assert row["hi"] - row["lo"] == pytest.approx(
        min(1.0, row["mean"] + row["ci95"]) - max(0.0, row["mean"] - row["ci95"])
    )
