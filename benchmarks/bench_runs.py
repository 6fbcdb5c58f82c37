"""Wall time of single runs: the paper preset and the grasp preset, as multiples of real time.

``paper``  Rig(preset("paper")).run(Run()): DualLQR, rho 0, goal central, target
           oscillating 0.15 m along x; 16 s simulated (96 control steps at 6 Hz, 96
           differential-IK steps, 30 Hz logs).
``grasp``  Rig(preset("grasp", rho=-1.2)).run(Run()): the dynamic arm behind the servoJ
           filter, the pendulum apple and the bellows cup, 120 Hz control after the
           motion-capture delay; the run ends at the grasp (a simulator monitor), so its
           simulated time is read from the Context. ``grasp-lumped``: the same with the
           earlier latency model (45 ms delay + the 30 ms first-order servo) and the rigid
           cup on a hinged pendulum, the grasp preset before its bellows cup and servoJ filter.

``reach``  the sweep's per-run reachability check (``Rig.check_reachable``: up to 9
           inverse-kinematics solves, cached per pose in ``reach.py``), cold (cache
           cleared) and warm, for the paper preset's default run.

Each figure is the min and median over ``--repeat`` runs of one Rig, after one warm-up
run (the first run after building pays one-off costs; it is reported separately, with the
build), in wall time and in the process's CPU time (which other load on a shared machine
inflates less). ``--profile`` adds a cProfile table (by own time) of the timed runs.

Run:  python benchmarks/bench_runs.py [--json benchmarks/results.json] [--profile]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _bench import add_common_args, machine, quiet_drake, write_json  # noqa: E402


def time_preset(name: str, repeat: int, profile: bool, yaml: str = "", **fields) -> dict:
    from drake_duallqr.rig import Rig
    from drake_duallqr.scenario import Run, preset

    t0 = time.perf_counter()
    scenario = preset(name, **fields)
    station = Rig(scenario.with_yaml(yaml) if yaml else scenario)
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    first = station.run(Run())
    first_s = time.perf_counter() - t0
    walls, cpus, sims = [], [], []
    prof = None
    if profile:
        import cProfile

        prof = cProfile.Profile()
    for _ in range(repeat):
        if prof:
            prof.enable()
        t0, c0 = time.perf_counter(), time.process_time()
        station.run(Run())
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        if prof:
            prof.disable()
        sims.append(station.context.get_time())
    sim = statistics.median(sims)
    out = {
        "build_s": build,
        "first_run_s": first_s,
        "status": first.status,
        "accuracy": first.metrics.get("accuracy"),
        "simulated_s": sim,
        "wall_ms_min": min(walls) * 1e3,
        "wall_ms_median": statistics.median(walls) * 1e3,
        "realtime_multiple_min_wall": sim / min(walls),
        "realtime_multiple_median_wall": sim / statistics.median(walls),
        "cpu_ms_min": min(cpus) * 1e3,
        "realtime_multiple_min_cpu": sim / min(cpus),
        "repeat": repeat,
        "steps": station.simulator.get_num_steps_taken(),
    }
    if prof:
        import io
        import pstats

        s = io.StringIO()
        pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(15)
        out["profile"] = s.getvalue()
    return out


def time_reach(repeat: int) -> dict:
    from drake_duallqr import reach
    from drake_duallqr.rig import Rig
    from drake_duallqr.scenario import Run, preset

    station = Rig(preset("paper"))
    run = Run()
    cold, warm = [], []
    for _ in range(repeat):
        reach._solve.cache_clear()
        t0 = time.perf_counter()
        station.check_reachable(run)
        cold.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        station.check_reachable(run)
        warm.append(time.perf_counter() - t0)
    return {
        "cold_ms_min": min(cold) * 1e3,
        "cold_ms_median": statistics.median(cold) * 1e3,
        "warm_ms_min": min(warm) * 1e3,
        "warm_ms_median": statistics.median(warm) * 1e3,
        "repeat": repeat,
    }


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--repeat",
        type=int,
        default=20,
        help="timed paper-preset runs (the grasp preset runs a quarter as many, at least 3)",
    )
    ap.add_argument("--profile", action="store_true", help="print a cProfile table of the timed runs")
    ap.add_argument("--only", choices=("paper", "grasp", "grasp-lumped", "reach"), help="time one part only")
    add_common_args(ap)
    args = ap.parse_args(argv)
    quiet_drake()
    figures = {}
    if args.only in (None, "paper"):
        figures["paper"] = time_preset("paper", args.repeat, args.profile)
    if args.only in (None, "grasp"):
        figures["grasp"] = time_preset("grasp", max(3, args.repeat // 4), args.profile, rho=-1.2)
    if args.only in (None, "grasp-lumped"):
        from drake_duallqr.experiments.grasp import LATENCY_MODELS
        from drake_duallqr.scenario import CupParameters, Pendulum
        from drake_duallqr.scenario.yaml_text import yaml_text

        figures["grasp-lumped"] = time_preset(
            "grasp",
            max(3, args.repeat // 4),
            args.profile,
            yaml_text(LATENCY_MODELS["lumped"]),
            rho=-1.2,
            target=Pendulum(cup=CupParameters(), pivot="hinge"),
        )
    reach = time_reach(max(3, args.repeat // 2)) if args.only in (None, "reach") else None
    print(f"single runs (min / median wall); load {machine()['load_average']}")
    if reach:
        print(
            f"  reach  check_reachable: cold {reach['cold_ms_min']:.1f} / {reach['cold_ms_median']:.1f} ms, warm {reach['warm_ms_min']:.2f} / {reach['warm_ms_median']:.2f} ms"
        )
    for name, f in figures.items():
        print(
            f"  {name:12s} {f['wall_ms_min']:8.1f} / {f['wall_ms_median']:8.1f} ms for {f['simulated_s']:.2f} s simulated"
            f" = {f['realtime_multiple_min_wall']:6.1f}x / {f['realtime_multiple_median_wall']:6.1f}x real time (CPU {f['cpu_ms_min']:.1f} ms: {f['realtime_multiple_min_cpu']:.1f}x)"
            f"  (build {f['build_s']:.2f} s, first run {f['first_run_s'] * 1e3:.0f} ms, {f['steps']} simulator steps, {f['status']})"
        )
        if "profile" in f:
            print(f["profile"])
    out = {k: {kk: vv for kk, vv in v.items() if kk != "profile"} for k, v in figures.items()}
    if reach:
        out["reach"] = reach
    write_json(args.json, "runs", out)
    return figures


if __name__ == "__main__":
    main()
