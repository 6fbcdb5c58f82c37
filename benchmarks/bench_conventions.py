"""The authors' factorial against the paper's, CPU time side by side, on a fixed sample.

The sample is ``--sample`` runs (default 240) drawn at ``--seed`` from the paper
factorial's 13,167 (3 controllers x 21 rhos x 19 oscillations x 11 goals, the sweep's
``plan_runs``), without replacement, so every run of the factorial is equally likely and
the sample's CPU time over its size estimates the factorial's per-run CPU time. Runs the
sweep refuses as out of reach are left out, as the sweep does. Each sampled run is run
three times, one after the other so the three share the machine's load:

``paper``            the paper preset;
``authors``          the authors' preset (position IK with its restarts batched,
                     ``ur5e.ik.solve_ik``);
``authors, one by one``  the same with the restarts one after another
                     (``ur5e.ik._solve_ik_sequential``, the solver as it was before the
                     batching; ``--no-sequential`` skips it).

Every figure is CPU time of this process (``time.process_time``, one worker, BLAS held to
one thread): each run alone, and each Rig build apart (a sweep builds one per
controller and rho per worker, 63 per conventions on one worker, the same count for
both). The two authors columns must agree run for run (every logged array and metric,
exactly); the script checks it and reports the largest difference, so the batching is
tested on the ``ik_stuck`` runs the sample holds too. The sum over the sample, scaled
to 13,167 runs, is an EXTRAPOLATION and labelled so.

Run:  python benchmarks/bench_conventions.py [--sample 240] [--seed 0] [--json benchmarks/results.json]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _bench import add_common_args, machine, quiet_drake, write_json  # noqa: E402

FULL_RUNS = 13167
SETS = ("paper", "authors", "authors_sequential_ik")


def sample_runs(n: int, seed: int) -> dict:
    """``{(controller, rho): [(axis, level, goal), ...]}``: ``n`` runs of the paper
    factorial drawn without replacement, in the factorial's order within a group."""
    from drake_duallqr.experiments.sweep_design import plan_runs, sweep_spec

    spec = sweep_spec("paper")
    every = [(key, run) for key, runs in plan_runs(spec) for run in runs]
    assert len(every) == FULL_RUNS, len(every)
    pick = np.sort(np.random.default_rng(seed).choice(len(every), size=min(n, len(every)), replace=False))
    groups = defaultdict(list)
    for i in pick:
        key, run = every[i]
        groups[key].append(run)
    return dict(groups)


def _sequential_ik(enabled: bool):
    """A context manager that makes PositionIk call the one-by-one solver."""
    import contextlib

    from drake_duallqr.systems import position_ik
    from drake_duallqr.ur5e import ik

    @contextlib.contextmanager
    def cm():
        original = position_ik.solve_ik
        if enabled:
            position_ik.solve_ik = ik._solve_ik_sequential
        try:
            yield
        finally:
            position_ik.solve_ik = original

    return cm()


def _largest_difference(a, b) -> float:
    """Largest relative difference between two RunResults' logged arrays and metrics."""
    worst = 0.0
    for k in ("x_WE", "x_WE_desired", "u_W", "x_TE"):
        x, y = getattr(a, k), getattr(b, k)
        if x.shape != y.shape:
            return float("inf")
        both = np.isfinite(x) & np.isfinite(y)
        if not np.array_equal(np.isfinite(x), np.isfinite(y)):
            return float("inf")
        d = np.abs(x[both] - y[both])
        if d.size:
            worst = max(worst, float(np.max(d / np.maximum(np.abs(x[both]), 1e-300))) if np.any(d) else 0.0)
    if a.status != b.status or a.metrics.keys() != b.metrics.keys():
        return float("inf")
    for m, v in a.metrics.items():
        w = b.metrics[m]
        if v != w and not (v != v and w != w):
            worst = max(worst, abs(v - w) / max(abs(v), 1e-300))
    return worst


def measure(groups: dict, sequential: bool) -> dict:
    from drake_duallqr.rig import Rig
    from drake_duallqr.scenario import Run, preset

    sets = SETS if sequential else SETS[:2]
    cpu = {s: [] for s in sets}
    build = {s: [] for s in sets}
    status = {s: [] for s in sets}
    runs_meta, worst, unreachable = [], 0.0, 0
    for (controller, rho), runs in groups.items():
        stations = {}
        for s in sets:
            t = time.process_time()
            stations[s] = Rig(preset("paper" if s == "paper" else "authors", controller=controller, rho=rho))
            build[s].append(time.process_time() - t)
        for axis, level, goal in runs:
            run = Run(goal=goal, axis=axis, amplitude=level)
            try:
                stations["paper"].check_reachable(run)
            except ValueError:
                unreachable += 1
                continue
            results = {}
            for s in sets:
                with _sequential_ik(s == "authors_sequential_ik"):
                    t = time.process_time()
                    results[s] = stations[s].run(run)
                    cpu[s].append(time.process_time() - t)
                status[s].append(results[s].status)
            if sequential:
                worst = max(worst, _largest_difference(results["authors_sequential_ik"], results["authors"]))
            runs_meta.append((controller, rho, axis, level, goal))
    out = {"runs": len(runs_meta), "unreachable_left_out": unreachable, "stations_per_set": len(groups), "sets": {}}
    for s in sets:
        c, st = np.asarray(cpu[s]), np.asarray(status[s])
        stuck = st == "ik_stuck"
        out["sets"][s] = {
            "cpu_runs_s": float(c.sum()),
            "cpu_per_run_ms": 1e3 * float(c.mean()),
            "cpu_per_run_median_ms": 1e3 * float(np.median(c)),
            "ik_stuck_runs": int(stuck.sum()),
            "cpu_in_ik_stuck_runs_s": float(c[stuck].sum()),
            "station_build_mean_s": float(np.mean(build[s])),
            # the full factorial on one worker: its runs at the sample's mean, 63 Rig builds
            "extrapolated_full_cpu_s": float(c.mean()) * FULL_RUNS + float(np.mean(build[s])) * 63,
            "status_counts": {k: int(v) for k, v in zip(*np.unique(st, return_counts=True))},
        }
    p = out["sets"]["paper"]
    for s in sets[1:]:
        a = out["sets"][s]
        a["cpu_runs_over_paper"] = a["cpu_runs_s"] / p["cpu_runs_s"]
        a["extrapolated_full_over_paper"] = a["extrapolated_full_cpu_s"] / p["extrapolated_full_cpu_s"]
    if sequential:
        out["authors_batched_vs_sequential_largest_relative_difference"] = worst
    return out


def main(argv=None) -> dict:
    from threadpoolctl import threadpool_limits

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sample", type=int, default=240, help="runs drawn from the 13,167 (default 240)")
    ap.add_argument("--seed", type=int, default=0, help="the draw's seed (default 0)")
    ap.add_argument("--no-sequential", action="store_true", help="skip the authors' runs with the one-by-one IK")
    add_common_args(ap)
    args = ap.parse_args(argv)
    quiet_drake()
    groups = sample_runs(args.sample, args.seed)
    figures = {"machine_at_start": machine(), "sample": args.sample, "seed": args.seed}
    with threadpool_limits(limits=1, user_api="blas"):
        figures.update(measure(groups, not args.no_sequential))
    figures["machine_at_end"] = machine()
    print(
        f"{figures['runs']} runs of the factorial ({figures['unreachable_left_out']} out of reach left out), {figures['stations_per_set']} Rigs per set; CPU time, one worker"
    )
    print(
        f"{'':24s} {'runs s':>8s} {'ms/run':>8s} {'median':>8s} {'ik_stuck':>8s} {'in stuck s':>10s} {'build s':>8s} {'x paper':>8s} {'full, EXTRAPOLATED':>20s}"
    )
    for s, f in figures["sets"].items():
        ratio = f.get("cpu_runs_over_paper", 1.0)
        print(
            f"{s:24s} {f['cpu_runs_s']:8.1f} {f['cpu_per_run_ms']:8.1f} {f['cpu_per_run_median_ms']:8.1f} {f['ik_stuck_runs']:8d} {f['cpu_in_ik_stuck_runs_s']:10.1f} "
            f"{f['station_build_mean_s']:8.2f} {ratio:8.2f} {f['extrapolated_full_cpu_s']:12.0f} s ({f.get('extrapolated_full_over_paper', 1.0):.2f}x)"
        )
    if "authors_batched_vs_sequential_largest_relative_difference" in figures:
        print(
            f"authors, batched vs one-by-one IK: largest relative difference in any logged array or metric {figures['authors_batched_vs_sequential_largest_relative_difference']:.3g}"
        )
    print(
        f"load average {figures['machine_at_start']['load_average']} at start, {figures['machine_at_end']['load_average']} at end"
    )
    write_json(args.json, "conventions", figures)
    return figures


if __name__ == "__main__":
    main()
