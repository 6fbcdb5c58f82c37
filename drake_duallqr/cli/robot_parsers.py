"""The parsers of the robot commands: execute (:mod:`.robot`) and emulate (:mod:`.emulate`)."""

from __future__ import annotations

from pathlib import Path

from drake_duallqr.cli.emulate import cmd_emulate
from drake_duallqr.cli.help import add_command
from drake_duallqr.cli.options import _at_most, _bounded_float, _finite_float, _nonnegative_float, _positive_float
from drake_duallqr.cli.robot import cmd_execute
from drake_duallqr.limits import MAX_MOCAP_LATENCY_S, MAX_POSE_AGE_S, MAX_STALE_S, MAX_WORKSPACE_MARGIN_M

__all__ = ["add_robot_parsers"]


def add_robot_parsers(sub, common) -> None:
    """execute and emulate on ``sub`` (the subparsers of :func:`.parser.build_parser`), each
    with the options of ``common`` (--verbose, --quiet)."""
    x = add_command(
        sub,
        "execute",
        common,
        help="run a controller on a UR5e over ur_rtde (or the simulated one) against a live apple pose, in real time, with safety checks (docs/robot.md)",
        description="Run a controller in real time on a UR5e over ur_rtde (--robot HOST), or on the "
        "simulated UR5e behind the same interfaces (--robot sim, the default), against a live apple pose: "
        "OptiTrack over NatNet, a recorded pose log, or the simulated pendulum. Every command is checked "
        "(workspace, step size, pose age) and the arm is stopped, and the stop confirmed, on any fault or "
        "interruption; --dry-run sends nothing. Prints the run's metrics; exit status 3 for a run that did "
        "not end ok, 4 for a stop not confirmed (docs/robot.md).",
        examples="""
            # the whole loop against the simulated UR5e and apple, in real time (about 16 s)
            duallqr execute --robot sim --apple sim --plot run.png
            # rehearse with the real clients against the emulated cell (duallqr emulate in another terminal)
            duallqr execute --robot 127.0.0.1 --apple natnet:127.0.0.1,apple --out rehearsal.parquet
            # every command computed, checked and logged, none sent; on the cell: --robot ROBOT_IP
            # --apple natnet:MOTIVE_IP,apple --calibration calib.yaml (docs/robot.md)
            duallqr execute --robot 127.0.0.1 --apple natnet:127.0.0.1,apple --dry-run --commands dry.parquet
        """,
    )
    x.add_argument(
        "--robot",
        default="sim",
        metavar="HOST|sim",
        help="the robot's host name or IP address, or sim: the simulated UR5e behind the same interfaces (default sim)",
    )
    x.add_argument(
        "--apple",
        default="sim",
        metavar="SOURCE",
        help="natnet:SERVER[,BODY] (OptiTrack), replay:FILE (a CSV/Parquet pose log) or sim (the pendulum; default)",
    )
    x.add_argument(
        "--controller",
        choices=["dual", "inf", "single"],
        default=None,
        help="DualLQR, InfLQR or Single LQR (default dual)",
    )
    x.add_argument("--rho", type=_finite_float, default=None, help="control cost: R = 10^rho I (default 0)")
    x.add_argument("--model", type=Path, metavar="FILE", help="model file (default the shipped model)")
    x.add_argument(
        "--dry-run",
        action="store_true",
        help="compute, check and log every command, send none (no servoJ, no IO); the log shows the arm as if it followed",
    )
    x.add_argument(
        "--calibration",
        type=Path,
        metavar="FILE",
        help="natnet: YAML/JSON with X_W_M (mocap frame in the robot world) and X_B_T (target in the rigid body)",
    )
    x.add_argument(
        "--mocap-latency",
        type=_at_most(MAX_MOCAP_LATENCY_S, "s", _nonnegative_float),
        default=None,
        help="added to every apple pose's age, s (natnet: Motive's reported latency; sim default 0.011)",
    )
    x.add_argument(
        "--lookahead",
        dest="lookahead_time",
        type=_positive_float,
        default=None,
        help="servoJ look-ahead time, s (0.03..0.2; default 0.03)",
    )
    x.add_argument("--gain", type=_positive_float, default=None, help="servoJ gain (100..2000; default 600)")
    x.add_argument(
        "--step-fraction",
        type=_positive_float,
        default=None,
        help="joint step cap per tick as a fraction of the UR5e speed limits (default 0.5)",
    )
    x.add_argument(
        "--workspace-margin",
        type=_at_most(MAX_WORKSPACE_MARGIN_M, "m"),
        default=None,
        help="workspace box margin around the start pose and the first apple pose, m (default 0.25)",
    )
    x.add_argument(
        "--max-pose-age",
        type=_at_most(MAX_POSE_AGE_S, "s"),
        default=None,
        help="hold the arm while the apple pose is older than this, s (default 0.1)",
    )
    x.add_argument(
        "--max-stale",
        type=_at_most(MAX_STALE_S, "s"),
        default=None,
        help="stop (stopJ) once the apple pose has been stale this long, s (default 1.0)",
    )
    x.add_argument(
        "--seal-below",
        type=_positive_float,
        default=None,
        help="vacuum reading (analog input 0) under which the cup is sealed and the servo stops (default 1.0)",
    )
    x.add_argument(
        "--out",
        type=Path,
        metavar="FILE",
        help="write the 30 Hz samples (simulate's columns + joints, commanded joints, apple age) to FILE.parquet",
    )
    x.add_argument(
        "--commands", type=Path, metavar="FILE", help="write every tick's command (t, action, q0..q5) to FILE.parquet"
    )
    x.add_argument(
        "--record", type=Path, metavar="FILE", help="write a self-contained Meshcat replay of the run to FILE.html"
    )
    x.add_argument("--plot", type=Path, metavar="FILE", help="write the X/Y-against-time approach plot to FILE.png")
    x.add_argument("--json", action="store_true", help="print the run's metrics as one JSON document")
    x.set_defaults(func=cmd_execute)

    e = add_command(
        sub,
        "emulate",
        common,
        help="rehearse the cell offline: an emulated UR e-Series controller and OptiTrack Motive on a loopback address, "
        "for execute's real ur_rtde and natnet clients (docs/robot.md)",
        description="Serve an emulated UR e-Series controller (dashboard, script and RTDE ports, the uploaded "
        "control script run on a simulated UR5e) and an emulated OptiTrack Motive (NatNet 3.1, the pendulum "
        "apple at 240 Hz) on a loopback address, until Ctrl-C or --seconds, so that duallqr execute's real "
        "ur_rtde and natnet clients can be rehearsed, faults included, before the robot. What it serves and "
        "each controller event go to stderr.",
        examples="""
            # serve for a minute; meanwhile, in another terminal:
            #   duallqr execute --robot 127.0.0.1 --apple natnet:127.0.0.1,apple
            duallqr emulate --seconds 60
            # a protective stop 12 s after start, in the middle of the execute run started meanwhile
            duallqr emulate --fault protective_stop@12
        """,
    )
    e.add_argument(
        "--host",
        default="127.0.0.1",
        metavar="ADDRESS",
        help="loopback address to serve on, 127.0.0.0/8 only (default 127.0.0.1)",
    )
    e.add_argument(
        "--seconds",
        type=_bounded_float(0.0, 86400.0, "s"),
        default=3600.0,
        help="stop by itself after this long, s (at most a day; default 3600)",
    )
    e.add_argument(
        "--release-angle",
        type=_bounded_float(-1.2, 1.2, "rad"),
        default=0.3,
        help="the pendulum apple's release angle, rad (|angle| <= 1.2; default 0.3)",
    )
    e.add_argument(
        "--fault",
        action="append",
        metavar="NAME[:VALUE][@SECONDS]",
        help="inject a fault SECONDS after start (repeatable): script_silent, program_stop, rtde_drop, protective_stop, emergency_stop, "
        "dashboard_refuse, servoj_delay:S, clear (the controller); stall[:S], lose_body[:S], missing_body[:S], late:S, out_of_order[:S], "
        "drop_command[:S], drop_modeldef[:S] (the motion capture)",
    )
    e.set_defaults(func=cmd_emulate)
