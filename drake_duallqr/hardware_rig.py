"""The hardware station: the simulated stations' Diagram with the plant swapped for the
UR5e driver and a measured apple (:mod:`drake_duallqr.scenes.hardware`), run in real time.

:class:`HardwareRig` is a :class:`~drake_duallqr.rig.Rig`: it wires the same
builder functions (task frames, controllers, PoseCommand, loggers) to a
:class:`~drake_duallqr.scenes.hardware.HardwareScene`, so every controller system is the
simulation's, unchanged. :meth:`HardwareRig.run` paces the Diagram with a fixed-rate
loop on a clock (:class:`PacedLoop`: tick k starts at ``t0 + k h``; a tick whose work
ends after the next tick's start is a *missed period*, counted, and the schedule slips
by the overrun). The start frame is the tool pose measured at the start. The result has
the 30 Hz log of ``simulate`` (so plots, metrics and the report tools read real runs)
plus the joints, the commanded joints and the apple pose's age.

Faults (the robot leaving normal mode, a stale apple pose, servoJ failing) stop the arm
and end the run with status ``fault``; an interruption (Ctrl-C, SIGTERM, SIGHUP: a
KeyboardInterrupt) stops it and ends the run with status ``interrupted``, its log kept.
Every stop is confirmed from the arm's own joint speeds
(:mod:`drake_duallqr.drivers.stopping`); a stop that was not seen to happen ends the run
with status ``stop_unconfirmed``, whatever else happened. A run whose loop missed more
than :data:`MAX_MISSED_FRACTION` of its periods ends ``late``: its commands did not
reach the robot at the rate the controllers were designed for.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.systems.analysis import SimulatorStatus

from drake_duallqr import _interrupt
from drake_duallqr.drivers.apple_sources import PendulumApple, ReplayApple, parse_apple_spec
from drake_duallqr.drivers.natnet_apple import NatNetApple
from drake_duallqr.drivers.paced_loop import PacedLoop
from drake_duallqr.drivers.safety import SafetyFault
from drake_duallqr.poses import compose_pose
from drake_duallqr.protocol import CENTRAL_GOAL, GRASP_LATENCY_S
from drake_duallqr.rig import Rig, RunResult
from drake_duallqr.scenario import Run, Scenario, preset
from drake_duallqr.scenes.hardware import HardwareScene
from drake_duallqr.systems.ur5e_rtde_driver import DriverSettings
from drake_duallqr.ur5e.kinematics import tool_pose
from drake_duallqr.ur5e.servoj import servoj_delay

__all__ = [
    "MAX_MISSED_FRACTION",
    "SIM_MOCAP_LATENCY_S",
    "hardware_scenario",
    "make_apple_source",
    "attach_simulated_apple",
    "PacedLoop",
    "ExecutionResult",
    "HardwareRig",
]

#: Motion-capture latency of the simulated apple: the experiment's ~45 ms from target
#: motion to arm action less the servoJ model's own delay (34 ms at the authors' setting).
SIM_MOCAP_LATENCY_S = round(GRASP_LATENCY_S - servoj_delay(), 6)
#: Above this fraction of missed periods a run's status is ``late``, not ``ok`` (1 %: one
#: command in a hundred arriving a period or more late; the servoJ filter's look-ahead,
#: 0.03 s, is under four periods at 120 Hz).
MAX_MISSED_FRACTION = 0.01
#: Release angle of the simulated apple (rad): 0.1 m and 0.3 rad, the "medium" levels.
SIM_RELEASE_ANGLE = 0.3


def hardware_scenario(**fields) -> Scenario:
    """The grasp preset for a real arm: 120 Hz, no simulated latency (the real one is
    measured), each command sent at once (zero-order hold, one IK step per command, as
    the authors' executor; servoJ's look-ahead smooths it). ``fields``: Scenario fields
    (controller, rho, model, ...), :meth:`~drake_duallqr.scenario.Scenario.override`."""
    s = preset("grasp", **fields).with_yaml("{latency: null, predictor: null}", "hardware_scenario")
    return s.override(arm=replace(s.arm, hold="zero_order", ik_rate_hz=s.control_rate_hz))


def make_apple_source(spec: str, clock, x_WS, calibration: dict | None = None, latency: float | None = None):
    """The apple source of an ``--apple`` value: ``sim`` (the pendulum at rest on the
    central goal in the start frame ``x_WS``), ``replay:FILE``, ``natnet:SERVER[,BODY]``
    (``calibration``: ``X_W_M``, ``X_B_T``; ``latency``: Motive's, s)."""
    kind = parse_apple_spec(spec)
    if kind[0] == "sim":
        rest = compose_pose(np.asarray(x_WS, dtype=float), CENTRAL_GOAL)
        return PendulumApple(
            rest, SIM_RELEASE_ANGLE, latency=SIM_MOCAP_LATENCY_S if latency is None else latency, clock=clock
        )
    if kind[0] == "replay":
        return ReplayApple(kind[1], clock=clock)
    return NatNetApple(kind[1], kind[2], **(calibration or {}), latency=latency or 0.0, clock=clock)


def attach_simulated_apple(robot, source) -> None:
    """Give a :class:`~drake_duallqr.drivers.rtde_sim.SimulatedUr5e` the source's TRUE pose
    for its vacuum (the pendulum's or the replayed log's; NatNet has none: no seal)."""
    if not hasattr(source, "pose_at"):
        robot.apple = None
        return
    robot.apple = lambda t: source.pose_at(robot.clock_time(t) - source.started_at)


@dataclass
class ExecutionResult(RunResult):
    """A run on the robot: :class:`~drake_duallqr.rig.RunResult` (``x_WT`` and
    ``x_WT_measured`` are both the measured apple) plus joints ``q`` and ``q_commanded``
    (n, 6), ``apple_age`` (n,) at the 30 Hz samples, ``commands`` (every tick's
    ``t``, ``action``, ``q``), ``info`` (robot, apple, dry run), ``fault`` ('' if none),
    ``stop`` (the :class:`~drake_duallqr.drivers.stopping.StopReport` of the run's stop;
    None in a dry run) and ``interrupted`` (the signal's name, '' if none)."""

    q_commanded: np.ndarray | None = None
    apple_age: np.ndarray | None = None
    commands: tuple = ()
    info: dict = field(default_factory=dict)
    fault: str = ""
    stop: object = None
    interrupted: str = ""

    def summary(self) -> dict:
        """The run's numbers; ``time_to_grasp_s`` is None unless the cup sealed, ``stop``
        what the stop saw (None in a dry run: nothing was sent)."""
        s, m = self.scenario, dict(self.metrics)
        if not m.get("success"):
            m["time_to_grasp_s"] = None
        stop = self.stop.as_dict() if self.stop is not None else None
        return {
            "controller": s.controller,
            "rho": s.rho,
            "preset": s.preset,
            **self.info,
            **m,
            "status": self.status,
            "fault": self.fault,
            "interrupted": self.interrupted,
            "stop": stop,
            "stop_confirmed": None if stop is None else stop["confirmed"],
            "fault_to_stop_s": None if stop is None or not stop["confirmed"] else stop["seconds"],
            "wall_time_s": self.wall_time_s,
        }

    def samples(self):
        df = super().samples()
        for i in range(6):
            df[f"q{i}"] = self.q[:, i]
        for i in range(6):
            df[f"q_cmd{i}"] = self.q_commanded[:, i]
        df["apple_age_s"] = self.apple_age
        return df

    def command_table(self):
        """Every tick's command (sent, or recorded in a dry run): t, action, q0..q5."""
        import pandas as pd

        t, action, q = self.commands
        return pd.DataFrame({"t": t, "action": action, **{f"q{i}": q[:, i] for i in range(6)}})


class HardwareRig(Rig):
    """The Diagram for one scenario on a robot, built once; :meth:`run` runs it in real time.

    Parameters
    ----------
    scenario : e.g. :func:`hardware_scenario` (control rate, controller, rho, model, hold).
    robot : ``RobotInterfaces(control, receive, io)``; ``apple``: a pose source.
    settings : :class:`~drake_duallqr.systems.ur5e_rtde_driver.DriverSettings`.
    clock : the pacing clock (``WallClock`` on hardware; the simulated robot's clock).
    info : what to report about the set-up (robot, apple).

    A robot starts where its arm is and reports its tool in its own ``base_link``, so a
    scenario's ``start_q`` and ``base_pose`` (a simulated cell's) are refused here.
    """

    def __init__(
        self,
        scenario: Scenario,
        robot,
        apple,
        settings: DriverSettings = DriverSettings(),
        clock=None,
        model=None,
        first_pose_timeout: float = 2.0,
        info: dict | None = None,
    ):
        for name in ("start_q", "base_pose"):
            if getattr(scenario, name) is not None:
                raise ValueError(
                    f"{name} is for simulation: a robot starts where its arm is, in its own base_link (set {name}: null)"
                )
        if clock is None:
            from drake_duallqr.drivers.clocks import WallClock

            clock = WallClock()
        self.robot, self.apple_source, self.settings, self.clock = robot, apple, settings, clock
        self.first_pose_timeout = float(first_pose_timeout)
        self.info = {"dry_run": settings.dry_run, **(info or {})}
        self._loop, self._phase = None, "starting"
        super().__init__(scenario, model)

    NAME = "duallqr_hardware"

    def _make_scene(self) -> HardwareScene:
        """The robot and the measured apple, in place of the simulated world."""
        return HardwareScene(self.scenario, self.robot, self.apple_source, self.settings, self.clock)

    def _set_start_frame(self, x_WS) -> None:
        """The start frame (and any extra frames, given in it) from the measured tool pose."""
        poses = [x_WS] + [compose_pose(x_WS, np.asarray(f, dtype=float)) for f in self.scenario.extra_frames]
        for (_, port, _), x in zip([f for f in self._frames if f[0] != 1], poses):
            source = port.get_system()
            source.get_mutable_source_value(source.GetMyMutableContextFromRoot(self.context)).set_value(x)

    def run(self, run: Run | None = None, realtime_rate: float = 1.0) -> ExecutionResult:
        """Start from the robot as it is (``run`` does not apply: the apple is measured) and
        run the controllers for the model's duration or until ``hold_s`` after the seal.
        ``realtime_rate`` must be 1: the robot runs in real time."""
        if realtime_rate != 1.0:
            raise ValueError(f"a hardware run is paced in real time (rate 1.0), got {realtime_rate}")
        self._loop, self._phase = None, "starting"
        wall = time.perf_counter()
        ctx, driver = self.context, self.scene.driver
        ctx.SetTimeStateAndParametersFrom(self._default_context)
        q0, _ = self.scene.reset(ctx, n_ticks=self.n_control, timeout=self.first_pose_timeout, duration=self.duration)
        self.x_WS = x_WS = tool_pose(q0)
        self._set_start_frame(x_WS)
        self._cmd.set_initial_pose(self._cmd.GetMyMutableContextFromRoot(ctx), x_WS)
        for sink in self._logs.values():
            sink.FindMutableLog(ctx).Clear()
        self.simulator.set_target_realtime_rate(0.0)  # (paced by its loop, not by the Simulator)
        self.simulator.Initialize()
        h, lead = 1.0 / self.scenario.control_rate_hz, driver.lead
        ended = SimulatorStatus.ReturnReason.kReachedTerminationCondition
        self._loop = loop = PacedLoop(self.clock, h)
        fault = interrupted = ""
        try:
            try:
                loop.run(self.n_control, lambda k: self.simulator.AdvanceTo(k * h + 2.0 * lead).reason() == ended)
            except SafetyFault as exc:  # the driver has stopped the arm already
                fault = str(exc)
            except KeyboardInterrupt:  # Ctrl-C, SIGTERM, SIGHUP
                interrupted = _interrupt.name(_interrupt.received())
        finally:  # at the end, on a fault, on an interruption, on any error
            self._phase = "stopping"
            driver.stop(f"interrupted by {interrupted}" if interrupted else "end of the run")
            self._phase = "ended"
        if not interrupted and _interrupt.seen():  # arrived while a fault's stop was running
            interrupted = _interrupt.name(_interrupt.received())
        return self._execution_result(time.perf_counter() - wall, loop.stats(), fault, interrupted)

    def progress(self) -> dict:
        """The run so far, for a display on another thread: it reads what the loop and the
        driver keep anyway and writes nothing. ``elapsed_s`` on the loop's clock,
        ``planned_s`` (the model's duration), ``ticks``, ``missed_periods`` and ``state``:
        starting (before the first tick), approaching, grasped (the seal holds), stopping
        (the arm's stop running: a fault, an interruption, the end) or ended."""
        loop, driver = self._loop, self.scene.driver
        t0 = loop.t0 if loop is not None else None
        if self._phase == "ended":
            state = "ended"
        elif self._phase == "stopping" or driver.stopping:
            state = "stopping"
        elif t0 is None:
            state = "starting"
        else:
            state = "grasped" if driver.sealed else "approaching"
        return {
            "elapsed_s": loop.clock.now() - t0 if t0 is not None else 0.0,
            "planned_s": self.duration,
            "ticks": loop.ticks if loop is not None else 0,
            "missed_periods": loop.missed if loop is not None else 0,
            "state": state,
        }

    def _execution_result(self, wall: float, pacing: dict, fault: str, interrupted: str = "") -> ExecutionResult:
        base = self._result(Run(axis="none", amplitude="none"), wall)
        n = len(base.t)
        # (the joints are RunResult's own, base.q; the rest are the robot's extra logs)
        extra = {k: self._logs[k].FindLog(self.context).data().T[:n].copy() for k in ("q_commanded", "apple_age")}
        age = extra["apple_age"][:, 0]
        driver = self.scene.driver
        metrics = {
            **base.metrics,
            **pacing,
            **driver.counts(),
            "apple_age_mean_s": float(np.mean(age)) if n else math.nan,
            "apple_age_max_s": float(np.max(age)) if n else math.nan,
        }
        fields = {k: getattr(base, k) for k in RunResult.__dataclass_fields__}
        stop = driver.stop_report
        if stop is not None and not stop.confirmed:
            status = "stop_unconfirmed"
        elif interrupted:
            status = "interrupted"
        elif fault:
            status = "fault"
        elif base.status == "ok" and pacing["missed_fraction"] > MAX_MISSED_FRACTION:
            status = "late"
        else:
            status = base.status
        fields.update(metrics=metrics, status=status)
        return ExecutionResult(
            **fields,
            q_commanded=extra["q_commanded"],
            apple_age=age,
            commands=driver.commands(),
            info=dict(self.info),
            fault=fault,
            stop=stop,
            interrupted=interrupted,
        )


# --------------------------------------------------------------------------- one run
def open_rig(robot: str, apple: str, clock=None, calibration=None, mocap_latency: float | None = None):
    """Connect the robot (``HOST`` or ``sim``) and make the apple source (``--apple``).

    ``sim``: a simulated UR5e on ``clock`` (default a WallClock: real time) whose vacuum
    sees the source's true apple. ``calibration``: a file for :func:`load_calibration`
    (NatNet). Returns ``(interfaces, source, info)``; MissingExtraError or
    ConnectionError when the robot or the motion capture cannot be reached."""
    from drake_duallqr.drivers.clocks import WallClock
    from drake_duallqr.drivers.connection import open_robot
    from drake_duallqr.drivers.natnet_apple import load_calibration
    from drake_duallqr.drivers.rtde_sim import SimulatedUr5e

    kind = parse_apple_spec(apple)  # a bad value fails before anything connects
    calib = load_calibration(calibration) if calibration else None
    clock = clock if clock is not None else WallClock()
    simulated = SimulatedUr5e(clock=clock) if robot == "sim" else None
    interfaces = open_robot(robot, robot=simulated)
    try:
        x_WS = tool_pose(interfaces.receive.getActualQ())
        source = make_apple_source(apple, clock, x_WS, calib, mocap_latency)
    except BaseException:
        close_rig(interfaces, None)
        raise
    if simulated is not None:
        attach_simulated_apple(simulated, source)
    return interfaces, source, {"robot": robot, "apple": apple if kind[0] != "replay" else f"replay:{kind[1]}"}


#: How long one interface's disconnect may take before it is left behind (s): ur_rtde's
#: control interface stops its script on disconnect and waits for an answer.
DISCONNECT_TIMEOUT_S = 5.0


def close_rig(interfaces, source) -> None:
    """Disconnect the robot's interfaces and the apple source (errors ignored: best effort;
    a disconnect that does not return within DISCONNECT_TIMEOUT_S is left in its thread)."""
    from drake_duallqr.drivers.stopping import call_with_timeout

    for closer in ([source.close] if source is not None else []) + [getattr(i, "disconnect", None) for i in interfaces]:
        if closer is not None:
            try:
                call_with_timeout(closer, DISCONNECT_TIMEOUT_S)
            except Exception:  # a dead connection cannot be closed more
                pass


def execute(
    robot: str = "sim",
    apple: str = "sim",
    settings: DriverSettings = DriverSettings(),
    clock=None,
    calibration=None,
    mocap_latency: float | None = None,
    watch=None,
    scenario: Scenario | None = None,
) -> ExecutionResult:
    """One run of ``duallqr execute``: connect, run the controller in real time, stop,
    disconnect. ``scenario``: default :func:`hardware_scenario` (the command line's
    --controller, --rho, --model are written over it). ``watch``: None, or what follows
    the run from another thread (the CLI's progress line): ``watch.start(read)`` before
    the run, ``read()`` giving :meth:`HardwareRig.progress`, and ``watch.stop(keep)``
    after it, however it ends (``keep``: the run gave a result).
    Raises SafetyFault when the robot is not ready, ConnectionError / MissingExtraError
    when something cannot be reached; a fault during the run is the result's
    ``status == "fault"``."""
    scenario = scenario if scenario is not None else hardware_scenario()
    interfaces, source, info = open_rig(robot, apple, clock, calibration, mocap_latency)
    try:
        station = HardwareRig(
            scenario, interfaces, source, settings, clock if clock is not None else source.clock, info=info
        )
        if watch is None:
            return station.run()
        watch.start(station.progress)
        result = None
        try:
            result = station.run()
            return result
        finally:  # a result's summary follows the last state; an error's one line, a cleared line
            watch.stop(keep=result is not None)
    finally:
        close_rig(interfaces, source)
