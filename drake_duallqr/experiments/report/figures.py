"""The paper's Fig. res-lqr from our runs: accuracy and distance against rho (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drake_duallqr._atomic import atomic_path
from drake_duallqr.experiments.paper_results import METRICS
from drake_duallqr.experiments.report.stats import curve_stats
from drake_duallqr.experiments.results import metric_columns
from drake_duallqr.protocol import CONTROLLER_LABELS, REQUIRED_ACCURACY

__all__ = ["plot_accuracy_distance"]


def _pyplot():
    from drake_duallqr.plots import _pyplot  # Agg, and a configuration directory under a read-only HOME

    return _pyplot()


def plot_accuracy_distance(df, path, rotation_metric="rotation_rad", required=REQUIRED_ACCURACY, dpi=100):
    """The paper's Fig. res-lqr as one grid: metric against rho per oscillation level.

    Rows: accuracy, translation, rotation. Column pairs: one per method (InfLQR, Single
    LQR, DualLQR, the paper's order), position oscillations on the left of each pair and
    orientation on the right; one line per level (darker = higher, "none" in both), 95 %
    t-interval bars (:func:`~.stats.curve_stats`), the required accuracy dashed.

    Parameters
    ----------
    df : usable runs.
    path : image file to write (atomically); its suffix names the format (PNG by default).
    rotation_metric : rotation column to plot.
    required : level of the dashed line.
    dpi : resolution; 100 keeps the PNG at a few hundred kB.

    Returns
    -------
    pathlib.Path
    """
    plt = _pyplot()
    import matplotlib.cm as cm

    cols = metric_columns(rotation_metric)
    curves = {k: curve_stats(df, c) for k, c in cols.items()}
    order = ("inf", "single", "dual")
    shades = cm.Blues(np.linspace(0.35, 1.0, 4))
    fig, axes = plt.subplots(3, 6, figsize=(18, 9), sharex=True, sharey="row", squeeze=False)
    for j, method in enumerate(order):
        for k, kind in enumerate(("position", "orientation")):
            col = 2 * j + k
            levels = ("none", f"low, {kind}", f"medium, {kind}", f"high, {kind}")
            for r, metric in enumerate(METRICS):
                ax = axes[r, col]
                c = curves[metric]
                c = c[c["controller"] == method]
                for shade, group in zip(shades, levels):
                    s = c[c["oscillation"] == group]
                    if s.empty:
                        continue
                    ax.errorbar(
                        s["rho"],
                        s["mean"],
                        # The interval cut to the metric's range (curve_stats): asymmetric near a bound.
                        yerr=[s["mean"] - s["lo"], s["hi"] - s["mean"]],
                        color=shade,
                        lw=1.2,
                        marker=".",
                        ms=3,
                        capsize=2,
                        elinewidth=0.8,
                        label=group.split(",")[0],
                    )
                if metric == "accuracy":
                    ax.axhline(required, color="k", ls="--", lw=1.0)
                    # Accuracy lives in [0, 1]: wide intervals of small samples must not stretch the axis.
                    ax.set_ylim(-0.02, 1.05)
                ax.grid(alpha=0.3)
                if col == 0:
                    unit = {"accuracy": "", "translation": " (m)", "rotation": " (rad)"}[metric]
                    ax.set_ylabel(f"{metric}{unit}")
                if r == len(METRICS) - 1:
                    ax.set_xlabel("control cost rho")
            axes[0, col].set_title(f"{CONTROLLER_LABELS[method]}: {kind}", fontsize="medium")
            if j == 0:
                axes[0, col].legend(loc="lower left", fontsize="x-small", title="oscillation", title_fontsize="x-small")
    fig.suptitle(
        f"Accuracy and distance against control cost (95 % t-intervals cut to each metric's range; rotation column {rotation_metric})"
    )
    # Fixed margins: tight_layout on 18 axes costs seconds (it draws the figure twice).
    fig.subplots_adjust(left=0.045, right=0.99, bottom=0.06, top=0.92, wspace=0.08, hspace=0.08)
    path = Path(path)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".").lower() or "png")
    finally:
        plt.close(fig)
    return path
