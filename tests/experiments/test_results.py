"""The one results loader (drake_duallqr.experiments.results), as the sweep and the report use it."""

import numpy as np
import pandas as pd
import pyarrow.dataset as pads
import pytest

from drake_duallqr.experiments import sweep
from drake_duallqr.experiments.paper_results import OSCILLATION_GROUPS
from drake_duallqr.experiments.results import (
    REQUIRED_COLUMNS,
    add_oscillation,
    is_hidden,
    load_results,
    part_files,
    read_results,
    run_ids,
    usable_runs,
)


def test_part_files_are_the_files_a_parquet_dataset_reader_reads(tmp_path, synthetic):
    df = synthetic().iloc[:4]
    names = [
        "part-0.parquet",
        "results-1.parquet",
        "sub/part-2.parquet",
        "_sweep/part-3.parquet",
        "_x.parquet",
        ".part-4.parquet",
        "a/.b/part-5.parquet",
        "a/_c/part-6.parquet",
        "a/d/part-7.parquet",
    ]
    for i, name in enumerate(names):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        df.iloc[i % 4 : i % 4 + 1].to_parquet(tmp_path / name, index=False)
    # pyarrow's own discovery (ignore_prefixes ".", "_") is the independent reference.
    expected = sorted(pads.dataset(str(tmp_path), format="parquet").files)
    assert [str(p) for p in part_files(tmp_path)] == expected
    assert [p.relative_to(tmp_path).as_posix() for p in part_files(tmp_path)] == [
        "a/d/part-7.parquet",
        "part-0.parquet",
        "results-1.parquet",
        "sub/part-2.parquet",
    ]
    assert is_hidden("_report/claims.md") and is_hidden(".part-1.parquet.tmp") and not is_hidden("report/claims.md")


def test_read_results_keeps_the_first_row_of_each_run(results_dir, synthetic):
    df = synthetic()
    df.iloc[:5].assign(accuracy=-1.0).to_parquet(results_dir / "part-2.parquet", index=False)  # written twice
    got = read_results(results_dir)
    pd.testing.assert_frame_equal(got, df)
    assert set(run_ids(results_dir)) == set(df["run_id"])
    # One file reads the same way.
    df.to_parquet(results_dir.parent / "one.parquet", index=False)
    pd.testing.assert_frame_equal(read_results(results_dir.parent / "one.parquet"), df)


def test_the_sweep_reads_through_the_same_loader(results_dir, tmp_path):
    pd.testing.assert_frame_equal(sweep.read_results(results_dir), read_results(results_dir))
    assert sweep.completed_ids(results_dir) == run_ids(results_dir)
    assert sweep._parts(results_dir) == part_files(results_dir)
    # Before the first chunk: no rows, the sweep's columns, nothing completed.
    empty = tmp_path / "fresh"
    empty.mkdir()
    assert list(sweep.read_results(empty).columns) == sweep.RESULT_COLUMNS and len(sweep.read_results(empty)) == 0
    assert sweep.completed_ids(empty) == set() == run_ids(tmp_path / "absent")
    with pytest.raises(FileNotFoundError, match="results not found"):
        sweep.read_results(tmp_path / "absent")


def test_read_results_names_an_unreadable_part(results_dir):
    (results_dir / "part-9.parquet").write_bytes(b"not parquet")
    with pytest.raises(ValueError, match=r"cannot read results .*part-9\.parquet as Parquet: ArrowInvalid"):
        read_results(results_dir)


def test_load_results_rejects_missing_columns(tmp_path, synthetic):
    path = tmp_path / "bad.parquet"
    synthetic().drop(columns=["accuracy", "status"]).to_parquet(path)
    with pytest.raises(ValueError, match=r"lack columns \['accuracy', 'status'\]"):
        load_results(path)


def test_load_results_rejects_unreadable_empty_absent_and_unknown(tmp_path, synthetic):
    junk = tmp_path / "junk.parquet"
    junk.write_text("not parquet")
    with pytest.raises(ValueError, match="cannot read results"):
        load_results(junk)
    empty = tmp_path / "empty.parquet"
    synthetic().iloc[:0].to_parquet(empty)
    with pytest.raises(ValueError, match="no rows"):
        load_results(empty)
    with pytest.raises(FileNotFoundError, match="results not found"):
        load_results(tmp_path / "absent")
    (tmp_path / "none").mkdir()
    with pytest.raises(ValueError, match="no Parquet part files"):
        load_results(tmp_path / "none")
    bad = tmp_path / "bad.parquet"
    synthetic().assign(controller="best").to_parquet(bad)
    with pytest.raises(ValueError, match=r"unknown controller values \['best'\]"):
        load_results(bad)
    synthetic().assign(axis="sideways").to_parquet(bad)
    with pytest.raises(ValueError, match=r"axis values \['sideways'\]"):
        load_results(bad)


def test_load_results_reads_a_directory_and_adds_oscillation(results_dir, synthetic):
    df = synthetic()
    df.iloc[:5].to_parquet(results_dir / "part-2.parquet")  # a run written twice (mid-compaction)
    (results_dir / ".part-3.parquet.tmp").write_text("partial")
    (results_dir / "_report").mkdir()
    (results_dir / "_report" / "claims.md").write_text("# not data")
    got = load_results(results_dir)
    assert len(got) == len(df) and set(REQUIRED_COLUMNS) <= set(got.columns)
    assert got.attrs["duplicate_rows_dropped"] == 5
    assert usable_runs(got)[1]["duplicate_rows_dropped"] == 5
    pairs = set(zip(got.axis, got.amplitude_level, got.oscillation))
    assert ("none", "none", "none") in pairs
    assert ("pitch", "medium", "medium, orientation") in pairs and ("z", "low", "low, position") in pairs
    assert set(got.oscillation) == set(OSCILLATION_GROUPS)


def test_load_results_rounds_rho_to_the_grid(tmp_path, synthetic):
    df = synthetic()
    df["rho"] = df["rho"] + 3e-9  # float noise from a rho computed as -3 + 0.3 i
    df.to_parquet(tmp_path / "r.parquet")
    got = load_results(tmp_path / "r.parquet")
    assert set(got["rho"]) == {-0.6, -0.3, 0.0, 0.3, 0.6}


def test_add_oscillation_none_wins_on_either_column():
    df = pd.DataFrame({"axis": ["none", "x", "roll", "y"], "amplitude_level": ["high", "none", "low", "medium"]})
    assert list(add_oscillation(df)["oscillation"]) == ["none", "none", "low, orientation", "medium, position"]
    assert "oscillation" not in df  # a copy


def test_usable_runs_counts_exclusions(synthetic):
    df = add_oscillation(synthetic())
    df.loc[0, "status"] = "error"
    df.loc[1, "status"] = "nan"
    df.loc[1, "accuracy"] = np.nan
    df.loc[2, "translation_m"] = np.nan
    df.loc[3, "status"] = "ik_stuck"
    usable, counts = usable_runs(df)
    assert len(usable) == len(df) - 3
    assert counts["excluded"] == 3 and counts["excluded_nan_metrics"] == 1
    assert counts["excluded_by_status"] == {"error": 1, "nan": 1}
    assert counts["ik_stuck_used"] == 1
    # The chord column decides finiteness when it is the rotation metric.
    df.loc[4, "rotation_chord"] = np.nan
    assert usable_runs(df, "rotation_chord")[1]["excluded"] == 4 and usable_runs(df)[1]["excluded"] == 3
    with pytest.raises(ValueError, match="rotation_metric must be one of"):
        usable_runs(df, "rotation_deg")


def test_reading_and_reporting_import_no_drake():
    import subprocess
    import sys

    code = (
        "import sys, drake_duallqr.experiments.results, drake_duallqr.experiments.report; "
        "sys.exit('pydrake' in sys.modules)"
    )
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
