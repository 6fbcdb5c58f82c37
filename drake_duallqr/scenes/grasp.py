"""The ``grasp`` preset's world: a dynamic UR5e with a suction cup and a swinging apple.

:class:`GraspScene` is a :class:`~drake_duallqr.scenes.Scene` for ``arm: ServoArm``
(:class:`~drake_duallqr.scenario.ServoArm` holds the servo's settings, and
:class:`~drake_duallqr.scenario.Pendulum` the suction cup's).

Decisions (numbers measured in ``tests/scenes/test_grasp.py``)
-------------------------------------------------------------
* **One discrete MultibodyPlant**, ``Scenario.plant_config`` through Drake's
  ``AddMultibodyPlant`` (default :func:`~drake_duallqr.scenario.drake_configs.default_plant_config`):
  time step 1/1200 s, ten steps per 120 Hz control period, so the plant, the suction
  cup, the grasp clock and the 1/1200 s latency line all share one base period; the
  time step must divide the control period (every control instant is a plant step).
  Holds the arm + cup (:func:`~drake_duallqr.ur5e.plant.add_ur5e`: added and welded by
  the model directives ``models/scene.dmd.yaml``) and the apple pendulum (``apple_pendulum.sdf``).
* **Contact** (the default ``plant_config``): point contact with the SAP-based
  ``lagged`` approximation (Drake's default discrete solver; TAMSI is deprecated in 1.51). Point contact because the cup's
  compliance is a mechanism (the bellows' joints, see :mod:`drake_duallqr.cup.bellows`)
  and the seal is decided from the lip's pose; plant contact pushes the apple (sphere)
  against the lip's spheres and cylinders robustly and cheaply.
* **Rest pose per run without rebuilding**: the pendulum's root body is welded to a
  :class:`FixedOffsetFrame` ``apple_rest`` of the world placed at ``X_WT_rest *
  X_target_base``; a FixedOffsetFrame's pose is a Context parameter in Drake 1.51, so
  :meth:`reset` moves it with ``SetPoseInParentFrame(plant_context, X)`` (checked in the
  tests: the target lands exactly on the goal, twice on one Context).
* **Arm**: gravity disabled for the arm's model instance (the real UR5e compensates it
  internally), kept for the apple. Each joint gets a reflected rotor inertia
  (:data:`~drake_duallqr.ur5e.constants.REFLECTED_INERTIA`, 0.4 kg m^2 for the three big joints, 0.1 for the wrists: an
  order-of-magnitude assumption for harmonic drives of ratio ~100 and rotor inertias of
  ~4e-5 / 1e-5 kg m^2; UR publishes none). Without it the bare wrist links have 2e-4..2e-2
  kg m^2 about their axes and a servo designed on them would yield to the apple's contact
  and the suction spring; with it the joints are stiff, as real geared joints are.
* **Joint command** (``ServoArm.servoj``). With the servoJ filter (the grasp preset):
  differential IK at ``ik_rate_hz`` gives joint targets, held between IK steps like
  streamed ``servoJ`` calls; UR's look-ahead/gain filter
  (:func:`~drake_duallqr.ur5e.servoj.servoj_state_space`, a C++ discrete LinearSystem
  at the plant step: the look-ahead stage then the gain stage, 34 ms of delay at 0.03 s
  and 600) turns them into joint positions and velocities, and a stiff PD tracks both
  (``wn = 2 / ServoJ.tracking_lag_s``, 250 rad/s: with the velocity feed-forward it adds
  no delay, so the arm's joints lag the targets by the filter's 34 ms, measured in
  ``tests/scenes/test_grasp.py``). The filter's velocity clip is left out: the IK
  already keeps the targets within the same joint speed limit. Without ``servoj``:
  desired positions from the IK, desired velocities ZERO, so the PD is a position servo
  whose ramp lag is exactly ``Kd / Kp = ServoArm.lag_s = 0.03 s``; a 2 cm step of the
  desired tool pose reaches 63 % in 38-39 ms. Gains per joint, critically damped on the
  mass-matrix diagonal at the start joints (``Scenario.start_q``, default START_Q): ``Kp = I wn^2``, ``Kd = 2 I wn``. Torques saturate at
  the joints' effort limits (150 / 28 N m). Two implementations (``ServoArm.servo``):

  - ``"explicit"`` (default): ``u = Kp (q_d - q) + Kd (v_d - v)`` as a stateless C++
    MatrixGain + ``Saturation`` into the plant's actuation input (not Drake's
    PidController: its integral states, even with Ki = 0, are continuous and would make
    the Simulator run an error-controlled integrator between the discrete steps).
    Explicit in the plant step, stable because ``h max eig(M^-1 Kd) < 2`` and
    ``h^2 max eig(M^-1 Kp) < 1`` at 1/1200 s (checked in a test). About 2.5x cheaper
    per step than the implicit one: SAP turns each PD actuator into a constraint and
    solves a convex problem every step even without contact.
  - ``"implicit"``: the same gains as the plant's actuator PD (``PdControllerGains``,
    desired-state input port), solved implicitly by SAP. Same behaviour, slower.
* **Cup** (``Pendulum.cup``): the bellows cup (default,
  :func:`~drake_duallqr.cup.bellows.add_bellows` and
  :class:`~drake_duallqr.cup.bellows_cup.BellowsCup`: the lip on a bending,
  compressing bellows; the seal needs the lip ring on the apple for the evacuation
  time) or the rigid cup (``!CupParameters``,
  :class:`~drake_duallqr.cup.suction_cup.SuctionCup`, a geometric seal test on the
  mouth). The pendulum's pivot is a universal joint (``Pendulum.pivot``), so a cup that
  pushes the apple away from the robot sets it swinging along Y_T too.
* **Outputs** from the plant: ``q`` the arm positions, ``x_WE`` and ``x_WT`` from the body
  poses (:class:`~drake_duallqr.systems.frame_pose.FramePose`): ``x_WT`` is the TRUE
  target pose.
* **End of a run**: the rod is rigid, so after a grasp the arm cannot move freely. A
  discrete ``grasp_clock`` (an AffineSystem ``c <- c + h (1 - grasped)``, C++) holds the
  time spent ungrasped, i.e. the grasp time once grasped; :meth:`monitor` (the scene's simulator
  monitor, which the Rig installs) ends the run ``GRASP_HOLD_S`` after the grasp.

Cost: see docs/performance.md (``benchmarks/bench_runs.py``).

``diagram`` exports ``X_WE_desired`` (input, RigidTransform), ``q`` (6), ``x_WE`` (6),
``x_WT`` (6), ``pressure`` (1, bar), ``grasped`` (1, 0/1). Attributes: ``monitor``; ``plant``, ``scene_graph``, ``ik_plant``, ``ik``, ``q0`` (the start joints), ``servoj`` (the filter or None), ``cup``,
``bellows`` (or None), ``grasp_clock``, ``time_step``, ``kp``, ``kd`` (6 each).
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, PdControllerGains
from pydrake.systems.framework import DiagramBuilder, EventStatus
from pydrake.systems.primitives import AffineSystem, LinearSystem, MatrixGain, Multiplexer, Saturation

from drake_duallqr import models as M
from drake_duallqr.cup.bellows import add_bellows, filter_bellows_collisions
from drake_duallqr.cup.bellows_cup import BellowsCup
from drake_duallqr.cup.params import BellowsCupParams, SuctionCupParams
from drake_duallqr.cup.suction_cup import add_suction_cup
from drake_duallqr.poses import to_rigid_transform
from drake_duallqr.scenario import BellowsCupParameters, Pendulum, Run, Scenario, ServoArm
from drake_duallqr.scenario.drake_configs import plant_steps_per_control
from drake_duallqr.scenes import Scene
from drake_duallqr.scenes.ur5e import add_ur5e_ik, arm_pd_gains
from drake_duallqr.systems.frame_pose import FramePose
from drake_duallqr.systems.oscillating_apple import OscillatingApple
from drake_duallqr.ur5e.constants import CUP_LENGTH, UR5E_EFFORT_LIMITS, UR5E_JOINT_NAMES
from drake_duallqr.ur5e.plant import add_ur5e, arm_plant, set_reflected_inertia, tool_frame
from drake_duallqr.ur5e.servoj import servoj_state_space

__all__ = ["GRASP_HOLD_S", "GraspScene"]

#: The run ends this long after ``grasped`` first becomes 1 (s).
GRASP_HOLD_S = 0.25
#: Where the pendulum is parked, out of reach, when the target is the sinusoid.
_PARKED = np.array([3.0, 3.0, 0.5, 0.0, 0.0, 0.0])


class GraspScene(Scene):
    """The ``grasp`` preset's world as a Diagram (see the module docstring).

    Parameters
    ----------
    scenario : :class:`~drake_duallqr.scenario.Scenario` with ``arm: ServoArm`` (its
        ``ik_rate_hz``, ``lag_s``, ``servo`` and ``servoj``), ``control_rate_hz`` and
        ``plant_config`` (the plant, its time step a divisor of the control period).
        ``target: Pendulum`` swings the apple and sets the pivot and the cup; ``target: Sinusoid`` parks the pendulum out of reach and makes
        ``x_WT`` the paper's sinusoid (the ablations' dynamic arm).
    """

    def __init__(self, scenario: Scenario):
        servo_arm = scenario.arm
        if not isinstance(servo_arm, ServoArm):
            raise ValueError(f"GraspScene takes arm: !ServoArm, got {type(servo_arm).__name__}")
        config = scenario.plant_config
        self.time_step = h = config.time_step
        steps_per_control = plant_steps_per_control(h, scenario.control_rate_hz)
        target = scenario.target if isinstance(scenario.target, Pendulum) else None
        # (The sinusoid parks the pendulum out of reach: its cup never acts, the rigid one is cheaper.)
        bellows = target is not None and isinstance(target.cup, BellowsCupParameters)
        cup_overrides = target.cup.overrides() if target is not None else {}
        cup_params = BellowsCupParams(**cup_overrides) if bellows else SuctionCupParams(**cup_overrides)
        universal = target is not None and target.pivot == "universal"

        builder = DiagramBuilder()
        # The shared arm-only plant (with the rotor inertia): differential IK and the PD design.
        self.ik_plant = ik_plant = arm_plant(reflected_inertia=True, base_pose=scenario.base_pose)
        self.q0 = scenario.start_joints()
        self.kp, self.kd = arm_pd_gains(
            ik_plant, servo_arm.servoj.tracking_lag_s if servo_arm.servoj else servo_arm.lag_s, self.q0
        )

        plant, scene_graph = AddMultibodyPlant(config, builder)
        plant.set_name("plant")
        self.plant, self.scene_graph = plant, scene_graph
        arm = add_ur5e(plant, base_pose=scenario.base_pose)
        set_reflected_inertia(plant, arm)
        parser = Parser(plant)
        M.register_models_package(parser)
        (apple,) = parser.AddModels(
            url=f"package://{M.MODELS_PACKAGE}/apple_pendulum{'_universal' if universal else ''}.sdf"
        )
        # The pendulum hangs from a frame whose pose is a Context parameter (see reset).
        self._X_target_base = RigidTransform(-M.P_BASE_TARGET)
        self._rest_frame = plant.AddFrame(FixedOffsetFrame("apple_rest", plant.world_frame(), RigidTransform(), apple))
        plant.WeldFrames(self._rest_frame, plant.GetFrameByName("apple_pivot_base", apple), RigidTransform())
        plant.mutable_gravity_field().set_enabled(arm, False)
        # The frame the controllers see: the target frame, or a point of the apple deeper in
        # along -Y_T (Pendulum.target_depth_m: where a motion-capture body's origin may sit).
        self._depth = float(target.target_depth_m) if target is not None else 0.0
        tracked = plant.AddFrame(
            FixedOffsetFrame("target_tracked", M.target_frame(plant, apple), RigidTransform([0.0, -self._depth, 0.0]))
        )
        mount = plant.GetBodyByName("suction_cup", arm)
        self.bellows = (
            add_bellows(plant, mount, RigidTransform([0.0, 0.0, CUP_LENGTH - cup_params.bellows_length]), cup_params)
            if bellows
            else None
        )
        if servo_arm.servo == "implicit":
            for index in plant.GetJointActuatorIndices():
                actuator = plant.get_mutable_joint_actuator(index)
                if actuator.model_instance() == arm:
                    i = UR5E_JOINT_NAMES.index(actuator.joint().name())
                    actuator.set_controller_gains(PdControllerGains(p=self.kp[i], d=self.kd[i]))
        plant.Finalize()
        plant.SetDefaultPositions(arm, self.q0)  # the default Context's arm (velocities zero)
        self._arm, self._apple, self._universal = arm, apple, universal
        self._pivot = plant.GetJointByName("apple_pivot", apple)
        tool, target_frame = tool_frame(plant, arm), M.target_frame(plant, apple)

        self.ik = add_ur5e_ik(
            builder,
            ik_plant,
            tool_frame(ik_plant),
            servo_arm.ik_rate_hz,
            scenario.conventions.ik,
            scenario.compute_delay_s,
            q_nominal=self.q0,
            base_pose=scenario.base_pose,
        )
        # The IK starts where the arm is at initialization (its own initialization event).
        builder.Connect(plant.get_state_output_port(arm), self.ik.GetInputPort("robot_state"))
        self.servoj = self._add_joint_servo(builder, servo_arm)

        # Measurements.
        positions = builder.AddNamedSystem("arm_positions", MatrixGain(np.hstack([np.eye(6), np.zeros((6, 6))])))
        builder.Connect(plant.get_state_output_port(arm), positions.get_input_port())
        tool_pose = builder.AddNamedSystem("tool_pose", FramePose(plant, tool, "x_WE"))
        target_pose = builder.AddNamedSystem("target_pose", FramePose(plant, tracked, "x_WT"))
        for fp in (tool_pose, target_pose):
            builder.Connect(plant.get_body_poses_output_port(), fp.get_input_port())

        # Suction cup and the grasp clock (time spent ungrasped).
        if bellows:
            filter_bellows_collisions(plant, scene_graph, self.bellows, arm)
            robot = list(plant.GetBodyIndices(arm)) + list(plant.GetBodyIndices(self.bellows.instance))
            self.cup = builder.AddNamedSystem(
                "suction_cup",
                BellowsCup(plant, self.bellows, target_frame, robot, h, steps_per_control),
            )
            builder.Connect(plant.get_body_poses_output_port(), self.cup.get_body_poses_input_port())
            builder.Connect(plant.get_contact_results_output_port(), self.cup.get_contact_results_input_port())
            builder.Connect(plant.get_state_output_port(self.bellows.instance), self.cup.get_bellows_state_input_port())
            builder.Connect(
                self.cup.get_applied_spatial_force_output_port(), plant.get_applied_spatial_force_input_port()
            )
        else:
            self.cup = add_suction_cup(builder, plant, tool, target_frame, period_s=h, params=cup_params)
        self.grasp_clock = builder.AddNamedSystem(
            "grasp_clock",
            AffineSystem(
                A=[[1.0]], B=[[-h]], f0=[h], C=np.zeros((0, 1)), D=np.zeros((0, 1)), y0=np.zeros(0), time_period=h
            ),
        )
        builder.Connect(self.cup.get_grasped_output_port(), self.grasp_clock.get_input_port())

        self.X_WE_desired = self.ik.GetInputPort("X_AE_desired")
        self.q = positions.get_output_port()
        self.x_WE = tool_pose.get_output_port()
        self.x_WT = target_pose.get_output_port()
        # Ablations: the dynamic arm against the paper's sinusoidal target. The pendulum is
        # then parked out of reach (its cup stays ambient) and x_WT is the sinusoid.
        self.sinusoid = target is None
        if self.sinusoid:
            self.apple = builder.AddNamedSystem("apple", OscillatingApple())
            self.x_WT = self.apple.get_output_port()
        self.pressure = self.cup.get_pressure_output_port()
        self.grasped = self.cup.get_grasped_output_port()
        self._export(builder, "station")

    def _add_joint_servo(self, builder, servo_arm: ServoArm):
        """IK joint targets -> (servoJ filter ->) the joint PD -> the arm; returns the filter or None."""
        plant, arm, h = self.plant, self._arm, self.time_step
        servoj = None
        if servo_arm.servoj is not None:
            j = servo_arm.servoj
            A, B, C, D = servoj_state_space(h, j.lookahead_s, j.gain)
            servoj = builder.AddNamedSystem("servoj", LinearSystem(A, B, C, D, time_period=h))
            servoj.configure_default_state(np.concatenate([self.q0, self.q0]))  # the look-ahead starts at the arm
            builder.Connect(self.ik.get_output_port(), servoj.get_input_port())
            desired = servoj.get_output_port()  # [q_d, v_d] (12)
        if servo_arm.servo == "implicit":
            if servoj is None:
                to_desired = builder.AddNamedSystem(
                    "desired_state", MatrixGain(np.vstack([np.eye(6), np.zeros((6, 6))]))
                )
                builder.Connect(self.ik.get_output_port(), to_desired.get_input_port())
                desired = to_desired.get_output_port()
            builder.Connect(desired, plant.get_desired_state_input_port(arm))
            return servoj
        # u = Kp (q_d - q) + Kd (v_d - v), stateless (Drake's PidController would add six
        # continuous integral states and force a continuous integrator on the loop).
        Kp, Kd = np.diag(self.kp), np.diag(self.kd)
        if servoj is None:  # v_d = 0
            stack = builder.AddNamedSystem("pd_inputs", Multiplexer([6, 12]))
            gain = np.hstack([Kp, -Kp, -Kd])
            builder.Connect(self.ik.get_output_port(), stack.get_input_port(0))
        else:
            stack = builder.AddNamedSystem("pd_inputs", Multiplexer([12, 12]))
            gain = np.hstack([Kp, Kd, -Kp, -Kd])
            builder.Connect(desired, stack.get_input_port(0))
        pd = builder.AddNamedSystem("joint_pd", MatrixGain(gain))
        effort = np.array(UR5E_EFFORT_LIMITS)
        limit = builder.AddNamedSystem("effort_limit", Saturation(-effort, effort))
        builder.Connect(plant.get_state_output_port(arm), stack.get_input_port(1))
        builder.Connect(stack.get_output_port(), pd.get_input_port())
        builder.Connect(pd.get_output_port(), limit.get_input_port())
        builder.Connect(limit.get_output_port(), plant.get_actuation_input_port(arm))
        return servoj

    # ------------------------------------------------------------------ runs
    def set_apple_rest_pose(self, root_context, X_WT_rest) -> None:
        """Place the pendulum so that ``target`` is at ``X_WT_rest`` (RigidTransform or (6,)) at zero angle."""
        if not isinstance(X_WT_rest, RigidTransform):
            X_WT_rest = to_rigid_transform(X_WT_rest)
        plant_context = self.plant.GetMyMutableContextFromRoot(root_context)
        self._rest_frame.SetPoseInParentFrame(plant_context, X_WT_rest @ self._X_target_base)

    def reset(self, root_context, run: Run, oscillation: dict) -> None:
        """Write the run: the apple's rest pose ``oscillation["x_WT_default"]`` (a parameter
        of the plant) and its release at rest from ``run.release_angle`` (rad) at
        ``run.release_phase``, the pendulum's joint state (the plant has no initialization
        events of its own). The oscillation's axis and amplitude are ignored: the pendulum
        is the oscillation. The rest is the default Context's: the arm at the start joints ``q0`` at rest
        (the plant's default positions), the servoJ filter there, the cup ambient and not
        grasped, the grasp clock at zero; the IK starts at the arm's positions by its
        initialization event."""
        angle = float(run.release_angle)
        if not (np.isfinite(angle) and abs(angle) < np.pi / 2):
            raise ValueError(f"release_angle must be a finite angle in (-pi/2, pi/2) rad, got {run.release_angle}")
        if self.sinusoid:
            self.apple.set_oscillation(self.apple.GetMyMutableContextFromRoot(root_context), **oscillation)
            self.set_apple_rest_pose(root_context, _PARKED)
            return
        # The tracked frame at the goal: the apple's surface point depth further out.
        self.set_apple_rest_pose(
            root_context, to_rigid_transform(oscillation["x_WT_default"]) @ RigidTransform([0.0, self._depth, 0.0])
        )
        pc = self.plant.GetMyMutableContextFromRoot(root_context)
        # A swing of amplitude `angle` caught at `release_phase`: theta = A cos(phase),
        # theta_dot = -A w sin(phase) with the small-angle pendulum frequency w.
        phase = float(run.release_phase)
        w = float(
            np.sqrt(
                9.81
                * M.APPLE_MASS
                * M.APPLE_ROD_LENGTH
                / (M.APPLE_MASS * M.APPLE_ROD_LENGTH**2 + 0.4 * M.APPLE_MASS * M.APPLE_RADIUS**2)
            )
        )
        theta, theta_dot = angle * np.cos(phase), -angle * w * np.sin(phase)
        if self._universal:  # (about X_T, about Y_T): the release swings along X_T only
            self._pivot.set_angles(pc, [0.0, theta])
            self._pivot.set_angular_rates(pc, [0.0, theta_dot])
        else:
            self._pivot.set_angle(pc, theta)
            self._pivot.set_angular_rate(pc, theta_dot)

    def run_metrics(self, root_context) -> dict:
        """The bellows cup's contact book (:data:`~drake_duallqr.cup.bellows_cup.BOOK`
        without its first four, working entries): ``contacts``, ``bounces``,
        ``longest_contact_s``, ``contact_time_s``; empty for the rigid cup."""
        if self.bellows is None:
            return {}
        book = self.cup.book(self.cup.GetMyContextFromRoot(root_context))
        if book["in_contact"]:  # the run ended during a contact: count it to the end
            extra = root_context.get_time() - book["t_contact_start"]
            book["longest_contact_s"] = max(book["longest_contact_s"], extra)
            book["contact_time_s"] += extra
        return {
            "contacts": int(book["contacts"]),
            "bounces": int(book["bounces"]),
            "longest_contact_s": book["longest_contact_s"],
            "contact_time_s": book["contact_time_s"],
        }

    def grasp_time(self, root_context) -> float | None:
        """Time of the grasp (s, to within one plant step), or None before it."""
        if self.grasped.Eval(self.cup.GetMyContextFromRoot(root_context))[0] < 0.5:
            return None
        return self._clock_value(root_context)

    def _clock_value(self, root_context) -> float:
        return self.grasp_clock.GetMyContextFromRoot(root_context).get_discrete_state_vector().GetAtIndex(0)

    def monitor(self, root_context) -> EventStatus:
        """The scene's simulator monitor: terminate ``GRASP_HOLD_S`` after the grasp.

        Called after every step, so it reads only the clock: ungrasped, the clock keeps up
        with the time (``t - c = 0`` after each step); grasped, it stops at the grasp time.
        """
        t_since = root_context.get_time() - self._clock_value(root_context)
        if t_since >= GRASP_HOLD_S - 1e-9:
            return EventStatus.ReachedTermination(self.cup, f"grasped at t = {root_context.get_time() - t_since:.4f} s")
        return EventStatus.Succeeded()
