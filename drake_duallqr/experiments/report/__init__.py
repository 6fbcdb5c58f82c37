"""Analysis of a sweep: the paper's Fig. res-lqr, its choice of rho, Table 1 and headline.

Pipeline (pure functions; :func:`write_report` runs them all and writes the files)::

    results.load_results -> results.usable_runs -> selection.select_rho -> table1.table1 -> table1.compare_with_paper
                                                                                          -> table1.headline
                                                                     -> claims.check_claims
    stats.curve_stats -> figures.plot_accuracy_distance
    formatting.format_*  (Markdown / LaTeX of each frame)

Modules: :mod:`.stats` (Tukey HSD, letters, t-intervals), :mod:`.selection`,
:mod:`.table1`, :mod:`.claims`, :mod:`.formatting`, :mod:`.figures`,
:mod:`.write_report`. Loading lives one layer down, in
:mod:`drake_duallqr.experiments.results` (shared with the sweep). The command line is
``duallqr report`` (:mod:`drake_duallqr.cli`).

Definitions used throughout
---------------------------
* A *run* is one row of the results table; statistics use *usable* runs only: status not
  in :data:`~drake_duallqr.experiments.results.EXCLUDED_STATUSES` and finite accuracy,
  translation and rotation. Runs with status ``ik_stuck`` stay in (the arm did run; its
  poor tracking is part of the result) and are counted separately.
* *Oscillation group* (paper's Table 1 rows): ``none``, or ``"<level>, position"`` for
  target axes x, y, z and ``"<level>, orientation"`` for roll, pitch, yaw; runs of the
  three axes of a group are pooled, as are goals.
* *Selection rule* (:func:`select_rho`), rule ``"paper"``: walk the groups from the
  hardest (:data:`~drake_duallqr.experiments.paper_results.HARDEST_FIRST`) and keep the
  control costs whose mean accuracy reaches 0.88 in every group where that is possible
  at all; the chosen rho is the highest one kept. A group no rho can satisfy is skipped
  (Single LQR under high orientation), and so is a group that no rho kept so far can
  satisfy (harder groups take precedence). The *deciding group* is the last one that
  lowered the highest kept rho. This reproduces all three of the paper's statements
  ("highest control cost that reached the required accuracy under high position /
  high orientation / medium orientation oscillations"). Rule ``"hardest_group"`` is the
  literal reading "highest rho that reaches 0.88 in the hardest group where any rho
  does"; it ignores easier groups, so for Single LQR it would follow high *position*
  (1.5 by the paper's text) rather than the paper's -0.3. If no group can be satisfied,
  both rules fall back to the rho with the highest mean accuracy under high orientation.
* *Tukey groups*: per oscillation group and metric, :func:`scipy.stats.tukey_hsd` over
  the three methods at their chosen rho, letters by a compact letter display
  (:func:`compact_letter_display`), ``a`` on the best mean (highest accuracy, lowest
  distance). *Bold* = not significantly different from the best = shares a letter with
  it (the paper bolds every cell in group ``a``).
* *Headline percentage* of DualLQR against method M for a metric:
  ``mean over the oscillation groups g of (mean_dual(g) - mean_M(g)) / mean_M(g) * 100``.
  Applied to the paper's rounded Table 1 it gives +18.1, +7.1, -3.7, -25.7, -2.8, -6.8
  against the printed +18, +7.0, -3.9 (3.7 in the conclusion), -26, -2.8, -6.8.
* Confidence bars: the 95 % t-interval of the mean over runs,
  ``t(0.975, n - 1) * sd / sqrt(n)``.
"""

from drake_duallqr.experiments.report.claims import check_claims
from drake_duallqr.experiments.report.figures import plot_accuracy_distance
from drake_duallqr.experiments.report.formatting import (
    format_claims_markdown,
    format_comparison_markdown,
    format_headline_markdown,
    format_selection_markdown,
    format_table1_latex,
    format_table1_markdown,
)
from drake_duallqr.experiments.report.selection import RhoSelection, chosen_rhos, select_rho
from drake_duallqr.experiments.report.stats import ALPHA, compact_letter_display, curve_stats, tukey_pvalues
from drake_duallqr.experiments.report.table1 import compare_with_paper, headline, headline_percentages, table1
from drake_duallqr.experiments.report.write_report import default_report_dir, write_report

__all__ = [
    "ALPHA",
    "curve_stats",
    "RhoSelection",
    "select_rho",
    "chosen_rhos",
    "tukey_pvalues",
    "compact_letter_display",
    "table1",
    "compare_with_paper",
    "headline_percentages",
    "headline",
    "check_claims",
    "plot_accuracy_distance",
    "format_table1_markdown",
    "format_table1_latex",
    "format_comparison_markdown",
    "format_headline_markdown",
    "format_claims_markdown",
    "format_selection_markdown",
    "default_report_dir",
    "write_report",
]
