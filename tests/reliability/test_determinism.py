"""The same seed gives bit-identical sweep results, across reruns and worker counts."""

import hashlib
import io

import pandas as pd
import pytest

from drake_duallqr.experiments.sweep import read_results, run_sweep
from drake_duallqr.experiments.sweep_design import SweepSpec

# 2 controllers x 1 rho x 2 oscillations (none, x high) x 1 goal = 4 runs in 2 chunks,
# so workers=2 really runs the chunks in two processes.
SPEC = SweepSpec(
    controllers=("dual", "inf"), rhos=(0.0,), axes=("x",), amplitudes=("high",), goals=("central",), seed=0
)


def _canonical(out_dir) -> pd.DataFrame:
    df = read_results(out_dir).drop(columns="wall_time_s")
    return df.sort_values("run_id").reset_index(drop=True)


def _parquet_digest(df) -> str:
    buf = io.BytesIO()
    df.to_parquet(buf, index=False)
    return hashlib.sha256(buf.getvalue()).hexdigest()


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory):
    root = tmp_path_factory.mktemp("determinism")
    out = {}
    for name, workers in (("first", 1), ("rerun", 1), ("two_workers", 2)):
        s = run_sweep(SPEC, root / name, workers=workers)
        assert s["ran"] == SPEC.n_runs == 4
        out[name] = _canonical(root / name)
    return out


def test_rerun_is_bit_identical(sweeps):
    pd.testing.assert_frame_equal(sweeps["first"], sweeps["rerun"], check_exact=True)
    assert _parquet_digest(sweeps["first"]) == _parquet_digest(sweeps["rerun"])


def test_one_and_two_workers_are_bit_identical(sweeps):
    pd.testing.assert_frame_equal(sweeps["first"], sweeps["two_workers"], check_exact=True)
    assert _parquet_digest(sweeps["first"]) == _parquet_digest(sweeps["two_workers"])


def test_the_runs_are_real(sweeps):
    df = sweeps["first"]
    assert len(df) == 4 and df["run_id"].is_unique
    assert set(df["status"]) == {"ok"}
    assert df["accuracy"].notna().all() and (df["translation_m"] > 0.1).all()
