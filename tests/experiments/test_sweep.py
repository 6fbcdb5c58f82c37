import json

import numpy as np
import pandas as pd
import pytest

from drake_duallqr.experiments.sweep import RESULT_COLUMNS, read_results, run_sweep
from drake_duallqr.experiments.sweep_design import SweepSpec, plan_runs, run_id, sweep_spec


def tiny(**kw):
    base = dict(controllers=("dual", "single"), rhos=(0.0,), axes=("x",), amplitudes=("high",), goals=("central",))
    base.update(kw)
    return SweepSpec(**base).validate()


def test_paper_factorial_has_13167_runs():
    spec = sweep_spec("paper")
    assert spec.n_runs == 21 * (1 + 6 * 3) * 11 * 3 == 13167
    chunks = plan_runs(spec)
    ids = [run_id("paper", c, r, *run) for (c, r), runs in chunks for run in runs]
    assert len(ids) == len(set(ids)) == 13167
    assert sorted(set(spec.rhos)) == [round(-3 + 0.3 * i, 1) for i in range(21)]


def test_bad_spec_is_rejected():
    with pytest.raises(ValueError, match="unknown controllers"):
        sweep_spec("paper", controllers=("best",))
    with pytest.raises(ValueError, match="unknown goals"):
        sweep_spec("paper", goals=("moon",))
    with pytest.raises(ValueError, match="unknown sweep preset"):
        sweep_spec("huge")


def test_sweep_writes_one_row_per_run_and_resumes(tmp_path):
    spec = tiny()
    out = tmp_path / "res"
    s1 = run_sweep(spec, out, workers=1)
    assert s1["ran"] == spec.n_runs == 4
    df = read_results(out)
    assert list(df.columns) == RESULT_COLUMNS
    assert len(df) == 4 and df["run_id"].is_unique
    assert set(df["status"]) <= {"ok", "ik_stuck"}
    assert df.loc[df["axis"] == "none", "accuracy"].min() >= 0.88
    # Rerunning skips everything and leaves the data as it was.
    s2 = run_sweep(spec, out, workers=1)
    assert s2["ran"] == 0 and s2["skipped"] == 4
    pd.testing.assert_frame_equal(read_results(out).drop(columns="wall_time_s"), df.drop(columns="wall_time_s"))


def test_a_different_sweep_in_the_same_directory_is_refused(tmp_path):
    run_sweep(tiny(controllers=("dual",), include_none=False), tmp_path, workers=1)
    with pytest.raises(ValueError, match="different sweep"):
        run_sweep(tiny(), tmp_path, workers=1)


def test_partial_results_are_completed_exactly_once(tmp_path):
    spec = tiny()
    out = tmp_path / "res"
    out.mkdir()
    # A previous, interrupted sweep left one part (and a stray temporary file).
    full = tmp_path / "full"
    run_sweep(spec, full, workers=1)
    first = read_results(full).iloc[:1]
    first.to_parquet(out / "part-0.parquet", index=False)
    (out / ".part-1.parquet.tmp").write_bytes(b"half-written")
    (out / "_sweep.json").write_text(json.dumps(__import__("dataclasses").asdict(spec)))
    s = run_sweep(spec, out, workers=1)
    assert s["ran"] == 3 and s["skipped"] == 1
    df = read_results(out)
    assert len(df) == 4 and df["run_id"].is_unique


def test_beyond_the_paper_options_are_seeded_and_recorded(tmp_path):
    spec = tiny(controllers=("dual",), decay_tau=6.0, random_phase=True, axis2="pitch", amplitude2="medium")
    a = read_results(run_sweep(spec, tmp_path / "a", workers=1)["out"])
    b = read_results(run_sweep(spec, tmp_path / "b", workers=1)["out"])
    pd.testing.assert_frame_equal(a.drop(columns="wall_time_s"), b.drop(columns="wall_time_s"))
    plain = read_results(run_sweep(tiny(controllers=("dual",)), tmp_path / "c", workers=1)["out"])
    moving = a["axis"] != "none"
    assert not np.allclose(a.loc[moving, "translation_m"], plain.loc[moving.values, "translation_m"])
    # The still baseline stays still.
    np.testing.assert_allclose(a.loc[~moving, "translation_m"], plain.loc[~moving.values, "translation_m"])
    with pytest.raises(ValueError, match="axis2"):
        tiny(axis2="sideways", amplitude2="high")


def test_ablation_table_on_a_tiny_design(tmp_path):
    from drake_duallqr.experiments.ablation import ablation_table, run_ablation

    df = run_ablation(
        tmp_path,
        variants=["kinematic 6 Hz (paper preset)", "+ InfLQR compute delay 1.1 ms (measured)"],
        workers=1,
        goals=("central",),
        oscillations=(("none", "none"), ("roll", "high")),
    )
    assert len(df) == 2 * 2 * 2 and (tmp_path / "ablation.md").is_file()
    base = df[df["variant"].str.startswith("kinematic") & (df["controller"] == "inf") & (df["axis"] == "roll")][
        "accuracy"
    ].iloc[0]
    slow = df[df["variant"].str.startswith("+ InfLQR") & (df["controller"] == "inf") & (df["axis"] == "roll")][
        "accuracy"
    ].iloc[0]
    assert slow <= base  # a compute delay cannot help a tracking controller here
    assert "| + InfLQR compute delay 1.1 ms (measured) | orientation |" in ablation_table(df)
