"""Markdown and LaTeX of the report's tables: Table 1, the side-by-side, headline, claims,
selection. Pure string building from the frames of :mod:`.table1`, :mod:`.claims` and
:mod:`.selection`; numbers are rounded as the paper prints them (:data:`DECIMALS`)."""

from __future__ import annotations

import math

import pandas as pd

from drake_duallqr.experiments.paper_results import (
    CHOSEN_RHO,
    GROUP_LABELS,
    HARDEST_FIRST,
    HEADLINE_TRANSLATION_VS_INF_CONCLUSION,
    METRICS,
    OSCILLATION_GROUPS,
    SELECTION_GROUP,
)
from drake_duallqr.experiments.report.stats import ALPHA
from drake_duallqr.protocol import CONTROLLER_LABELS, CONTROLLERS, REQUIRED_ACCURACY

__all__ = [
    "DECIMALS",
    "format_table1_markdown",
    "table1_latex_rows",
    "format_table1_latex",
    "format_comparison_markdown",
    "format_headline_markdown",
    "format_claims_markdown",
    "format_selection_markdown",
]

#: Decimals of mean and sd per metric, as the paper prints them.
DECIMALS = {"accuracy": (2, 2), "translation": (2, 3), "rotation": (2, 3)}


def _num(v, digits):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    return f"{round(float(v), digits) + 0.0:.{digits}f}"  # + 0.0: no "-0.000"


def _cell_text(mean, sd, metric, pm="±"):
    dm, ds = DECIMALS[metric]
    return f"{_num(mean, dm)}{pm}{_num(sd, ds)}"


def _md_cell(mean, sd, letters, bold, metric):
    text = _cell_text(mean, sd, metric)
    text = f"**{text}**" if bold else text
    return f"{text}<sup>{letters}</sup>" if letters else text


def format_table1_markdown(table, title="Table 1"):
    """Markdown of :func:`~.table1.table1` (bold = Tukey group of the best; letters superscript)."""
    rotation = table["column"][table["metric"] == "rotation"].iloc[0] if len(table) else "rotation_rad"
    lines = [
        f"## {title}",
        "",
        f"Mean ± sd over runs; **bold** = not significantly different from the best (Tukey HSD, "
        f"alpha {ALPHA:g}); superscripts = compact letter display. Rotation column: `{rotation}`.",
        "",
        "| Oscillation | Method | rho | n | Accuracy | Translation (m) | Rotation (rad) |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for g in OSCILLATION_GROUPS:
        tg = table[table["oscillation"] == g]
        label = GROUP_LABELS[g]  # on the group's first row only, as in the paper
        for m in CONTROLLERS:
            tm = tg[tg["controller"] == m].set_index("metric")
            if tm.empty:
                continue
            cells = [
                _md_cell(tm.at[k, "mean"], tm.at[k, "sd"], tm.at[k, "letters"], tm.at[k, "bold"], k) for k in METRICS
            ]
            lines.append(
                f"| {label} | {CONTROLLER_LABELS[m]} | {tm['rho'].iloc[0]:g} | {int(tm['n'].iloc[0])} | "
                + " | ".join(cells)
                + " |"
            )
            label = ""
    return "\n".join(lines) + "\n"


def table1_latex_rows(table):
    """The body rows of :func:`format_table1_latex`: ``\\midrule`` and one line per method.

    Laid out as the paper's ``tab:best_models``: the group label in a ``\\multirow`` on
    its first method, ``mean\\(\\pm\\)sd\\textsuperscript{letters}``, bold cells in
    ``\\textbf``.
    """
    lines = []
    for g in OSCILLATION_GROUPS:
        tg = table[table["oscillation"] == g]
        methods = [m for m in CONTROLLERS if m in set(tg["controller"])]
        if not methods:
            continue
        lines.append("        \\midrule")
        for i, m in enumerate(methods):
            tm = tg[tg["controller"] == m].set_index("metric")
            cells = []
            for k in METRICS:
                text = _cell_text(tm.at[k, "mean"], tm.at[k, "sd"], k, pm="\\(\\pm\\)")
                if tm.at[k, "letters"]:
                    text += f"\\textsuperscript{{{tm.at[k, 'letters']}}}"
                cells.append(f"\\textbf{{{text}}}" if tm.at[k, "bold"] else text)
            head = f"\\multirow[t]{{{len(methods)}}}{{*}}{{{GROUP_LABELS[g]}}}" if i == 0 else ""
            lines.append(f"        {head} & {CONTROLLER_LABELS[m]} & " + " & ".join(cells) + " \\\\")
    return lines


def format_table1_latex(table, caption=None):
    """LaTeX (booktabs, multirow) of :func:`~.table1.table1`, laid out like the paper's table."""
    rhos = table.groupby("controller")["rho"].first()
    if caption is None:
        chosen = ", ".join(f"{CONTROLLER_LABELS[m]} \\(\\rho={rhos[m]:g}\\)" for m in CONTROLLERS if m in rhos)
        caption = (
            "Performance in simulation of best models for each oscillation level \\& method "
            f"({chosen}). Each value shows the average and standard deviation. Bold values indicate "
            "the best method. Superscripts indicate grouping using Tukey's HSD test."
        )
    lines = [
        "\\begin{table}[t]",
        "    \\centering",
        f"    \\caption{{{caption}}}",
        "    \\label{tab:best_models_reproduced}",
        "    \\begin{tabular*}{\\linewidth}{@{\\extracolsep{\\fill}} llrrr}",
        "        \\toprule",
        "         Oscillation & Method & Accuracy & Translation & Rotation \\\\",
    ]
    lines += table1_latex_rows(table)
    lines += ["        \\bottomrule", "    \\end{tabular*}", "\\end{table}"]
    return "\n".join(lines) + "\n"


def format_comparison_markdown(cmp, title):
    """Markdown of :func:`~.table1.compare_with_paper`: one row per paper cell."""
    n_letters = int(cmp["letters_match"].sum())
    n_bold = int(cmp["bold_match"].sum())
    lines = [
        f"## {title}",
        "",
        f"Tukey letters agree in {n_letters} of {len(cmp)} cells, bold marks in {n_bold} of {len(cmp)}. "
        "Difference = ours - paper; relative = 100 difference / paper.",
        "",
        "| Oscillation | Method | Metric | ours (rho) | paper (rho) | ours - paper | relative % | letters ours / paper | bold ours / paper |",
        "|---|---|---|---:|---:|---:|---:|---|---|",
    ]
    for r in cmp.itertuples(index=False):
        ours = _md_cell(
            r.ours_mean,
            r.ours_sd,
            r.ours_letters if isinstance(r.ours_letters, str) else "",
            bool(r.ours_bold is True),
            r.metric,
        )
        paper = _md_cell(r.paper_mean, r.paper_sd, r.paper_letters, r.paper_bold, r.metric)
        ours_rho = "n/a" if pd.isna(r.ours_rho) else f"{r.ours_rho:g}"
        bold_ours = "n/a" if pd.isna(r.ours_mean) else ("yes" if r.ours_bold is True else "no")
        lines.append(
            f"| {GROUP_LABELS[r.oscillation]} | {CONTROLLER_LABELS[r.controller]} | {r.metric} | {ours} ({ours_rho}) | "
            f"{paper} ({r.paper_rho:g}) | {_num(r.diff, 3)} | {_num(r.rel_diff_pct, 1)} | "
            f"{r.ours_letters if isinstance(r.ours_letters, str) and r.ours_letters else 'n/a'} / {r.paper_letters} | "
            f"{bold_ours} / {'yes' if r.paper_bold else 'no'} |"
        )
    return "\n".join(lines) + "\n"


def format_headline_markdown(hl, title):
    """Markdown of :func:`~.table1.headline`, with the formula."""
    lines = [
        f"## {title}",
        "",
        "Formula: `pct = mean over the oscillation groups g of (mean_dual(g) - mean_other(g)) / mean_other(g) * 100`, "
        "each method at its chosen rho (positive = DualLQR higher; for distances negative = DualLQR travelled less). "
        "'paper table' applies the same formula to the paper's rounded Table 1; it reproduces the printed values "
        f"(the Results section prints -3.9 % for translation against InfLQR, the conclusion "
        f"{HEADLINE_TRANSLATION_VS_INF_CONCLUSION:g} %).",
        "",
        "| Metric | DualLQR vs | ours % | groups | paper printed % | paper table % | ours - printed |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for r in hl.itertuples(index=False):
        lines.append(
            f"| {r.metric} | {CONTROLLER_LABELS[r.other]} | {_num(r.ours_pct, 1)} | {r.n_groups} | "
            f"{r.paper_pct:g} | {_num(r.paper_table_pct, 1)} | {_num(r.diff, 1)} |"
        )
    return "\n".join(lines) + "\n"


def format_claims_markdown(claims, title: str | None = None, heading: bool = True):
    """Markdown list of :func:`~.claims.check_claims`, under ``## TITLE`` if given
    (``heading``: the document's ``#`` title first)."""
    lines = ["# Qualitative claims of the paper, checked on our runs", ""] if heading else []
    if title:
        lines += [f"## {title}", ""]
    for c in claims:
        lines.append(
            f"- **{'holds' if c['holds'] else 'does not hold'}**: {c['claim']}.  \n  Evidence: {c['evidence']}"
        )
    return "\n".join(lines) + "\n"


def format_selection_markdown(selections, required=REQUIRED_ACCURACY):
    """Markdown of both selection rules, beside the paper's choice.

    Parameters
    ----------
    selections : ``{rule: {method: RhoSelection}}``.
    """
    single = f"{CHOSEN_RHO['single']:g} under {SELECTION_GROUP['single'].replace(', ', ' ')}"
    lines = [
        "## Selection of rho",
        "",
        f"Rule 'paper' (used for Table 1): walk the oscillation groups from the hardest ({', '.join(HARDEST_FIRST)}); "
        f"keep the rhos whose mean accuracy reaches {required:g} in every group where any rho reaches it; choose the "
        "highest kept rho. Groups no rho reaches are skipped, and so are groups no rho kept so far reaches (harder "
        "groups win). The deciding group is the last one that lowered the highest kept rho. "
        "Rule 'hardest_group' (literal reading): the highest rho reaching it in the hardest group where any rho does, "
        f"ignoring easier groups; it cannot reproduce the paper's Single LQR choice ({single}), "
        "since Single LQR reaches the requirement under high position oscillation up to rho 1.5 by the paper's text. "
        "Fallback (both rules, when no group is reachable): the rho with the highest mean accuracy under high "
        "orientation.",
        "",
        "| Method | rule | rho | deciding group | fallback | paper rho (group) | explanation |",
        "|---|---|---:|---|---|---|---|",
    ]
    for rule, sel in selections.items():
        for m, s in sel.items():
            lines.append(
                f"| {CONTROLLER_LABELS[m]} | {rule} | {s.rho:g} | {s.deciding_group or '-'} | "
                f"{'YES' if s.fallback else 'no'} | {CHOSEN_RHO[m]:g} ({SELECTION_GROUP[m]}) | {s.explanation} |"
            )
    lines += ["", "Rhos reaching the requirement, per group (rule-independent):", ""]
    first = next(iter(selections.values()))
    for m, s in first.items():
        lines.append(f"- {CONTROLLER_LABELS[m]}:")
        for g, r in s.reachable.items():
            lines.append(f"  - {g}: {', '.join(f'{x:g}' for x in r) if r else 'none'}")
    return "\n".join(lines) + "\n"
