"""The paper sweep: a timed subset extrapolated to all 13,167 runs, and worker memory.

Three parts, each optional:

``subset``  (default on) a factorial subset of the paper sweep run through the real code
            path, ``run_sweep`` (worker pool or ``--scheduler``, reachability checks,
            Parquet parts, compaction) into a temporary directory: all 3 controllers x
            ``--rhos`` x all 19 oscillations x ``--goals`` (default 3 x 2 x 19 x 3 = 342
            runs). Its runs per second are EXTRAPOLATED to the full 13,167 runs in two
            ways: (a) by the measured rate; (b) by a cost model, per-run times (the rows'
            ``wall_time_s``, per controller) x the full sweep's runs + one Rig build
            per (controller, rho) per worker, divided by the workers. (a) over-weights
            Rig builds (one per 57 runs here, one per ~104 in the full sweep); (b)
            leaves out pool start-up and Parquet writes. Both are labelled extrapolations.
``memory``  (``--memory-runs N``, default 300) a worker process (same function and
            module-level Rig cache as a pool worker) runs N runs over several
            (controller, rho) Rigs and reports ``ru_maxrss`` after every chunk, so
            both the peak and any growth show.
``what-if`` (``--reach-cache N``) the subset again, in THIS process (workers=1), with
            ``reach.py``'s IK cache enlarged to N poses (the paper sweep checks 803
            distinct poses; the shipped cache holds 256, so every run re-solves its
            checks); extrapolated as serial rate x workers. A what-if, labelled so.
``log``     (``--log PATH``) the last progress line of a full sweep's log (the measured
            rate of a real run), and with ``--results DIR`` its rows' per-run times.

Run:  python benchmarks/bench_sweep.py [--json benchmarks/results.json]
          [--workers 2] [--scheduler local] [--log results/paper.log --results results/paper]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _bench import add_common_args, machine, quiet_drake, write_json  # noqa: E402

FULL_RUNS = 13167

_WORKER = r"""
import json, resource, sys, time
from drake_duallqr.experiments.sweep import run_chunk
from drake_duallqr.experiments.sweep_design import plan_runs, sweep_spec
rhos, goals, limit = json.loads(sys.argv[1])
spec = sweep_spec("paper", rhos=tuple(rhos), goals=tuple(goals))
done, t0, trace = 0, time.perf_counter(), []
for key, runs in plan_runs(spec):
    if done >= limit:
        break
    runs = runs[: limit - done]
    done += len(run_chunk((spec, key, runs)))
    trace.append([done, key[0], key[1], resource.getrusage(resource.RUSAGE_SELF).ru_maxrss])
print(json.dumps({"runs": done, "wall_s": time.perf_counter() - t0, "trace": trace}))
"""


def subset(rhos, goals, workers, scheduler) -> dict:
    from drake_duallqr.experiments.sweep import read_results, run_sweep
    from drake_duallqr.experiments.sweep_design import sweep_spec
    from drake_duallqr.rig import Rig
    from drake_duallqr.scenario import preset

    spec = sweep_spec("paper", rhos=tuple(rhos), goals=tuple(goals))
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        t0 = time.perf_counter()
        summary = run_sweep(spec, Path(tmp) / "out", workers=workers, scheduler=scheduler)
        wall = time.perf_counter() - t0
        df = read_results(Path(tmp) / "out")
    n = len(df)
    rate = n / wall
    per_run = df.groupby("controller")["wall_time_s"].mean().to_dict()
    builds = {}
    for c in spec.controllers:  # one Rig build per controller, in this process
        t = time.perf_counter()
        Rig(preset("paper", controller=c, rho=0.0))
        builds[c] = time.perf_counter() - t
    full = sweep_spec("paper")
    per_controller = full.n_runs // len(full.controllers)
    w = 1 if (workers == 1 and not scheduler) else (workers or os.cpu_count() or 1)
    model_s = (
        sum(per_run[c] * per_controller for c in full.controllers)
        + sum(builds[c] * len(full.rhos) * w for c in full.controllers)
    ) / w
    return {
        "runs": n,
        "wall_s": wall,
        "runs_per_s": rate,
        "workers": w,
        "scheduler": scheduler or "processes",
        "not_ok": int(summary["not_ok"]),
        "per_run_s_by_controller": per_run,
        "station_build_s": builds,
        "extrapolated_full_wall_s_by_rate": FULL_RUNS / rate,
        "extrapolated_full_wall_s_by_model": model_s,
        "spec": {"rhos": list(rhos), "goals": list(goals)},
    }


def what_if_reach_cache(rhos, goals, size, workers) -> dict:
    import functools

    from drake_duallqr import reach
    from drake_duallqr.experiments.sweep import run_sweep
    from drake_duallqr.experiments.sweep_design import sweep_spec

    original = reach._solve
    reach._solve = functools.lru_cache(maxsize=size)(original.__wrapped__)
    try:
        spec = sweep_spec("paper", rhos=tuple(rhos), goals=tuple(goals))
        with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
            t0 = time.perf_counter()
            summary = run_sweep(spec, Path(tmp) / "out", workers=1)
            wall = time.perf_counter() - t0
    finally:
        reach._solve = original
    w = workers or os.cpu_count() or 1
    rate = summary["ran"] / wall
    return {
        "reach_cache": size,
        "runs": summary["ran"],
        "serial_wall_s": wall,
        "serial_runs_per_s": rate,
        "workers": w,
        "extrapolated_full_wall_s": FULL_RUNS / (rate * w),
    }


def memory(rhos, goals, runs) -> dict:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    out = subprocess.run(
        [sys.executable, "-c", _WORKER, json.dumps([rhos, goals, runs])],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    r = json.loads(out.stdout.strip().splitlines()[-1])
    trace = r["trace"]
    kb = [t[3] for t in trace]  # Linux: ru_maxrss in KiB
    first_station = [t for t in trace if (t[1], t[2]) == (trace[0][1], trace[0][2])][-1][3]
    return {
        "runs": r["runs"],
        "wall_s": r["wall_s"],
        "peak_mb": max(kb) / 1024,
        "after_first_station_mb": first_station / 1024,
        "stations": len({(t[1], t[2]) for t in trace}),
        "trace_mb": [[t[0], t[1], t[2], round(t[3] / 1024, 1)] for t in trace],
    }


def from_log(log: Path, results: Path | None) -> dict:
    lines = [ln for ln in log.read_text(errors="replace").splitlines() if re.match(r"sweep: \d+/\d+ runs", ln)]
    out = {"log": str(log), "last_progress": lines[-1] if lines else None}
    if lines:
        m = re.match(r"sweep: (\d+)/(\d+) runs, ([\d.]+) runs/s", lines[-1])
        done, total, rate = int(m[1]), int(m[2]), float(m[3])
        out.update(
            {
                "done": done,
                "total": total,
                "runs_per_s": rate,
                "full_wall_s_at_that_rate": total / rate if rate else None,
            }
        )
    if results is not None:
        from drake_duallqr.experiments.sweep import read_results

        df = read_results(results)
        out.update(
            {
                "rows": len(df),
                "mean_run_wall_s": float(df["wall_time_s"].mean()),
                "per_run_s_by_controller": df.groupby("controller")["wall_time_s"].mean().to_dict(),
                "status_counts": df["status"].value_counts().to_dict(),
            }
        )
        files = sorted(results.glob("*.parquet"))
        if files:  # the span of part-file times bounds the sweep's wall time from below
            mt = [f.stat().st_mtime for f in files]
            out["part_files"] = len(files)
            out["part_mtime_span_s"] = max(mt) - min(mt)
    return out


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rhos", type=float, nargs="+", default=[-1.5, 0.6])
    ap.add_argument("--goals", nargs="+", default=["central", "y+", "roll-"])
    ap.add_argument("--workers", type=int, default=None, help="pool size (default: the core count)")
    ap.add_argument("--scheduler", default=None, help="time the subset on Dask: local or tcp://HOST:PORT")
    ap.add_argument("--no-subset", action="store_true")
    ap.add_argument("--memory-runs", type=int, default=300, help="runs of the memory worker (0: skip)")
    ap.add_argument(
        "--reach-cache",
        type=int,
        default=0,
        help="what-if: rerun the subset serially with reach.py's cache this large (0: skip)",
    )
    ap.add_argument("--log", type=Path, help="a full sweep's log: report its last progress line")
    ap.add_argument("--results", type=Path, help="with --log: that sweep's results directory")
    add_common_args(ap)
    args = ap.parse_args(argv)
    quiet_drake()
    figures = {"machine_at_start": machine()}
    if not args.no_subset:
        s = figures["subset"] = subset(args.rhos, args.goals, args.workers, args.scheduler)
        print(
            f"subset: {s['runs']} runs in {s['wall_s']:.1f} s = {s['runs_per_s']:.1f} runs/s on {s['workers']} {s['scheduler']} workers ({s['not_ok']} not ok)"
        )
        print(
            "  per run (s): "
            + ", ".join(f"{c} {v * 1e3:.1f} ms" for c, v in s["per_run_s_by_controller"].items())
            + "; Rig build: "
            + ", ".join(f"{c} {v:.2f} s" for c, v in s["station_build_s"].items())
        )
        print(
            f"  EXTRAPOLATED to {FULL_RUNS} runs: {s['extrapolated_full_wall_s_by_rate']:.0f} s by rate, {s['extrapolated_full_wall_s_by_model']:.0f} s by cost model"
        )
    if args.reach_cache > 0:
        wi = figures["what_if_reach_cache"] = what_if_reach_cache(args.rhos, args.goals, args.reach_cache, args.workers)
        print(
            f"WHAT-IF reach cache {wi['reach_cache']}: serial {wi['serial_runs_per_s']:.1f} runs/s; x {wi['workers']} workers "
            f"EXTRAPOLATED to {FULL_RUNS} runs: {wi['extrapolated_full_wall_s']:.0f} s"
        )
    if args.memory_runs > 0:
        m = figures["memory"] = memory(args.rhos, args.goals, args.memory_runs)
        print(
            f"memory: one worker, {m['runs']} runs over {m['stations']} Rigs: peak ru_maxrss {m['peak_mb']:.0f} MB "
            f"({m['after_first_station_mb']:.0f} MB after the first Rig's runs)"
        )
    if args.log:
        lg = figures["full_sweep_log"] = from_log(args.log, args.results)
        print(f"full sweep log: {lg.get('last_progress')}")
        if "mean_run_wall_s" in lg:
            print(f"  {lg['rows']} rows, mean run {lg['mean_run_wall_s'] * 1e3:.1f} ms, statuses {lg['status_counts']}")
    print(f"load at end {machine()['load_average']}")
    write_json(args.json, "sweep", figures)
    return figures


if __name__ == "__main__":
    main()
