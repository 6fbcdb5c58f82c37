"""Table 1 from our runs, beside the paper's, and the headline percentages.

Cells, letters and bold as the package docstring defines them ("Tukey groups",
"Headline percentage").
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from drake_duallqr.experiments.paper_results import CHOSEN_RHO, HEADLINE, METRICS, OSCILLATION_GROUPS, paper_table1
from drake_duallqr.experiments.report.selection import at_rho, chosen_rhos
from drake_duallqr.experiments.report.stats import ALPHA, compact_letter_display, tukey_pvalues
from drake_duallqr.experiments.results import metric_columns
from drake_duallqr.protocol import CONTROLLER_LABELS, CONTROLLERS, GOALS

__all__ = [
    "HIGHER_IS_BETTER",
    "TABLE1_COLUMNS",
    "table1",
    "compare_with_paper",
    "headline_percentages",
    "headline",
    "protocol_group_size",
    "small_sample_caveat",
]

#: Accuracy is better high, distances better low.
HIGHER_IS_BETTER = {"accuracy": True, "translation": False, "rotation": False}
#: Columns of :func:`table1`.
TABLE1_COLUMNS = ["oscillation", "controller", "metric", "column", "rho", "n", "mean", "sd", "letters", "bold", "best"]


def table1(df, chosen, rotation_metric="rotation_rad", alpha=ALPHA):
    """Table 1: per oscillation group and method, mean +- sd at the chosen rho, letters, bold.

    Parameters
    ----------
    df : usable runs.
    chosen : method -> rho (or :func:`~.selection.select_rho`'s result).
    rotation_metric : rotation column.
    alpha : Tukey significance level.

    Returns
    -------
    pandas.DataFrame
        One row per (oscillation, controller, metric) in the paper's order for the groups
        and methods present, columns :data:`TABLE1_COLUMNS`. A method without runs in a
        group has ``n = 0``, NaN statistics, no letters.
    """
    rhos = chosen_rhos(chosen)
    cols = metric_columns(rotation_metric)
    methods = [m for m in CONTROLLERS if m in rhos]
    groups = [g for g in OSCILLATION_GROUPS if g in set(df["oscillation"])]
    rows = []
    for g in groups:
        dg = df[df["oscillation"] == g]
        for metric, column in cols.items():
            samples = {}
            for m in methods:
                v = at_rho(dg, m, rhos[m])[column].to_numpy(dtype=float)
                samples[m] = v[np.isfinite(v)]
            tested = [m for m in methods if samples[m].size]
            means = [samples[m].mean() for m in tested]
            p = tukey_pvalues([samples[m] for m in tested])
            letters = dict(zip(tested, compact_letter_display(means, p, alpha, HIGHER_IS_BETTER[metric])))
            best = None
            if tested:
                best = tested[int(np.argmax(means) if HIGHER_IS_BETTER[metric] else np.argmin(means))]
            for m in methods:
                v = samples[m]
                rows.append(
                    {
                        "oscillation": g,
                        "controller": m,
                        "metric": metric,
                        "column": column,
                        "rho": rhos[m],
                        "n": int(v.size),
                        "mean": float(v.mean()) if v.size else math.nan,
                        "sd": float(v.std(ddof=1)) if v.size > 1 else math.nan,
                        "letters": letters.get(m, ""),
                        # Shares a letter with the best = not significantly worse than it.
                        "bold": bool(best is not None and set(letters.get(m, "")) & set(letters[best])),
                        "best": m == best,
                    }
                )
    return pd.DataFrame(rows, columns=TABLE1_COLUMNS)


def compare_with_paper(table):
    """Our Table 1 beside the paper's, cell by cell.

    Parameters
    ----------
    table : from :func:`table1`.

    Returns
    -------
    pandas.DataFrame
        63 rows in the paper's order, columns ``oscillation, controller, metric,
        ours_rho, ours_n, ours_mean, ours_sd, ours_letters, ours_bold, paper_rho,
        paper_mean, paper_sd, paper_letters, paper_bold, diff`` (ours - paper),
        ``rel_diff_pct`` (100 diff / paper), ``letters_match``, ``bold_match``. Cells we
        lack have NaN numbers and False matches.
    """
    paper = paper_table1()
    ours = table.rename(columns={c: f"ours_{c}" for c in ("rho", "n", "mean", "sd", "letters", "bold")})
    ours = ours[
        [
            "oscillation",
            "controller",
            "metric",
            "ours_rho",
            "ours_n",
            "ours_mean",
            "ours_sd",
            "ours_letters",
            "ours_bold",
        ]
    ]
    paper = paper.rename(columns={c: f"paper_{c}" for c in ("mean", "sd", "letters", "bold")})
    paper["paper_rho"] = paper["controller"].map(CHOSEN_RHO)
    out = paper.merge(ours, on=["oscillation", "controller", "metric"], how="left")
    out["diff"] = out["ours_mean"] - out["paper_mean"]
    out["rel_diff_pct"] = 100.0 * out["diff"] / out["paper_mean"]
    out["letters_match"] = out["ours_letters"].fillna("").astype(str) == out["paper_letters"]
    # Plain True/False/None so a missing cell stays distinguishable from "not bold".
    out["ours_bold"] = [None if pd.isna(v) else bool(v) for v in out["ours_bold"]]
    out["bold_match"] = [o is not None and o == p for o, p in zip(out["ours_bold"], out["paper_bold"])]
    out.loc[out["ours_mean"].isna(), "letters_match"] = False
    cols = [
        "oscillation",
        "controller",
        "metric",
        "ours_rho",
        "ours_n",
        "ours_mean",
        "ours_sd",
        "ours_letters",
        "ours_bold",
        "paper_rho",
        "paper_mean",
        "paper_sd",
        "paper_letters",
        "paper_bold",
        "diff",
        "rel_diff_pct",
        "letters_match",
        "bold_match",
    ]
    return out[cols]


def headline_percentages(table):
    """DualLQR against each other method, averaged over the oscillation groups.

    ``pct = mean over groups g of (mean_dual(g) - mean_other(g)) / mean_other(g) * 100``,
    over the groups where both means exist.

    Parameters
    ----------
    table : long frame with ``oscillation, controller, metric, mean`` (:func:`table1`
        or :func:`~drake_duallqr.experiments.paper_results.paper_table1`).

    Returns
    -------
    dict
        ``(metric, other) -> (pct, n_groups)``; pct NaN when no group has both.
    """
    pivot = table.pivot_table(index=["metric", "oscillation"], columns="controller", values="mean", aggfunc="first")
    out = {}
    for metric in METRICS:
        for other in ("inf", "single"):
            if metric not in pivot.index.get_level_values(0) or "dual" not in pivot or other not in pivot:
                out[(metric, other)] = (math.nan, 0)
                continue
            d, o = pivot.loc[metric, "dual"], pivot.loc[metric, other]
            rel = ((d - o) / o * 100.0).replace([np.inf, -np.inf], np.nan).dropna()
            out[(metric, other)] = (float(rel.mean()) if len(rel) else math.nan, int(len(rel)))
    return out


def headline(table):
    """Headline percentages: ours, the paper's, and the formula applied to the paper's table.

    Returns
    -------
    pandas.DataFrame
        Columns ``metric, other, ours_pct, n_groups, paper_pct, paper_table_pct, diff``
        (ours - paper's printed value).
    """
    ours = headline_percentages(table)
    from_paper = headline_percentages(paper_table1())
    rows = []
    for (metric, other), printed in HEADLINE.items():
        pct, n = ours[(metric, other)]
        rows.append(
            {
                "metric": metric,
                "other": other,
                "ours_pct": pct,
                "n_groups": n,
                "paper_pct": printed,
                "paper_table_pct": from_paper[(metric, other)][0],
                "diff": pct - printed,
            }
        )
    return pd.DataFrame(rows)


def protocol_group_size(group: str) -> int:
    """Runs of one method in an oscillation group at one rho under the paper's protocol:
    every goal on each of the group's three axes (without oscillation, every goal once)."""
    return len(GOALS) * (1 if group == "none" else 3)


def small_sample_caveat(tab) -> str:
    """One line when a group of Table 1 has fewer runs than the paper's protocol (its
    intervals are wide and the choice of rho rests on few runs), else ''."""
    t = tab[tab["n"] > 0]
    if t.empty:
        return ""
    short = t[t["n"] < t["oscillation"].map(protocol_group_size)]
    if short.empty:
        return ""
    row = short.loc[short["n"].idxmin()]
    return (
        f"caveat: small sample: {len(short.drop_duplicates(['oscillation', 'controller']))} group(s) of Table 1 have "
        f"fewer runs than the paper's protocol (the smallest: {int(row['n'])} runs of {CONTROLLER_LABELS.get(row['controller'], row['controller'])} in "
        f"'{row['oscillation']}', against {protocol_group_size(row['oscillation'])}); its intervals are wide "
        "and the chosen rhos rest on few runs"
    )
