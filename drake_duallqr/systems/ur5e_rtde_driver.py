"""Ur5eRtdeDriver: a UR5e over ur_rtde (or the simulated one behind the same API) as a
Drake system: measured joints in, ``servoJ`` joint targets out, the suction cup's vacuum.

Each control period ``h`` (1/120 s) has two events, ``lead`` apart around the control
instant ``k h`` at which the controllers, PoseCommand and differential IK update:

* **read** at ``k h - lead``: ``getActualQ`` and ``getStandardAnalogInput0`` into the
  state, the tool pose from the project's UR5e kinematics (``ur5e/kinematics.py``),
  the seal (the vacuum below ``seal_below`` for ``seal_ticks`` reads), and the robot's
  own safety state (a protective stop or an e-stop is a fault), that both RTDE
  connections are up (ur_rtde's servoJ returns True on a dropped link: a fault), and
  that the joints follow the last target (within ``DriverSettings.tracking_limit``);
* **send** at ``k h + lead``: the IK's joint target through the :class:`SafetyGuard`
  (stale apple pose, workspace box, joint-step cap) and
  ``servoJ(q, speed, acceleration, h, lookahead_time, gain)``; once the seal holds,
  ``servoStop`` and nothing more.

So read, control and send fall in one period, in that order, as in the authors' loop.
A fault stops the arm and raises :class:`SafetyFault` out of the Simulator. Every stop
(a fault, Ctrl-C, the end of the run) is :func:`~drake_duallqr.drivers.stopping.stop_and_confirm`:
``stopJ``, then readings of the joint speeds until the arm is seen at rest, escalating
to a protective stop and the dashboard's ``stop`` when it is not; :attr:`Ur5eRtdeDriver.stop_report`
says what was seen.

Why some state lives outside the Context: the robot is a hardware boundary (a Context
cannot roll a robot back), so the connection, the :class:`SafetyGuard`'s bookkeeping and
the per-tick command record belong to this object; every OUTPUT is computed from the
Context's discrete state only, so Drake's caching stays correct.

``dry_run``: nothing is sent (no servoJ, servoStop, stopJ or IO); every command is still
computed, checked and recorded, and the ``q`` output is the last safe target, as if the
arm followed it exactly (the paper's mock hardware), so a dry run logs the whole motion.

Input ports:
    q_desired (6): joint target (from differential IK).
    apple_age (1): age of the apple pose the controllers used, s (inf: none).
Output ports:
    q (6): measured joints (dry run: the last safe target).
    x_WE (6): tool pose (cup mouth) in the world at ``q``.
    pressure (1): the vacuum reading times ``bar_per_unit``, bar.
    grasped (1): 1 once the seal held (latched; the servo is stopped then).
    q_commanded (6): the last safe target (sent, or recorded in a dry run).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_duallqr._interrupt import held
from drake_duallqr.drivers.clocks import WallClock
from drake_duallqr.drivers.rtde_sim_interfaces import RobotInterfaces
from drake_duallqr.drivers.safety import (
    ROBOT_MODE_RUNNING,
    ROBOT_MODES,
    SAFETY_MODE_NORMAL,
    SAFETY_MODES,
    JointStepLimiter,
    SafetyFault,
    SafetyGuard,
    StalePoseWatchdog,
    WorkspaceBox,
    check_ready,
)
from drake_duallqr.drivers.stopping import StopReport, StopSettings, stop_and_confirm
from drake_duallqr.ur5e.constants import UR5E_JOINT_VELOCITY_LIMITS
from drake_duallqr.ur5e.kinematics import tool_pose
from drake_duallqr.ur5e.servoj import check_servoj_arguments, servoj_delay

__all__ = ["DriverSettings", "Ur5eRtdeDriver", "ACTIONS"]

#: Per-tick actions in the command record.
ACTIONS = ("send", "hold", "stop", "seal_stop", "idle")
_SEND, _HOLD, _STOP, _SEAL_STOP, _IDLE = range(5)


@dataclass(frozen=True)
class DriverSettings:
    """The driver's and the safety checks' settings (defaults: the authors' servoJ values,
    docs/protocol.md, "Real robot settings"; the safety limits of docs/robot.md).

    servoJ: ``speed`` and ``acceleration`` (unused by UR's servoj, sent as the authors
    did), ``lookahead_time`` (s) and ``gain``. Safety: ``step_fraction`` of the UR5e joint
    speed limits per tick, ``workspace_margin`` (m) around the start pose and the first
    apple pose, ``max_pose_age`` (hold above it, s) and ``max_stale`` (stop after that
    long stale, s), ``stop_deceleration`` for stopJ (rad/s^2); a stop is confirmed
    when every joint is slower than ``stop_speed_threshold`` (rad/s), within
    ``stop_timeout`` (s) of stopJ, else escalated; ``max_tracking_error`` (rad): a fault
    when a measured joint is further than this from the last target sent (the arm not
    following); None: :meth:`tracking_limit`, twice the servoJ filter's lag at the step
    cap. Vacuum:
    ``suction_output`` (standard digital output), ``seal_below`` (the reading of
    standard analog input 0 under which the cup is sealed; the authors stop below 1.0),
    ``seal_ticks`` (reads in a row), ``bar_per_unit`` (reading -> bar).
    """

    speed: float = 3.0
    acceleration: float = 1.5
    lookahead_time: float = 0.03
    gain: float = 600.0
    step_fraction: float = 0.5
    workspace_margin: float = 0.25
    max_pose_age: float = 0.1
    max_stale: float = 1.0
    stop_deceleration: float = 2.0
    max_tracking_error: float | None = None
    stop_speed_threshold: float = 0.01
    stop_timeout: float = 2.0
    suction_output: int = 0
    seal_below: float = 1.0
    seal_ticks: int = 2
    bar_per_unit: float = 1.0
    dry_run: bool = False

    def __post_init__(self):
        check_servoj_arguments(self.lookahead_time, self.gain)
        JointStepLimiter(1.0, fraction=self.step_fraction)  # validates the fraction
        StalePoseWatchdog(self.max_pose_age, self.max_stale)  # validates the ages
        self.stop_settings()  # validates the stop settings
        if self.max_tracking_error is not None and not (
            isinstance(self.max_tracking_error, (int, float))
            and math.isfinite(self.max_tracking_error)
            and self.max_tracking_error > 0.0
        ):
            raise ValueError(
                f"driver setting max_tracking_error must be a positive number (rad), got {self.max_tracking_error!r}"
            )
        for name in ("speed", "acceleration", "workspace_margin", "stop_deceleration", "seal_below", "bar_per_unit"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0):
                raise ValueError(f"driver setting {name} must be a positive number, got {v!r}")
        if not (isinstance(self.suction_output, int) and 0 <= self.suction_output <= 7):
            raise ValueError(f"suction_output must be a standard digital output 0..7, got {self.suction_output!r}")
        if not (isinstance(self.seal_ticks, int) and self.seal_ticks >= 1):
            raise ValueError(f"seal_ticks must be a positive integer, got {self.seal_ticks!r}")

    def tracking_limit(self) -> float:
        """How far (rad) a measured joint may be from the last target sent:
        ``max_tracking_error``, or twice the lag of the servoJ filter at the step cap's
        speed (0.107 rad at the defaults; the simulated runs' largest lag is 0.047 rad)."""
        if self.max_tracking_error is not None:
            return float(self.max_tracking_error)
        speed = self.step_fraction * float(np.max(UR5E_JOINT_VELOCITY_LIMITS))
        return 2.0 * speed * servoj_delay(self.lookahead_time, self.gain)

    def stop_settings(self) -> StopSettings:
        return StopSettings(
            deceleration=self.stop_deceleration, speed_threshold=self.stop_speed_threshold, timeout=self.stop_timeout
        )


class Ur5eRtdeDriver(LeafSystem):
    """See the module docstring. ``robot``: ``RobotInterfaces(control, receive, io,
    dashboard)`` (``drivers.connection.open_robot``); ``period``: the control period h, s;
    ``clock``: what a stop's confirmation waits on (default the wall clock)."""

    def __init__(
        self, robot, period: float, settings: DriverSettings = DriverSettings(), lead: float = 1e-4, clock=None
    ):
        super().__init__()
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"driver period must be a positive time in s, got {period}")
        if not 0.0 < lead < period / 4:
            raise ValueError(f"driver lead must be in (0, {period / 4:g}) s, got {lead}")
        check_servoj_arguments(settings.lookahead_time, settings.gain, period)
        self.robot = robot = RobotInterfaces(*robot)
        self.control, self.receive, self.io = robot.control, robot.receive, robot.io
        self.clock = clock if clock is not None else WallClock()
        self.settings, self.period, self.lead = settings, float(period), float(lead)
        self._tracking_limit = settings.tracking_limit()
        self.guard = None
        self.stopped = False  # a stop was asked for (a fault, Ctrl-C, the end of the run)
        self.stopping = False  # a stop has begun (what a progress display reads)
        self.sealed = False  # servoStop called: the seal holds
        self.stop_report: StopReport | None = None  # what the last stop saw (None: none, or a dry run)
        self._record = None
        # State: measured [q (6), x_WE (6), pressure, grasped, seal reads, grasp time] and
        # commanded [q (6)].
        self._meas = self.DeclareDiscreteState(16)
        self._cmd = self.DeclareDiscreteState(6)
        self._q_desired = self.DeclareVectorInputPort("q_desired", 6)
        self._age = self.DeclareVectorInputPort("apple_age", 1)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period, offset_sec=period - lead, update=self._read)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period, offset_sec=lead, update=self._send)
        xd = {self.xd_ticket()}
        self._q_port = self.DeclareVectorOutputPort(
            "q", 6, lambda c, o: o.set_value(c.get_discrete_state(self._meas).get_value()[:6]), prerequisites_of_calc=xd
        )
        self._x_WE_port = self.DeclareVectorOutputPort(
            "x_WE",
            6,
            lambda c, o: o.set_value(c.get_discrete_state(self._meas).get_value()[6:12]),
            prerequisites_of_calc=xd,
        )
        self._pressure_port = self.DeclareVectorOutputPort(
            "pressure",
            1,
            lambda c, o: o.set_value(c.get_discrete_state(self._meas).get_value()[12:13]),
            prerequisites_of_calc=xd,
        )
        self._grasped_port = self.DeclareVectorOutputPort(
            "grasped",
            1,
            lambda c, o: o.set_value(c.get_discrete_state(self._meas).get_value()[13:14]),
            prerequisites_of_calc=xd,
        )
        self._q_commanded_port = self.DeclareVectorOutputPort(
            "q_commanded",
            6,
            lambda c, o: o.set_value(c.get_discrete_state(self._cmd).get_value()),
            prerequisites_of_calc=xd,
        )

    # ------------------------------------------------------------------ ports
    def get_q_desired_input_port(self):
        return self._q_desired

    def get_apple_age_input_port(self):
        return self._age

    def get_q_output_port(self):
        return self._q_port

    def get_x_WE_output_port(self):
        return self._x_WE_port

    def get_pressure_output_port(self):
        return self._pressure_port

    def get_grasped_output_port(self):
        return self._grasped_port

    def get_q_commanded_output_port(self):
        return self._q_commanded_port

    # ------------------------------------------------------------------ start / stop
    def start(self, context, x_WT0, n_ticks: int) -> np.ndarray:
        """Before a run: refuse unless the robot is ready (normal mode, program running);
        read the joints; the workspace box around the tool and the first apple pose
        ``x_WT0``; the suction on (not in a dry run). Returns the measured joints (6,)."""
        s = self.settings
        check_ready(self.receive, self.control)
        q0 = np.asarray(self.receive.getActualQ(), dtype=float)
        if q0.shape != (6,) or not np.all(np.isfinite(q0)):
            raise SafetyFault(f"the robot reported joints {q0.tolist()}: expected 6 finite values")
        x_WE0 = tool_pose(q0)
        workspace = WorkspaceBox.around(x_WE0, x_WT0, margin=s.workspace_margin)
        self.guard = SafetyGuard(
            JointStepLimiter(self.period, fraction=s.step_fraction),
            workspace,
            StalePoseWatchdog(s.max_pose_age, s.max_stale),
            tool_pose,
        )
        self.guard.start(q0)
        self.stopped = self.stopping = self.sealed = False
        self.stop_report = None
        self._record = (np.zeros(n_ticks), np.full(n_ticks, _IDLE, dtype=np.int8), np.zeros((n_ticks, 6)), [0])
        reading = float(self.receive.getStandardAnalogInput0())
        context.get_mutable_discrete_state(self._meas).set_value(
            np.r_[q0, x_WE0, reading * s.bar_per_unit, 0.0, 0.0, math.inf]
        )
        context.get_mutable_discrete_state(self._cmd).set_value(q0)
        if not s.dry_run:
            self.io.setStandardDigitalOut(s.suction_output, True)
        return q0

    def stop(self, reason: str = "end of the run") -> StopReport | None:
        """Stop the arm and confirm it at rest (:func:`stop_and_confirm`; idempotent:
        the first call's report stays; nothing in a dry run). Called on a fault, on an
        interruption and at the end of every run."""
        if not self.stopped:
            self.stopping = True
            if not self.settings.dry_run:
                with held():  # a second Ctrl-C (or SIGTERM) must not cut the stop short
                    self.stop_report = stop_and_confirm(self.robot, self.clock, reason, self.settings.stop_settings())
            self.stopped = True
        return self.stop_report

    def _fault(self, reason: str):
        self.stop(reason)
        raise SafetyFault(reason)

    # ----------------------------------------------------------------------- events
    def _read(self, context, discrete_state):
        s, rx = self.settings, self.receive
        if not s.dry_run:
            # ur_rtde's servoJ returns True on a dropped RTDE link (it sends on the closed
            # socket) and the receive interface keeps its last values: ask.
            lost = [name for name, i in (("control", self.control), ("receive", rx)) if not i.isConnected()]
            if lost:
                self._fault(
                    f"RTDE connection lost at t = {context.get_time():.3f} s ({' and '.join(lost)} interface disconnected)"
                )
        mode, safety = int(rx.getRobotMode()), int(rx.getSafetyMode())
        if mode != ROBOT_MODE_RUNNING or safety != SAFETY_MODE_NORMAL:
            self._fault(
                f"robot left normal operation at t = {context.get_time():.3f} s: robot mode {mode} ({ROBOT_MODES.get(mode, 'unknown')}), "
                f"safety mode {safety} ({SAFETY_MODES.get(safety, 'unknown')})"
            )
        meas = context.get_discrete_state(self._meas).get_value()
        q_cmd = context.get_discrete_state(self._cmd).get_value()
        q = q_cmd if s.dry_run else np.asarray(rx.getActualQ(), dtype=float)
        lag = float(np.max(np.abs(q_cmd - q))) if q.shape == (6,) else math.inf
        if not self.sealed and not lag <= self._tracking_limit:
            # servoJ returning True does not mean the arm follows (a control script that
            # does not act on its registers, the speed slider at 0): the joints say.
            self._fault(
                f"the arm does not follow its commands at t = {context.get_time():.3f} s: measured joints {lag:.3f} rad from the last target "
                f"(> {self._tracking_limit:.3f} rad; {self._robot_state()})"
            )
        reading = float(rx.getStandardAnalogInput0())
        seal_reads = meas[14] + 1.0 if reading < s.seal_below else 0.0
        grasped, t_grasp = meas[13], meas[15]
        if grasped == 0.0 and seal_reads >= s.seal_ticks:
            grasped, t_grasp = 1.0, context.get_time()
        value = discrete_state.get_mutable_value(int(self._meas))
        value[:6] = q
        value[6:12] = tool_pose(q)
        value[12:] = (reading * s.bar_per_unit, grasped, seal_reads, t_grasp)

    def _send(self, context, discrete_state):
        s = self.settings
        k = self._record[3][0]
        t = context.get_time()
        grasped = context.get_discrete_state(self._meas).get_value()[13] > 0.5
        if self.stopped or self.sealed:
            action, q = _IDLE, context.get_discrete_state(self._cmd).get_value()
        elif grasped:
            # The seal holds: stop servoing (the authors' break out of the loop).
            action, q = _SEAL_STOP, context.get_discrete_state(self._cmd).get_value()
            if not s.dry_run:
                self.control.servoStop()
            self.sealed = True
        else:
            decision = self.guard.decide(self._q_desired.Eval(context), float(self._age.Eval(context)[0]), t)
            q = decision.q
            if decision.action == "stop":
                self._note(k, t, _STOP, q)
                self._fault(f"safety stop at t = {t:.3f} s: {decision.reason}")
            action = _SEND if decision.action == "send" else _HOLD
            if not s.dry_run:
                if not self.control.isConnected():  # never call into ur_rtde while it reconnects
                    self._note(k, t, _STOP, q)
                    self._fault(f"RTDE connection lost at t = {t:.3f} s (control interface disconnected)")
                try:
                    ok = self.control.servoJ(q.tolist(), s.speed, s.acceleration, self.period, s.lookahead_time, s.gain)
                except RuntimeError as exc:  # ur_rtde: the control script is not running
                    ok, why = False, (str(exc).strip().splitlines() or [""])[0]
                else:
                    why = "servoJ returned False"
                if not ok:
                    self._note(k, t, _STOP, q)
                    self._fault(f"servoJ failed at t = {t:.3f} s: {why} ({self._robot_state()})")
        self._note(k, t, action, q)
        discrete_state.get_mutable_value(int(self._cmd))[:] = q

    def _robot_state(self, settle: float = 0.02) -> str:
        """The robot's own words on why a command failed: its modes and the program, read
        ``settle`` s later (ten packets of the 500 Hz RTDE stream: the receive interface's
        values lag the controller's, and servoJ can fail before they show a protective stop)."""
        self.clock.sleep_until(self.clock.now() + settle)
        words = []
        for what, read in (
            ("robot mode", lambda: int(self.receive.getRobotMode())),
            ("safety mode", lambda: int(self.receive.getSafetyMode())),
        ):
            try:
                v = read()
            except (RuntimeError, OSError):
                words.append(f"{what} unreadable")
                continue
            names = ROBOT_MODES if what == "robot mode" else SAFETY_MODES
            words.append(f"{what} {v} ({names.get(v, 'unknown')})")
        try:
            words.append("program running" if self.control.isProgramRunning() else "program not running")
        except (RuntimeError, OSError):
            words.append("program state unreadable")
        return ", ".join(words)

    def _note(self, k, t, action, q) -> None:
        times, actions, qs, counter = self._record
        if k < len(times):
            times[k], actions[k], qs[k] = t, action, q
            counter[0] = k + 1

    # ----------------------------------------------------------------------- report
    def commands(self):
        """The command record of the last run: ``(t (n,), action names (n,), q (n, 6))``."""
        if self._record is None:
            return np.zeros(0), np.zeros(0, dtype=object), np.zeros((0, 6))
        times, actions, qs, (n,) = self._record
        return times[:n].copy(), np.array(ACTIONS, dtype=object)[actions[:n]], qs[:n].copy()

    def counts(self) -> dict:
        """Safety counters of the last run: ticks commanded (sent, or recorded in a dry run) and held, steps capped, targets refused."""
        _, actions, _ = self.commands()
        g = self.guard
        return {
            "ticks_commanded": int(np.sum(actions == "send")),
            "ticks_held": int(np.sum(actions == "hold")),
            "steps_capped": g.capped if g else 0,
            "targets_refused": g.refused if g else 0,
        }

    def grasp_time(self, context) -> float:
        """Time the seal held (s), or inf before it."""
        return float(context.get_discrete_state(self._meas).get_value()[15])
