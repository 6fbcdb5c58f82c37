"""The one runner (experiments/runner.py): rows, tasks, the executor and the writers."""

import os

import numpy as np
import pandas as pd
import pytest

from drake_duallqr.experiments import runner as R
from drake_duallqr.rig import Rig, RunResult
from drake_duallqr.scenario import Run, preset


def _result(metrics, status="ok", wall=0.25):
    n = 3
    z = np.zeros((n, 6))
    return RunResult(preset("paper"), Run(), np.arange(n) / 30.0, z, z, z, z, z, z, dict(metrics), status, wall)


# ----------------------------------------------------------------------------- rows
def test_to_row_is_keys_then_metrics_status_message_wall_time():
    row = _result({"accuracy": 0.75, "n_final": 4}, status="ik_stuck", wall=1.5).to_row(run_id="a|b", rho=-0.3)
    assert row == {
        "run_id": "a|b",
        "rho": -0.3,
        "accuracy": 0.75,
        "n_final": 4,
        "status": "ik_stuck",
        "message": "",
        "wall_time_s": 1.5,
    }
    assert list(row) == ["run_id", "rho", "accuracy", "n_final", "status", "message", "wall_time_s"]


def test_to_row_refuses_keys_that_would_overwrite_the_run():
    with pytest.raises(ValueError, match=r"\['accuracy', 'status'\]"):
        _result({"accuracy": 1.0}).to_row(accuracy=0.0, status="mine", trial=1)


def test_error_row_and_select():
    row = R.error_row(ValueError("goal out of reach"), 0.5, run_id="x", rho=0.0)
    assert row == {"run_id": "x", "rho": 0.0, "status": "error", "message": "goal out of reach", "wall_time_s": 0.5}
    df = R.select([row, {"run_id": "y", "accuracy": 1.0, "status": "ok"}], ["status", "run_id", "accuracy"])
    assert list(df.columns) == ["status", "run_id", "accuracy"]
    assert df["accuracy"].isna().tolist() == [True, False] and df["run_id"].tolist() == ["x", "y"]


# ----------------------------------------------------------------------------- tasks
def test_run_task_rows_match_the_station_and_reuse_it():
    runs = [({"trial": i}, Run(goal="central", axis=a, amplitude="high")) for i, a in enumerate(("x", "roll"))]
    task = R.make_task("paper", runs, keep=(1,), controller="dual", rho=0.0)
    assert task.overrides == '{controller: "dual", rho: 0.0}'  # YAML in name order: a stable cache key
    assert task.scenario() == preset("paper", controller="dual", rho=0.0)
    out = R.run_task(task)
    station = Rig(preset("paper", controller="dual", rho=0.0))  # independent of the cache
    for (keys, run), row in zip(runs, out.rows):
        direct = station.run(run).to_row(**keys)
        assert {k: v for k, v in row.items() if k != "wall_time_s"} == {
            k: v for k, v in direct.items() if k != "wall_time_s"
        }
        assert row["wall_time_s"] > 0
    assert list(out.kept) == [1] and out.kept[1].run.axis == "roll"
    cached = next(iter(R._STATIONS.values()))
    R.run_task(R.make_task("paper", runs[:1], controller="dual", rho=0.0))
    assert next(iter(R._STATIONS.values())) is cached  # same scenario: the Diagram is reused


def test_an_unreachable_goal_is_a_row_not_a_crash():
    far = Run(goal=[2.0, 0.0, 0.0, 0.0, 0.0, 0.0], axis="none", amplitude="none")
    out = R.run_task(
        R.make_task(
            "paper", [({"trial": 0}, far), ({"trial": 1}, Run(axis="none", amplitude="none"))], check_reachable=True
        )
    )
    bad, good = out.rows
    assert bad["status"] == "error" and bad["message"] and "accuracy" not in bad
    assert good["status"] == "ok" and good["accuracy"] >= 0.88


# ----------------------------------------------------------------------------- executor
@pytest.mark.parametrize("workers", [1, 2])
def test_execute_yields_every_index_once(workers):
    assert sorted(R.execute(abs, [-3, 1, -2, 5], workers=workers)) == [(0, 3), (1, 1), (2, 2), (3, 5)]
    assert list(R.execute(abs, [], workers=workers)) == []


def test_an_exception_in_a_task_reraises():
    with pytest.raises(TypeError):
        list(R.execute(abs, [1, "x"], workers=2))


def test_a_dead_worker_raises_instead_of_hanging():
    # os._exit(1) in the worker: what SIGKILL or the OOM killer look like to the parent.
    with pytest.raises(R.WorkerDied):
        list(R.execute(os._exit, [1, 1, 1], workers=2))


def test_run_tasks_returns_task_order_and_reports_progress():
    tasks = [
        R.make_task("paper", [({"i": i}, Run(goal=g, axis="none", amplitude="none"))], keep=(0,), rho=0.0)
        for i, g in enumerate(("x+", "central", "yaw-"))
    ]
    seen = []
    results = R.run_tasks(tasks, workers=2, skipped=4, progress=lambda p: seen.append((p.done, p.total, p.skipped)))
    assert [r.rows[0]["i"] for r in results] == [0, 1, 2]
    assert [r.kept[0].run.goal for r in results] == ["x+", "central", "yaw-"]  # whole RunResults come back from workers
    assert results[0].kept[0].to_row(i=0)["accuracy"] == results[0].rows[0]["accuracy"]
    assert seen[0] == (4, 7, 4) and seen[-1] == (7, 7, 4) and len(seen) == 4
    one = R.run_tasks(tasks, workers=1)
    strip = lambda rs: [{k: v for k, v in r.rows[0].items() if k != "wall_time_s"} for r in rs]
    assert strip(one) == strip(results)


# ----------------------------------------------------------------------------- writers
class _HalfWriter:
    """A frame whose writer dies half-way, like a killed process."""

    def to_parquet(self, path, index=False):
        with open(path, "wb") as f:
            f.write(b"PAR1 half")
        raise OSError("disk gone")


def test_writers_are_atomic(tmp_path):
    df = pd.DataFrame({"a": [1, 2]})
    path = R.write_parquet(tmp_path / "t.parquet", df)
    with pytest.raises(OSError, match="disk gone"):
        R.write_parquet(path, _HalfWriter())
    pd.testing.assert_frame_equal(pd.read_parquet(path), df)  # the previous file, intact
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.parquet"]  # and no temporary
    (tmp_path / "ds").mkdir()
    a, b = R.write_part(tmp_path / "ds", df), R.write_part(tmp_path / "ds", df)
    assert a != b and a.name.startswith("part-") and len(pd.read_parquet(tmp_path / "ds")) == 4
    assert R.write_text(tmp_path / "m.json", "{}").read_text() == "{}"
