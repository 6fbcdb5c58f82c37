"""Run experiment tasks on a Dask cluster: ``duallqr sweep --scheduler local|tcp://HOST:PORT``.

:func:`map_chunks` (and :func:`map_indexed`, which also says which task each result
belongs to) submits every task to the cluster and yields each result as soon as it
completes, in completion order, so :mod:`drake_duallqr.experiments.runner` hands it on
(the sweep writes its Parquet parts from the client) exactly as it does for local
processes: the output stays resumable and the workers need no access to the output
directory.

``"local"`` starts a :class:`~dask.distributed.LocalCluster` on 127.0.0.1 (one
single-threaded worker process per core; the dashboard off) and closes it afterwards;
``tcp://HOST:PORT`` connects to a running scheduler (``dask scheduler``) and leaves the
cluster up. Workers of a remote cluster must have this package, the same version,
installed (``pip install drake_duallqr[dask]``); the function and its arguments travel
by reference to ``drake_duallqr``, not as code. See docs/performance.md.

Dask is optional: ``pip install -e ".[dask]"``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from contextlib import closing

__all__ = ["map_chunks", "map_indexed", "connect"]

#: How long to wait for a remote cluster to have at least one worker.
WORKER_TIMEOUT_S = 60.0


def _distributed():
    try:
        import distributed
    except ImportError:
        raise ValueError(
            "--scheduler needs Dask: pip install 'dask[distributed]' (or this package's [dask] extra)"
        ) from None
    return distributed


def _probe() -> str:
    """Run on each worker: the drake_duallqr version it imports (or raises)."""
    from importlib.metadata import version

    import drake_duallqr  # noqa: F401  (the import is the check)

    return version("drake_duallqr")


def connect(
    scheduler: str,
    n_workers: int | None = None,
    worker_timeout_s: float = WORKER_TIMEOUT_S,
    connect_timeout_s: float = 10.0,
):
    """A ``(client, cluster)`` pair for ``scheduler``; ``cluster`` is None for tcp://.

    Parameters
    ----------
    scheduler : ``"local"`` or ``"tcp://HOST:PORT"``.
    n_workers : worker processes of a local cluster (default: the core count).
    worker_timeout_s : a remote cluster must have a worker within this many seconds.
    connect_timeout_s : time allowed to reach a remote scheduler.

    Raises ValueError on a malformed address, an unreachable scheduler, a cluster
    without workers or workers without this package.
    """
    distributed = _distributed()
    if scheduler == "local":
        n = n_workers or os.cpu_count() or 1
        cluster = distributed.LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        )
        try:
            return distributed.Client(cluster), cluster
        except BaseException:
            cluster.close()
            raise
    if not (isinstance(scheduler, str) and scheduler.startswith("tcp://") and ":" in scheduler[6:]):
        raise ValueError(f"--scheduler must be 'local' or tcp://HOST:PORT, got {scheduler!r}")
    try:
        client = distributed.Client(scheduler, timeout=f"{connect_timeout_s}s")
    except OSError as exc:
        raise ValueError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    try:
        try:
            client.wait_for_workers(1, timeout=worker_timeout_s)
        except TimeoutError:
            raise ValueError(
                f"the Dask scheduler at {scheduler} has no workers after {worker_timeout_s:g} s (start some with: dask worker {scheduler})"
            ) from None
        mine = _probe()
        versions = client.run(_probe, on_error="return")
        bad = {w: v for w, v in versions.items() if v != mine}
        if bad:
            w, v = next(iter(bad.items()))
            found = f"{type(v).__name__}: {v}" if isinstance(v, BaseException) else f"version {v}"
            raise ValueError(
                f"Dask worker {w} cannot run drake_duallqr {mine} ({found}); install the same version on every worker"
            )
    except BaseException:
        client.close()
        raise
    return client, None


def map_chunks(scheduler: str, fn: Callable, tasks: Iterable, n_workers: int | None = None) -> Iterator:
    """Yield ``fn(task)`` for every task, computed on a Dask cluster, as each completes.

    Parameters
    ----------
    scheduler : ``"local"`` (a LocalCluster on 127.0.0.1, ``n_workers`` processes with
        one thread each) or ``"tcp://HOST:PORT"`` (a running scheduler).
    fn : a module-level function importable on the workers (e.g. ``runner.run_task``).
    tasks : its arguments, one per call; each must pickle.
    n_workers : local cluster size (default: the core count); ignored for tcp://.

    A task that raises re-raises here (the remaining tasks are cancelled). Closing the
    generator early, or an interrupt, cancels what is still queued and, for "local",
    shuts the cluster down.
    """
    with closing(map_indexed(scheduler, fn, tasks, n_workers)) as results:  # an early close reaches the cluster
        for _, result in results:
            yield result


def map_indexed(scheduler: str, fn: Callable, tasks: Iterable, n_workers: int | None = None) -> Iterator:
    """:func:`map_chunks` yielding ``(index of the task, fn(task))`` pairs, for
    :func:`drake_duallqr.experiments.runner.execute`."""
    tasks = list(tasks)
    if not tasks:
        return
    distributed = _distributed()
    client, cluster = connect(scheduler, n_workers)
    futures = []
    try:
        # pure=False: every task runs, even two with equal arguments.
        futures = client.map(fn, tasks, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for future in distributed.as_completed(futures):
            result = future.result()
            future.release()  # the client keeps nothing it has handed on
            yield index[future.key], result
    finally:
        if futures:
            client.cancel(futures)
        client.close()
        if cluster is not None:
            cluster.close()
