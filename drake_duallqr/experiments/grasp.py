"""The apple-grasping experiment in simulation (the paper's Sect. apple grasping).

Ten trials per control cost over the paper's range (rho = -3.0 .. 0.0, 110 attempts),
each with a seeded release angle and release phase of the pendulum apple, in the grasp
preset (dynamic arm behind UR's servoJ filter, 120 Hz, the motion-capture delay, the
bellows suction cup). Results: one row per trial (Parquet) with the contacts before the
seal and the bounces, boxplots like the paper's Fig. apple-dual-lqr beside the paper's
published facts, and X/Y approach plots like Fig. apple-approach.

The table, its summary, the failure causes and the figures are
:mod:`~drake_duallqr.experiments.grasp_results`'s. ``latency_model``
(:data:`LATENCY_MODELS`): ``chain`` (the preset: motion capture + servoJ) or ``lumped``
(the earlier 45 ms block in front of the 30 ms first-order servo).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from drake_duallqr._paths import check_output_dir
from drake_duallqr.experiments.grasp_results import grasp_figures, grasp_summary, trials_table
from drake_duallqr.experiments.runner import make_task, run_tasks, write_parquet, write_text
from drake_duallqr.limits import MAX_GRID_VALUES, MAX_TRIALS
from drake_duallqr.protocol import CONTROLLERS, GRASP_RHOS
from drake_duallqr.scenario.yaml_text import Tag

__all__ = [
    "GRASP_RHOS",
    "LATENCY_MODELS",
    "trial_runs",
    "grasp_tasks",
    "check_options",
    "run_grasp_experiment",
    "run_grasp",
]

RELEASE_ANGLE_RAD = (0.25, 0.35)  # around the 0.30 rad "medium" swing, varied per trial
#: The two latency models as scenario settings over the grasp preset (which is ``chain``):
#: ``lumped`` is the 30 ms first-order servo (no servoJ filter) and the 45 ms in one block.
LATENCY_MODELS = {
    "chain": {},
    "lumped": {"arm": Tag("ServoArm", servoj=None), "latency": {"delay_s": 0.045, "period_s": 1.0 / 1200.0}},
}


def trial_runs(rho: float, trials: int, seed: int):
    """The seeded runs of one control cost: (trial, Run) pairs."""
    from drake_duallqr.scenario import Run

    # One stream per (seed, rho) so adding control costs never changes another's trials.
    rng = np.random.default_rng([seed, int(round((rho + 10.0) * 100))])
    out = []
    for i in range(trials):
        angle = rng.uniform(*RELEASE_ANGLE_RAD) * rng.choice([-1.0, 1.0])
        phase = rng.uniform(0.0, 2.0 * math.pi)
        out.append(
            (
                i,
                Run(
                    goal="central",
                    axis="none",
                    amplitude="none",
                    release_angle=float(angle),
                    release_phase=float(phase),
                ),
            )
        )
    return out


def grasp_tasks(
    rhos=GRASP_RHOS,
    trials: int = 10,
    seed: int = 0,
    controller: str = "dual",
    keep_runs=(),
    model: str = "",
    keys=None,
    latency_model: str = "chain",
    **overrides,
) -> list:
    """One runner task per trial (two workers share a control cost's trials), in the
    order of the trials table; trial 0 of each rho in ``keep_runs`` keeps its RunResult.
    ``keys``: leading columns for every row; ``latency_model``: a key of
    :data:`LATENCY_MODELS`; ``overrides``: more scenario settings, as keywords of
    :func:`~drake_duallqr.experiments.runner.make_task`."""
    if latency_model not in LATENCY_MODELS:
        raise ValueError(f"unknown latency model '{latency_model}' (expected one of {', '.join(LATENCY_MODELS)})")
    overrides = {**LATENCY_MODELS[latency_model], **overrides}
    tasks = []
    for rho in rhos:
        keep = (0,) if any(abs(rho - k) < 1e-9 for k in keep_runs) else ()
        for trial, run in trial_runs(rho, trials, seed):
            row_keys = {
                **(keys or {}),
                "rho": rho,
                "trial": trial,
                "release_angle": run.release_angle,
                "release_phase": run.release_phase,
            }
            tasks.append(
                make_task(
                    "grasp",
                    [(row_keys, run)],
                    keep=keep if trial == 0 else (),
                    controller=controller,
                    rho=float(rho),
                    model=model or None,
                    **overrides,
                )
            )
    return tasks


def check_options(rhos, trials: int, controller: str, model: str = "") -> tuple:
    """Refuse bad options before anything runs or is created; returns the control costs
    with repeats merged (a repeated rho would run the same seeded trials twice)."""
    from drake_duallqr.learning.tpgmm import load_model

    try:
        rhos = tuple(dict.fromkeys(float(r) + 0.0 for r in rhos))
    except (TypeError, ValueError):
        raise ValueError(f"rho values must be numbers, got {list(rhos)}") from None
    bad = [r for r in rhos if not (math.isfinite(r) and -10.0 <= r <= 10.0)]
    if bad or not rhos:
        raise ValueError(f"rho must be a finite number in [-10, 10], got {bad[0] if bad else 'no value'}")
    if len(rhos) > MAX_GRID_VALUES:
        raise ValueError(
            f"{len(rhos)} rho values; the grasp experiment takes at most {MAX_GRID_VALUES} (limits.MAX_GRID_VALUES)"
        )
    if not (isinstance(trials, int) and 1 <= trials <= MAX_TRIALS):
        raise ValueError(f"trials must be an integer in 1..{MAX_TRIALS} (limits.MAX_TRIALS), got {trials!r}")
    if controller not in CONTROLLERS:
        raise ValueError(f"unknown controller '{controller}' (expected one of {', '.join(CONTROLLERS)})")
    load_model(model or None)
    return rhos


def run_grasp_experiment(
    out_dir,
    rhos=GRASP_RHOS,
    trials: int = 10,
    seed: int = 0,
    controller: str = "dual",
    progress=None,
    keep_runs=(-0.3, -1.2, -3.0),
    model: str = "",
    workers: int | None = None,
    scheduler: str | None = None,
    latency_model: str = "chain",
    **overrides,
):
    """Run every trial (``workers`` local processes, default the core count, or a Dask
    ``scheduler``); write ``trials.parquet``; return (table, {rho: first RunResult}).

    ``progress(RunProgress)`` is called after each trial; ``latency_model`` and
    ``overrides`` as in :func:`grasp_tasks`. Every option, the model and the output
    directory are checked first (:func:`check_options`); the directory is created only
    when the trials are done."""
    from drake_duallqr.experiments.inputs import pinned_model

    rhos = check_options(rhos, trials, controller, model)
    out_dir = check_output_dir(out_dir, "--out", create_parents=True)
    # The model's bytes are read once; the trials load that copy, never the path again.
    with pinned_model(model, local=scheduler in (None, "local")) as (pinned, _):
        tasks = grasp_tasks(rhos, trials, seed, controller, keep_runs, pinned, latency_model=latency_model, **overrides)
        results = run_tasks(tasks, workers=workers, scheduler=scheduler, progress=progress, label="grasp")
    out_dir.mkdir(parents=True, exist_ok=True)
    df = trials_table([row for r in results for row in r.rows])
    kept = {float(res.scenario.rho): res for r in results for res in r.kept.values()}
    write_parquet(out_dir / "trials.parquet", df)
    return df, kept


def run_grasp(out_dir, rhos=None, **kw) -> dict:
    """The whole grasp experiment: the trials (:func:`run_grasp_experiment`, same
    keywords), the figures and ``summary.json``; returns the summary."""
    from drake_duallqr.plots import check_plotting

    out_dir = Path(out_dir)
    check_plotting()  # the figures come after the trials: MPLBACKEND is checked before them
    df, kept = run_grasp_experiment(out_dir, rhos=rhos or GRASP_RHOS, **kw)
    summary = grasp_summary(df)
    summary["latency_model"] = kw.get("latency_model", "chain")
    summary["figures"] = [str(p) for p in grasp_figures(df, kept, out_dir)]
    summary["trials_file"] = str(out_dir / "trials.parquet")
    write_text(out_dir / "summary.json", json.dumps(summary, indent=1, default=float))
    return summary
