"""The transcription of the paper's results (experiments/paper_results.py), checked against
sources other than itself.

``data/paper_table1.tex`` is the ``tab:best_models`` environment copied verbatim from the
paper's LaTeX source (section "Results of simulation experiment"); it is parsed here with a regular
expression of its own, independently of the report's formatter. The other checks are
relations the paper states in its text (headline percentages, which method is better
where) or that its table obeys (bold = Tukey group a, letters follow the means).
"""

import re
from pathlib import Path

import pytest

from drake_duallqr.experiments import paper_results as P
from drake_duallqr.experiments.report.table1 import headline_percentages
from drake_duallqr.protocol import CONTROLLER_LABELS, CONTROLLERS, RHOS

TEX = Path(__file__).with_name("data") / "paper_table1.tex"
_CELL = re.compile(r"^(\\textbf\{)?([0-9.]+)\\\(\\pm\\\)([0-9.]+)\\textsuperscript\{([a-z]+)\}(\})?$")
HIGHER_IS_BETTER = {"accuracy": True, "translation": False, "rotation": False}


def parse_latex_table(text):
    """``{(group label, method label, metric): (mean, sd, letters, bold)}`` and the row labels."""
    body = text.split("\\midrule", 1)[1].split("\\bottomrule", 1)[0]
    cells, labels, group = {}, [], None
    for line in body.splitlines():
        line = line.strip().rstrip("\\").strip()
        if not line or line == "\\midrule":
            continue
        head, method, *values = [c.strip() for c in line.split("&")]
        if head:
            group = re.fullmatch(r"\\multirow\[t\]\{3\}\{\*\}\{(.+)\}", head).group(1)
            labels.append(group)
        assert len(values) == 3, line
        for metric, v in zip(P.METRICS, values):
            m = _CELL.match(v)
            assert m, v
            bold = bool(m.group(1))
            assert bold == bool(m.group(5)), v
            cells[(group, method, metric)] = (float(m.group(2)), float(m.group(3)), m.group(4), bold)
    return cells, labels


@pytest.fixture(scope="module")
def latex():
    return parse_latex_table(TEX.read_text())


def test_the_latex_table_has_seven_groups_of_three_methods(latex):
    cells, labels = latex
    assert len(cells) == 7 * 3 * 3 == 63
    assert labels == [P.GROUP_LABELS[g] for g in P.OSCILLATION_GROUPS]  # our row order is the paper's
    assert {k[1] for k in cells} == {CONTROLLER_LABELS[m] for m in CONTROLLERS}


def test_transcription_matches_the_papers_latex_cell_by_cell(latex):
    cells, _ = latex
    assert len(P.TABLE1) == len(cells)
    for (g, m, metric), c in P.TABLE1.items():
        assert (c.mean, c.sd, c.letters, c.bold) == cells[(P.GROUP_LABELS[g], CONTROLLER_LABELS[m], metric)], (
            g,
            m,
            metric,
        )
    frame = P.paper_table1()
    assert list(frame.columns) == ["oscillation", "controller", "metric", "mean", "sd", "letters", "bold"]
    assert len(frame) == 63 and not frame.duplicated(["oscillation", "controller", "metric"]).any()


def test_bold_is_tukey_group_a_and_the_best_mean_carries_a():
    for g in P.OSCILLATION_GROUPS:
        for metric in P.METRICS:
            column = {m: P.TABLE1[(g, m, metric)] for m in CONTROLLERS}
            assert all(c.bold == ("a" in c.letters) for c in column.values()), (g, metric)
            pick = max if HIGHER_IS_BETTER[metric] else min
            best = pick(c.mean for c in column.values())
            assert all("a" in c.letters for c in column.values() if c.mean == best), (g, metric)
            # Letters run with the means: ordered best first, first letters never go back.
            ranked = sorted(column.values(), key=lambda c: -c.mean if HIGHER_IS_BETTER[metric] else c.mean)
            firsts = [c.letters[0] for c in ranked]
            assert firsts == sorted(firsts), (g, metric, firsts)


def _plain_headline(metric, other):
    rel = [
        (P.TABLE1[(g, "dual", metric)].mean - P.TABLE1[(g, other, metric)].mean) / P.TABLE1[(g, other, metric)].mean
        for g in P.OSCILLATION_GROUPS
    ]
    return 100.0 * sum(rel) / len(rel)


def test_headline_percentages_follow_from_the_table():
    report = headline_percentages(P.paper_table1())
    for (metric, other), printed in P.HEADLINE.items():
        pct = _plain_headline(metric, other)
        # Table 1 is rounded, so allow a little more than the printed rounding.
        assert pct == pytest.approx(printed, abs=0.35), (metric, other)
        assert report[(metric, other)] == (pytest.approx(pct, abs=1e-12), 7)
    # The conclusion's 3.7 % is what the rounded table gives; the Results section's 3.9 % is not.
    assert _plain_headline("translation", "inf") == pytest.approx(P.HEADLINE_TRANSLATION_VS_INF_CONCLUSION, abs=0.05)


def test_the_papers_statements_about_the_table_hold():
    # "DualLQR resulted in higher accuracy for all oscillations".
    for g in P.OSCILLATION_GROUPS:
        dual = P.TABLE1[(g, "dual", "accuracy")].mean
        assert all(dual >= P.TABLE1[(g, m, "accuracy")].mean for m in ("inf", "single")), g
    # "The InfLQR had lower rotated distance for medium and high orientation oscillations".
    for g in ("medium, orientation", "high, orientation"):
        assert P.TABLE1[(g, "inf", "rotation")].mean < P.TABLE1[(g, "dual", "rotation")].mean


def test_selection_facts_are_on_the_protocol():
    assert set(P.CHOSEN_RHO) == set(CONTROLLERS) == set(P.SELECTION_GROUP)
    assert all(r in RHOS for r in P.CHOSEN_RHO.values())
    assert set(P.SELECTION_GROUP.values()) <= set(P.OSCILLATION_GROUPS)
    # Hardest first: a higher level first, orientation before position at equal level.
    assert sorted(P.HARDEST_FIRST) == sorted(P.OSCILLATION_GROUPS) and P.HARDEST_FIRST[-1] == "none"
    level = {"high": 0, "medium": 1, "low": 2}
    keys = [(level[g.split(", ")[0]], g.endswith("position")) for g in P.HARDEST_FIRST[:-1]]
    assert keys == sorted(keys)
