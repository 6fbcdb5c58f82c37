"""``duallqr emulate``: the robot cell on this computer, for a rehearsal before the robot.

An emulated UR e-Series controller (:mod:`drake_duallqr.drivers.ur_emulator`: dashboard,
script and RTDE servers, the uploaded control script run at 500 Hz on a simulated UR5e)
and an emulated OptiTrack Motive (:mod:`drake_duallqr.drivers.natnet_server`: NatNet
3.1, the pendulum apple as a rigid body at 240 Hz), on one loopback address. The real
ur_rtde and natnet client libraries of ``duallqr execute --robot HOST --apple
natnet:HOST,apple`` talk to them over sockets, exactly as to the real cell. Both agree on
the apple (the same pendulum law and release time), so the emulated cup seals on it.

Faults are injected at a time (``--fault NAME[:VALUE]@SECONDS``, seconds after start) or,
on a terminal, by typing the fault's name and Enter while it runs.

Everything it says (what it serves, the controller's events, why it stopped) is a note on
stderr, silenced by ``--quiet``: a server has no results for stdout.
"""

from __future__ import annotations

import functools
import sys
import time

from drake_duallqr.cli.common import UserError, say

__all__ = ["cmd_emulate"]


def _typed_line():
    """A line typed on the terminal within 0.2 s, or None (stdin not a terminal: None)."""
    import select

    if not sys.stdin or not sys.stdin.isatty():
        time.sleep(0.2)
        return None
    ready, _, _ = select.select([sys.stdin], [], [], 0.2)
    return sys.stdin.readline().strip() if ready else None


def cmd_emulate(args) -> int:
    from drake_duallqr.drivers.emulated_cell import EmulatedCell, parse_fault_spec

    faults = []
    for spec in args.fault or []:
        try:
            faults.append((spec, parse_fault_spec(spec)[2]))
        except ValueError as exc:
            raise UserError(str(exc)) from None
    try:
        cell = EmulatedCell(args.host, args.release_angle, args.seconds)
    except (OSError, ValueError) as exc:
        raise UserError(f"cannot start the emulated cell on {args.host}: {exc}") from None
    with cell:
        for spec, _ in faults:
            cell.inject(spec)
        why, seconds = _serve(args, cell, faults)
        stats = cell.mocap.stats()
    say(  # once both have been stopped (leaving the block)
        args,
        f"emulators stopped {why}, {seconds:.1f} s after start ({stats['frames']} NatNet frames sent, {stats['connects']} NatNet connects)",
    )
    return 0


def _serve(args, cell, faults) -> tuple:
    """Serve until ``--seconds`` or an interruption; ``(why it ended, seconds served)``."""
    from drake_duallqr.drivers.emulated_cell import MOCAP_FAULTS, ROBOT_FAULTS

    host = args.host
    tell = functools.partial(say, args)
    tell(
        f"UR e-Series controller emulator on {host}: dashboard 29999, script 30001-30003, RTDE 30004 (no program runs until a client uploads its script)"
    )
    tell(
        f"OptiTrack Motive emulator (NatNet 3.1) on {host}: commands 1510, data 1511, rigid body 'apple' at 240 Hz (the pendulum, released at {args.release_angle:g} rad)"
    )
    for spec, at in faults:
        tell(f"fault {spec} scheduled" + ("" if at is None else f" at {at:g} s"))
    tell("rehearse in another terminal:")
    tell(f"  duallqr execute --robot {host} --apple natnet:{host},apple")
    tty = bool(sys.stdin) and sys.stdin.isatty()
    tell(
        (
            "type a fault's name and Enter to inject it now (" + ", ".join(ROBOT_FAULTS + MOCAP_FAULTS) + "); "
            if tty
            else ""
        )
        + f"Ctrl-C stops the emulators (or after {args.seconds:g} s)"
    )
    start, seen, why = time.monotonic(), -1.0, f"after {args.seconds:g} s"
    try:
        while time.monotonic() - start < args.seconds:
            if not cell.ur.running:
                raise UserError("the UR controller emulator ended unexpectedly")
            line = _typed_line()
            if line:
                try:
                    cell.inject(line, now=True)
                    tell(f"injected {line}")
                except ValueError as exc:
                    tell(f"not injected: {exc}")
            for t, text in cell.ur.state().get("events", []):  # the controller's last few, each printed once
                if t > seen:
                    tell(f"[{t:8.3f} s] controller: {text}")
                    seen = t
    except KeyboardInterrupt:  # Ctrl-C, SIGTERM, SIGHUP: how a server is meant to end
        from drake_duallqr import _interrupt

        why = f"by {_interrupt.name(_interrupt.received())}"
    return why, time.monotonic() - start
