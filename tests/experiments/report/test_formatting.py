"""Markdown and LaTeX of the report (report.formatting)."""

from pathlib import Path

import pandas as pd

from drake_duallqr.experiments import paper_results as P
from drake_duallqr.experiments.report.formatting import (
    _num,
    format_claims_markdown,
    format_comparison_markdown,
    format_headline_markdown,
    format_selection_markdown,
    format_table1_latex,
    format_table1_markdown,
    table1_latex_rows,
)
from drake_duallqr.experiments.report.selection import select_rho
from drake_duallqr.experiments.report.table1 import compare_with_paper, headline

# The paper's tab:best_models, verbatim from its LaTeX source (see tests/experiments/test_paper_results.py).
TEX = Path(__file__).parents[1] / "data" / "paper_table1.tex"


def paper_as_table1():
    """The paper's Table 1 in the shape of report.table1.table1's result."""
    paper = P.paper_table1()
    return paper.assign(
        column=paper.metric.map({"accuracy": "accuracy", "translation": "translation_m", "rotation": "rotation_chord"}),
        rho=paper.controller.map(P.CHOSEN_RHO),
        n=40,
        best=False,
    )


def _rows(lines):
    return [" ".join(line.split()) for line in lines if line.strip()]


def test_latex_of_the_papers_numbers_is_the_papers_table():
    paper_tex = TEX.read_text().splitlines()
    start = next(i for i, line in enumerate(paper_tex) if "Oscillation & Method" in line) + 1
    end = next(i for i, line in enumerate(paper_tex) if "\\bottomrule" in line)
    assert _rows(table1_latex_rows(paper_as_table1())) == _rows(paper_tex[start:end])
    tex = format_table1_latex(paper_as_table1())
    assert tex.startswith("\\begin{table}[t]") and tex.rstrip().endswith("\\end{table}")
    assert "DualLQR \\(\\rho=0\\), InfLQR \\(\\rho=0\\), Single LQR \\(\\rho=-0.3\\)" in tex
    assert tex.count("\\midrule") == 7 and tex.count("\\toprule") == tex.count("\\bottomrule") == 1
    assert "\\caption{mine}" in format_table1_latex(paper_as_table1(), caption="mine")


def test_markdown_table1_rows_and_cells():
    md = format_table1_markdown(paper_as_table1(), title="T")
    lines = md.splitlines()
    assert lines[0] == "## T" and "Rotation column: `rotation_chord`" in md
    rows = [line for line in lines if line.startswith("| ") and not line.startswith("| Oscillation")]
    assert len(rows) == 21
    # The group label on the first method only, as in the paper.
    assert rows[0].startswith("| None | DualLQR | 0 | 40 | **0.96±0.11**<sup>a</sup> | **0.59±0.039**<sup>a</sup> |")
    assert rows[1].startswith("|  | InfLQR | 0 | 40 | **0.91±0.15**<sup>ab</sup> | 0.62±0.033<sup>b</sup> |")
    assert sum(r.startswith("| High, Orientation |") for r in rows) == 1


def test_numbers_round_like_the_paper_and_say_n_a():
    assert _num(-0.0004, 3) == "0.000" and _num(0.125, 2) == "0.12" and _num(1.005, 1) == "1.0"
    assert _num(float("nan"), 2) == "n/a" and _num(None, 2) == "n/a"


def test_comparison_headline_and_claims_markdown():
    cmp = compare_with_paper(paper_as_table1().iloc[9:])  # no "none" group
    md = format_comparison_markdown(cmp, "Side by side")
    assert "Tukey letters agree in 54 of 63 cells, bold marks in 54 of 63." in md
    assert (
        "| None | DualLQR | accuracy | n/a±n/a (n/a) | **0.96±0.11**<sup>a</sup> (0) | n/a | n/a | n/a / a | n/a / yes |"
        in md
    )
    assert (
        "| High, Orientation | InfLQR | accuracy | 0.55±0.25<sup>b</sup> (0) | 0.55±0.25<sup>b</sup> (0) | 0.000 | 0.0 | b / b | no / no |"
        in md
    )
    hl = format_headline_markdown(headline(paper_as_table1()), "H")
    assert "| translation | InfLQR | -3.7 | 7 | -3.9 | -3.7 | 0.2 |" in hl and "the conclusion -3.7 %" in hl
    claims = format_claims_markdown(
        [{"claim": "(a) x", "holds": True, "evidence": "e1"}, {"claim": "(b) y", "holds": False, "evidence": "e2"}]
    )
    assert claims.splitlines()[2:] == [
        "- **holds**: (a) x.  ",
        "  Evidence: e1",
        "- **does not hold**: (b) y.  ",
        "  Evidence: e2",
    ]


def test_selection_markdown_names_the_papers_choice():
    rows = [
        {"controller": "single", "oscillation": g, "rho": r, "accuracy": 0.9 if r <= t else 0.5}
        for g, t in (("medium, orientation", -0.3), ("none", 0.3))
        for r in (-0.3, 0.0, 0.3)
    ]
    sel = {rule: select_rho(pd.DataFrame(rows), rule=rule) for rule in ("paper", "hardest_group")}
    md = format_selection_markdown(sel)
    assert "the paper's Single LQR choice (-0.3 under medium orientation)" in md
    assert "| Single LQR | paper | -0.3 | medium, orientation | no | -0.3 (medium, orientation) |" in md
    assert "  - medium, orientation: -0.3" in md and "  - none: -0.3, 0, 0.3" in md
