"""The ablation (experiments/ablation.py, ``duallqr ablation``) on the runner."""

import pandas as pd
import pytest

from drake_duallqr.experiments.ablation import (
    ABLATION_COLUMNS,
    MEASURED_COMPUTE_DELAY_S,
    VARIANTS,
    ablation_tasks,
    run_ablation,
)
from drake_duallqr.rig import Rig
from drake_duallqr.scenario import Latency, Run, Sinusoid, preset

DESIGN = dict(goals=("central",), oscillations=(("none", "none"), ("roll", "high")))


def test_tasks_apply_each_variants_overrides():
    tasks = ablation_tasks(["+ latency + InfLQR compute delay 1.1 ms (measured)", "dynamic arm 120 Hz"], **DESIGN)
    scenarios = [t.scenario() for t in tasks]
    assert [(t.preset, s.controller) for t, s in zip(tasks, scenarios)] == [
        ("paper", "dual"),
        ("paper", "inf"),
        ("grasp", "dual"),
        ("grasp", "inf"),
    ]
    dual, inf, servo = scenarios[:3]
    assert dual.latency == inf.latency == Latency(0.045, 1.0 / 600.0)
    assert dual.compute_delay_s == 0.0 and inf.compute_delay_s == MEASURED_COMPUTE_DELAY_S
    assert servo.target == Sinusoid() and servo.latency is None and servo.arm.servoj is None
    assert servo.arm.ik_rate_hz == preset("grasp").arm.ik_rate_hz  # the rest of the preset's arm kept
    assert all(len(t.runs) == 2 for t in tasks)


def test_an_unknown_variant_is_a_value_error():
    with pytest.raises(ValueError, match="unknown ablation variants \\['fast'\\]"):
        ablation_tasks(["fast"])


def test_rows_are_in_task_order_whatever_the_workers_and_match_a_direct_run(tmp_path):
    names = ["kinematic 6 Hz (paper preset)", "+ InfLQR compute delay 1.1 ms (measured)"]
    two = run_ablation(tmp_path / "two", variants=names, workers=2, **DESIGN)
    run_ablation(tmp_path / "one", variants=names, workers=1, **DESIGN)
    one = pd.read_parquet(tmp_path / "one" / "ablation.parquet")  # what was written, read back
    assert list(two.columns) == ABLATION_COLUMNS
    pd.testing.assert_frame_equal(two.drop(columns="wall_time_s"), one.drop(columns="wall_time_s"))
    assert two["variant"].tolist() == [names[0]] * 4 + [names[1]] * 4
    # The slowed InfLQR, run directly in this process.
    row = two[(two["variant"] == names[1]) & (two["controller"] == "inf") & (two["axis"] == "roll")].iloc[0]
    direct = Rig(preset("paper", controller="inf", rho=0.0, **VARIANTS[names[1]][2])).run(
        Run(goal="central", axis="roll", amplitude="high")
    )
    assert row["accuracy"] == direct.metrics["accuracy"] and row["translation_m"] == direct.metrics["translation_m"]


def test_the_compute_delay_is_the_measured_tick_difference():
    """Not an assumed 50 ms: bench_authors_tick.py's median InfLQR - DualLQR tick."""
    import json
    from pathlib import Path

    measured = json.loads((Path(__file__).resolve().parents[2] / "benchmarks" / "results.json").read_text())[
        "authors_tick"
    ]
    assert MEASURED_COMPUTE_DELAY_S == pytest.approx(
        measured["blas_1_thread"]["inf_minus_dual_median_us"] * 1e-6, rel=1e-5
    )
    assert all(VARIANTS[v][2].get("compute_delay_s") in (None, MEASURED_COMPUTE_DELAY_S) for v in VARIANTS)
    assert sum("compute_delay_s" in VARIANTS[v][2] for v in VARIANTS) == 2 and all(
        "(measured)" in v for v in VARIANTS if "compute delay" in v
    )
