"""Claim (a) against the demonstrations' statistics: a sensitivity, not a tuning.

Claim (a) of the paper (DualLQR reaches 0.88 under every oscillation at its chosen rho
0.0) fails here through the start frame's pitch precision at the end of the task
(docs/reproduction.md). This experiment asks which statistics of the demonstrations,
none of which the paper reports, would make it hold. Each *cell* of a small factorial
(:mod:`~drake_duallqr.experiments.sensitivity_cells`) is the shipped set's generator
(same seed, so the same random draws) with three statistics changed: the dwell at the
grasp pose, the start-pose spread and the goal's pitch spread.

Every cell is trained as the shipped model (its K and seed), then DualLQR runs at rho 0
in the paper preset: no oscillation, orientation oscillation at medium and high
amplitude (roll, pitch, yaw), and position oscillation at high amplitude as a control,
on the 11 goals. Per cell: the demonstration statistic (fraction of final-approach
poses within limits; the paper's 0.88), the start- and end-frame pitch sd at t = 100 %
and the start frame's share of the pitch weight there, and the accuracy per group.
The shipped set and model are not changed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from drake_duallqr.experiments.runner import (
    RunAborted,
    RunProgress,
    WorkerDied,
    execute,
    make_task,
    run_tasks,
    select,
    write_parquet,
    write_text,
)
from drake_duallqr.experiments.sensitivity_cells import LATE_FROM, Cell, grid, pitch_at_end
from drake_duallqr.protocol import GOAL_NAMES, ORIENTATION_AXES, POSITION_AXES, REQUIRED_ACCURACY

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "OSCILLATIONS",
    "GROUPS",
    "NEAR_STATISTIC",
    "RUN_COLUMNS",
    "train_cell",
    "sensitivity_tasks",
    "run_sensitivity",
    "summarise",
    "sensitivity_table",
]

#: (axis, level) of every run in a cell: none, orientation medium and high, position high.
OSCILLATIONS = (
    (("none", "none"),)
    + tuple((a, lvl) for lvl in ("medium", "high") for a in ORIENTATION_AXES)
    + tuple((a, "high") for a in POSITION_AXES)
)
#: Accuracy groups of the summary: (name, axes, level).
GROUPS = (
    ("none", ("none",), "none"),
    ("orientation medium", ORIENTATION_AXES, "medium"),
    ("orientation high", ORIENTATION_AXES, "high"),
    ("position high", POSITION_AXES, "high"),
)
#: "Still near 0.88": the demonstration statistic within this of the paper's 0.88, the
#: tolerance tests/learning/test_demos.py allows the shipped set (0.862).
NEAR_STATISTIC = 0.04
PAPER_STATISTIC = 0.88
CELL_KEYS = ["cell", "dwell", "start_scale", "goal_pitch", "seed"]
#: The columns of ``runs.parquet``, one row per run.
RUN_COLUMNS = CELL_KEYS + [
    "axis",
    "amplitude_level",
    "goal",
    "status",
    "accuracy",
    "translation_m",
    "rotation_rad",
    "wall_time_s",
]


@dataclass(frozen=True)
class _Training:
    """What a worker needs to train one cell."""

    cell: Cell
    model_path: str
    n_demos: int
    n_components: int
    seed: int
    n_samples: int


def train_cell(job: _Training) -> dict:
    """Generate a cell's demonstrations, train and save its model; its statistics."""
    from drake_duallqr.learning.demos import demonstration_statistics, demonstrations_from_table
    from drake_duallqr.learning.tpgmm import fit_tpgmm

    df = job.cell.demonstrations(job.n_demos)
    model = fit_tpgmm(demonstrations_from_table(df, job.n_samples), n_components=job.n_components, seed=job.seed)
    model.save(job.model_path)
    stats = demonstration_statistics(df)
    c = job.cell
    return {
        "cell": c.name,
        "dwell": c.dwell,
        "start_scale": c.start_scale,
        "goal_pitch": c.goal_pitch,
        "seed": c.seed,
        "fraction_within_limits": stats["fraction_within_limits"],
        "n_final_approach": stats["n_final_approach"],
        **pitch_at_end(model),
        "em_converged": bool(model.info.get("converged")),
        "model": job.model_path,
    }


def sensitivity_tasks(models: dict, goals=GOAL_NAMES, oscillations=OSCILLATIONS, rho: float = 0.0) -> list:
    """One runner task per cell: DualLQR at ``rho`` with the cell's model (``models``:
    :class:`Cell` -> model file), every oscillation x goal, reachability checked."""
    from drake_duallqr.scenario import Run

    tasks = []
    for cell, path in models.items():
        keys = {
            "cell": cell.name,
            "dwell": cell.dwell,
            "start_scale": cell.start_scale,
            "goal_pitch": cell.goal_pitch,
            "seed": cell.seed,
        }
        runs = [
            ({**keys, "axis": a, "amplitude_level": lvl, "goal": g}, Run(goal=g, axis=a, amplitude=lvl))
            for a, lvl in oscillations
            for g in goals
        ]
        tasks.append(make_task("paper", runs, check_reachable=True, controller="dual", rho=rho, model=str(path)))
    return tasks


def run_sensitivity(
    out_dir,
    cells=None,
    goals=GOAL_NAMES,
    oscillations=OSCILLATIONS,
    n_demos: int = 40,
    n_components: int | None = None,
    seed: int | None = None,
    n_samples: int = 96,
    workers: int | None = None,
    scheduler: str | None = None,
    progress=None,
    train_progress=None,
):
    """Train every cell (default :func:`grid`), run it, write the results; return the
    summary (:func:`summarise`) and the runs.

    ``n_components`` and ``seed`` default to the shipped model's. Writes
    ``models/CELL.npz``, ``cells.parquet`` (one row per cell: training statistics and
    group accuracies), ``runs.parquet`` (:data:`RUN_COLUMNS`) and ``sensitivity.md``.
    ``train_progress`` / ``progress`` receive a :class:`RunProgress` after each trained
    model / each finished cell's runs.
    """
    import pandas as pd

    from drake_duallqr.learning.tpgmm import load_model

    cells = grid() if cells is None else list(cells)
    if not cells or len({c.name for c in cells}) != len(cells):
        raise ValueError(f"cells must be distinct and at least one, got {[c.name for c in cells]}")
    shipped = load_model() if n_components is None or seed is None else None
    n_components = shipped.n_components if n_components is None else n_components
    seed = shipped.seed if seed is None else seed
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"output directory {out_dir} is a file")
    (out_dir / "models").mkdir(parents=True, exist_ok=True)
    jobs = [
        _Training(c, str((out_dir / "models" / f"{c.name}.npz").resolve()), n_demos, n_components, seed, n_samples)
        for c in cells
    ]
    trained = [None] * len(jobs)
    prog = RunProgress(total=len(jobs))
    try:
        for i, row in execute(train_cell, jobs, workers, scheduler):
            trained[i] = row
            prog.done += 1
            if train_progress:
                train_progress(prog)
    except WorkerDied:
        raise RunAborted(
            f"a sensitivity worker died (killed, or out of memory) after training {prog.done} of {prog.total} models"
        ) from None
    results = run_tasks(
        sensitivity_tasks({c: j.model_path for c, j in zip(cells, jobs)}, goals, oscillations),
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        label="sensitivity",
    )
    runs = select([row for r in results for row in r.rows], RUN_COLUMNS)
    summary = summarise(pd.DataFrame(trained), runs)
    write_parquet(out_dir / "runs.parquet", runs)
    write_parquet(out_dir / "cells.parquet", summary)
    write_text(out_dir / "sensitivity.md", sensitivity_table(summary))
    return summary, runs


def summarise(trained: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """One row per cell: its training statistics, the mean accuracy per :data:`GROUPS`
    group and per orientation axis at high amplitude over the usable runs (status not
    ``error``/``nan``), the runs not ``ok``, and the verdicts: ``claim_a`` (every group
    run reaches 0.88), ``statistic_near`` (within :data:`NEAR_STATISTIC` of 0.88), both."""
    from drake_duallqr.experiments.results import EXCLUDED_STATUSES

    usable = runs[~runs["status"].isin(EXCLUDED_STATUSES)]
    out = trained.copy()
    group_cols = []
    for name, axes, level in GROUPS:
        sel = usable[usable["axis"].isin(axes) & (usable["amplitude_level"] == level)]
        if len(sel):
            out[name] = out["cell"].map(sel.groupby("cell")["accuracy"].mean())
            group_cols.append(name)
    for a in ORIENTATION_AXES:
        sel = usable[(usable["axis"] == a) & (usable["amplitude_level"] == "high")]
        if len(sel):
            out[f"{a} high"] = out["cell"].map(sel.groupby("cell")["accuracy"].mean())
    out["runs"] = out["cell"].map(runs.groupby("cell").size()).fillna(0).astype(int)
    out["usable"] = out["cell"].map(usable.groupby("cell").size()).fillna(0).astype(int)
    out["ik_stuck"] = out["cell"].map(runs[runs["status"] == "ik_stuck"].groupby("cell").size()).fillna(0).astype(int)
    out["claim_a"] = (out[group_cols] >= REQUIRED_ACCURACY).all(axis=1) if group_cols else False
    out["statistic_near"] = (out["fraction_within_limits"] - PAPER_STATISTIC).abs() <= NEAR_STATISTIC
    out["both"] = out["claim_a"] & out["statistic_near"]
    return out


def sensitivity_table(summary: pd.DataFrame) -> str:
    """Markdown: one line per seed-0 cell, which of them make claim (a) hold, then the
    cells rerun with other generator seeds."""
    acc = [c for c in [g[0] for g in GROUPS] + [f"{a} high" for a in ORIENTATION_AXES] if c in summary]
    head = (
        [
            "dwell",
            "start spread",
            "goal pitch (rad)",
            "demo statistic",
            "pitch sd start",
            "pitch sd end",
            "start pitch weight",
            f"same, t >= {LATE_FROM:g} %",
        ]
        + acc
        + ["(a)"]
    )
    lines = ["| " + " | ".join(head) + " |", "|" + "---:|" * (len(head) - 1) + ":---:|"]
    main = summary[summary["seed"] == 0]
    for _, r in main.iterrows():
        vals = _cell_labels(r) + [
            f"{r['fraction_within_limits']:.3f}",
            f"{r['pitch_sd_start']:.3f}",
            f"{r['pitch_sd_end']:.4f}",
            f"{r['start_pitch_weight']:.3f}",
            f"{r['start_pitch_weight_late']:.3f}",
        ]
        lines.append("| " + " | ".join(vals + [_bold_if_met(r[c]) for c in acc] + [_verdict(r)]) + " |")
    lines += [
        "",
        f"Claim (a) holds (every group >= {REQUIRED_ACCURACY:g}) in {int(main['claim_a'].sum())} of {len(main)} cells; "
        f"with the demonstration statistic also within {NEAR_STATISTIC:g} of {PAPER_STATISTIC:g} (**yes**) in {int(main['both'].sum())}.",
    ]
    others = summary[summary["seed"] != 0]
    if len(others):
        seeds = sorted(summary["seed"].unique())
        cols = [c for c in ("orientation medium", "orientation high", "pitch high") if c in summary]
        lines += [
            "",
            "Other generator seeds (" + " / ".join(f"seed {k}" for k in seeds) + "):",
            "",
            "| dwell | start spread | goal pitch (rad) | demo statistic | " + " | ".join(cols) + " | (a) |",
            "|" + "---:|" * (4 + len(cols)) + ":---:|",
        ]
        key = ["dwell", "start_scale", "goal_pitch"]
        for _, group in summary[summary.set_index(key).index.isin(others.set_index(key).index)].groupby(
            key, sort=False
        ):
            g = group.set_index("seed").reindex(seeds)
            vals = _cell_labels(g.iloc[0]) + [" / ".join(f"{v:.3f}" for v in g["fraction_within_limits"])]
            vals += [" / ".join(_bold_if_met(v) for v in g[c]) for c in cols] + [
                " / ".join(_verdict(r) or "no" for _, r in g.iterrows())
            ]
            lines.append("| " + " | ".join(vals) + " |")
    lines += [
        "",
        f"Runs: {int(summary['runs'].sum())}, usable {int(summary['usable'].sum())} (ik_stuck {int(summary['ik_stuck'].sum())}, kept as in Table 1).",
    ]
    return "\n".join(lines) + "\n"


def _cell_labels(r) -> list:
    return [f"{100 * r['dwell']:.0f} %", f"x{r['start_scale']:g}", f"+-{r['goal_pitch']:g}"]


def _verdict(r) -> str:
    return "**yes**" if r["both"] else ("yes, statistic far" if r["claim_a"] else "")


def _bold_if_met(v) -> str:
    return "--" if v != v else (f"**{v:.2f}**" if v >= REQUIRED_ACCURACY else f"{v:.2f}")
