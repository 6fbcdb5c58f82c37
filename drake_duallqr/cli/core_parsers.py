"""The parsers of the core commands: demos, train, show and simulate (:mod:`.commands`)."""

from __future__ import annotations

from pathlib import Path

from drake_duallqr.cli.commands import cmd_demos, cmd_show, cmd_simulate, cmd_train
from drake_duallqr.cli.help import add_command
from drake_duallqr.cli.options import (
    _add_cell_args,
    _add_convention_args,
    _amplitude_arg,
    _finite_float,
    _goal_arg,
    _nonnegative_float,
    _positive_float,
    _positive_int,
    _rate,
    _reg,
    _seed,
)
from drake_duallqr.limits import MAX_DEMO_RATE_HZ

__all__ = ["add_core_parsers"]


def add_core_parsers(sub, common) -> None:
    """demos, train, show and simulate on ``sub`` (the subparsers of :func:`.parser.build_parser`),
    each with the options of ``common`` (--verbose, --quiet)."""
    d = add_command(
        sub,
        "demos",
        common,
        help="generate synthetic demonstrations, or print a set's statistics",
        description="Print the statistics of a demonstration set (the shipped one, or --demos FILE): its "
        "accuracy against the paper's limits, the spread of the final approach, durations and path lengths. "
        "With --out, write a set instead: synthetic demonstrations, --demos FILE converted, or rosbag2 "
        "recordings (--from-bag) turned into a demonstration table (docs/own_demonstrations.md).",
        examples="""
            # the shipped demonstrations' statistics, as a table, then as one JSON document
            duallqr demos
            duallqr demos --json | python -m json.tool
            # generate 10 synthetic demonstrations
            duallqr demos --n 10 --seed 1 --out demos.csv
            # recorded rosbag2 files, one per demonstration (needs the ros extra)
            duallqr demos --from-bag run01 run02 --topic /tool_pose --out mine.parquet
        """,
    )
    d.add_argument(
        "--out",
        type=Path,
        metavar="FILE",
        help="write a generated set (or, with --demos, that set; with --from-bag, the bags' demonstrations) to FILE (.csv or .parquet); never one of the inputs",
    )
    d.add_argument("--demos", type=Path, metavar="FILE", help="statistics of this file instead of the shipped set")
    d.add_argument("--n", type=_positive_int, default=40, help="number of demonstrations to generate (default 40)")
    d.add_argument("--seed", type=_seed, default=0, help="random seed (default 0)")
    d.add_argument(
        "--rate",
        type=_rate(MAX_DEMO_RATE_HZ),
        default=20.0,
        help="recording rate of generated demonstrations, or the rate bags are resampled at, Hz (default 20)",
    )
    d.add_argument(
        "--from-bag",
        type=Path,
        nargs="+",
        metavar="BAG",
        help="convert rosbag2 files (sqlite3 or MCAP; one bag = one demonstration) to --out (needs the ros extra)",
    )
    d.add_argument(
        "--topic",
        help="with --from-bag: the geometry_msgs/PoseStamped topic of the tool pose, or with --frame the tool's TF child frame",
    )
    d.add_argument(
        "--frame",
        metavar="BASE",
        help="with --from-bag: the base frame (poses through /tf from BASE to --topic, or the frame_id a PoseStamped topic must have)",
    )
    d.add_argument(
        "--stats", action="store_true", help="print the set's statistics as a table (the default without --out)"
    )
    d.add_argument("--json", action="store_true", help="print the statistics as one JSON document instead")
    d.set_defaults(func=cmd_demos)

    t = add_command(
        sub,
        "train",
        common,
        help="fit a TP-GMM to demonstrations and write a model file",
        description="Fit a task-parameterised Gaussian mixture (TP-GMM) to demonstrations (the shipped set, "
        "or --demos FILE) and write it as a model file for simulate, execute and the studies. With --select, "
        "the number of components K is chosen by BIC (the table on stdout; a warning when K is at an end of "
        "the range searched). The model file records the conventions it was trained under.",
        examples="""
            # the paper's model (K = 6) from the shipped demonstrations
            duallqr train --out model.npz
            # your own demonstrations, K chosen by BIC over 2..8 (a warning if it is 2 or 8)
            duallqr train --demos demos.csv --select --k-max 8 --out mine.npz
            # as the authors' code trained it (their EM start, K = 5, pairing)
            duallqr train --conventions authors --out authors.npz
        """,
    )
    t.add_argument(
        "--demos", type=Path, metavar="FILE", help="demonstration file (.csv or .parquet; default the shipped set)"
    )
    t.add_argument(
        "--components",
        "-K",
        type=_positive_int,
        metavar="K",
        default=None,
        help="number of Gaussian components (default: the conventions' n_components, 6 for paper, 5 for authors)",
    )
    t.add_argument("--select", action="store_true", help="choose K by BIC over --k-min..--k-max")
    t.add_argument(
        "--k-min", type=_positive_int, default=2, metavar="K", help="with --select: the smallest K tried (default 2)"
    )
    t.add_argument(
        "--k-max",
        type=_positive_int,
        metavar="K",
        default=12,
        help="with --select: the largest K tried (default 12; at most half of --samples)",
    )
    t.add_argument(
        "--via-frame",
        type=_finite_float,
        action="append",
        metavar="PERCENT",
        help="add a task frame at each demonstration's pose at PERCENT of the task (repeatable; beyond the paper)",
    )
    t.add_argument(
        "--samples",
        type=_positive_int,
        metavar="N",
        default=96,
        help="resampled length N of each demonstration (default 96: 16 s at 6 Hz)",
    )
    t.add_argument(
        "--rate",
        type=_positive_float,
        default=6.0,
        help="model steps per second at execution (default 6); --samples / --rate is the task's duration, at most 600 s",
    )
    t.add_argument("--reg", type=_reg, default=1e-8, help="covariance regularisation (default 1e-8)")
    t.add_argument("--seed", type=_seed, default=0, help="random seed of EM's start (default 0)")
    t.add_argument(
        "--out",
        type=Path,
        metavar="FILE",
        default=Path("model.npz"),
        help="model file to write (.npz; default model.npz); never the --demos file",
    )
    _add_convention_args(
        t,
        "train as the paper or as the authors' code did (frame transform, EM start, K, pairing); the model file records them",
    )
    t.add_argument(
        "--json",
        action="store_true",
        help="print the model's summary (and with --select, every K's BIC) as one JSON document",
    )
    t.set_defaults(func=cmd_train)

    s = add_command(
        sub,
        "show",
        common,
        help="summarise a model file",
        description="Summarise a model file: K, frames, steps and rate, log-likelihood and BIC, the "
        "conventions it was trained under, the components' weights and times, and the spread of the "
        "trajectory it reproduces (GMR) at the start and the end of the task.",
        examples="""
            # the shipped model
            duallqr show
            # a model you trained, as one JSON document
            duallqr show model.npz --json
        """,
    )
    s.add_argument("model", type=Path, nargs="?", metavar="MODEL", help="model file (default the shipped model)")
    s.add_argument("--json", action="store_true", help="print the summary as one JSON document")
    s.set_defaults(func=cmd_show)

    m = add_command(
        sub,
        "simulate",
        common,
        help="run one scenario in Drake; print metrics, write a Meshcat replay",
        description="Run one approach in Drake: a UR5e driven by DualLQR, InfLQR or Single LQR towards an "
        "apple that oscillates (--axis, --amplitude, --frequency). Prints the final-approach accuracy, the "
        "distance travelled and, with the grasp preset, whether the suction cup sealed; writes a "
        "self-contained Meshcat replay (replay.html, open it in a browser) unless --no-replay. Exit status "
        "3 when the run did not end ok.",
        examples="""
            # DualLQR against the apple swinging along x at high amplitude; writes replay.html
            duallqr simulate
            # InfLQR at rho = -1 against a pitch oscillation, a plot instead of the replay
            duallqr simulate --controller inf --rho -1 --axis pitch --amplitude medium --no-replay --plot approach.png
            # the grasp preset (dynamic arm, motion-capture delay, suction cup), as one JSON document
            duallqr simulate --preset grasp --no-replay --json
            # any scenario field, as YAML over the preset
            duallqr simulate --scenario-text '{control_rate_hz: 12, arm: !KinematicArm {ik_rate_hz: 12}}' --no-replay
            # Drake's own structs: the grasp plant's contact (plant_config), the Simulator's (simulator_config)
            duallqr simulate --preset grasp --scenario-text '{plant_config: {penetration_allowance: 0.002}}' --no-replay
            # your own model
            duallqr simulate --model model.npz
            # your own cell: another start configuration, the base 0.2 m along x (docs/own_demonstrations.md)
            duallqr simulate --start-q=-0.3,-1.8,1.9,-3.2,-2.5,0 --base-pose 0.2,0,0,0,0,0 --no-replay
        """,
    )
    m.add_argument(
        "--controller",
        choices=["dual", "inf", "single"],
        default=None,
        help="DualLQR, InfLQR or Single LQR (default dual)",
    )
    m.add_argument("--rho", type=_finite_float, default=None, help="control cost: R = 10^rho I (default 0)")
    m.add_argument(
        "--axis",
        choices=["none", "x", "y", "z", "roll", "pitch", "yaw"],
        default="x",
        help="oscillation axis in the target's own frame (default x)",
    )
    m.add_argument(
        "--amplitude",
        type=_amplitude_arg,
        default="high",
        help="none, low, medium, high (paper levels) or metres/radians (default high)",
    )
    m.add_argument("--frequency", type=_finite_float, default=1.0, help="oscillation frequency, rad/s (default 1)")
    m.add_argument(
        "--decay",
        type=_positive_float,
        default=None,
        help="oscillation decay time constant, s (default none: the paper's undamped sinusoid)",
    )
    m.add_argument("--phase", type=_finite_float, default=0.0, help="oscillation phase at t = 0, rad (default 0)")
    m.add_argument(
        "--axis2",
        choices=["none", "x", "y", "z", "roll", "pitch", "yaw"],
        default="none",
        help="a second, simultaneous oscillation axis (e.g. x with pitch, like the real apple)",
    )
    m.add_argument(
        "--amplitude2", type=_amplitude_arg, default=0.0, help="amplitude of the second axis (level or number)"
    )
    m.add_argument(
        "--release-angle",
        type=_finite_float,
        default=0.30,
        help="grasp preset: pendulum amplitude at release, rad (default 0.30)",
    )
    m.add_argument(
        "--release-phase",
        type=_finite_float,
        default=0.0,
        help="grasp preset: swing phase at t = 0, rad (default 0: released at rest from the extreme)",
    )
    m.add_argument(
        "--goal",
        type=_goal_arg,
        default="central",
        help="central, x+, x-, y+, y-, z+, z-, roll+, roll-, yaw+, yaw- or x,y,z,roll,pitch,yaw in the start frame",
    )
    m.add_argument(
        "--preset",
        choices=["paper", "grasp", "authors"],
        default="paper",
        help="paper: kinematic arm, 6 Hz (default); grasp: dynamic arm behind UR's servoJ filter, 120 Hz, motion-capture delay, bellows suction cup; authors: paper with the authors' conventions",
    )
    _add_convention_args(
        m, "run as the paper's equations or as the authors' code (the model must share the frame transform)"
    )
    m.add_argument(
        "--latency", type=_nonnegative_float, default=None, help="target-measurement latency, s (preset default)"
    )
    m.add_argument("--model", type=Path, metavar="FILE", help="model file (default the shipped model)")
    m.add_argument(
        "--extra-frame",
        type=_goal_arg,
        action="append",
        metavar="POSE",
        help="a fixed extra task frame x,y,z,roll,pitch,yaw in the start frame, for a model trained with --via-frame (repeatable)",
    )
    _add_cell_args(m)
    m.add_argument(
        "--predict", action="store_true", help="compensate the latency with the target predictor (beyond the paper)"
    )
    m.add_argument(
        "--config",
        type=Path,
        metavar="FILE",
        help="scenario YAML (fields of drake_duallqr.scenario.Scenario) written over the preset it names; "
        "--scenario-text and the options above are written over it (docs/cli.md, 'Scenario overrides')",
    )
    m.add_argument(
        "--scenario-text",
        metavar="YAML",
        help="YAML written over the preset or --config, as Drake's --scenario_text: the same fields and "
        "variant tags as a scenario file, e.g. '{control_rate_hz: 12, arm: !KinematicArm {ik_rate_hz: 30}}'; "
        "the options above are applied after it",
    )
    m.add_argument("--meshcat", action="store_true", help="serve Meshcat live on localhost and run in real time")
    m.add_argument(
        "--record",
        type=Path,
        metavar="FILE",
        default=Path("replay.html"),
        help="self-contained Meshcat replay to write (default replay.html)",
    )
    m.add_argument("--no-replay", action="store_true", help="do not write the replay (faster)")
    m.add_argument("--out", type=Path, metavar="FILE", help="write the 30 Hz samples to FILE.parquet")
    m.add_argument("--plot", type=Path, metavar="FILE", help="write the X/Y-against-time approach plot to FILE.png")
    m.add_argument("--json", action="store_true", help="print the run's metrics as one JSON document")
    m.set_defaults(func=cmd_simulate)
