"""The published simulation results of the DualLQR paper, as data (and, in
:data:`GRASP`, its real-robot apple-grasping numbers).

Source: van de Ven et al., section "Results of simulation experiment", Table
``tab:best_models`` (here "Table 1") and the text around it; the same numbers are in
docs/protocol.md, "Published results". Nothing here is computed: these are the paper's rounded values, so a
percentage recomputed from them can differ in the last digit from the one the paper
printed (which was presumably computed before rounding).

Keys used across :mod:`drake_duallqr.experiments`
-------------------------------------------------
* method: ``"dual"`` (DualLQR), ``"inf"`` (InfLQR), ``"single"`` (single LQR in the end
  frame), the ``controller`` values of a sweep results table.
* oscillation group: ``"none"`` or ``"<level>, <kind>"`` with level low/medium/high and
  kind ``position`` (target axes x, y, z) or ``orientation`` (roll, pitch, yaw); the
  seven groups in Table 1's row order are :data:`OSCILLATION_GROUPS`.
* metric: ``"accuracy"`` (final-approach accuracy, 0..1), ``"translation"`` (m),
  ``"rotation"`` (rad). The authors' analysis code summed the quaternion chord for the
  rotation column (docs/protocol.md, "Metrics"), so compare it with a ``rotation_chord``
  column.
"""

from __future__ import annotations

import dataclasses

__all__ = [
    "METRICS",
    "METRIC_UNITS",
    "OSCILLATION_GROUPS",
    "GROUP_LABELS",
    "HARDEST_FIRST",
    "CHOSEN_RHO",
    "SELECTION_GROUP",
    "PaperCell",
    "TABLE1",
    "HEADLINE",
    "HEADLINE_TRANSLATION_VS_INF_CONCLUSION",
    "GRASP",
    "paper_table1",
]

METRICS = ("accuracy", "translation", "rotation")
METRIC_UNITS = {"accuracy": "", "translation": "m", "rotation": "rad"}

#: Oscillation groups in Table 1's row order.
OSCILLATION_GROUPS = (
    "none",
    "low, orientation",
    "low, position",
    "medium, orientation",
    "medium, position",
    "high, orientation",
    "high, position",
)
#: Spelling of the groups in the paper's table.
GROUP_LABELS = {
    "none": "None",
    "low, orientation": "Low, Orientation",
    "low, position": "Low, Position",
    "medium, orientation": "Medium, Orientation",
    "medium, position": "Medium, Position",
    "high, orientation": "High, Orientation",
    "high, position": "High, Position",
}
#: Groups from the hardest to the easiest, as the selection rule walks them: a higher
#: amplitude first, and at equal amplitude orientation before position (the paper found
#: orientation oscillations harder for every method).
HARDEST_FIRST = (
    "high, orientation",
    "high, position",
    "medium, orientation",
    "medium, position",
    "low, orientation",
    "low, position",
    "none",
)

#: The control cost the paper chose per method ("Results of simulation experiment").
CHOSEN_RHO = {"dual": 0.0, "inf": 0.0, "single": -0.3}
#: The oscillation group the paper named as deciding each choice.
SELECTION_GROUP = {
    "dual": "high, orientation",
    "inf": "high, position",
    "single": "medium, orientation",
}


@dataclasses.dataclass(frozen=True)
class PaperCell:
    """One cell of Table 1.

    Attributes
    ----------
    mean, sd : the printed mean and standard deviation (rounded as printed).
    letters : Tukey HSD group letters (superscript), e.g. ``"ab"``.
    bold : the paper printed the cell in bold ("best method"; in practice every cell
        whose letters contain ``a``).
    """

    mean: float
    sd: float
    letters: str
    bold: bool


# (oscillation, method, accuracy, translation m, rotation rad); cell = (mean, sd, letters,
# bold), transcribed from the LaTeX of tab:best_models.
_ROWS = (
    ("none", "dual", (0.96, 0.11, "a", True), (0.59, 0.039, "a", True), (1.69, 0.073, "a", True)),
    ("none", "inf", (0.91, 0.15, "ab", True), (0.62, 0.033, "b", False), (1.77, 0.076, "c", False)),
    ("none", "single", (0.89, 0.23, "b", False), (0.68, 0.048, "c", False), (1.73, 0.060, "b", False)),
    ("low, orientation", "dual", (0.95, 0.16, "a", True), (0.61, 0.041, "a", True), (2.42, 0.119, "a", True)),
    ("low, orientation", "inf", (0.83, 0.23, "a", True), (0.63, 0.033, "a", True), (2.47, 0.114, "a", True)),
    ("low, orientation", "single", (0.89, 0.21, "a", True), (0.77, 0.138, "b", False), (2.71, 0.208, "b", False)),
    ("low, position", "dual", (0.98, 0.10, "a", True), (0.73, 0.043, "a", True), (1.69, 0.072, "a", True)),
    ("low, position", "inf", (0.90, 0.15, "a", True), (0.76, 0.039, "a", True), (1.78, 0.075, "b", False)),
    ("low, position", "single", (0.90, 0.23, "a", True), (0.92, 0.123, "b", False), (1.74, 0.118, "ab", True)),
    ("medium, orientation", "dual", (0.92, 0.15, "a", True), (0.66, 0.081, "a", True), (3.41, 0.261, "a", True)),
    ("medium, orientation", "inf", (0.72, 0.20, "b", False), (0.66, 0.039, "a", True), (3.39, 0.192, "a", True)),
    ("medium, orientation", "single", (0.89, 0.20, "a", True), (0.91, 0.088, "b", False), (3.85, 0.487, "b", False)),
    ("medium, position", "dual", (0.95, 0.16, "a", True), (0.94, 0.102, "a", True), (1.69, 0.090, "a", True)),
    ("medium, position", "inf", (0.91, 0.19, "a", True), (1.00, 0.046, "b", False), (1.79, 0.080, "b", False)),
    ("medium, position", "single", (0.92, 0.20, "a", True), (1.31, 0.088, "c", False), (1.73, 0.060, "a", True)),
    ("high, orientation", "dual", (0.88, 0.13, "a", True), (0.65, 0.044, "a", True), (4.44, 0.279, "a", True)),
    ("high, orientation", "inf", (0.55, 0.25, "b", False), (0.69, 0.053, "a", True), (4.28, 0.271, "a", True)),
    ("high, orientation", "single", (0.77, 0.24, "a", True), (1.05, 0.101, "b", False), (5.28, 0.394, "b", False)),
    ("high, position", "dual", (0.96, 0.14, "a", True), (1.20, 0.078, "a", True), (1.69, 0.094, "a", True)),
    ("high, position", "inf", (0.91, 0.14, "a", True), (1.23, 0.054, "a", True), (1.81, 0.078, "b", False)),
    ("high, position", "single", (0.91, 0.21, "a", True), (1.75, 0.084, "b", False), (1.72, 0.064, "a", True)),
)

#: Table 1: ``TABLE1[(oscillation, method, metric)] -> PaperCell`` (63 cells).
TABLE1 = {
    (group, method, metric): PaperCell(*cell) for group, method, *cells in _ROWS for metric, cell in zip(METRICS, cells)
}

#: Headline percentages: DualLQR relative to the other method, averaged over the seven
#: oscillation groups (``HEADLINE[(metric, other_method)]``, percent; negative = DualLQR
#: travelled less).
HEADLINE = {
    ("accuracy", "inf"): 18.0,
    ("accuracy", "single"): 7.0,
    ("translation", "inf"): -3.9,
    ("translation", "single"): -26.0,
    ("rotation", "inf"): -2.8,
    ("rotation", "single"): -6.8,
}
#: The conclusion gives 3.7 % (not the Results section's 3.9 %) for the
#: translation decrease against InfLQR; 3.7 is what the rounded Table 1 gives.
HEADLINE_TRANSLATION_VS_INF_CONCLUSION = -3.7

#: The published apple-grasping experiment on the real UR5e (section "Results of apple grasping experiment"):
#: 109 of 110 attempts grasped (the failure at rho -0.3), fastest at rho -1.2 with
#: 14.9 s on average, 15.6 s for the slowest setting.
GRASP = {
    "attempts": 110,
    "successes": 109,
    "failed_rho": -0.3,
    "fastest_rho": -1.2,
    "fastest_time_s": 14.9,
    "slowest_time_s": 15.6,
}


def paper_table1():
    """Table 1 as a long DataFrame.

    Returns
    -------
    pandas.DataFrame
        63 rows in the paper's order, columns ``oscillation, controller, metric, mean,
        sd, letters, bold``.
    """
    import pandas as pd

    rows = [
        {"oscillation": g, "controller": m, "metric": k, **dataclasses.asdict(c)} for (g, m, k), c in TABLE1.items()
    ]
    return pd.DataFrame(rows)
