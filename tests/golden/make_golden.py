"""The fixed sample of runs whose results a refactoring must leave bit for bit as they were
(tests/test_golden.py), and the script that stores them.

    python tests/golden/make_golden.py        # rewrite tests/golden/golden.json

Run it only on purpose, on code whose results are meant to change (a fix, a new model),
and say so in the commit: the stored rows are the behaviour a refactoring keeps.
"""

from __future__ import annotations

import hashlib
import json
import sys
from importlib.metadata import version
from pathlib import Path

import numpy as np

OUT = Path(__file__).with_name("golden.json")

#: (name, preset, overrides, runs): every controller under the paper's equations and the
#: authors' code (one authors run that ends ik_stuck among them), and the grasp preset.
SAMPLE = (
    ("paper", "paper", {"controller": "dual", "rho": 0.0}, (("roll", "high", "central"), ("x", "medium", "y+"))),
    ("paper", "paper", {"controller": "inf", "rho": 0.0}, (("pitch", "high", "central"), ("none", "none", "z-"))),
    ("paper", "paper", {"controller": "single", "rho": -0.3}, (("yaw", "medium", "x+"), ("y", "low", "central"))),
    ("authors", "paper", {"controller": "dual", "rho": 0.0, "conventions": "authors"}, (("roll", "high", "central"),)),
    (
        "authors",
        "paper",
        {"controller": "inf", "rho": 0.0, "conventions": "authors"},
        (("yaw", "high", "central"), ("x", "low", "y-"), ("x", "high", "x-")),
    ),
    (
        "authors",
        "paper",
        {"controller": "single", "rho": -0.3, "conventions": "authors"},
        (("pitch", "medium", "y+"), ("z", "high", "central"), ("roll", "high", "x-")),
    ),
    ("grasp", "grasp", {"controller": "dual", "rho": 0.0}, (("pendulum", 0.3, "central"),)),
)


def _digest(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()


def _row(result) -> dict:
    """A run's metrics and status (floats exactly, as JSON's shortest round trip), and a
    digest of its whole log."""
    row = {
        k: (float(v) if isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool) else v)
        for k, v in result.to_row().items()
        if k != "wall_time_s"
    }
    row["log_sha256"] = _digest(result.t, result.x_WE, result.x_WT, result.x_WE_desired, result.u_W)
    return row


def sample_rows() -> list:
    from drake_duallqr.rig import Rig
    from drake_duallqr.scenario import Run, preset

    rows = []
    for name, preset_name, overrides, runs in SAMPLE:
        station = Rig(preset(preset_name, **overrides))
        for axis, level, goal in runs:
            run = (
                Run(goal=goal, release_angle=level)
                if axis == "pendulum"
                else Run(axis=axis, amplitude=level, goal=goal)
            )
            rows.append(
                {
                    "set": name,
                    **{k: str(v) for k, v in overrides.items()},
                    "axis": axis,
                    "level": str(level),
                    "goal": goal,
                    **_row(station.run(run)),
                }
            )
    return rows


def execute_digest() -> dict:
    """``execute --robot sim --apple sim`` on a simulated clock: every command's digest."""
    from drake_duallqr.drivers.clocks import SimulatedClock
    from drake_duallqr.drivers.rtde_sim import SimulatedUr5e
    from drake_duallqr.drivers.rtde_sim_interfaces import simulated_interfaces
    from drake_duallqr.hardware_rig import (
        HardwareRig,
        attach_simulated_apple,
        hardware_scenario,
        make_apple_source,
    )
    from drake_duallqr.protocol import START_Q
    from drake_duallqr.ur5e.kinematics import tool_pose

    clock = SimulatedClock()
    robot = SimulatedUr5e(clock=clock)
    source = make_apple_source("sim", clock, tool_pose(START_Q))
    attach_simulated_apple(robot, source)
    result = HardwareRig(hardware_scenario(rho=-1.2), simulated_interfaces(robot), source, clock=clock).run()
    t, action, q = result.commands
    return {
        "status": result.status,
        "ticks": len(t),
        "commands_sha256": _digest(t, q),
        "actions": sorted(set(map(str, action))),
        "success": bool(result.metrics.get("success")),
    }


def main() -> int:
    doc = {
        "versions": {p: version(p) for p in ("drake", "numpy", "scipy", "scikit-learn")},
        "rows": sample_rows(),
        "execute": execute_digest(),
    }
    OUT.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {OUT} ({len(doc['rows'])} runs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
