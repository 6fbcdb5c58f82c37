"""The simulation sweep: the paper's full factorial, in parallel, resumable and crash-safe.

Output is a Parquet *dataset*: a directory of part files, each written atomically
(temporary name, then rename) by the parent process as soon as a chunk of runs finishes.
A killed sweep therefore loses at most the chunks in flight; rerunning the same command
skips every run whose ``run_id`` is already on disk. When a sweep completes, its parts
are compacted into one file (written before the parts are removed; readers drop
duplicate ``run_id`` rows, so a crash in between is harmless).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from drake_duallqr._paths import check_output_dir, quote
from drake_duallqr.conventions import PAPER, Conventions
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
from drake_duallqr.limits import MAX_GRID_VALUES
from drake_duallqr.protocol import CONTROLLERS, GOAL_NAMES, GOALS, OSCILLATION_AXES, OSCILLATION_LEVELS, RHOS

__all__ = [
    "SweepSpec",
    "SWEEP_PRESETS",
    "sweep_spec",
    "rho_text",
    "run_id",
    "plan_runs",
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


@dataclass(frozen=True)
class SweepSpec:
    """A factorial design: controllers x rho x (none + axes x amplitudes) x goals."""

    preset: str = "paper"
    controllers: tuple = CONTROLLERS
    rhos: tuple = RHOS
    axes: tuple = OSCILLATION_AXES
    amplitudes: tuple = OSCILLATION_LEVELS
    goals: tuple = GOAL_NAMES
    include_none: bool = True
    seed: int = 0
    # Beyond the paper's undamped single-axis sinusoid (defaults = the paper):
    decay_tau: float = math.inf  # s; exponential decay of the oscillation
    random_phase: bool = False  # a seeded random phase per run instead of 0
    axis2: str = "none"  # a second oscillation axis added to every run (two-axis motion)
    amplitude2: str = "none"  # its level
    model: str = ""  # model file; "" = the shipped model of the conventions' training switches
    conventions: Conventions = PAPER  # the paper's equations, the authors' code, or a mix

    def validate(self) -> SweepSpec:
        """Check every field (ValueError, one line naming the value) and return the spec
        with repeated list entries merged (first occurrence kept) and ``-0.0`` read as
        ``0.0``: a repeated value would otherwise plan the same runs twice."""
        lists = {name: _merged(getattr(self, name)) for name in ("controllers", "axes", "amplitudes", "goals")}
        try:
            lists["rhos"] = _merged(float(r) + 0.0 for r in self.rhos)
        except (TypeError, ValueError):
            raise ValueError(f"rho values must be numbers, got {list(self.rhos)}") from None
        for name, values in lists.items():
            if len(values) > MAX_GRID_VALUES:
                raise ValueError(
                    f"{len(values)} {name} values; a sweep takes at most {MAX_GRID_VALUES} (limits.MAX_GRID_VALUES)"
                )
        spec = dataclasses.replace(self, **lists) if any(lists[k] != tuple(getattr(self, k)) for k in lists) else self
        spec._check()
        return spec

    def _check(self) -> None:
        bad = [c for c in self.controllers if c not in CONTROLLERS]
        if bad or not self.controllers:
            raise ValueError(f"unknown controllers {bad} (expected some of {', '.join(CONTROLLERS)})")
        bad = [a for a in self.axes if a not in OSCILLATION_AXES]
        if bad:
            raise ValueError(f"unknown axes {bad} (expected some of {', '.join(OSCILLATION_AXES)})")
        bad = [a for a in self.amplitudes if a not in OSCILLATION_LEVELS]
        if bad:
            raise ValueError(f"unknown amplitudes {bad} (expected some of {', '.join(OSCILLATION_LEVELS)})")
        bad = [g for g in self.goals if g not in GOALS]
        if bad or not self.goals:
            raise ValueError(f"unknown goals {bad} (expected some of {', '.join(GOALS)})")
        bad = [r for r in self.rhos if not (math.isfinite(r) and -10 <= r <= 10)]
        if bad or not self.rhos:
            raise ValueError(f"rho values must be finite in [-10, 10], got {list(self.rhos)}")
        if self.axis2 != "none" and (self.axis2 not in OSCILLATION_AXES or self.amplitude2 not in OSCILLATION_LEVELS):
            raise ValueError(
                f"axis2/amplitude2 must be one of {', '.join(OSCILLATION_AXES)} / {', '.join(OSCILLATION_LEVELS)}, got {self.axis2}/{self.amplitude2}"
            )
        if not self.decay_tau > 0:
            raise ValueError(f"decay_tau must be > 0 s (inf for none), got {self.decay_tau}")
        if self.preset not in ("paper",):
            raise ValueError(
                f"the sweep runs the paper preset (got '{self.preset}'); use duallqr grasp for the grasp preset"
            )
        if not isinstance(self.conventions, Conventions):
            raise ValueError(f"conventions must be a Conventions record, got {self.conventions!r}")
        if self.random_phase and self.conventions.validate().phase == "random":
            raise ValueError("random_phase and the random-phase convention both set the phase: choose one")

    def oscillations(self):
        out = [("none", "none")] if self.include_none else []
        return out + [(a, lvl) for a in self.axes for lvl in self.amplitudes]

    @property
    def n_runs(self) -> int:
        return len(self.controllers) * len(self.rhos) * len(self.oscillations()) * len(self.goals)


SWEEP_PRESETS = {
    "paper": SweepSpec(),
    # A representative subset for tests and first-time users: every controller, three
    # control costs, no / high position / high orientation oscillation, two goals.
    "quick": SweepSpec(rhos=(-1.5, 0.0, 1.5), axes=("x", "roll"), amplitudes=("high",), goals=("central", "y+")),
}


def sweep_spec(name: str = "paper", **overrides) -> SweepSpec:
    if name not in SWEEP_PRESETS:
        raise ValueError(f"unknown sweep preset '{name}' (expected {', '.join(SWEEP_PRESETS)})")
    return dataclasses.replace(SWEEP_PRESETS[name], **{k: v for k, v in overrides.items() if v is not None}).validate()


def _merged(values) -> tuple:
    """``values`` with repeats removed, first occurrence kept, in order."""
    return tuple(dict.fromkeys(values))


def rho_text(rho: float) -> str:
    """``rho`` in a run id: ``+0.30`` where two decimals say it exactly (every grid of the
    paper, so older result directories resume), else the shortest text that reads back as
    the same float (``+0.001``, ``+1e-07``). Reading the text back gives ``rho`` in both
    cases, so different values never share an id; ``-0.0`` is ``0.0``."""
    rho = float(rho) + 0.0
    short = f"{rho:+.2f}"
    return short if float(short) == rho else f"{rho:+}"


def run_id(preset: str, controller: str, rho: float, axis: str, level: str, goal: str, conventions: str = "") -> str:
    """``preset|controller|rho|axis|level|goal``, then ``|KEY`` for conventions other than
    the paper's (:attr:`~drake_duallqr.conventions.Conventions.key` of what the runs really
    use), so results of two conventions never share an id. Injective over every accepted
    parameter value: the names come from fixed sets without ``|``, rho as :func:`rho_text`."""
    base = f"{preset}|{controller}|{rho_text(rho)}|{axis}|{level}|{goal}"
    return f"{base}|{conventions}" if conventions else base


@functools.lru_cache(maxsize=16)
def conventions_key(spec: SweepSpec) -> str:
    """The key of the conventions the sweep's runs use: the spec's run-time switches and
    its model's training ones (the model is loaded, and one of another frame transform
    refused, here in the parent)."""
    from drake_duallqr.conventions import shipped_model_path
    from drake_duallqr.learning.tpgmm import load_model

    c = spec.conventions
    path = spec.model or shipped_model_path(c)
    model = load_model(path)
    c.check_model(model, f"model {path}")
    return c.effective(model).key


def plan_runs(spec: SweepSpec):
    """Chunks of runs sharing one Diagram: [((controller, rho), [(axis, level, goal), ...])].

    One chunk per (controller, rho, goal): a worker keeps its Station for a (controller,
    rho) and reuses it for the next chunk with the same key."""
    chunks = []
    for c in spec.controllers:
        for rho in spec.rhos:
            for g in spec.goals:
                chunks.append(((c, float(rho)), [(a, lvl, g) for a, lvl in spec.oscillations()]))
    return chunks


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
        model=spec.model,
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
