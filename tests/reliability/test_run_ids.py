"""Property tests of the sweep's keys and resume (L-rows): over generated parameter grids,
run ids are unique and injective, and an interrupted sweep resumed any number of times
ends with every planned run exactly once, none run twice.

The resume goes through the real :func:`~drake_duallqr.experiments.sweep.run_sweep`
(manifest, parts, skip, compaction) with the runner's simulation replaced by rows made
from each run's keys, so hypothesis can try many grids in seconds.
"""

import math
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drake_duallqr.experiments import sweep as S
from drake_duallqr.experiments.runner import RunInterrupted, TaskResult
from drake_duallqr.experiments.sweep_design import plan_runs, rho_text, run_id, sweep_spec
from drake_duallqr.protocol import CONTROLLERS, GOAL_NAMES, OSCILLATION_AXES, OSCILLATION_LEVELS

rhos = st.floats(min_value=-10.0, max_value=10.0, allow_nan=False)
# Grid-like values too (two decimals, the paper's step), where the short form applies.
grid_rhos = st.one_of(
    rhos, st.integers(-1000, 1000).map(lambda i: i / 100.0), st.sampled_from([0.0, -0.0, 1e-7, -1e-7, 0.001])
)
specs = st.builds(
    lambda c, r, a, l, g: sweep_spec("paper", controllers=c, rhos=r, axes=a, amplitudes=l, goals=g),
    st.lists(st.sampled_from(CONTROLLERS), min_size=1, max_size=4).map(tuple),
    st.lists(grid_rhos, min_size=1, max_size=6).map(tuple),
    st.lists(st.sampled_from(OSCILLATION_AXES), min_size=0, max_size=3).map(tuple),
    st.lists(st.sampled_from(OSCILLATION_LEVELS), min_size=1, max_size=3).map(tuple),
    st.lists(st.sampled_from(GOAL_NAMES), min_size=1, max_size=3).map(tuple),
)


def _planned(spec):
    return [run_id(spec.preset, c, r, *run) for (c, r), runs in plan_runs(spec) for run in runs]


@given(st.lists(grid_rhos, min_size=2, max_size=8))
def test_run_ids_are_injective_in_rho(values):
    ids = {rho_text(v) for v in values}
    assert len(ids) == len({v + 0.0 for v in values})  # -0.0 is 0.0, nothing else merges
    for v in values:
        assert float(rho_text(v)) == v  # the id reads back as the value


@given(specs)
def test_every_planned_run_has_its_own_id(spec):
    ids = _planned(spec)
    assert len(ids) == len(set(ids)) == spec.n_runs
    distinct = {(c, r + 0.0) for c in spec.controllers for r in spec.rhos}
    assert spec.n_runs == len(distinct) * len(spec.oscillations()) * len(spec.goals)  # repeats merged


def _fake_runner(stop_after, calls):
    """run_tasks with rows from each run's keys; raises RunInterrupted after ``stop_after`` tasks."""

    def run_tasks(tasks, consume=None, **kw):
        results = []
        for i, task in enumerate(tasks):
            if stop_after is not None and i >= stop_after:
                raise RunInterrupted("test")
            rows = [
                {**keys, "accuracy": 1.0, "n_final": 1, "status": "ok", "message": "", "wall_time_s": float(len(calls))}
                for keys, _ in task.runs
            ]
            calls.append([r["run_id"] for r in rows])
            res = TaskResult(rows)
            consume(res)
            results.append(res)
        return results

    return run_tasks


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(spec=specs, stops=st.lists(st.integers(0, 4), max_size=3))
def test_interrupted_and_resumed_sweeps_run_every_run_exactly_once(monkeypatch, spec, stops):
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "sweep"
        calls = []
        for stop in stops:
            monkeypatch.setattr(S, "run_tasks", _fake_runner(stop, calls))
            try:
                S.run_sweep(spec, out, workers=1)
            except RunInterrupted:
                pass
        monkeypatch.setattr(S, "run_tasks", _fake_runner(None, calls))
        summary = S.run_sweep(spec, out, workers=1)
        ran = [i for c in calls for i in c]
        assert sorted(ran) == sorted(_planned(spec))  # each planned run ran once, over all attempts
        df = S.read_results(out)
        assert sorted(df["run_id"]) == sorted(_planned(spec)) and df["run_id"].is_unique
        assert summary["skipped"] + summary["ran"] == spec.n_runs
        assert len(S._parts(out)) == 1  # compacted
        # Rows of the earlier attempts are kept as written (each attempt's calls are numbered).
        first = {i: n for n, c in enumerate(calls) for i in c}
        assert all(df.set_index("run_id")["wall_time_s"].loc[i] == n for i, n in first.items())


def test_a_rho_the_spec_cannot_take_is_refused_not_keyed():
    with pytest.raises(ValueError, match=r"rho values must be finite in \[-10, 10\]"):
        sweep_spec("paper", rhos=(math.nan,))
