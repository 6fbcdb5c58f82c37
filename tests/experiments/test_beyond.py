"""The latency measurements of docs/beyond.md (experiments/beyond.py, ``duallqr beyond``)."""

import pandas as pd

from drake_duallqr.experiments.beyond import (
    GRASP_COLUMNS,
    PAPER_COLUMNS,
    latency_table,
    paper_tasks,
    predictor_grasp_table,
    run_beyond,
)

TINY = dict(
    paper={"latencies": (0.0, 0.1), "axes": ("x", "roll"), "goals": ("central",)}, grasp={"rhos": (-1.2,), "trials": 1}
)


def test_the_design_runs_the_predictor_only_where_there_is_latency():
    tasks = paper_tasks()
    scenarios = [t.scenario() for t in tasks]
    assert [(s.latency and s.latency.delay_s, s.predictor is not None) for s in scenarios] == [
        (None, False),
        (0.045, False),
        (0.045, True),
        (0.1, False),
        (0.1, True),
    ]
    assert all(len(t.runs) == 6 * 3 for t in tasks)


def test_a_tiny_measurement_end_to_end(tmp_path):
    p, g = run_beyond(tmp_path, workers=1, **TINY)
    assert list(p.columns) == PAPER_COLUMNS and list(g.columns) == GRASP_COLUMNS
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "latency_paper.parquet"), p)
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "latency_grasp.parquet"), g)
    assert p[["latency_ms", "predictor"]].drop_duplicates().values.tolist() == [[0, False], [100, False], [100, True]]
    late = p[p["latency_ms"] == 100].set_index(["predictor", "axis"])["accuracy"]
    assert late[(True, "x")] != late[(False, "x")]  # the predictor changes what the controller sees
    # The grasp rows: the grasp experiment's seeded trial, without and with the predictor.
    assert (
        g["predictor"].tolist() == [False, True] and g["trial"].tolist() == [0, 0] and g["rho"].tolist() == [-1.2, -1.2]
    )
    assert g["success"].all() and g["time_to_grasp_s"].iloc[1] != g["time_to_grasp_s"].iloc[0]
    assert "position" in latency_table(p) and "orientation" in latency_table(p)
    assert "time_to_grasp_s" in predictor_grasp_table(g)
