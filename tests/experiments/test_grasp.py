import numpy as np

from drake_duallqr.experiments.grasp import GRASP_RHOS, grasp_figures, grasp_summary, run_grasp_experiment, trial_runs


def test_the_papers_range_gives_110_attempts():
    assert len(GRASP_RHOS) == 11 and GRASP_RHOS[0] == -3.0 and GRASP_RHOS[-1] == 0.0
    assert sum(len(trial_runs(r, 10, 0)) for r in GRASP_RHOS) == 110


def test_trials_are_seeded_and_vary():
    a = [r.release_angle for _, r in trial_runs(-1.2, 5, 0)]
    assert a == [r.release_angle for _, r in trial_runs(-1.2, 5, 0)]
    assert len(set(np.round(a, 6))) == 5 and all(0.25 <= abs(x) <= 0.35 for x in a)
    assert a != [r.release_angle for _, r in trial_runs(-0.9, 5, 0)]


def test_one_grasp_trial_end_to_end(tmp_path):
    df, kept = run_grasp_experiment(tmp_path, rhos=(-1.2,), trials=1, keep_runs=(-1.2,))
    assert (tmp_path / "trials.parquet").is_file()
    row = df.iloc[0]
    assert row["success"] and 5.0 < row["time_to_grasp_s"] < 16.5
    assert row["min_pressure_bar"] < 0.9
    s = grasp_summary(df)
    assert s["attempts"] == 1 and s["success_rate"] == 1.0 and s["fastest_rho"] == -1.2
    paths = grasp_figures(df, kept, tmp_path)
    assert len(paths) == 2 and all(p.stat().st_size > 5000 for p in paths)
