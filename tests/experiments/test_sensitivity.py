"""The data-side sensitivity (experiments/sensitivity.py, sensitivity_cells.py, ``duallqr sensitivity``)."""

import numpy as np
import pandas as pd
import pytest

from drake_duallqr.cli import main
from drake_duallqr.experiments.sensitivity import RUN_COLUMNS, run_sensitivity, sensitivity_table, summarise
from drake_duallqr.experiments.sensitivity_cells import SEED_CHECK, Cell, grid, pitch_at_end, with_dwell
from drake_duallqr.learning.demos import (
    POSE_COLUMNS,
    default_demonstrations_path,
    demonstration_statistics,
    demonstrations_from_table,
    read_demonstration_table,
)
from drake_duallqr.learning.tpgmm import TPGMM, load_model
from drake_duallqr.rig import Rig
from drake_duallqr.scenario import Run, preset


def test_the_default_cell_is_the_shipped_set():
    shipped = read_demonstration_table(default_demonstrations_path())
    pd.testing.assert_frame_equal(
        Cell().demonstrations().reset_index(drop=True), shipped.reset_index(drop=True), check_dtype=False
    )
    assert (
        Cell().name == "dwell00_start1_pitch0.02" and Cell(0.15, 0.5, 0.2, 3).name == "dwell15_start0.5_pitch0.2_seed3"
    )


def test_grid_is_the_factorial_then_the_seed_check():
    cells = grid()
    assert len(cells) == 4 * 3 * 4 + len(SEED_CHECK[0]) * len(SEED_CHECK[1])
    assert cells[0] == Cell(0.0, 0.5, 0.02) and cells[4] == Cell() and cells[47] == Cell(0.15, 2.0, 0.2)
    assert len({c.name for c in cells}) == len(cells)
    assert {c.seed for c in cells[48:]} == set(SEED_CHECK[1]) and all(c.seed == 0 for c in cells[:48])


def test_a_cell_changes_only_its_spreads():
    base, wide = Cell().demonstrations(4), Cell(0.0, 2.0, 0.2).demonstrations(4)
    # Same random draws: the same durations and sample times.
    np.testing.assert_array_equal(base["t"].to_numpy(), wide["t"].to_numpy())
    assert not np.allclose(base["pitch"].to_numpy(), wide["pitch"].to_numpy())


def test_with_dwell_repeats_the_last_sample_for_the_fraction_of_the_task():
    df = pd.DataFrame({"demo": [0] * 11 + [1] * 21, "t": np.r_[np.arange(11) * 0.1, 5.0 + np.arange(21) * 0.5]})
    for c in POSE_COLUMNS:
        df[c] = np.random.default_rng(1).normal(size=len(df))
    out = with_dwell(df, 0.2)
    # 1 s + 0.25 s (0.2 of 1.25 s) at 0.1 s; 10 s + 2.5 s at 0.5 s.
    sizes = out.groupby("demo").size()
    assert sizes[0] == 11 + 3 and sizes[1] == 21 + 5
    d1 = out[out["demo"] == 1]
    np.testing.assert_allclose(d1["t"].to_numpy()[-5:], 15.0 + 0.5 * np.arange(1, 6))
    np.testing.assert_array_equal(
        d1[POSE_COLUMNS].to_numpy()[-6:], np.repeat(df[POSE_COLUMNS].to_numpy()[-1:], 6, axis=0)
    )
    pd.testing.assert_frame_equal(out[out["demo"] == 0].iloc[:11].reset_index(drop=True), df.iloc[:11])
    # After resampling, the last 20 % of the task is the grasp pose.
    x = demonstrations_from_table(out, n_samples=51).x_W[1]
    np.testing.assert_array_equal(x[-10:], np.repeat(x[-1:], 10, axis=0))
    assert with_dwell(df, 0.0) is df
    with pytest.raises(ValueError, match="dwell must be a fraction of the task in \\[0, 1\\), got 1.0"):
        with_dwell(df, 1.0)


def _model(sigma_start, sigma_end):
    """One component: t independent of the poses, frames' covariances as given."""
    cov = np.zeros((13, 13))
    cov[0, 0] = 800.0
    cov[1:7, 1:7], cov[7:, 7:] = sigma_start, sigma_end
    return TPGMM(
        priors=np.ones(1),
        means=np.r_[50.0, np.zeros(12)][None],
        covariances=cov[None],
        time_axis=np.linspace(0, 100, 11),
    )


def test_pitch_at_end_closed_form():
    s, e = np.diag([1e-4] * 3 + [4e-2, 9e-4, 1e-2]), np.diag([1e-4] * 3 + [1e-2, 1e-4, 1e-2])
    r = pitch_at_end(_model(s, e))
    assert r["pitch_sd_start"] == pytest.approx(0.03) and r["pitch_sd_end"] == pytest.approx(0.01)
    assert r["start_pitch_weight"] == pytest.approx(1e-4 / (9e-4 + 1e-4))  # precision shares
    assert r["start_pitch_weight_late"] == pytest.approx(r["start_pitch_weight"])  # one component: the same at every t
    # A correlation with roll raises the start frame's pitch precision by 1 / (1 - c^2).
    c = 0.6
    s[3, 4] = s[4, 3] = c * np.sqrt(4e-2 * 9e-4)
    d_s = 1.0 / (9e-4 * (1 - c**2))
    assert pitch_at_end(_model(s, e))["start_pitch_weight"] == pytest.approx(d_s / (d_s + 1e4))


def test_late_pitch_weight_reads_only_the_late_steps():
    """Two components far apart in time: from 70 % on only the late one is active."""
    early, late = (
        _model(np.eye(6) * 1e-4, np.eye(6) * 1e-2),
        _model(np.diag([1e-4] * 4 + [4e-4, 1e-4]), np.eye(6) * 1e-4),
    )
    cov = np.concatenate([early.covariances, late.covariances])
    cov[:, 0, 0] = 25.0
    means = np.zeros((2, 13))
    means[1, 0] = 100.0
    both = TPGMM(priors=np.array([0.5, 0.5]), means=means, covariances=cov, time_axis=np.linspace(0, 100, 11))
    r = pitch_at_end(both)
    assert r["start_pitch_weight_late"] == pytest.approx(0.2) and r["start_pitch_weight"] == pytest.approx(0.2)
    # From 0 % on, the early steps (start frame 100 x as precise: share 0.99) count too.
    assert 0.5 < pitch_at_end(both, late_from=0.0)["start_pitch_weight_late"] < 0.99


def test_summary_verdicts():
    trained = pd.DataFrame(
        {
            "cell": ["a", "b", "c"],
            "dwell": 0.0,
            "start_scale": 1.0,
            "goal_pitch": [0.02, 0.1, 0.2],
            "seed": 0,
            "fraction_within_limits": [0.86, 0.93, 0.90],
            "pitch_sd_start": 0.02,
            "pitch_sd_end": 0.01,
            "start_pitch_weight": 0.1,
            "start_pitch_weight_late": 0.2,
        }
    )
    rows = []
    for cell, (medium, high) in {"a": (0.95, 0.80), "b": (0.90, 0.89), "c": (0.88, 0.95)}.items():
        rows += [
            {"cell": cell, "axis": a, "amplitude_level": lvl, "goal": "central", "status": "ok", "accuracy": acc}
            for a, lvl, acc in (
                ("none", "none", 1.0),
                ("pitch", "medium", medium),
                ("pitch", "high", high),
                ("x", "high", 1.0),
            )
        ]
    rows.append(
        {"cell": "a", "axis": "pitch", "amplitude_level": "high", "goal": "x-", "status": "error", "accuracy": np.nan}
    )
    s = summarise(trained, pd.DataFrame(rows))
    assert s["claim_a"].tolist() == [False, True, True] and s["statistic_near"].tolist() == [True, False, True]
    assert (
        s["both"].tolist() == [False, False, True]
        and s["runs"].tolist() == [5, 4, 4]
        and s["usable"].tolist() == [4, 4, 4]
    )
    assert s["orientation high"].tolist() == [0.80, 0.89, 0.95]
    table = sensitivity_table(s)
    assert "yes, statistic far" in table and "**yes**" in table and "in 2 of 3 cells" in table


def test_tiny_grid_end_to_end(tmp_path):
    cells = [Cell(), Cell(0.1, 1.0, 0.2)]
    osc = (("none", "none"), ("pitch", "high"))
    summary, runs = run_sensitivity(
        tmp_path,
        cells=cells,
        goals=("central",),
        oscillations=osc,
        n_demos=6,
        n_components=3,
        seed=0,
        n_samples=40,
        workers=1,
    )
    assert list(runs.columns) == RUN_COLUMNS and len(runs) == 4 and set(runs["status"]) <= {"ok", "ik_stuck"}
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "cells.parquet"), summary)
    assert (tmp_path / "sensitivity.md").read_text() == sensitivity_table(summary)
    for cell, row in zip(cells, summary.itertuples()):
        df = cell.demonstrations(6)
        assert row.fraction_within_limits == demonstration_statistics(df)["fraction_within_limits"]
        model = load_model(row.model)
        assert (
            model.n_components == 3
            and model.n_steps == 40
            and row.pitch_sd_start == pitch_at_end(model)["pitch_sd_start"]
        )
    # A run, repeated directly in this process with the cell's model file.
    r = runs[(runs["cell"] == cells[1].name) & (runs["axis"] == "pitch")].iloc[0]
    direct = Rig(preset("paper", controller="dual", rho=0.0, model=summary["model"].iloc[1])).run(
        Run(goal="central", axis="pitch", amplitude="high")
    )
    assert r["accuracy"] == direct.metrics["accuracy"]
    assert summary["pitch high"].iloc[1] == r["accuracy"]


def test_cli_refuses_a_file_as_output_in_one_line(tmp_path, capfd):
    f = tmp_path / "f"
    f.write_text("")
    assert main(["sensitivity", str(f), "--quiet"]) == 1
    err = capfd.readouterr().err
    # The CLI checks every command's output directory the same way before any work
    # (tests/reliability/test_outputs.py), with the path quoted.
    assert err == f"duallqr sensitivity: error: OUT '{f}' exists and is not a directory\n"
