"""Ablation: which simulation ingredients produce the paper's InfLQR-vs-DualLQR ranking?

Switches on and off, one at a time and together, what separates our kinematic 6 Hz
simulation from the authors' set-up: the 45 ms measurement latency, a controller
compute delay inside the real-time loop (the paper's explanation for InfLQR's deficit),
and arm dynamics (the grasp preset's joint-servo UR5e at 120 Hz with a first-order hold,
against the same sinusoidal target). Each variant runs the same design: DualLQR and
InfLQR at the paper's chosen rho (0.0 both), every oscillation axis at high amplitude
plus none, on a few goals.

The compute delay is measured, not assumed: :data:`MEASURED_COMPUTE_DELAY_S` is the
median per-tick difference between InfLQR's and DualLQR's ticks written as the
authors' code computes them (``benchmarks/bench_authors_tick.py``, BLAS at one thread;
``benchmarks/results.json``, ``authors_tick``; docs/performance.md section 6). Only
InfLQR gets it: DualLQR's tick is table look-ups.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from drake_duallqr._paths import check_output_dir
from drake_duallqr._yaml_tag import Tag  # (not the scenario package: the help imports this module)
from drake_duallqr.experiments.runner import make_task, run_tasks, select, write_parquet, write_text

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "VARIANTS",
    "MEASURED_COMPUTE_DELAY_S",
    "ABLATION_COLUMNS",
    "ablation_tasks",
    "run_ablation",
    "ablation_table",
]
# (numpy and pandas are imported where used: the CLI lists VARIANTS in its help.)

#: InfLQR's tick minus DualLQR's (s), median, as measured by bench_authors_tick.py
#: (results.json: authors_tick.blas_1_thread.inf_minus_dual_median_us = 1126.77 us).
MEASURED_COMPUTE_DELAY_S = 1.12677e-3
_LATENCY_600 = {"latency": {"delay_s": 0.045, "period_s": 1.0 / 600.0}}
# (the grasp preset's arm without its servoJ filter: the first-order servo)
_SINUSOID_SERVO = {"target": Tag("Sinusoid"), "arm": Tag("ServoArm", servoj=None)}
# name -> (preset, scenario settings for both controllers, extra settings for InfLQR), as
# keywords of make_task: the YAML written over the preset
VARIANTS = {
    "kinematic 6 Hz (paper preset)": ("paper", {}, {}),
    "+ 45 ms latency": ("paper", _LATENCY_600, {}),
    "+ InfLQR compute delay 1.1 ms (measured)": ("paper", {}, {"compute_delay_s": MEASURED_COMPUTE_DELAY_S}),
    "+ latency + InfLQR compute delay 1.1 ms (measured)": (
        "paper",
        _LATENCY_600,
        {"compute_delay_s": MEASURED_COMPUTE_DELAY_S},
    ),
    # (and the 45 ms in one block)
    "dynamic arm 120 Hz": ("grasp", {**_SINUSOID_SERVO, "latency": None}, {}),
    "dynamic arm 120 Hz + 45 ms latency": (
        "grasp",
        {**_SINUSOID_SERVO, "latency": {"delay_s": 0.045, "period_s": 1.0 / 1200.0}},
        {},
    ),
}
OSCILLATIONS = (
    ("none", "none"),
    ("x", "high"),
    ("y", "high"),
    ("z", "high"),
    ("roll", "high"),
    ("pitch", "high"),
    ("yaw", "high"),
)
GOALS = ("central", "x+", "yaw-")
#: The columns of ``ablation.parquet``, one row per run.
ABLATION_COLUMNS = [
    "variant",
    "controller",
    "rho",
    "axis",
    "amplitude_level",
    "goal",
    "status",
    "accuracy",
    "translation_m",
    "rotation_rad",
    "wall_time_s",
]


def ablation_tasks(variants=None, controllers=("dual", "inf"), rho=0.0, goals=GOALS, oscillations=OSCILLATIONS) -> list:
    """One runner task per (variant, controller): every oscillation x goal in it."""
    from drake_duallqr.scenario import Run

    variants = list(VARIANTS) if variants is None else list(dict.fromkeys(variants))  # a repeated name runs once
    bad = [v for v in variants if v not in VARIANTS]
    if bad or not variants:
        raise ValueError(f"unknown ablation variants {bad} (expected some of: {'; '.join(VARIANTS)})")
    tasks = []
    for name in variants:
        preset, common, inf_extra = VARIANTS[name]
        for c in controllers:
            overrides = dict(common, **(inf_extra if c == "inf" else {}))
            runs = [
                (
                    {"variant": name, "controller": c, "rho": rho, "axis": a, "amplitude_level": lvl, "goal": g},
                    Run(goal=g, axis=a, amplitude=lvl),
                )
                for a, lvl in oscillations
                for g in goals
            ]
            tasks.append(make_task(preset, runs, controller=c, rho=rho, **overrides))
    return tasks


def run_ablation(
    out_dir, variants=None, workers: int | None = None, scheduler: str | None = None, progress=None, **kw
) -> pd.DataFrame:
    """Run the variants (``workers`` local processes, default the core count, or a Dask
    ``scheduler``) and write ``ablation.parquet`` and ``ablation.md``; rows in the order
    of :func:`ablation_tasks` (``kw``: its design options). ``progress(RunProgress)``
    is called after each task."""
    out_dir = check_output_dir(out_dir, "--out", create_parents=True)
    results = run_tasks(
        ablation_tasks(variants, **kw), workers=workers, scheduler=scheduler, progress=progress, label="ablation"
    )
    out_dir.mkdir(parents=True, exist_ok=True)  # only now: a refused or interrupted run creates nothing
    df = select([row for r in results for row in r.rows], ABLATION_COLUMNS)
    write_parquet(out_dir / "ablation.parquet", df)
    write_text(out_dir / "ablation.md", ablation_table(df))
    return df


def ablation_table(df: pd.DataFrame) -> str:
    """Mean accuracy / translation per variant, controller and oscillation kind."""
    import numpy as np

    kind = np.where(df["axis"] == "none", "none", np.where(df["axis"].isin(["x", "y", "z"]), "position", "orientation"))
    d = df.assign(kind=kind)
    g = d.groupby(["variant", "kind", "controller"])[["accuracy", "translation_m"]].mean().unstack("controller")
    order = [v for v in VARIANTS if v in set(d["variant"])]
    lines = [
        "| variant | oscillation | accuracy DualLQR | accuracy InfLQR | Dual - Inf | translation DualLQR (m) | translation InfLQR (m) |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for v in order:
        for k in ("none", "position", "orientation"):
            if (v, k) not in g.index:
                continue
            row = g.loc[(v, k)]
            ad, ai = row[("accuracy", "dual")], row[("accuracy", "inf")]
            lines.append(
                f"| {v} | {k} | {ad:.3f} | {ai:.3f} | {ad - ai:+.3f} | {row[('translation_m', 'dual')]:.3f} | {row[('translation_m', 'inf')]:.3f} |"
            )
    n = d.groupby("variant").size()
    lines += [
        "",
        f"Runs per variant: {int(n.min())}"
        + ("" if n.min() == n.max() else f"..{int(n.max())}")
        + f"; not ok: {int((d['status'] != 'ok').sum())}.",
    ]
    return "\n".join(lines) + "\n"
