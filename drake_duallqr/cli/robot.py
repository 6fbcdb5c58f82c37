"""``duallqr execute``: a controller on a UR5e over ur_rtde (or the simulated one).

Every output is checked before the arm moves: a run on the real robot must not end in a
file that cannot be written.
"""

from __future__ import annotations

from drake_duallqr._atomic import write_parquet
from drake_duallqr._paths import check_output_file, quote
from drake_duallqr.cli.commands import PLOT_SUFFIXES
from drake_duallqr.cli.common import EXIT_STOP_UNCONFIRMED, Interrupted, UserError, print_json, say, warning
from drake_duallqr.cli.progress_line import ProgressLine
from drake_duallqr.cli.run_format import accuracy_line

__all__ = ["cmd_execute"]


def _format_execution(summary: dict) -> str:
    late = summary["missed_periods"]
    ttg = summary["time_to_grasp_s"]
    stop = summary["stop"]
    stopped = "nothing sent (dry run)" if stop is None else stop["line"]
    mode = "DRY RUN (nothing sent), " if summary["dry_run"] else ""
    lines = [
        f"{summary['controller']} LQR, rho {summary['rho']:g}, {mode}robot {summary['robot']}, apple {summary['apple']}",
        accuracy_line(summary),
        "  grasp                   "
        + (f"sealed, time {ttg:.2f} s" if summary["success"] else "none")
        + f" (min pressure {summary['min_pressure_bar']:.3f} bar)",
        f"  distance travelled      {summary['translation_m']:.3f} m, {summary['rotation_rad']:.3f} rad",
        f"  real time               {summary['ticks']} ticks, {late} missed periods ({summary['missed_fraction']:.1%}; slip {summary['schedule_slip_s'] * 1e3:.1f} ms, longest tick {summary['tick_work_max_s'] * 1e3:.2f} ms), "
        f"send jitter p50 {summary['send_jitter_p50_ms']:.2f} ms, p99 {summary['send_jitter_p99_ms']:.2f} ms",
        f"  safety                  {summary['ticks_held']} ticks held, {summary['steps_capped']} steps capped, {summary['targets_refused']} targets refused; "
        f"apple pose age {summary['apple_age_mean_s'] * 1e3:.1f} ms mean, {summary['apple_age_max_s'] * 1e3:.1f} ms max",
        f"  stop                    {stopped}",
        *(
            [f"  ur_rtde said            {len(said)} line(s), the last: {said[-1]}"]
            if (said := summary.get("robot_library_messages"))
            else []
        ),
        f"  status                  {summary['status']}" + (f": {summary['fault']}" if summary["fault"] else ""),
    ]
    return "\n".join(lines)


def _check_outputs(args) -> None:
    """--out, --commands, --record, --plot: each writable, none an input, no two the same."""
    from pathlib import Path

    replay = args.apple[len("replay:") :] if args.apple.startswith("replay:") else None
    inputs = {"--model": args.model, "--calibration": args.calibration, "--apple replay:": replay}
    outs = {}
    for option, suffixes in (
        ("--out", (".parquet",)),
        ("--commands", (".parquet",)),
        ("--record", (".html",)),
        ("--plot", PLOT_SUFFIXES),
    ):
        path = getattr(args, option[2:])
        if path is None:
            continue
        check_output_file(path, option, suffixes, inputs)
        same = [o for o, p in outs.items() if Path(p).absolute() == Path(path).absolute()]
        if same:
            raise UserError(f"{option} and {same[0]} are the same file {quote(path)}: one would overwrite the other")
        outs[option] = path
    if replay:  # the pose log is checked (units, workspace, time) before anything connects
        from drake_duallqr.drivers.apple_sources import read_pose_log

        read_pose_log(replay)
    if args.plot:  # matplotlib must load (MPLBACKEND) before the arm moves
        from drake_duallqr.plots import check_plotting

        check_plotting()


def _library_output(robot: str):
    """The robot libraries' own output captured (a real robot), or nothing to capture (sim)."""
    import contextlib

    from drake_duallqr._native_output import captured

    return captured() if robot != "sim" else contextlib.nullcontext([])


def _progress_terminal(args):
    """stderr, when it is a terminal and neither --quiet nor --json: the progress line's."""
    import contextlib

    from drake_duallqr._native_output import terminal_stream

    return contextlib.nullcontext(None) if args.quiet or args.json else terminal_stream()


def cmd_execute(args) -> int:
    from drake_duallqr.cli.scenario_flags import apply_flags
    from drake_duallqr.hardware_rig import execute, hardware_scenario
    from drake_duallqr.systems.ur5e_rtde_driver import DriverSettings

    _check_outputs(args)
    names = ("lookahead_time", "gain", "step_fraction", "workspace_margin", "max_pose_age", "max_stale", "seal_below")
    settings = DriverSettings(
        dry_run=args.dry_run, **{k: getattr(args, k) for k in names if getattr(args, k) is not None}
    )
    scenario = apply_flags(args, hardware_scenario())  # --controller, --rho, --model
    # the progress line's terminal is taken before ur_rtde's C++ prints are kept off stdout and stderr
    with _progress_terminal(args) as tty, _library_output(args.robot) as said:
        result = execute(
            args.robot,
            args.apple,
            settings,
            calibration=args.calibration,
            mocap_latency=args.mocap_latency,
            watch=ProgressLine(tty) if tty is not None else None,
            scenario=scenario,
        )
    summary = result.summary()
    summary["robot_library_messages"] = list(said)
    written = {}
    if args.out:
        write_parquet(args.out, result.samples())
        written["samples"] = str(args.out)
    if args.commands:
        write_parquet(args.commands, result.command_table())
        written["commands"] = str(args.commands)
    if args.record:
        from drake_duallqr.visualization import write_log_replay

        write_log_replay(args.record, result.t, result.q, result.x_WT)
        written["replay"] = str(args.record)
    if args.plot:
        from drake_duallqr.plots import approach_plot

        approach_plot(
            result,
            args.plot,
            title=f"{result.scenario.controller} LQR, rho {result.scenario.rho:g}: robot {args.robot}, apple {args.apple}",
        )
        written["plot"] = str(args.plot)
    summary.update(written)
    if args.json:
        print_json(summary)
    else:
        print(_format_execution(summary))
    status = _outcome(args, result, list(written.values()))  # a fault's one line names the files itself
    for path in written.values():
        say(args, f"wrote {path}")
    return status


def _outcome(args, result, written: list) -> int:
    """The exit status, and the one stderr line of a run that did not end ``ok``. What
    the line says of the arm comes from the stop's readings, never from a command sent."""
    from drake_duallqr.hardware_rig import MAX_MISSED_FRACTION

    stop = result.stop
    seen = stop.line() if stop is not None else "dry run: nothing was sent"
    kept = f"; wrote {', '.join(written)}" if written else ""
    if result.status == "stop_unconfirmed":
        what = result.fault or (f"interrupted by {result.interrupted}" if result.interrupted else "end of the run")
        raise UserError(f"{what}: {seen}{kept}", EXIT_STOP_UNCONFIRMED)
    if result.interrupted:
        raise Interrupted(f"after {result.metrics['ticks']} ticks ({seen}){kept}")
    if result.fault:
        raise UserError(f"{result.fault} ({seen}){kept}")
    if result.status == "late":
        m = result.metrics
        warning(
            args,
            f"the {result.scenario.control_rate_hz:g} Hz loop missed {m['missed_periods']} of {m['ticks']} periods "
            f"({m['missed_fraction']:.1%} > {MAX_MISSED_FRACTION:.0%}; send jitter p99 {m['send_jitter_p99_ms']:.1f} ms): status late, "
            "this host did not hold real time (docs/performance.md)",
        )
    return 0 if result.status == "ok" else 3
