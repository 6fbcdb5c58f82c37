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
"""

from __future__ import annotations

import sys
import time

from drake_duallqr.cli.common import UserError

__all__ = ["cmd_emulate", "ROBOT_FAULTS", "MOCAP_FAULTS", "parse_fault_spec"]

#: The controller's faults (drivers.ur_emulator) and the motion capture's (drivers.natnet_server).
ROBOT_FAULTS = ("script_silent", "program_stop", "rtde_drop", "protective_stop", "emergency_stop", "dashboard_refuse", "servoj_delay", "clear")
MOCAP_FAULTS = ("stall", "lose_body", "missing_body", "late", "out_of_order", "drop_command", "drop_modeldef")


def parse_fault_spec(spec: str) -> tuple:
    """``NAME[:VALUE][@SECONDS]`` -> ``(target, "NAME[:VALUE]", seconds or None)``;
    ``target`` is ``robot`` or ``mocap``. ValueError names what is wrong."""
    text, _, at = str(spec).partition("@")
    name = text.partition(":")[0]
    if name in ROBOT_FAULTS:
        target = "robot"
    elif name in MOCAP_FAULTS:
        target = "mocap"
    else:
        raise ValueError(f"unknown fault {name!r}: the robot's are {', '.join(ROBOT_FAULTS)}; the motion capture's {', '.join(MOCAP_FAULTS)}")
    if not at:
        return target, text, None
    try:
        seconds = float(at)
    except ValueError:
        raise ValueError(f"fault {spec!r}: the time after '@' must be seconds, got {at!r}") from None
    if not 0.0 <= seconds < 1e6:
        raise ValueError(f"fault {spec!r}: the time must be in [0, 1e6) s, got {at!r}")
    return target, text, seconds


def _inject(ur, natnet, spec: str, now: bool = False) -> None:
    target, fault, at = parse_fault_spec(spec)
    at = None if now else at
    if target == "robot":
        ur.inject(fault, at=at)
    else:
        natnet.inject(fault, at=at)


def _typed_line():
    """A line typed on the terminal within 0.2 s, or None (stdin not a terminal: None)."""
    import select

    if not sys.stdin or not sys.stdin.isatty():
        time.sleep(0.2)
        return None
    ready, _, _ = select.select([sys.stdin], [], [], 0.2)
    return sys.stdin.readline().strip() if ready else None


def cmd_emulate(args) -> int:
    from drake_duallqr.drivers.kinematics import tool_pose
    from drake_duallqr.drivers.natnet_server import NatNetServerEmulator
    from drake_duallqr.drivers.ur_emulator import UrControllerEmulator
    from drake_duallqr.poses import compose_pose
    from drake_duallqr.protocol import CENTRAL_GOAL, START_Q

    faults = []
    for spec in args.fault or []:
        try:
            faults.append((spec, parse_fault_spec(spec)))
        except ValueError as exc:
            raise UserError(str(exc)) from None
    # The apple hangs at the paper's central goal in the start frame of the arm's start pose.
    apple = (compose_pose(tool_pose(START_Q), CENTRAL_GOAL), args.release_angle, time.time())
    try:
        ur = UrControllerEmulator(args.host, q0=START_Q, apple=apple, max_seconds=args.seconds)
    except (OSError, ValueError) as exc:
        raise UserError(f"cannot start the UR controller emulator on {args.host}: {exc}") from None
    try:
        try:
            natnet = NatNetServerEmulator(args.host, apple=apple, body_name="apple", max_seconds=args.seconds)
        except (OSError, ValueError) as exc:
            raise UserError(f"cannot start the NatNet emulator on {args.host}: {exc}") from None
        try:
            for spec, _ in faults:
                _inject(ur, natnet, spec)
            return _serve(args, ur, natnet, faults)
        finally:
            natnet.stop()
    finally:
        ur.stop()


def _serve(args, ur, natnet, faults) -> int:
    host = args.host
    say = (lambda *a: None) if args.quiet else (lambda text: print(text, flush=True))
    say(f"UR e-Series controller emulator on {host}: dashboard 29999, script 30001-30003, RTDE 30004 (no program runs until a client uploads its script)")
    say(f"OptiTrack Motive emulator (NatNet 3.1) on {host}: commands 1510, data 1511, rigid body 'apple' at 240 Hz (the pendulum, released at {args.release_angle:g} rad)")
    for spec, (_, _, at) in faults:
        say(f"fault {spec} scheduled" + ("" if at is None else f" at {at:g} s"))
    say("rehearse in another terminal:")
    say(f"  duallqr execute --robot {host} --apple natnet:{host},apple")
    tty = bool(sys.stdin) and sys.stdin.isatty()
    say(("type a fault's name and Enter to inject it now (" + ", ".join(ROBOT_FAULTS + MOCAP_FAULTS) + "); " if tty else "")
        + f"Ctrl-C stops the emulators (or after {args.seconds:g} s)")
    start, seen = time.monotonic(), 0
    while time.monotonic() - start < args.seconds and ur.running:
        line = _typed_line()
        if line:
            try:
                _inject(ur, natnet, line, now=True)
                say(f"injected {line}")
            except ValueError as exc:
                say(f"not injected: {exc}")
        events = ur.state().get("events", [])
        for t, text in events[seen:] if len(events) >= seen else events:
            say(f"[{t:8.3f} s] controller: {text}")
        seen = len(events)
    stats = natnet.stats()
    say(f"emulators stopped after {time.monotonic() - start:.1f} s ({stats['frames']} NatNet frames sent, {stats['connects']} NatNet connects)")
    return 0
