"""One runner for every experiment (sweep, grasp, ablation, beyond).

An experiment is a list of :class:`Task` s, each one scenario (a preset and the YAML
written over it, :meth:`~drake_duallqr.scenario.Scenario.with_yaml`) and the runs to simulate in it. :func:`run_task` runs one task in whatever
process it lands in, keeping the task's :class:`~drake_duallqr.rig.Rig` for the
next task with the same scenario, and returns one row per run
(:meth:`~drake_duallqr.rig.RunResult.to_row`). :func:`execute` maps a function over
the tasks, in this process, on local worker processes or on a Dask cluster, and yields
each result as it completes; :func:`run_tasks` drives it with progress and returns the
results in task order. Everything an experiment writes goes through :func:`write_parquet`,
:func:`write_part` or :func:`write_text` (the first and last from :mod:`drake_duallqr._atomic`):
a temporary file renamed over the target.

Local processes are crash-safe: a worker that dies (SIGKILL, the OOM killer) aborts the
experiment with :class:`RunAborted` instead of hanging (``multiprocessing.Pool``
silently replaces a dead worker and waits forever for its task), and workers whose
parent died exit instead of blocking on their queue forever. Ctrl-C (SIGINT to the
process group) reaches the parent only: workers ignore it and are terminated, and
:func:`run_tasks` raises :class:`RunInterrupted` saying how far it got. The worker count
is clamped to the cores this process may use (:func:`usable_cores`).
"""

from __future__ import annotations

import os
import time
import uuid
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from drake_duallqr._atomic import write_parquet, write_text  # the runner's writers, re-exported
from drake_duallqr._interrupt import seen as interrupted

__all__ = [
    "Task",
    "TaskResult",
    "RunProgress",
    "RunAborted",
    "RunInterrupted",
    "WorkerDied",
    "make_task",
    "run_task",
    "error_row",
    "usable_cores",
    "execute",
    "run_tasks",
    "select",
    "write_parquet",
    "write_part",
    "write_text",
]


# ----------------------------------------------------------------------------- tasks
@dataclass(frozen=True)
class Task:
    """One scenario and the runs to simulate in it, in order.

    preset : a :func:`~drake_duallqr.scenario.preset` name ("paper", "grasp").
    overrides : YAML written over the preset (:meth:`~drake_duallqr.scenario.Scenario.with_yaml`),
        ``""`` for none; with the preset it keys the Rig cache (in memory only).
    runs : ``(keys, Run)`` pairs; ``keys`` (a dict) become the row's leading columns.
    check_reachable : solve the goal's inverse kinematics before each run; an unreachable
        goal gives a row with status "error" and the reason in ``message``.
    keep : indices into ``runs`` whose whole RunResult is returned too (figures).
    """

    preset: str
    overrides: str = ""
    runs: tuple = ()
    check_reachable: bool = False
    keep: tuple = ()

    def scenario(self):
        """The task's :class:`~drake_duallqr.scenario.Scenario`: the preset, the YAML over it."""
        from drake_duallqr.scenario import preset

        base = preset(self.preset)
        return base.with_yaml(self.overrides, f"task override {self.overrides}") if self.overrides else base


def make_task(preset: str, runs, *, check_reachable: bool = False, keep=(), **settings) -> Task:
    """A :class:`Task` from Scenario fields and any iterable of ``(keys, Run)`` pairs. The
    fields are written as YAML (:func:`~drake_duallqr.scenario.yaml_text.yaml_text`, in
    name order), a nested one as a mapping or a :class:`~drake_duallqr.scenario.yaml_text.Tag`
    with only what it changes: ``latency={"delay_s": 0.045}``, ``arm=Tag("ServoArm", servoj=None)``."""
    from drake_duallqr.scenario.yaml_text import yaml_text

    text = yaml_text(dict(sorted(settings.items()))) if settings else ""
    return Task(preset, text, tuple(runs), check_reachable, tuple(keep))


@dataclass
class TaskResult:
    """The rows of one task (one per run, in the task's order) and its kept RunResults."""

    rows: list
    kept: dict = field(default_factory=dict)  # index into Task.runs -> RunResult


def error_row(exc: BaseException, wall_time_s: float, **keys) -> dict:
    """The row of a run that could not run (an unreachable goal, a bad setting)."""
    return {**keys, "status": "error", "message": str(exc), "wall_time_s": wall_time_s}


_STATIONS: dict = {}


def _station(task: Task):
    from drake_duallqr._interrupt import deferred

    with deferred():  # Ctrl-C is raised after pydrake's import, not inside it
        from drake_duallqr.rig import Rig

    key = (task.preset, task.overrides)
    if key not in _STATIONS:
        _STATIONS.clear()  # one Diagram per worker at a time keeps memory flat
        _STATIONS[key] = Rig(task.scenario())
    return _STATIONS[key]


def run_task(task: Task) -> TaskResult:
    """Run one task in this process. ``wall_time_s`` covers the reachability check too."""
    from drake_duallqr._quiet import quiet

    quiet()  # Drake's per-step warnings (a stuck IK is in the run's status)
    station = _station(task)
    out = TaskResult([])
    for i, (keys, run) in enumerate(task.runs):
        t0 = time.perf_counter()
        try:
            if task.check_reachable:
                station.check_reachable(run)
            result = station.run(run)
        except ValueError as exc:  # recorded, not fatal: the other runs go on
            out.rows.append(error_row(exc, time.perf_counter() - t0, **keys))
            continue
        row = result.to_row(**keys)
        row["wall_time_s"] = time.perf_counter() - t0
        out.rows.append(row)
        if i in task.keep:
            out.kept[i] = result
    return out


def select(rows, columns) -> pandas.DataFrame:  # noqa: F821
    """The rows as a DataFrame of exactly ``columns``, in that order (missing: NaN)."""
    import pandas as pd

    return pd.DataFrame(rows).reindex(columns=list(columns))


# ----------------------------------------------------------------------------- executor
class WorkerDied(RuntimeError):
    """A local worker process died (killed, or out of memory)."""


class RunAborted(RuntimeError):
    """The experiment stopped before its end because a worker died."""


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped the experiment; the message says how far it got and what to do."""


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _worker_init(parent_pid: int | None = None):
    import signal

    from drake_duallqr._quiet import quiet

    # Ctrl-C goes to the whole process group: the parent stops the experiment and
    # terminates its workers, which would otherwise each print a KeyboardInterrupt traceback.
    # A closing terminal sends SIGHUP to the group too: the parent handles it as Ctrl-C.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    quiet()
    # Workers are processes; keep numpy single-threaded so 2 workers use 2 cores.
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    if parent_pid is not None:
        # A worker blocks on its task queue forever once the parent is gone (SIGKILL,
        # OOM killer): watch the parent and exit with it.
        import threading

        threading.Thread(target=_exit_with_parent, args=(parent_pid, os.getppid()), daemon=True).start()


def _exit_with_parent(parent_pid: int, ppid: int, period_s: float = 1.0) -> None:
    while True:
        time.sleep(period_s)
        try:
            os.kill(parent_pid, 0)
            alive = os.getppid() == ppid
        except ProcessLookupError:
            alive = False
        except PermissionError:  # the pid was reused by another user's process
            alive = False
        if not alive:
            os._exit(1)


def _start_helpers_deaf_to_sighup(ctx) -> None:
    """Start multiprocessing's own helper processes (its resource tracker, the fork server)
    with SIGHUP ignored, which they keep across their exec: a closing terminal sends SIGHUP
    to the whole group, and a tracker killed by it is restarted empty and prints a
    KeyError traceback for every semaphore the workers leave. The parent handles SIGHUP as
    Ctrl-C and ends them itself."""
    import signal
    import threading
    from multiprocessing import resource_tracker

    if threading.current_thread() is not threading.main_thread():
        return
    previous = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        resource_tracker.ensure_running()
        if ctx.get_start_method() == "forkserver":
            from multiprocessing import forkserver

            forkserver.ensure_running()
    finally:
        signal.signal(signal.SIGHUP, previous)


def descriptors_needed(workers: int) -> int:
    """File descriptors a pool of ``workers`` processes needs, with a margin: the
    interpreter's own, the fork server's and resource tracker's pipes, two pipes and a
    sentinel per worker (2 workers ran under ``ulimit -n 20`` and failed under 16)."""
    return 24 + 4 * workers


def _check_descriptors(workers: int) -> None:
    """Refuse, before any process starts, a pool the descriptor limit cannot hold: past
    it the fork server fails half-way and prints its own EOFError traceback."""
    from drake_duallqr._limits_os import descriptor_limit

    limit, need = descriptor_limit(), descriptors_needed(workers)
    if limit is not None and limit < need:
        raise OSError(
            f"{workers} worker processes need about {need} open files; the limit (ulimit -n) is {limit}: "
            "raise it or run with --workers 1"
        )


def _local_processes(fn: Callable, tasks: list, workers: int) -> Iterator:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    _check_descriptors(workers)
    ctx = mp.get_context("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
    _start_helpers_deaf_to_sighup(ctx)
    # Not multiprocessing.Pool: it silently replaces a killed worker and then waits
    # forever for that worker's task; the executor reports the death instead.
    pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_worker_init, initargs=(os.getpid(),))
    try:
        futures = {pool.submit(fn, task): i for i, task in enumerate(tasks)}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()
    except BrokenProcessPool:
        raise WorkerDied("a worker process died") from None
    except BaseException:  # Ctrl-C, or an error in a task: stop the workers now
        for proc in list((pool._processes or {}).values()):
            proc.terminate()
        raise
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def execute(fn: Callable, tasks: Iterable, workers: int | None = None, scheduler: str | None = None) -> Iterator:
    """Yield ``(index, fn(task))`` for every task, in completion order.

    Parameters
    ----------
    fn : a module-level function (it travels to workers by reference), e.g. :func:`run_task`.
    tasks : its arguments, one per call; each must pickle.
    workers : local worker processes (default, and at most: :func:`usable_cores`); 1, or
        a single task, runs in this process.
    scheduler : run on Dask instead: ``"local"`` or ``"tcp://HOST:PORT"``
        (:mod:`drake_duallqr.experiments.dask_backend`).

    Raises :class:`WorkerDied` when a local worker process dies; an exception inside
    ``fn`` re-raises here.
    """
    tasks = list(tasks)
    workers = min(workers or usable_cores(), usable_cores())
    if scheduler:
        from drake_duallqr.experiments.dask_backend import map_indexed

        yield from map_indexed(scheduler, fn, tasks, n_workers=workers)
    elif workers == 1 or len(tasks) <= 1:
        for i, task in enumerate(tasks):
            yield i, fn(task)
    else:
        yield from _local_processes(fn, tasks, workers)


@dataclass
class RunProgress:
    """Runs done of a total, as ``progress`` callbacks receive it."""

    total: int
    done: int = 0
    skipped: int = 0
    failed: int = 0
    started: float = field(default_factory=time.perf_counter)

    @property
    def rate(self) -> float:
        el = time.perf_counter() - self.started
        return (self.done - self.skipped) / el if el > 0 else 0.0

    @property
    def eta_s(self) -> float:
        r = self.rate
        return (self.total - self.done) / r if r > 0 else float("inf")


def run_tasks(
    tasks,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress=None,
    consume=None,
    skipped: int = 0,
    label: str = "run",
    hint: str = "",
) -> list:
    """Run every task with :func:`run_task`; return the TaskResults in task order.

    ``consume(TaskResult)`` is called as each task completes (the sweep writes its part
    there), then ``progress(RunProgress)``; progress is also called once before the first
    task. ``skipped`` runs done before (a resumed sweep) count as done. A dead worker
    raises :class:`RunAborted`: "a LABEL worker died ... after N of M runs; HINT"; Ctrl-C
    raises :class:`RunInterrupted`: "after N of M runs; HINT" (the HINT says what was
    kept; by default nothing was written).
    """
    tasks = list(tasks)
    prog = RunProgress(total=skipped + sum(len(t.runs) for t in tasks), done=skipped, skipped=skipped)
    if progress:
        progress(prog)
    results = [None] * len(tasks)
    try:
        for i, res in execute(run_task, tasks, workers, scheduler):
            if consume:
                consume(res)
            results[i] = res
            prog.done += len(res.rows)
            prog.failed += sum(r["status"] != "ok" for r in res.rows)
            if progress:
                progress(prog)
    except WorkerDied:
        if interrupted():  # SIGTERM to the whole group (systemd, docker stop): the workers went first
            raise RunInterrupted(f"after {prog.done} of {prog.total} runs; {hint or 'nothing was written'}") from None
        article = "an" if label[:1] in "aeiou" else "a"
        raise RunAborted(
            f"{article} {label} worker died (killed, or out of memory) after {prog.done} of {prog.total} runs"
            + (f"; {hint}" if hint else "")
        ) from None
    except Exception as exc:
        if not interrupted():  # Ctrl-C can arrive as another error (pydrake's import: ImportError)
            raise
        raise RunInterrupted(f"after {prog.done} of {prog.total} runs; {hint or 'nothing was written'}") from exc
    except KeyboardInterrupt:
        raise RunInterrupted(f"after {prog.done} of {prog.total} runs; {hint or 'nothing was written'}") from None
    return results


# ----------------------------------------------------------------------------- writers
def write_part(out_dir, df) -> Path:
    """Write ``df`` as a new, uniquely named part file of the Parquet dataset ``out_dir``."""
    return write_parquet(Path(out_dir) / f"part-{time.time_ns()}-{uuid.uuid4().hex[:8]}.parquet", df)
