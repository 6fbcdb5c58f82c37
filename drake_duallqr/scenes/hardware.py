"""The real world as a scene: a UR5e over ur_rtde and a measured apple.

:class:`HardwareScene` is a :class:`~drake_duallqr.scenes.Scene` whose plant is swapped
for driver systems (the manipulation course's hardware-station pattern): the IK of the
``ik`` convention (:func:`~drake_duallqr.scenes.ur5e.add_ur5e_ik`, as in the simulated scenes) turns
the commanded tool pose into joint targets for the
:class:`~drake_duallqr.systems.ur5e_rtde_driver.Ur5eRtdeDriver`, and an
:class:`~drake_duallqr.systems.apple_pose_source.ApplePoseSource` gives the measured
apple pose and its age. The controllers are wired to it exactly as to a simulated scene.

Timing: the driver reads ``lead`` before each control instant, the apple is sampled then
too, the controllers and IK update at the instant, the driver sends ``lead`` after it.
IK runs open loop on its own joints (streamed targets, as in the grasp scene), started
at the measured joints.

``diagram`` exports ``X_WE_desired`` (input, RigidTransform), ``q`` (6, measured),
``x_WE`` (6, from the project's UR5e kinematics), ``x_WT`` (6, MEASURED: on hardware the
true pose is not known), ``pressure`` (1, bar), ``grasped`` (1), and also ``q_commanded``
(6) and ``apple_age`` (1, s), all logged; ``monitor`` ends the run ``hold_s`` after the
grasp.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import DiagramBuilder, EventStatus
from pydrake.systems.primitives import MatrixGain

from drake_duallqr.scenario import Run, Scenario
from drake_duallqr.scenes import Scene
from drake_duallqr.scenes.grasp import GRASP_HOLD_S
from drake_duallqr.scenes.ur5e import add_ur5e_ik
from drake_duallqr.systems.apple_pose_source import ApplePoseSource
from drake_duallqr.systems.ur5e_rtde_driver import DriverSettings, Ur5eRtdeDriver
from drake_duallqr.ur5e.plant import arm_plant, tool_frame

__all__ = ["HardwareScene"]


class HardwareScene(Scene):
    """See the module docstring.

    Parameters
    ----------
    scenario : reads ``control_rate_hz`` and ``arm.ik_rate_hz`` (either arm variant:
        the arm's dynamics are the robot's own); ``latency`` and ``predictor`` must be
        None (the latency is real, and measured).
    robot : ``RobotInterfaces(control, receive, io)`` (``drivers.connection.open_robot``).
    apple : a started-or-not source of :mod:`drake_duallqr.drivers.apple_sources` (or NatNet's,
        :mod:`drake_duallqr.drivers.natnet_apple`).
    settings : :class:`DriverSettings`.
    clock : the pacing clock (``now()``, ``sleep_until(t)``), for waiting on the first pose.
    """

    def __init__(
        self,
        scenario: Scenario,
        robot,
        apple,
        settings: DriverSettings = DriverSettings(),
        clock=None,
        hold_s: float = GRASP_HOLD_S,
    ):
        if scenario.latency is not None or scenario.predictor is not None:
            raise ValueError(
                "on hardware the latency is real and measured: the scenario must have latency: null and predictor: null"
            )
        h = 1.0 / scenario.control_rate_hz
        builder = DiagramBuilder()
        self.ik_plant = ik_plant = arm_plant()
        self.ik = add_ur5e_ik(
            builder,
            ik_plant,
            tool_frame(ik_plant),
            scenario.arm.ik_rate_hz,
            scenario.conventions.ik,
            scenario.compute_delay_s,
        )
        self.driver = builder.AddNamedSystem(
            "ur5e_driver",
            Ur5eRtdeDriver(robot, h, settings, clock=clock if clock is not None else getattr(apple, "clock", None)),
        )
        self.apple = builder.AddNamedSystem("apple_pose", ApplePoseSource(apple, h, h - self.driver.lead))
        builder.Connect(self.ik.get_output_port(), self.driver.get_q_desired_input_port())
        # The IK starts at the measured joints (its initialization event reads robot_state).
        measured = builder.AddNamedSystem("measured_state", MatrixGain(np.vstack([np.eye(6), np.zeros((6, 6))])))
        builder.Connect(self.driver.get_q_output_port(), measured.get_input_port())
        builder.Connect(measured.get_output_port(), self.ik.GetInputPort("robot_state"))
        builder.Connect(self.apple.get_age_output_port(), self.driver.get_apple_age_input_port())
        self.clock, self.hold_s = clock, float(hold_s)
        self.X_WE_desired = self.ik.GetInputPort("X_AE_desired")
        self.q = self.driver.get_q_output_port()
        self.x_WE = self.driver.get_x_WE_output_port()
        self.x_WT = self.apple.get_x_WT_output_port()
        self.pressure = self.driver.get_pressure_output_port()
        self.grasped = self.driver.get_grasped_output_port()
        self.apple_age = self.apple.get_age_output_port()
        self.q_commanded = self.driver.get_q_commanded_output_port()
        self._export(
            builder,
            "station",
            extra=("q_commanded", "apple_age"),
            logged=("pressure", "grasped", "q", "q_commanded", "apple_age"),
        )

    def first_pose(self, timeout: float = 2.0, duration: float = 0.0):
        """Prepare the apple source for ``duration`` s, start it and wait (on the clock) for
        a pose; ConnectionError if none arrives within ``timeout`` s."""
        source = self.apple.source
        source.prepare(duration + timeout)
        source.start()
        clock = self.clock or source.clock
        deadline = clock.now() + timeout
        while True:
            pose = source.latest()
            if pose is not None:
                return pose
            if clock.now() >= deadline:
                raise ConnectionError(f"no apple pose from {type(source).__name__} within {timeout:g} s")
            clock.sleep_until(clock.now() + 0.002)

    def reset(
        self,
        root_context,
        run: Run | None = None,
        oscillation: dict | None = None,
        n_ticks: int = 0,
        timeout: float = 2.0,
        duration: float = 0.0,
    ):
        """Start a run from the world as it is (``run`` and ``oscillation`` do not apply:
        the apple is measured): wait for the first apple pose (the source prepared for
        ``duration`` s) and write it into the apple source's parameter, start the driver
        (ready check, workspace box, suction on; a record of ``n_ticks``; it reads the
        joints into its state). At ``Initialize()`` the apple source starts from that pose
        and the IK at the measured joints, by their initialization events. Returns
        ``(q0 (6,), first ApplePose)``."""
        pose = self.first_pose(timeout, duration)
        self.apple.set_first_pose(self.apple.GetMyMutableContextFromRoot(root_context), pose)
        q0 = self.driver.start(self.driver.GetMyMutableContextFromRoot(root_context), pose.x_WT, n_ticks)
        return q0, pose

    def monitor(self, root_context) -> EventStatus:
        """End the run ``hold_s`` after the seal held (default: as the simulated grasp scene)."""
        t_grasp = self.driver.grasp_time(self.driver.GetMyContextFromRoot(root_context))
        if math.isfinite(t_grasp) and root_context.get_time() - t_grasp >= self.hold_s - 1e-9:
            return EventStatus.ReachedTermination(self.driver, f"sealed at t = {t_grasp:.4f} s")
        return EventStatus.Succeeded()
