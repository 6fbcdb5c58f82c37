"""The rehearsal cell, measured: ``duallqr execute --robot HOST --apple natnet:HOST,apple``
(the real ur_rtde and natnet clients) against the emulated controller and Motive.

For each of ``--runs`` grasp runs: missed periods (count, fraction), the send instants'
jitter (p50, p99, max), the longest tick, the apple pose's age, the grasp. For each
fault of ``--faults``: the fault-to-confirmed-stop time (the stop request to the reading
that showed the arm at rest) and how the run ended. The load average is recorded at the
start and the end: a figure measured under load says so.

    python benchmarks/bench_rehearsal.py [--runs 3] [--faults protective_stop,script_silent,stall:5] [--json PATH]
"""

from __future__ import annotations

import argparse
import itertools
import json
import subprocess
import sys
from pathlib import Path
from tempfile import TemporaryDirectory

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from _bench import load_average, machine, write_json  # noqa: E402

from drake_duallqr.drivers.emulated_cell import EmulatedCell  # noqa: E402

FIELDS = (
    "status",
    "success",
    "time_to_grasp_s",
    "ticks",
    "missed_periods",
    "missed_fraction",
    "send_jitter_p50_ms",
    "send_jitter_p99_ms",
    "send_jitter_max_ms",
    "tick_work_max_s",
    "apple_age_mean_s",
    "apple_age_max_s",
    "fault_to_stop_s",
    "stop_confirmed",
    "fault",
)
_HOSTS = (f"127.0.2.{i}" for i in itertools.count(10))


def one_run(fault: str | None, after_servoj: int = 240) -> dict:
    with EmulatedCell(next(_HOSTS), max_seconds=120.0) as cell, TemporaryDirectory() as d:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "drake_duallqr.cli",
                "execute",
                "--robot",
                cell.host,
                "--apple",
                f"natnet:{cell.host},apple",
                "--json",
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            cwd=d,
        )
        try:
            if fault:
                cell.inject_after(fault, after_servoj, proc)
            out, err = proc.communicate(timeout=150)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    lines = [line for line in out.splitlines() if line.startswith("{")]
    if not lines:
        return {"status": "no result", "fault": err.strip()[-200:]}
    summary = json.loads(lines[-1])
    return {k: summary.get(k) for k in FIELDS} | {"exit": proc.returncode, "injected": fault or ""}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--faults", default="protective_stop,emergency_stop,program_stop,script_silent,stall:5,rtde_drop")
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    load_start = load_average()
    grasps = [one_run(None) for _ in range(args.runs)]
    faults = [one_run(f) for f in args.faults.split(",") if f]
    load_end = load_average()
    print(f"load average at start {load_start}, at end {load_end}")
    print(
        "grasp runs: status, missed (fraction), send jitter p50 / p99 / max ms, longest tick ms, apple age mean / max ms"
    )
    for r in grasps:
        if "ticks" not in r:
            print(f"  {r['status']}: {r['fault']}")
            continue
        print(
            f"  {r['status']:>6} {r['missed_periods']:5d} ({r['missed_fraction']:.1%})  {r['send_jitter_p50_ms']:.2f} / {r['send_jitter_p99_ms']:.2f} / "
            f"{r['send_jitter_max_ms']:.2f}  {r['tick_work_max_s'] * 1e3:.1f}  {r['apple_age_mean_s'] * 1e3:.1f} / {r['apple_age_max_s'] * 1e3:.1f}"
            f"  grasp {r['time_to_grasp_s']}"
        )
    print("faults: injected, status (exit), fault-to-confirmed-stop s")
    for r in faults:
        print(f"  {r['injected']:>16}  {r['status']} ({r.get('exit')})  {r.get('fault_to_stop_s')}")
    result = {"machine": machine(), "load_start": load_start, "load_end": load_end, "grasps": grasps, "faults": faults}
    write_json(args.json, "rehearsal", result)
    return result


if __name__ == "__main__":
    main()
