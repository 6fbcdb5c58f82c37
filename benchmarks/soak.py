"""Soak: thousands of consecutive runs on one Rig, as one sweep worker does them.

One Rig (paper preset) is built once; every run resets its Context (``Rig.run``)
and the runs cycle through the paper factorial's goals and oscillations. The resident
set size (``VmRSS`` of /proc/self/status, after ``gc.collect()``) is sampled every
``--every`` runs. Memory growth is measured from the end of a warm-up (the first runs
allocate logs and caches once) to the last run:

    growth = (RSS_end - RSS_warm) / RSS_warm          pass: growth < 10 %

together with the least-squares slope of RSS over the runs after the warm-up (kB/run),
which tells a leak from noise. It also re-runs the first run at the end and checks the
metrics are bit-identical (no state leaks from run to run), and counts the statuses.

Not a test (it takes minutes): ``python benchmarks/soak.py`` (2,000 runs, ~0.1 s each
on an idle core); ``--runs 300`` for a short check. Exit status 1 if growth >= 10 % or
the repeat differs.
"""

from __future__ import annotations

import argparse
import gc
import itertools
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _bench import add_common_args, load_average, machine, quiet_drake, write_json  # noqa: E402

LIMIT = 0.10


def rss_kb() -> int:
    """Resident set size of this process in kB (VmRSS), or the peak from getrusage."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        pass
    import resource

    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)


def peak_kb() -> int:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    except OSError:
        pass
    import resource

    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)


def runs_cycle():
    """(axis, level, goal) of the paper factorial, in sweep order, forever."""
    from drake_duallqr.experiments.sweep_design import SWEEP_PRESETS

    spec = SWEEP_PRESETS["paper"]
    return itertools.cycle([(a, lvl, g) for g in spec.goals for a, lvl in spec.oscillations()])


def soak(n_runs: int, controller: str, rho: float, warmup: int, every: int, progress=True) -> dict:
    from drake_duallqr.rig import Rig
    from drake_duallqr.scenario import Run, preset

    quiet_drake()
    rss0 = rss_kb()
    station = Rig(preset("paper", controller=controller, rho=rho))
    rss_built = rss_kb()
    statuses = Counter()
    samples = []  # (runs done, RSS kB)
    first = None
    cycle = runs_cycle()
    t0 = time.perf_counter()
    for i in range(n_runs):
        axis, level, goal = next(cycle)
        r = station.run(Run(goal=goal, axis=axis, amplitude=level))
        statuses[r.status] += 1
        if i == 0:
            first = ((axis, level, goal), r.metrics, r.x_WE.copy())
        done = i + 1
        if done == warmup or done % every == 0 or done == n_runs:
            gc.collect()
            samples.append((done, rss_kb()))
            if progress:
                el = time.perf_counter() - t0
                print(
                    f"  {done:5d} runs  RSS {samples[-1][1] / 1024:7.1f} MB  {el / done * 1e3:6.1f} ms/run",
                    file=sys.stderr,
                    flush=True,
                )
    wall = time.perf_counter() - t0
    (axis, level, goal), metrics0, x0 = first
    again = station.run(Run(goal=goal, axis=axis, amplitude=level))
    repeat_identical = again.metrics == metrics0 and np.array_equal(again.x_WE, x0)

    warm = [s for s in samples if s[0] >= warmup]
    rss_warm, rss_end = warm[0][1], warm[-1][1]
    slope = float(np.polyfit([s[0] for s in warm], [s[1] for s in warm], 1)[0]) if len(warm) >= 3 else float("nan")
    growth = (rss_end - rss_warm) / rss_warm
    return {
        "runs": n_runs,
        "controller": controller,
        "rho": rho,
        "warmup_runs": warmup,
        "wall_s": wall,
        "ms_per_run": wall / n_runs * 1e3,
        "rss_start_mb": rss0 / 1024,
        "rss_after_build_mb": rss_built / 1024,
        "rss_warm_mb": rss_warm / 1024,
        "rss_end_mb": rss_end / 1024,
        "rss_peak_mb": peak_kb() / 1024,
        "growth": growth,
        "slope_kb_per_run": slope,
        "passed": bool(growth < LIMIT and repeat_identical),
        "repeat_identical": bool(repeat_identical),
        "statuses": dict(statuses),
        "samples": samples,
        "load_average_end": load_average(),
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=2000, help="consecutive runs (default 2000)")
    p.add_argument("--controller", choices=["dual", "inf", "single"], default="dual")
    p.add_argument("--rho", type=float, default=0.0)
    p.add_argument("--warmup", type=int, default=50, help="runs before the reference RSS (default 50)")
    p.add_argument("--every", type=int, default=100, help="RSS sample period in runs (default 100)")
    add_common_args(p)
    args = p.parse_args(argv)
    if not 1 <= args.warmup < args.runs:
        p.error(f"--warmup must be in 1..runs-1, got {args.warmup}")
    m = machine()
    print(
        f"soak: {args.runs} runs, {args.controller} LQR, rho {args.rho:g}, one Rig; {m['cpu']}, {m['cores']} cores, load {m['load_average']}",
        file=sys.stderr,
    )
    f = soak(args.runs, args.controller, args.rho, args.warmup, args.every)
    rows = [
        ("runs", f"{f['runs']}", f"{f['wall_s']:.0f} s, {f['ms_per_run']:.0f} ms/run"),
        ("RSS before the Rig", f"{f['rss_start_mb']:.1f} MB", ""),
        ("RSS after building it", f"{f['rss_after_build_mb']:.1f} MB", ""),
        (f"RSS after {f['warmup_runs']} runs", f"{f['rss_warm_mb']:.1f} MB", "reference"),
        (f"RSS after {f['runs']} runs", f"{f['rss_end_mb']:.1f} MB", f"peak {f['rss_peak_mb']:.1f} MB"),
        ("growth", f"{100 * f['growth']:+.2f} %", f"limit {100 * LIMIT:.0f} %"),
        ("slope after warm-up", f"{f['slope_kb_per_run']:+.2f} kB/run", ""),
        ("first run repeated", "identical" if f["repeat_identical"] else "DIFFERENT", ""),
        ("statuses", ", ".join(f"{k} {v}" for k, v in sorted(f["statuses"].items())), ""),
        ("verdict", "PASS" if f["passed"] else "FAIL", ""),
    ]
    w = max(len(r[0]) for r in rows)
    for name, value, note in rows:
        print(f"{name:<{w}}  {value:<18} {note}")
    write_json(args.json, f"soak_{args.controller}", f)
    return 0 if f["passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
