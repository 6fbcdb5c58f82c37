"""Python-level calls per run of one preset (cProfile counts, which no load changes).

For an A/B of two versions of the code on a shared machine, where wall and CPU time are
unreliable: run it once per version (``PYTHONPATH=<checkout>``) and compare the counts.
For the work in C++ too, count instructions instead of time:
``valgrind --tool=callgrind python benchmarks/bench_counts.py --repeat 0`` and again with
``--repeat 5``; the difference of the two totals over 5 is one run's instructions.

Run:  python benchmarks/bench_counts.py [--preset paper|grasp] [--repeat 20] [--top 25]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _bench import quiet_drake  # noqa: E402


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", choices=("paper", "grasp"), default="paper")
    ap.add_argument("--repeat", type=int, default=20, help="counted runs, after one warm-up run")
    ap.add_argument("--top", type=int, default=25, help="functions listed, most called first")
    args = ap.parse_args(argv)
    quiet_drake()
    from drake_duallqr.rig import Rig
    from drake_duallqr.scenario import Run, preset

    station = Rig(preset(args.preset, **({"rho": -1.2} if args.preset == "grasp" else {})))
    station.run(Run())
    if args.repeat <= 0:
        return
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(args.repeat):
        station.run(Run())
    prof.disable()
    stats = pstats.Stats(prof).stats  # {(file, line, name): (primitive, calls, own, cumulative, callers)}
    rows = sorted(((v[1] / args.repeat, f"{Path(k[0]).name}:{k[2]}") for k, v in stats.items()), reverse=True)
    print(
        f"{args.preset}: {sum(n for n, _ in rows):.0f} calls per run, {station.simulator.get_num_steps_taken()} steps"
    )
    for n, name in rows[: args.top]:
        print(f"{n:9.1f}  {name}")


if __name__ == "__main__":
    main()
