"""Attribution: what each convention switch does to the paper's InfLQR-vs-DualLQR ranking.

The variants (:mod:`~drake_duallqr.experiments.attribution_variants`) are the switches of
:mod:`drake_duallqr.conventions` ablated one at a time, both ways (``paper + S`` and
``authors - S``), the two named sets themselves and the InfLQR compute delay. Every
variant runs the design of Table 1 at the paper's chosen rhos
(:data:`~drake_duallqr.experiments.paper_results.CHOSEN_RHO`): no oscillation and the six
axes at the three levels, on the 11 goals, for the three controllers (627 runs).

A variant whose training switches (``frame_transform``, ``em_init``, ``n_components``,
``pairing``) are neither set's gets its own model, trained from the shipped
demonstrations as ``duallqr train`` does (seed 0, the default regularisation) and cached
in ``OUT/models/``; the named sets use the shipped models. Each (variant, controller)
is written to ``OUT/runs/`` as it finishes, so a stopped run resumes where it stopped.
The summary (:mod:`drake_duallqr.experiments.attribution_table`) is what the switch does
to the Dual - Inf accuracy gap, to DualLQR's pitch accuracy and to ``ik_stuck`` rates.

The authors' EM starts from random responsibilities, so their model is one draw of many:
:func:`run_em_seeds` repeats chosen variants with every model retrained at other EM
seeds (one directory per seed) and tabulates the spread (``em_seeds.md``).
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

from drake_duallqr.experiments.attribution_variants import OSCILLATIONS, Variant, variants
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
from drake_duallqr.limits import MAX_SEED
from drake_duallqr.protocol import GOAL_NAMES

__all__ = [
    "RUN_COLUMNS",
    "model_path",
    "train_model",
    "attribution_tasks",
    "run_attribution",
    "run_em_seeds",
    "read_runs",
    "write_table1",
]

KEY_COLUMNS = ["variant", "base", "switch", "controller", "rho", "axis", "amplitude_level", "goal"]
#: The columns of ``attribution.parquet``, one row per run (``run_id`` as the sweep's,
#: prefixed by the variant, so :func:`~drake_duallqr.experiments.results.load_results`
#: reads the file).
RUN_COLUMNS = (
    ["run_id"]
    + KEY_COLUMNS
    + ["status", "accuracy", "translation_m", "rotation_rad", "rotation_chord", "ik_error_max_m", "wall_time_s"]
)


# ----------------------------------------------------------------------------- models
def model_path(conventions, models_dir, em_seed: int = 0) -> Path:
    """The model a run under ``conventions`` uses: the shipped one when a named set's
    training switches are these and ``em_seed`` is 0 (the shipped models' seed), else
    ``models_dir/KEY.npz`` (trained by :func:`train_model`), KEY naming the training
    switches and a non-zero seed."""
    from drake_duallqr.conventions import NAMED, shipped_model_path

    if em_seed == 0 and any(c.training() == conventions.training() for c in NAMED.values()):
        return shipped_model_path(conventions)
    key = ",".join(f"{k}={v}" for k, v in conventions.training().items()) + (f",em_seed={em_seed}" if em_seed else "")
    return Path(models_dir) / (re.sub(r"[^A-Za-z0-9=,._-]+", "_", key) + ".npz")


def train_model(job) -> str:
    """Train ``(conventions, path, em_seed)`` from the shipped demonstrations as ``duallqr
    train --seed EM_SEED`` does (default regularisation and rate), under its training
    switches; save to ``path`` and return it."""
    from drake_duallqr.learning.demos import load_demonstrations
    from drake_duallqr.learning.tpgmm import fit_tpgmm

    conventions, path, em_seed = job
    model = fit_tpgmm(load_demonstrations(), seed=em_seed, **conventions.fit_options())
    model.save(path)
    return str(path)


def _check_em_seed(out_dir: Path, em_seed: int) -> None:
    """``OUT/_attribution.json`` records the EM seed of OUT's runs; another seed is refused
    (its runs would be taken for done). A directory without it holds seed 0's."""
    import json

    marker = out_dir / "_attribution.json"
    if marker.exists():
        try:
            found = int(json.loads(marker.read_text())["em_seed"])
        except (ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"{marker} is not an attribution record ({exc}); give another directory") from None
    else:
        found = 0 if any((out_dir / "runs").glob("*.parquet")) else em_seed
    if found != em_seed:
        raise ValueError(f"{out_dir} holds the attribution at EM seed {found}, not {em_seed}: give another directory")
    if not marker.exists():
        write_text(marker, json.dumps({"em_seed": em_seed}) + "\n")


# ----------------------------------------------------------------------------- runs
def attribution_tasks(variant_list, models: dict, rhos=None, goals=GOAL_NAMES, oscillations=OSCILLATIONS) -> list:
    """``[(variant, controller, Task)]``: one runner task per variant and controller, its
    runs every oscillation x goal at the controller's chosen rho (``rhos``, default the
    paper's), reachability checked. ``models``: variant name -> model file."""
    from drake_duallqr.experiments.paper_results import CHOSEN_RHO
    from drake_duallqr.experiments.sweep_design import run_id
    from drake_duallqr.scenario import Run

    rhos = CHOSEN_RHO if rhos is None else rhos
    out = []
    for v in variant_list:
        for c in v.controllers:
            rho = float(rhos[c])
            runs = []
            for a, lvl in oscillations:
                for g in goals:
                    keys = {
                        "run_id": f"{v.slug}|{run_id('paper', c, rho, a, lvl, g)}",
                        "variant": v.name,
                        "base": v.base,
                        "switch": v.switch,
                        "controller": c,
                        "rho": rho,
                        "axis": a,
                        "amplitude_level": lvl,
                        "goal": g,
                    }
                    runs.append((keys, Run(goal=g, axis=a, amplitude=lvl)))
            extra = dict(v.inf_overrides) if c == "inf" else {}
            out.append(
                (
                    v,
                    c,
                    make_task(
                        "paper",
                        runs,
                        check_reachable=True,
                        controller=c,
                        rho=rho,
                        model=str(models[v.name]),
                        conventions=v.conventions,
                        **extra,
                    ),
                )
            )
    return out


def _part(out_dir: Path, v: Variant, controller: str) -> Path:
    return out_dir / "runs" / f"{v.slug}__{controller}.parquet"


def run_attribution(
    out_dir,
    names=None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress=None,
    train_progress=None,
    em_seed: int = 0,
    **design,
):
    """Train the models the variants need, run every (variant, controller) not yet in
    ``out_dir/runs/``, then write ``attribution.parquet`` (:data:`RUN_COLUMNS`, every
    run of the variants), ``summary.parquet`` and ``attribution.md``; returns
    ``(summary, runs)``. ``names``: variant names (default all of :func:`variants`);
    ``em_seed``: the EM seed of every model (0: the shipped models where they apply);
    ``design``: :func:`attribution_tasks` options."""
    from drake_duallqr.experiments.attribution_table import attribution_markdown, summarise

    all_variants = {v.name: v for v in variants()}
    names = list(all_variants) if names is None else list(names)
    bad = [n for n in names if n not in all_variants]
    if bad or not names:
        raise ValueError(f"unknown attribution variants {bad} (expected some of: {'; '.join(all_variants)})")
    chosen = [all_variants[n] for n in names]
    # A variant run for InfLQR alone needs its base for the other controllers.
    for v in list(chosen):
        if v.inf_overrides and v.base not in names:
            chosen.insert(0, all_variants[v.base])
            names.insert(0, v.base)
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"output directory {out_dir} is a file")
    if isinstance(em_seed, bool) or not isinstance(em_seed, int) or not 0 <= em_seed <= MAX_SEED:
        raise ValueError(f"EM seed must be an integer in 0..{MAX_SEED}, got {em_seed!r}")
    (out_dir / "runs").mkdir(parents=True, exist_ok=True)
    (out_dir / "models").mkdir(parents=True, exist_ok=True)
    _check_em_seed(out_dir, em_seed)

    models = {v.name: model_path(v.conventions, out_dir / "models", em_seed) for v in chosen}
    jobs = sorted(
        {
            (dataclasses.replace(v.conventions), str(p), em_seed)
            for v in chosen
            for p in [models[v.name]]
            if not p.exists()
        },
        key=lambda j: j[1],
    )
    prog = RunProgress(total=len(jobs))
    try:
        for _ in execute(train_model, jobs, workers, scheduler):
            prog.done += 1
            if train_progress:
                train_progress(prog)
    except WorkerDied:
        raise RunAborted(
            f"an attribution worker died (killed, or out of memory) after training {prog.done} of {prog.total} models"
        ) from None

    todo = [(v, c, t) for v, c, t in attribution_tasks(chosen, models, **design) if not _part(out_dir, v, c).exists()]
    by_name = {v.name: v for v in chosen}

    def consume(res):
        # Results come back in completion order; a task's rows name its variant and controller.
        row = res.rows[0]
        write_parquet(_part(out_dir, by_name[row["variant"]], row["controller"]), select(res.rows, RUN_COLUMNS))

    run_tasks(
        [t for _, _, t in todo],
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        consume=consume,
        label="attribution",
        hint=f"the finished variants are saved in {out_dir / 'runs'}: rerun the same command to continue",
    )
    runs = read_runs(out_dir, names)
    summary = summarise(runs, chosen)
    write_parquet(out_dir / "attribution.parquet", runs)
    write_parquet(out_dir / "summary.parquet", summary)
    write_text(out_dir / "attribution.md", attribution_markdown(summary))
    return summary, runs


def run_em_seeds(out_dir, seeds, names=None, **options):
    """:func:`run_attribution` once per EM seed, into ``out_dir/em-seed-N/``, then
    ``em_seeds.parquet`` (the summaries, column ``em_seed``) and ``em_seeds.md``
    (:func:`~drake_duallqr.experiments.attribution_table.em_seed_markdown`) in
    ``out_dir``; returns the summaries."""
    import pandas as pd

    from drake_duallqr.experiments.attribution_table import em_seed_markdown

    seeds = list(dict.fromkeys(seeds))
    if not seeds:
        raise ValueError("no EM seeds given")
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"output directory {out_dir} is a file")
    out_dir.mkdir(parents=True, exist_ok=True)
    frames = []
    for seed in seeds:
        summary, _ = run_attribution(out_dir / f"em-seed-{seed}", names, em_seed=seed, **options)
        frames.append(summary.assign(em_seed=seed))
    out = pd.concat(frames, ignore_index=True)
    write_parquet(out_dir / "em_seeds.parquet", out)
    write_text(out_dir / "em_seeds.md", em_seed_markdown(out))
    return out


def read_runs(out_dir, names=None):
    """Every run under ``out_dir/runs/`` (of the variants ``names``, default all found),
    columns :data:`RUN_COLUMNS`."""
    import pandas as pd

    files = sorted((Path(out_dir) / "runs").glob("*.parquet"))
    if not files:
        raise ValueError(f"no attribution runs under {Path(out_dir) / 'runs'}")
    df = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
    if names is not None:
        df = df[df["variant"].isin(list(names))]
    return df.reindex(columns=RUN_COLUMNS).reset_index(drop=True)


def write_table1(out_dir, paper=None, authors=None) -> dict:
    """Table 1 with four columns per cell (:mod:`~.report.conventions_table1`) into
    ``out_dir/table1_conventions.md`` and ``.tex``. ``paper`` / ``authors``: sweep results
    (a directory or file) of each set; by default the attribution's own ``paper`` /
    ``authors`` variant runs in ``out_dir``, which are Table 1's runs at the chosen rhos.
    Returns ``{"files": [...], "sources": {set: source}}``."""
    from drake_duallqr.experiments.report.conventions_table1 import (
        format_four_columns_latex,
        format_four_columns_markdown,
        four_columns,
    )
    from drake_duallqr.experiments.results import add_oscillation, load_results, usable_runs

    out_dir = Path(out_dir)
    frames, sources = {}, {}
    for name, source in (("paper", paper), ("authors", authors)):
        if source is None:
            df = read_runs(out_dir, [name])
            if df.empty:
                raise ValueError(
                    f"no '{name}' runs in {out_dir / 'runs'}: run the attribution, or give the {name} sweep's results"
                )
            df, sources[name] = add_oscillation(df), f"{out_dir / 'runs'} (variant {name})"
        else:
            df, sources[name] = load_results(source), str(source)
        frames[name] = usable_runs(df)[0]
    table = four_columns(frames["paper"], frames["authors"])
    note = f"Sources: paper conventions {sources['paper']}; authors conventions {sources['authors']}.\n\n"
    files = [
        write_text(
            out_dir / "table1_conventions.md",
            "## Table 1 under both conventions\n\n" + note + format_four_columns_markdown(table),
        ),
        write_text(out_dir / "table1_conventions.tex", format_four_columns_latex(table)),
    ]
    write_parquet(out_dir / "table1_conventions.parquet", table)
    return {"files": [str(f) for f in files] + [str(out_dir / "table1_conventions.parquet")], "sources": sources}
