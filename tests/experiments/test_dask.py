"""The Dask backend of the sweep (experiments/dask_backend.py), on loopback clusters.

Skipped when dask[distributed] is not installed, except under CI (CI=true), where a
missing Dask is a failure: CI installs the [test] extra, which includes it.
"""

import math
import os

import pandas as pd
import pytest

try:
    import distributed
except ImportError:
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail("dask[distributed] is not installed but CI=true: install the [test] extra", pytrace=False)
    pytest.skip("dask[distributed] not installed (pip install -e '.[dask]')", allow_module_level=True)

from drake_duallqr.experiments.dask_backend import connect, map_chunks  # noqa: E402
from drake_duallqr.experiments.sweep import read_results, run_sweep  # noqa: E402
from drake_duallqr.experiments.sweep_design import SweepSpec  # noqa: E402


def tiny():
    # 2 controllers x 1 rho x (none + 1 oscillation) x 1 goal = 4 runs in 2 chunks.
    return SweepSpec(
        controllers=("dual", "single"), rhos=(0.0,), axes=("x",), amplitudes=("high",), goals=("central",)
    ).validate()


def rows(out):
    df = read_results(out).drop(columns="wall_time_s")
    return df.sort_values("run_id").reset_index(drop=True)


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as c:
        yield c


def test_local_cluster_gives_the_same_rows_as_one_process(tmp_path):
    spec = tiny()
    s1 = run_sweep(spec, tmp_path / "serial", workers=1)
    s2 = run_sweep(spec, tmp_path / "dask", scheduler="local")
    assert s1["ran"] == s2["ran"] == spec.n_runs == 4
    pd.testing.assert_frame_equal(rows(tmp_path / "dask"), rows(tmp_path / "serial"))
    # Resumable as before: the client wrote the parts, a rerun has nothing to do.
    assert run_sweep(spec, tmp_path / "dask", scheduler="local")["ran"] == 0


def test_remote_scheduler_runs_the_sweep_and_yields_as_completed(cluster, tmp_path):
    spec = tiny()
    run_sweep(spec, tmp_path / "serial", workers=1)
    s = run_sweep(spec, tmp_path / "tcp", scheduler=cluster.scheduler_address)
    assert s["ran"] == 4
    pd.testing.assert_frame_equal(rows(tmp_path / "tcp"), rows(tmp_path / "serial"))
    assert sorted(map_chunks(cluster.scheduler_address, abs, [-3, 1, -2])) == [1, 2, 3]
    assert list(map_chunks(cluster.scheduler_address, abs, [])) == []


def test_a_failing_task_raises_in_the_client(cluster):
    with pytest.raises(ValueError, match="math domain error"):
        list(map_chunks(cluster.scheduler_address, math.sqrt, [4.0, -1.0]))


@pytest.mark.parametrize("bad", ["localhost:8786", "tcp://", "udp://1.2.3.4:1", ""])
def test_a_malformed_scheduler_is_a_value_error(bad):
    with pytest.raises(ValueError, match="tcp://HOST:PORT"):
        list(map_chunks(bad, abs, [1]))


def test_an_unreachable_scheduler_is_a_value_error():
    with pytest.raises(ValueError, match="cannot reach"):
        connect("tcp://127.0.0.1:9", connect_timeout_s=1.0)
