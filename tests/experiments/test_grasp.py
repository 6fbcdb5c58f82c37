import math

import numpy as np
import pandas as pd
import pytest

from drake_duallqr.experiments.grasp import GRASP_RHOS, grasp_tasks, run_grasp_experiment, trial_runs
from drake_duallqr.experiments.grasp_results import (
    SLIP_CONTACT_S,
    TRIAL_COLUMNS,
    failure_cause,
    grasp_figures,
    grasp_summary,
)
from drake_duallqr.scenario import Latency, preset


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
    assert list(df.columns) == TRIAL_COLUMNS and row["failure"] == "" and row["contacts"] >= 0 and row["bounces"] >= 0
    s = grasp_summary(df)
    assert s["attempts"] == 1 and s["success_rate"] == 1.0 and s["fastest_rho"] == -1.2 and s["failures"] == []
    assert sum(s["contacts_per_trial"]["-1.2"].values()) == 1
    paths = grasp_figures(df, kept, tmp_path)
    assert [p.name for p in paths] == [
        "grasp_boxplots.png",
        "grasp_vs_paper.png",
        "grasp_contacts.png",
        "grasp_approach_rho-1.2.png",
    ]
    assert all(p.stat().st_size > 5000 for p in paths)


def test_a_failure_is_a_timeout_a_slip_or_a_bounce():
    assert failure_cause({"success": True, "status": "ok"}) == ""
    assert failure_cause({"success": False, "status": "ok", "contacts": 0, "longest_contact_s": 0.0}) == "timeout"
    assert (
        failure_cause({"success": False, "status": "ok", "contacts": math.nan}) == "timeout"
    )  # no contact book (the rigid cup)
    assert (
        failure_cause({"success": False, "status": "ok", "contacts": 3, "longest_contact_s": SLIP_CONTACT_S}) == "slip"
    )
    assert failure_cause({"success": False, "status": "ok", "contacts": 3, "longest_contact_s": 0.03}) == "bounce"
    assert failure_cause({"success": False, "status": "ik_stuck"}) == "ik_stuck"


def test_the_summary_reports_failures_contacts_and_the_spread_at_low_rho():
    rows = []
    for rho, times, contacts in ((-3.0, [15.0, 16.0, 15.2], [4, 1, 2]), (-1.2, [14.9, 15.0, 14.95], [0, 1, 1])):
        for trial, (t, c) in enumerate(zip(times, contacts)):
            ok = t < 16.0
            rows.append(
                {
                    "rho": rho,
                    "trial": trial,
                    "success": ok,
                    "time_to_grasp_s": t,
                    "accuracy": 1.0,
                    "translation_m": 1.0,
                    "contacts": c,
                    "bounces": c - 1 if ok and c else c,
                    "longest_contact_s": 0.02,
                    "failure": "" if ok else "bounce",
                }
            )
    s = grasp_summary(pd.DataFrame(rows))
    assert s["successes"] == 5 and s["failures"] == [
        {"rho": -3.0, "trial": 1, "failure": "bounce", "contacts": 1, "bounces": 1, "longest_contact_s": 0.02}
    ]
    assert s["fastest_rho"] == -1.2 and s["fastest_time_s"] == pytest.approx(14.95)
    assert s["time_sd_rho_le_-1.8_s"] == pytest.approx(np.std([15.0, 16.0, 15.2], ddof=1)) and s[
        "time_sd_rho_gt_-1.8_s"
    ] == pytest.approx(0.05)
    assert s["contacts_per_trial"] == {"-3": {"1": 1, "2": 1, "4": 1}, "-1.2": {"0": 1, "1": 2}}
    per = {r["rho"]: r for r in s["per_rho"]}
    assert per[-3.0]["trials_bounced"] == 3 and per[-1.2]["time_sd_s"] == pytest.approx(0.05)


def test_the_latency_models_are_scenario_overrides():
    chain, lumped = (grasp_tasks((-1.2,), 1, latency_model=m)[0] for m in ("chain", "lumped"))
    assert chain.scenario() == preset("grasp", rho=-1.2)
    assert chain.overrides == '{controller: "dual", model: null, rho: -1.2}'
    s = lumped.scenario()
    assert s.arm.servoj is None and s.latency == Latency(0.045, 1.0 / 1200.0) and s.target == preset("grasp").target
    with pytest.raises(ValueError, match="unknown latency model 'ideal'"):
        grasp_tasks((-1.2,), 1, latency_model="ideal")
