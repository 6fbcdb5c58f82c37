"""Table 1 under both conventions: paper | ours, paper conventions | ours, authors
conventions | difference (authors - paper conventions), per cell.

Each of our two columns is :func:`~.table1.table1` of one results set (usable runs, at
the chosen rhos, Tukey letters and bold within that set), so letters compare the methods
of one set, never the two sets.
"""

from __future__ import annotations

import pandas as pd

from drake_duallqr.experiments.paper_results import CHOSEN_RHO, METRICS, OSCILLATION_GROUPS, paper_table1
from drake_duallqr.experiments.report.formatting import DECIMALS, _md_cell, _num
from drake_duallqr.experiments.report.table1 import table1
from drake_duallqr.protocol import CONTROLLER_LABELS, CONTROLLERS

__all__ = ["FOUR_COLUMNS", "four_columns", "format_four_columns_markdown", "format_four_columns_latex"]

_KEYS = ["oscillation", "controller", "metric"]
_STATS = ["mean", "sd", "letters", "bold", "n"]
#: Columns of :func:`four_columns`.
FOUR_COLUMNS = _KEYS + [f"{s}_{c}" for s in ("paper", "ours_paper", "ours_authors") for c in _STATS] + ["diff"]


def four_columns(paper_runs, authors_runs, chosen=None, rotation_metric: str = "rotation_rad") -> pd.DataFrame:
    """Per (oscillation group, method, metric) in the paper's order: the published cell,
    ours under the paper's conventions, ours under the authors', and ``diff`` = authors'
    mean - paper conventions' mean.

    Parameters
    ----------
    paper_runs, authors_runs : usable runs (:func:`~drake_duallqr.experiments.results.usable_runs`)
        of the two results sets; any rhos, the chosen ones are selected.
    chosen : method -> rho (default the paper's, ``CHOSEN_RHO``).
    """
    chosen = dict(CHOSEN_RHO if chosen is None else chosen)
    published = paper_table1().assign(n=pd.NA).rename(columns={s: f"paper_{s}" for s in _STATS})
    out = published[_KEYS + [f"paper_{s}" for s in _STATS]]
    for name, runs in (("ours_paper", paper_runs), ("ours_authors", authors_runs)):
        t = table1(runs, chosen, rotation_metric)[_KEYS + _STATS].rename(columns={s: f"{name}_{s}" for s in _STATS})
        out = out.merge(t, on=_KEYS, how="left")
    out["diff"] = out["ours_authors_mean"] - out["ours_paper_mean"]
    return out[FOUR_COLUMNS]


def _cell(r, prefix, metric) -> str:
    mean, sd = r[f"{prefix}_mean"], r[f"{prefix}_sd"]
    if mean != mean:
        return "n/a"
    return _md_cell(mean, sd, r[f"{prefix}_letters"] or "", bool(r[f"{prefix}_bold"]), metric)


def format_four_columns_markdown(table: pd.DataFrame, rotation_metric: str = "rotation_rad") -> str:
    """Three Markdown tables (accuracy, translation, rotation), four columns per cell."""
    units = {"accuracy": "accuracy", "translation": "translation (m)", "rotation": f"rotation (rad, {rotation_metric})"}
    lines = []
    for metric in METRICS:
        t = table[table["metric"] == metric]
        lines += [
            f"### {units[metric]}",
            "",
            "| oscillation | method | paper | ours, paper conventions | ours, authors conventions | authors - paper |",
            "|---|---|---:|---:|---:|---:|",
        ]
        for g in OSCILLATION_GROUPS:
            for m in CONTROLLERS:
                r = t[(t["oscillation"] == g) & (t["controller"] == m)]
                if not len(r):
                    continue
                r = r.iloc[0]
                d = r["diff"]
                text = "n/a" if d != d else _num(d, DECIMALS[metric][0] + (1 if metric != "accuracy" else 0))
                diff = text if text.startswith(("-", "n")) else "+" + text
                label = g if m == CONTROLLERS[0] else ""
                lines.append(
                    f"| {label} | {CONTROLLER_LABELS[m]} | {_cell(r, 'paper', metric)} | {_cell(r, 'ours_paper', metric)} | "
                    f"{_cell(r, 'ours_authors', metric)} | {diff} |"
                )
        lines.append("")
    return "\n".join(lines)


def format_four_columns_latex(table: pd.DataFrame) -> str:
    """LaTeX (booktabs): one row per group and method, ``paper / ours paper / ours
    authors / difference`` for accuracy, translation and rotation (means only)."""
    cols = "ll" + "rrrr" * len(METRICS)
    head = " & ".join(f"\\multicolumn{{4}}{{c}}{{{m}}}" for m in METRICS)
    sub = " & ".join(["paper & ours P & ours A & A$-$P"] * len(METRICS))
    lines = [
        f"\\begin{{tabular}}{{{cols}}}",
        "\\toprule",
        f"oscillation & method & {head} \\\\",
        f" & & {sub} \\\\",
        "\\midrule",
    ]
    for g in OSCILLATION_GROUPS:
        for m in CONTROLLERS:
            cells = []
            for metric in METRICS:
                r = table[(table["oscillation"] == g) & (table["controller"] == m) & (table["metric"] == metric)]
                if not len(r):
                    cells += ["--"] * 4
                    continue
                r = r.iloc[0]
                dm = DECIMALS[metric][0]
                cells += [
                    _num(r["paper_mean"], dm),
                    _num(r["ours_paper_mean"], dm),
                    _num(r["ours_authors_mean"], dm),
                    "--" if r["diff"] != r["diff"] else f"{r['diff']:+.{dm}f}",
                ]
            lines.append(
                f"{g if m == CONTROLLERS[0] else ''} & {CONTROLLER_LABELS[m]} & " + " & ".join(cells) + " \\\\"
            )
    lines += ["\\bottomrule", "\\end{tabular}"]
    return "\n".join(lines) + "\n"
