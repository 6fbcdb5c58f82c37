"""The simulation sweep: the paper's full factorial, in parallel, resumable and crash-safe.

Output is a Parquet *dataset*: a directory of part files, each written atomically
(temporary name, then rename) by the parent process as soon as a chunk of runs finishes.
A killed sweep therefore loses at most the chunks in flight; rerunning the same command
skips every run whose ``run_id`` is already on disk. When a sweep completes, its parts
are compacted into one file (written before the parts are removed; readers drop
duplicate ``run_id`` rows, so a crash in between is harmless). The design, its run ids
and its plan are :mod:`~drake_duallqr.experiments.sweep_design`'s.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd

from drake_duallqr._paths import check_output_dir, quote
from drake_duallqr.conventions import PAPER
from drake_duallqr.experiments import results as _results
from drake_duallqr.experiments.manifest import MANIFEST, check_resume, make_manifest, sweep_inputs
from drake_duallqr.experiments.runner import (
    RunAborted,
    RunInterrupted,
    Task,
    make_task,
    run_task,
    run_tasks,
    write_part,
    write_text,
)
from drake_duallqr.experiments.sweep_design import SweepSpec, conventions_key, plan_runs, run_id
from drake_duallqr.experiments.sweep_dir import (
    check_contents,
    check_unlocked,
    compact,
    locked,
    own_files,
    read_model,
    set_aside_damaged,
    snapshot,
)

__all__ = [
    "check_sweep",
    "run_sweep",
    "read_results",
    "completed_ids",
    "RESULT_COLUMNS",
    "SweepAborted",
    "chunk_task",
    "run_chunk",
]


RESULT_COLUMNS = [
    "run_id",
    "controller",
    "rho",
    "axis",
    "amplitude_level",
    "amplitude",
    "goal",
    "preset",
    "seed",
    "accuracy",
    "n_final",
    "translation_m",
    "rotation_rad",
    "translation_chord_m",
    "rotation_chord",
    "success",
    "time_to_grasp_s",
    "ik_error_max_m",
    "status",
    "message",
    "wall_time_s",
]


# ----------------------------------------------------------------------------- tasks
def chunk_task(spec: SweepSpec, key, runs) -> Task:
    """One chunk of :func:`plan_runs` as a runner :class:`~.runner.Task`: its rows carry
    the sweep's keys (``run_id`` ... ``seed``) and every goal is checked for reach first."""
    import zlib

    from drake_duallqr.scenario import Run, resolve_amplitude

    controller, rho = key
    preset, seed = spec.preset, spec.seed
    pairs = []
    for axis, level, goal in runs:
        keys = {
            "run_id": run_id(preset, controller, rho, axis, level, goal, conventions_key(spec)),
            "controller": controller,
            "rho": rho,
            "axis": axis,
            "amplitude_level": level,
            "amplitude": resolve_amplitude(axis, level),
            "goal": goal,
            "preset": preset,
            "seed": seed,
        }
        phase = 0.0
        if spec.random_phase:  # seeded per run, independent of order and worker
            phase = float(
                np.random.default_rng([seed, zlib.crc32(keys["run_id"].encode())]).uniform(0.0, 2.0 * math.pi)
            )
        axis2 = spec.axis2 if axis not in ("none", spec.axis2) else "none"  # "none" stays the still baseline
        run = Run(
            goal=goal,
            axis=axis,
            amplitude=level,
            phase=phase,
            decay_tau=spec.decay_tau,
            axis2=axis2,
            amplitude2=spec.amplitude2 if axis2 != "none" else 0.0,
        )
        pairs.append((keys, run))
    return make_task(
        preset,
        pairs,
        check_reachable=True,
        controller=controller,
        rho=rho,
        model=spec.model or None,
        conventions=spec.conventions,
    )


def run_chunk(task):
    """Run one ``(spec, (controller, rho), runs)`` chunk in this process; its result rows."""
    spec, key, runs = task
    return run_task(chunk_task(spec, key, runs)).rows


SweepAborted = RunAborted  # the sweep stopped before its end (a worker died); what finished is on disk


# ----------------------------------------------------------------------------- storage
def _frame(rows) -> pd.DataFrame:
    df = pd.DataFrame(rows)
    for c in RESULT_COLUMNS:
        if c not in df:
            df[c] = np.nan
    df = df[RESULT_COLUMNS]
    df["success"] = df["success"].astype("object")
    df["message"] = df["message"].fillna("").astype(str)
    for c in (
        "accuracy",
        "translation_m",
        "rotation_rad",
        "translation_chord_m",
        "rotation_chord",
        "time_to_grasp_s",
        "ik_error_max_m",
        "wall_time_s",
        "amplitude",
        "rho",
    ):
        df[c] = pd.to_numeric(df[c], errors="coerce").astype(float)
    df["n_final"] = pd.to_numeric(df["n_final"], errors="coerce").fillna(0).astype(int)
    df["seed"] = df["seed"].astype(int)
    return df


def read_results(path) -> pd.DataFrame:
    """All finished rows of a sweep directory (or one file), one row per run_id.

    :func:`drake_duallqr.experiments.results.read_results`; a directory without a
    finished chunk gives an empty table with the columns of :data:`RESULT_COLUMNS`."""
    df = _results.read_results(path)
    return df if len(df.columns) else _frame([])


def completed_ids(out_dir: Path) -> set:
    return _results.run_ids(out_dir)


# ----------------------------------------------------------------------------- driver
def _check(spec: SweepSpec, out_dir, holding_lock: bool = False):
    import hashlib

    spec = spec.validate()
    out_dir = Path(out_dir)
    check_output_dir(out_dir, "--out", create_parents=True)
    if not holding_lock:
        check_unlocked(out_dir)
    _, content = read_model(spec)
    manifest = make_manifest(spec, sweep_inputs(spec, hashlib.sha256(content).hexdigest()))
    # (a manifest written before the conventions, or one of their switches, existed is the paper's)
    note = check_resume(out_dir, manifest, legacy={"conventions": dataclasses.asdict(PAPER)})
    check_contents(out_dir)
    return spec, manifest, note, content


def check_sweep(spec: SweepSpec, out_dir):
    """Everything :func:`run_sweep` checks before it touches ``out_dir``, touching
    nothing: the spec, the model file (it must load), the directory (writable, no Parquet
    data of another kind) and, on a resume, the manifest
    (:func:`~drake_duallqr.experiments.manifest.check_resume`: the same design and the
    same inputs, byte for byte). Returns ``(validated spec, manifest, note)``; the note
    says when an older manifest will be upgraded ("" otherwise)."""
    return _check(spec, out_dir)[:3]


def run_sweep(
    spec: SweepSpec, out_dir, workers: int | None = None, progress=None, scheduler: str | None = None, notify=None
) -> dict:
    """Run every run of ``spec`` not yet in ``out_dir``; returns a summary dict.

    ``progress(RunProgress)`` is called after each chunk. ``workers`` local processes
    (default: the core count; 1 runs in this process), or a Dask ``scheduler``.
    Everything is checked before the directory is touched (:func:`check_sweep`); the
    summary's ``note`` says when an older manifest was upgraded. Part files that do not
    read are set aside (``NAME.damaged``, listed in the summary's ``set_aside``) and their
    runs run again; ``notify(text)`` is told at once, in one line.
    """
    out_dir = Path(out_dir)
    _check(spec, out_dir)  # everything, before the directory is touched
    out_dir.mkdir(parents=True, exist_ok=True)
    with locked(out_dir):
        return _run_locked(spec, out_dir, workers, progress, scheduler, notify)


_parts = own_files  # (the name tests know)


def _run_locked(spec, out_dir, workers, progress, scheduler, notify) -> dict:
    spec, manifest, note, content = _check(
        spec, out_dir, holding_lock=True
    )  # again, now that no other sweep can write here
    # The runs use the bytes the manifest hashed, from a private copy (the manifest keeps
    # the user's path: a resume compares that file with the hash).
    runs_spec = dataclasses.replace(spec, model=str(snapshot(out_dir, content)))
    key = conventions_key(runs_spec)
    write_text(out_dir / MANIFEST, json.dumps(manifest, sort_keys=True))
    damaged = set_aside_damaged(out_dir)
    if damaged:
        more = f" and {len(damaged) - 1} more" if len(damaged) > 1 else ""
        aside = (
            f"note: {quote(out_dir)}: {quote(damaged[0][0])}{more} did not read (damaged: zero bytes or cut short), "
            f"set aside as {quote(damaged[0][1])}{more and ' ...'}; its runs run again"
        )
        if notify:
            notify(aside)

    done = completed_ids(out_dir)
    tasks = []
    for chunk, runs in plan_runs(spec):
        todo = [r for r in runs if run_id(spec.preset, *chunk, *r, key) not in done]
        if todo:
            tasks.append(chunk_task(runs_spec, chunk, todo))
    skipped = spec.n_runs - sum(len(t.runs) for t in tasks)
    t0 = time.perf_counter()
    try:
        results = run_tasks(
            tasks,
            workers=workers,
            scheduler=scheduler,
            progress=progress,
            skipped=skipped,
            consume=lambda res: write_part(out_dir, _frame(res.rows)),
            label="sweep",
            hint=f"the finished runs are saved in {quote(out_dir)}: rerun the same command to continue",
        )
    except RunInterrupted:  # count what is on disk: a part may have landed just before Ctrl-C
        saved = len(completed_ids(out_dir))
        raise RunInterrupted(
            f"with {saved} of {spec.n_runs} runs saved in {quote(out_dir)}: rerun the same command to continue"
        ) from None
    ran = sum(len(r.rows) for r in results)
    final = compact(out_dir, read_results) if skipped + ran == spec.n_runs else None
    return {
        "out": str(out_dir),
        "runs": spec.n_runs,
        "ran": ran,
        "skipped": skipped,
        "not_ok": sum(row["status"] != "ok" for r in results for row in r.rows),
        "wall_time_s": time.perf_counter() - t0,
        "file": str(final) if final else None,
        "note": note,
        "set_aside": [new for _, new in damaged],
    }
