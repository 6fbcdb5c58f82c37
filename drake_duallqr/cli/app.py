"""``duallqr app``: the live Meshcat page (:mod:`drake_duallqr.app`), its parser and command.

The page serves until Ctrl-C (or SIGTERM, SIGHUP), which ends it as every command's
interruption does: one line, ``duallqr app: interrupted after N runs``, status 130 (143,
129).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drake_duallqr.cli.common import Interrupted, UserError
from drake_duallqr.cli.help import add_command
from drake_duallqr.cli.options import _add_cell_args, _cell_overrides
from drake_duallqr.protocol import AMPLITUDE_LEVELS, AXES, CONTROLLERS, GOAL_NAMES, GRASP_RHOS, RHOS

__all__ = ["add_app_parser", "cmd_app"]


def _numbered(values) -> str:
    return ", ".join(f"{i} {v}" for i, v in enumerate(values))


HELP = (
    "Open the printed URL in a browser and click Open Controls (top right). Sliders choose "
    f"the next run: controller ({_numbered(CONTROLLERS)}), rho (R = 10^rho I; the paper's "
    f"grid, {RHOS[0]:g} to {RHOS[-1]:g} in steps of 0.3; grasp: {GRASP_RHOS[0]:g} to {GRASP_RHOS[-1]:g}), "
    f"axis ({_numbered(AXES)}) and amplitude ({_numbered(AMPLITUDE_LEVELS)}) of the apple's "
    "oscillation (not with the grasp preset: its pendulum is the oscillation), and goal "
    f"({_numbered(GOAL_NAMES)}); the button labelled 'next: ...' spells the choice out. "
    "Run (key R) runs one run in real time (16 s); Stop (S) ends it early; Push the apple (P), "
    "during a run, shoves the apple the same way every time: the sinusoid's amplitude grows "
    "by 0.05 m (0.15 rad on an orientation axis) with the apple where it was, so its speed "
    "jumps; the pendulum swings 0.5 rad/s faster. The page shows the floor (green), the "
    "target frame's triad on the apple, with the grasp preset the pendulum's rod (yellow), "
    "and the tool's path (magenta), drawn as the run goes. Meshcat has no text: 'sim time "
    "(s)' and 'last accuracy' are sliders the app sets, the button labelled 'last: ...' "
    "gives the last run's status and accuracy, and each run's metrics are printed on "
    "stderr. Changing the controller or rho rebuilds the Diagram (a second with the grasp "
    "preset); the goal and the oscillation do not. Ctrl-C ends the server."
)


def _port(s: str) -> int:
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a port number, got {s!r}") from None
    if not 1024 <= v <= 65535:  # Meshcat refuses the privileged ports
        raise argparse.ArgumentTypeError(f"expected a port from 1024 to 65535, got {v}")
    return v


def add_app_parser(sub, common) -> None:
    """``app`` on ``sub`` (the subparsers of :func:`.parser.build_parser`), with ``common``'s options."""
    a = add_command(
        sub,
        "app",
        common,
        help="a live Meshcat page: choose a controller, rho, oscillation and goal, press Run, watch",
        description="Serve a live Meshcat page that runs one run at a time, in real time, with the "
        "settings chosen in its controls.\n\n" + HELP,
        examples="""
            # the paper's world: the kinematic arm and the sinusoidal apple
            duallqr app
            # the dynamic arm, the suction cup and the pendulum apple, on a chosen port
            duallqr app --preset grasp --port 7001
            # your own cell: the arm's start joints and its base 0.2 m along x
            duallqr app --start-q=-0.3,-1.8,1.9,-3.2,-2.5,0 --base-pose 0.2,0,0,0,0,0
        """,
    )
    a.add_argument(
        "--preset",
        choices=["paper", "grasp", "authors"],
        default="paper",
        help="the scenario of the runs (as simulate's; default paper; grasp: the dynamic arm, suction cup and pendulum apple)",
    )
    a.add_argument("--model", type=Path, help="model file (default the shipped model of the preset's conventions)")
    _add_cell_args(a)
    a.add_argument(
        "--port", type=_port, default=None, help="Meshcat's port on localhost (default the first free one from 7000)"
    )
    a.set_defaults(func=cmd_app)


def _format_result(result) -> str:
    from drake_duallqr.cli.run_format import format_run

    return format_run({**result.summary(), "duration_s": float(result.t[-1]) if len(result.t) else 0.0})


def cmd_app(args) -> int:
    from drake_duallqr._interrupt import deferred

    with deferred():  # Ctrl-C is raised after pydrake's import, not inside it
        from drake_duallqr.app import App
        from drake_duallqr.visualization import make_meshcat

    if args.model is not None and not args.model.is_file():
        raise UserError(f"--model {str(args.model)!r}: no such file")
    try:
        meshcat = make_meshcat(args.port)
    except RuntimeError as exc:
        where = f"port {args.port} (in use? choose another --port)" if args.port else "a free port from 7000"
        raise UserError(f"cannot serve Meshcat on {where}: {exc}") from None
    print(f"meshcat: {meshcat.web_url()}", file=sys.stderr)

    def log(event) -> None:
        print(event if isinstance(event, str) else _format_result(event), file=sys.stderr)

    app = None
    try:
        app = App(meshcat, args.preset, model=args.model, log=log, cell=_cell_overrides(args))
        print(
            "duallqr app: serving; open Controls in the page, choose, press Run (Ctrl-C to quit)",
            file=sys.stderr,
            flush=True,
        )
        app.serve()
    except BaseException as exc:
        from drake_duallqr import _interrupt

        if not (isinstance(exc, KeyboardInterrupt) or _interrupt.seen()):  # (a signal may come back as another error)
            raise
        runs = app.runs if app is not None else 0
        raise Interrupted(f"after {runs} run{'' if runs == 1 else 's'}") from None
    return 0
