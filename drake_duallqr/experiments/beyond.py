"""Latency compensation measured (docs/beyond.md): ``duallqr beyond OUT``.

Paper preset: DualLQR at rho 0, every axis at high amplitude, three goals, with 0, 45 and
100 ms of target latency, with and without the TargetPredictor. Grasp preset: rho -3.0,
-1.2 and 0.0, three seeded trials each (:func:`.grasp.trial_runs`), with and without the
predictor. Writes ``latency_paper.parquet`` and ``latency_grasp.parquet``.
"""

from __future__ import annotations

import pandas as pd

from drake_duallqr._paths import check_output_dir
from drake_duallqr.experiments.ablation import GOALS
from drake_duallqr.experiments.grasp import grasp_tasks
from drake_duallqr.experiments.grasp_results import trials_table
from drake_duallqr.experiments.runner import make_task, run_tasks, select, write_parquet
from drake_duallqr.protocol import OSCILLATION_AXES
from drake_duallqr.scenario.yaml_text import Tag

__all__ = [
    "LATENCIES_S",
    "PAPER_COLUMNS",
    "GRASP_COLUMNS",
    "paper_tasks",
    "predictor_grasp_tasks",
    "run_beyond",
    "latency_table",
    "predictor_grasp_table",
]

LATENCIES_S = (0.0, 0.045, 0.1)
GRASP_RHOS = (-3.0, -1.2, 0.0)
#: The latency measurement's delay buffer step (s).
LATENCY_PERIOD_S = 1.0 / 600.0
PAPER_COLUMNS = ["latency_ms", "predictor", "axis", "goal", "accuracy", "translation_m"]
GRASP_COLUMNS = ["predictor", "rho", "trial", "success", "accuracy", "time_to_grasp_s"]


def paper_tasks(latencies=LATENCIES_S, axes=OSCILLATION_AXES, goals=GOALS) -> list:
    """One task per (latency, predictor): DualLQR, rho 0, every axis at high x goals.
    With no latency there is nothing to predict, so only the plain controller runs."""
    from drake_duallqr.scenario import Run

    tasks = []
    for latency in latencies:
        for predict in (False, True) if latency > 0 else (False,):
            runs = [
                (
                    {"latency_ms": round(latency * 1000), "predictor": predict, "axis": a, "goal": g},
                    Run(goal=g, axis=a, amplitude="high"),
                )
                for a in axes
                for g in goals
            ]
            tasks.append(
                make_task(
                    "paper",
                    runs,
                    latency={"delay_s": latency, "period_s": LATENCY_PERIOD_S} if latency > 0 else None,
                    predictor={} if predict else None,
                )
            )
    return tasks


def predictor_grasp_tasks(rhos=GRASP_RHOS, trials: int = 3, seed: int = 0) -> list:
    """The grasp experiment's seeded trials without and with the predictor."""
    # The predictor compensates the measured target's delay, so the lumped 45 ms (with the
    # rigid cup on a hinge: the grasp preset this measurement was made with).
    return [
        t
        for predict in (False, True)
        for t in grasp_tasks(
            rhos,
            trials,
            seed,
            keys={"predictor": predict},
            latency_model="lumped",
            target=Tag("Pendulum", cup=Tag("CupParameters"), pivot="hinge"),
            predictor={} if predict else None,
        )
    ]


def run_beyond(
    out_dir,
    workers: int | None = None,
    scheduler: str | None = None,
    progress=None,
    paper: dict | None = None,
    grasp: dict | None = None,
):
    """Run both measurements (``paper`` / ``grasp``: keywords of :func:`paper_tasks` /
    :func:`predictor_grasp_tasks`), write their Parquet files; return both tables."""
    out_dir = check_output_dir(out_dir, "--out", create_parents=True)
    g_tasks = predictor_grasp_tasks(**(grasp or {}))
    p_tasks = paper_tasks(**(paper or {}))
    # The long grasp runs first, so the short paper tasks fill the workers at the end.
    results = run_tasks(g_tasks + p_tasks, workers=workers, scheduler=scheduler, progress=progress, label="beyond")
    out_dir.mkdir(parents=True, exist_ok=True)  # only now: a refused or interrupted run creates nothing

    def rows(rs):
        return [row for r in rs for row in r.rows]

    g = trials_table(rows(results[: len(g_tasks)]), GRASP_COLUMNS)
    p = select(rows(results[len(g_tasks) :]), PAPER_COLUMNS)
    write_parquet(out_dir / "latency_paper.parquet", p)
    write_parquet(out_dir / "latency_grasp.parquet", g)
    return p, g


def latency_table(p: pd.DataFrame) -> str:
    """Mean final-approach accuracy per latency and predictor, position against orientation axes."""
    kind = p["axis"].isin(["x", "y", "z"]).map({True: "position", False: "orientation"})
    return (
        p.assign(kind=kind)
        .groupby(["latency_ms", "predictor", "kind"])["accuracy"]
        .mean()
        .unstack("kind")
        .round(3)
        .to_string()
    )


def predictor_grasp_table(g: pd.DataFrame) -> str:
    """Success rate, accuracy and time to grasp per predictor and control cost."""
    agg = g.groupby(["predictor", "rho"]).agg(
        success=("success", "mean"), accuracy=("accuracy", "mean"), time_to_grasp_s=("time_to_grasp_s", "mean")
    )
    return agg.round(3).to_string()
