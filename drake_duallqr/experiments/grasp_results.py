"""What the grasp trials give: the trials table (one row per trial, ``trials.parquet``),
its summary and its figures.

A failed trial's cause (column ``failure``): ``timeout`` (the trajectory ended without
the apple ever touching the cup), ``slip`` (a contact of at least :data:`SLIP_CONTACT_S`
without a seal: the apple rested or slid against the cup, as at the paper's failure),
``bounce`` (only shorter contacts: the apple was pushed off each time), or the run's
status when it did not run to the end.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from drake_duallqr.experiments.runner import select
from drake_duallqr.protocol import REQUIRED_ACCURACY

__all__ = ["TRIAL_COLUMNS", "SLIP_CONTACT_S", "failure_cause", "trials_table", "grasp_summary", "grasp_figures"]

#: A contact without a seal at least this long is a slip, shorter ones bounces (s).
SLIP_CONTACT_S = 0.1
#: The columns of ``trials.parquet``, one row per trial.
TRIAL_COLUMNS = [
    "rho",
    "trial",
    "release_angle",
    "release_phase",
    "success",
    "time_to_grasp_s",
    "accuracy",
    "n_final",
    "translation_m",
    "rotation_rad",
    "rotation_chord",
    "min_pressure_bar",
    "contacts",
    "bounces",
    "longest_contact_s",
    "contact_time_s",
    "failure",
    "status",
    "wall_time_s",
]


def failure_cause(row) -> str:
    """Why a trial failed (see the module docstring); ``""`` for a success."""
    if bool(row.get("success")):
        return ""
    if row.get("status") not in (None, "ok"):
        return str(row["status"])
    contacts = row.get("contacts")
    if contacts is None or (isinstance(contacts, float) and math.isnan(contacts)):
        return "timeout"  # a cup that keeps no contact book (the rigid one)
    if contacts == 0:
        return "timeout"
    return "slip" if row.get("longest_contact_s", 0.0) >= SLIP_CONTACT_S else "bounce"


def trials_table(rows, columns=TRIAL_COLUMNS) -> pd.DataFrame:
    """Runner rows -> a trials table of ``columns``; a run with no grasp (or no
    metrics) did not succeed."""
    return select([{**r, "success": bool(r.get("success")), "failure": failure_cause(r)} for r in rows], columns)


def grasp_summary(df: pd.DataFrame) -> dict:
    """Success rate, failures and their causes, the time to grasp per control cost (over
    every attempt, as the paper: a failure counts with the trajectory's duration), the
    contacts before the seal and the bounces, and the spread of the time at rho <= -1.8
    (where the paper saw large variation) against the rest."""
    per = df.groupby("rho").agg(
        trials=("trial", "size"),
        successes=("success", "sum"),
        time_to_grasp_s=("time_to_grasp_s", "mean"),
        time_sd_s=("time_to_grasp_s", "std"),
        time_min_s=("time_to_grasp_s", "min"),
        time_max_s=("time_to_grasp_s", "max"),
        accuracy=("accuracy", "mean"),
        translation_m=("translation_m", "mean"),
        contacts=("contacts", "mean"),
        bounces=("bounces", "mean"),
        trials_bounced=("bounces", lambda b: int((b > 0).sum())),
    )
    ok = df[df["success"]]
    fastest = ok.groupby("rho")["time_to_grasp_s"].mean()
    failed = df[~df["success"]]
    low = df["rho"] <= -1.8 + 1e-9
    distribution = {
        f"{rho:g}": {str(int(k)): int(v) for k, v in g["contacts"].dropna().value_counts().sort_index().items()}
        for rho, g in df.groupby("rho")
    }
    return {
        "attempts": int(len(df)),
        "successes": int(df["success"].sum()),
        "success_rate": float(df["success"].mean()) if len(df) else 0.0,
        "fastest_rho": float(fastest.idxmin()) if len(fastest) else None,
        "fastest_time_s": float(fastest.min()) if len(fastest) else None,
        "slowest_time_s": float(fastest.max()) if len(fastest) else None,
        "failures": [
            {
                "rho": float(r["rho"]),
                "trial": int(r["trial"]),
                "failure": r["failure"],
                "contacts": r["contacts"],
                "bounces": r["bounces"],
                "longest_contact_s": r["longest_contact_s"],
            }
            for _, r in failed.iterrows()
        ],
        "contacts_per_trial": distribution,
        "time_sd_rho_le_-1.8_s": float(df.loc[low, "time_to_grasp_s"].std()) if low.sum() > 1 else None,
        "time_sd_rho_gt_-1.8_s": float(df.loc[~low, "time_to_grasp_s"].std()) if (~low).sum() > 1 else None,
        "per_rho": per.reset_index().to_dict(orient="records"),
    }


def grasp_figures(df: pd.DataFrame, kept: dict, out_dir) -> list:
    """Boxplots (accuracy, translation, time to grasp against rho; failures as X), the
    time to grasp beside the paper's published facts, the contacts before the seal per
    rho, and the X/Y approach plots of the kept runs. Returns the PNG paths."""
    from drake_duallqr.plots import _pyplot

    plt = _pyplot()  # Agg, and a configuration directory under a read-only HOME

    from drake_duallqr.plots import approach_plot, save_figure

    out_dir = Path(out_dir)
    rhos = sorted(df["rho"].unique())
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for ax, col, label in zip(
        axes,
        ("accuracy", "translation_m", "time_to_grasp_s"),
        ("final-approach accuracy", "translation (m)", "time to grasp (s)"),
    ):
        _boxplot(ax, df, rhos, col, label)
        if col == "accuracy":
            ax.axhline(REQUIRED_ACCURACY, color="k", ls="--", lw=0.8)
    fig.tight_layout()
    paths = [save_figure(fig, out_dir / "grasp_boxplots.png", dpi=100)]
    paths.append(_paper_figure(df, rhos, out_dir / "grasp_vs_paper.png"))
    paths.append(_contacts_figure(df, rhos, out_dir / "grasp_contacts.png"))
    for rho, result in sorted(kept.items()):
        p = out_dir / f"grasp_approach_rho{rho:+.1f}.png"
        approach_plot(result, p, title=f"DualLQR grasp, rho {rho:g}")
        paths.append(p)
    return paths


def _boxplot(ax, df, rhos, col, label, failures=True):
    """The successful attempts' ``col`` per rho as boxes, the failed ones as X (the paper's style)."""
    data = [df.loc[(df["rho"] == r) & df["success"], col].dropna().to_numpy() for r in rhos]
    ax.boxplot(data, positions=range(len(rhos)), widths=0.6)
    fails = [(i, v) for i, r in enumerate(rhos) for v in df.loc[(df["rho"] == r) & ~df["success"], col].dropna()]
    if failures and fails:
        ax.scatter(*zip(*fails), marker="x", color="tab:red", zorder=3, label="failed")
        ax.legend(fontsize="small")
    ax.set_xticks(range(len(rhos)), [f"{r:g}" for r in rhos], rotation=60)
    ax.set_xlabel("rho")
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)


def _paper_figure(df, rhos, path):
    """Ours (boxplots of the time to grasp) beside the paper's figure as far as its text
    states it (the figure itself is not published here): the fastest rho -1.2 at 14.9 s
    on average, 15.6 s for the slowest setting, the one failure at -0.3, large variation
    at rho <= -1.8 and slightly slower above -1.2."""
    import matplotlib.pyplot as plt

    from drake_duallqr.experiments.paper_results import GRASP
    from drake_duallqr.plots import save_figure

    fig, (ours, paper) = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
    _boxplot(ours, df, rhos, "time_to_grasp_s", "time to grasp (s)")
    ours.set_title(f"simulated: {int(df['success'].sum())}/{len(df)} grasped")
    index = {round(r, 1): i for i, r in enumerate(rhos)}
    paper.axhline(
        GRASP["slowest_time_s"],
        color="0.4",
        ls="--",
        lw=1,
        label=f"slowest setting, mean {GRASP['slowest_time_s']:g} s",
    )
    if round(GRASP["fastest_rho"], 1) in index:
        paper.scatter(
            [index[round(GRASP["fastest_rho"], 1)]],
            [GRASP["fastest_time_s"]],
            marker="D",
            color="tab:blue",
            zorder=3,
            label=f"fastest, rho {GRASP['fastest_rho']:g}: mean {GRASP['fastest_time_s']:g} s",
        )
    low = [i for r, i in index.items() if r <= -1.8 + 1e-9]
    if low:
        paper.axvspan(
            min(low) - 0.4, max(low) + 0.4, color="tab:orange", alpha=0.15, label="rho <= -1.8: large variation"
        )
    above = [i for r, i in index.items() if r > GRASP["fastest_rho"] + 1e-9]
    if above:
        paper.axvspan(
            min(above) - 0.4, max(above) + 0.4, color="tab:green", alpha=0.1, label="above -1.2: slightly slower"
        )
    if round(GRASP["failed_rho"], 1) in index:
        paper.scatter(
            [index[round(GRASP["failed_rho"], 1)]],
            [GRASP["slowest_time_s"] + 0.4],
            marker="x",
            color="tab:red",
            zorder=3,
            label="the one failure",
        )
    times = df["time_to_grasp_s"].dropna()
    low_y = min([GRASP["fastest_time_s"]] + ([times.min()] if len(times) else []))
    high_y = max([GRASP["slowest_time_s"] + 0.4] + ([times.max()] if len(times) else []))
    ours.set_ylim(low_y - 0.2, high_y + 0.2)
    paper.set_xticks(range(len(rhos)), [f"{r:g}" for r in rhos], rotation=60)
    paper.set_xlabel("rho")
    paper.set_title(f"paper (real UR5e): {GRASP['successes']}/{GRASP['attempts']}, as its text states it")
    paper.legend(fontsize="x-small", loc="lower left")
    paper.grid(alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path, dpi=100)


def _contacts_figure(df, rhos, path):
    """Trials per rho by their number of contacts before the seal (0, 1, 2, 3+), and the mean bounces."""
    import matplotlib.pyplot as plt

    from drake_duallqr.plots import save_figure

    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    contacts = df["contacts"].fillna(-1).astype(int).clip(upper=3)
    bottom = np.zeros(len(rhos))
    for n, label in ((0, "0 (sealed before touching)"), (1, "1"), (2, "2"), (3, "3 or more")):
        counts = np.array([int(((df["rho"] == r) & (contacts == n)).sum()) for r in rhos])
        ax.bar(range(len(rhos)), counts, bottom=bottom, label=label, width=0.7)
        bottom += counts
    ax.set_xticks(range(len(rhos)), [f"{r:g}" for r in rhos], rotation=60)
    ax.set_xlabel("rho")
    ax.set_ylabel("trials")
    ax.set_title("contacts before the seal (or the end)")
    ax.legend(fontsize="small", title="contacts", ncol=2)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    return save_figure(fig, path, dpi=100)
