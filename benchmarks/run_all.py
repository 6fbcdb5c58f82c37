"""All benchmarks in one go, figures merged into one JSON file (default benchmarks/results.json).

Run on a quiet machine (the scripts record the load average at start and end; a number
measured under load says so):

    python benchmarks/run_all.py [--json benchmarks/results.json] [--quick]

``--quick`` shortens every part (fewer repeats, a 24-run conventions sample, a 114-run sweep subset, 120 memory runs)
for a smoke check; the published figures in docs/performance.md use the defaults.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import bench_control_step  # noqa: E402
import bench_conventions  # noqa: E402
import bench_runs  # noqa: E402
import bench_sweep  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", default=str(HERE / "results.json"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--log", help="a full sweep's log (passed to bench_sweep)")
    ap.add_argument("--results", help="that sweep's results directory")
    args = ap.parse_args(argv)
    j = ["--json", args.json]
    if args.quick:
        bench_control_step.main(["--repeat", "3", "--closed-loop-runs", "2", *j])
        bench_runs.main(["--repeat", "4", *j])
        bench_conventions.main(["--sample", "24", *j])
        sweep = ["--rhos", "0.0", "--goals", "central", "y+", "--memory-runs", "120"]
    else:
        bench_control_step.main(j)
        bench_runs.main(j)
        bench_conventions.main(j)
        sweep = []
    if args.log:
        sweep += ["--log", args.log] + (["--results", args.results] if args.results else [])
    bench_sweep.main(sweep + j)


if __name__ == "__main__":
    main()
