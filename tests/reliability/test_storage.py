"""Storage faults (F rows): what a power cut can leave in a sweep's directory, a part file
of zero bytes or cut short, is set aside on the resume and its runs run again."""

import re

import pandas as pd
import pytest

from drake_duallqr.experiments.sweep import read_results, run_sweep
from drake_duallqr.experiments.sweep_design import SweepSpec

TINY = SweepSpec(controllers=("dual",), rhos=(0.0, 1.0), axes=("x",), amplitudes=("high",), goals=("central",))


@pytest.mark.parametrize("damage", ["zero_bytes", "cut_short"])
def test_a_damaged_part_is_set_aside_and_its_runs_run_again(tmp_path, damage):
    """Before: every later resume refused: 'cannot read results ...part-2-....parquet as
    Parquet: ArrowInvalid: ...'."""
    ref = tmp_path / "ref"
    run_sweep(TINY, ref, workers=1)
    rows = read_results(ref)
    out = tmp_path / "s"
    out.mkdir()
    (out / "_sweep.json").write_bytes((ref / "_sweep.json").read_bytes())
    good, bad = out / "part-1-aaaaaaaa.parquet", out / "part-2-bbbbbbbb.parquet"
    rows.iloc[:2].to_parquet(good, index=False)
    rows.iloc[2:].to_parquet(bad, index=False)
    data = bad.read_bytes()
    damaged = b"" if damage == "zero_bytes" else data[: len(data) // 2]
    bad.write_bytes(damaged)
    notes = []
    summary = run_sweep(TINY, out, workers=1, notify=notes.append)
    assert summary["ran"] == 2 and summary["skipped"] == 2
    assert len(notes) == 1 and re.fullmatch(
        r"note: '.*s': 'part-2-bbbbbbbb\.parquet' did not read \(damaged: zero bytes or cut short\), "
        r"set aside as 'part-2-bbbbbbbb\.parquet\.damaged'; its runs run again",
        notes[0],
    ), notes
    assert summary["set_aside"] == ["part-2-bbbbbbbb.parquet.damaged"]
    assert (out / "part-2-bbbbbbbb.parquet.damaged").read_bytes() == damaged  # kept, for a look
    got = read_results(out)
    assert sorted(got["run_id"]) == sorted(rows["run_id"]) and got["run_id"].is_unique
    keep = rows.iloc[:2]["run_id"]
    pd.testing.assert_frame_equal(got.set_index("run_id").loc[keep].reset_index(), rows.iloc[:2].reset_index(drop=True))
    cols = [c for c in rows.columns if c != "wall_time_s"]
    pd.testing.assert_frame_equal(
        got.sort_values("run_id")[cols].reset_index(drop=True), rows.sort_values("run_id")[cols].reset_index(drop=True)
    )


def test_the_cli_says_so_in_one_note_line(tmp_path, cli_main):
    ONE = ["--controllers", "dual", "--axes", "x", "--amplitudes", "high", "--goals", "central", "--workers", "1"]
    out = tmp_path / "s"
    assert cli_main("sweep", "--rho=0,1", *ONE, "--quiet", "--out", out).rc == 0
    (final,) = out.glob("results-*.parquet")
    final.write_bytes(b"")  # the compacted file, zero bytes
    r = cli_main("sweep", "--rho=0,1", *ONE, "--out", out)
    assert r.rc == 0, r.err
    notes = [line for line in r.lines if ": note: " in line]
    assert (
        len(notes) == 1
        and notes[0].startswith("duallqr sweep: note: ")
        and "set aside as" in notes[0]
        and "Traceback" not in r.err
    )
    assert len(read_results(out)) == 4


def test_a_report_on_a_damaged_part_says_how_to_mend_it(tmp_path, cli_main):
    out = tmp_path / "s"
    run_sweep(TINY, out, workers=1)
    (final,) = out.glob("results-*.parquet")
    final.write_bytes(final.read_bytes()[:100])
    r = cli_main("report", out, "--out", tmp_path / "rep")
    line = r.one_line_error()
    assert re.search(
        r"cannot read results .*results-\d+\.parquet as Parquet: ArrowInvalid: .* \(a damaged part: rerun the sweep's "
        r"command, which sets it aside and runs its runs again\)$",
        line,
    ), line
