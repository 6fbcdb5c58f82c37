"""The builder functions a :class:`~drake_duallqr.rig.Rig` wires its Diagram with,
around a scene's exported ports: the measured target (latency, predictor), the task
frames, the controller of the scenario, PoseCommand, the loggers and the GMR reference.
Each adds its systems to a DiagramBuilder and returns what it adds."""

from __future__ import annotations

import numpy as np
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from drake_duallqr.control.lqr import finite_horizon_lqr
from drake_duallqr.learning.tpgmm import TPGMM
from drake_duallqr.poses import compose_pose
from drake_duallqr.scenario import KinematicArm, Scenario
from drake_duallqr.scenes import Scene
from drake_duallqr.scenes.grasp import GraspScene
from drake_duallqr.scenes.kinematic import KinematicScene
from drake_duallqr.systems.combiner import PrecisionWeightedCombiner
from drake_duallqr.systems.frame_lqr import FrameLqrController
from drake_duallqr.systems.gmr_source import GmrTrajectorySource
from drake_duallqr.systems.inf_lqr import InfLqrController
from drake_duallqr.systems.latency import add_pose_delay
from drake_duallqr.systems.moving_frame_dual import MovingFrameDualLqrController
from drake_duallqr.systems.pose_command import PoseCommand
from drake_duallqr.systems.target_predictor import TargetPredictor

__all__ = [
    "make_scene",
    "leaf_systems",
    "add_target_measurement",
    "add_task_frames",
    "frame_lqr_gains",
    "add_controllers",
    "add_pose_command",
    "add_loggers",
    "add_reference",
]


def make_scene(scenario: Scenario) -> Scene:
    """The scene of the scenario's arm: kinematic (the paper's) or the servo arm's."""
    return KinematicScene(scenario) if isinstance(scenario.arm, KinematicArm) else GraspScene(scenario)


def leaf_systems(diagram) -> list:
    """The leaf systems of ``diagram`` and of the Diagrams inside it, depth first."""
    out = []
    for system in diagram.GetSystems():
        out.extend(leaf_systems(system) if hasattr(system, "GetSystems") else [system])
    return out


def add_target_measurement(builder, scenario: Scenario, x_WT):
    """The target pose as the controllers see it: the true ``x_WT``, delayed by the
    scenario's latency (a PoseDelay), then predicted (a TargetPredictor) if asked.

    Returns ``(delay or None, predictor or None, x_WT_measured port, x_WT for the controllers)``."""
    if scenario.latency is None:
        return None, None, x_WT, x_WT
    lat = scenario.latency
    delay = add_pose_delay(builder, lat.delay_s, lat.period_s, name="target_delay")
    builder.Connect(x_WT, delay.get_input_port())
    x_WT_meas = delay.get_output_port()
    p = scenario.predictor
    if p is None:
        return delay, None, x_WT_meas, x_WT_meas
    dt = 1.0 / scenario.control_rate_hz
    predictor = builder.AddNamedSystem(
        "target_predictor",
        TargetPredictor(
            lat.delay_s + p.extra_periods * dt, dt, frequency_bounds=(p.min_frequency, min(p.max_frequency, 1.2 / dt))
        ),
    )
    builder.Connect(x_WT_meas, predictor.get_x_WT_measured_input_port())
    return delay, predictor, x_WT_meas, predictor.get_x_WT_predicted_output_port()


def add_task_frames(builder, x_WS, x_WT, extra_frames) -> list:
    """Task frames as ``[(index j, pose port, name)]``: start ``S`` (fixed, a
    ConstantVectorSource at ``x_WS``), target ``T`` (the port ``x_WT``), and one fixed
    ``F<j>`` per extra frame (poses in the start frame), j >= 2."""
    start = builder.AddNamedSystem("start_frame", ConstantVectorSource(x_WS))
    frames = [(0, start.get_output_port(), "S"), (1, x_WT, "T")]
    for j, x_SF in enumerate(extra_frames, start=2):
        src = builder.AddNamedSystem(
            f"frame_{j}", ConstantVectorSource(compose_pose(x_WS, np.asarray(x_SF, dtype=float)))
        )
        frames.append((j, src.get_output_port(), f"F{j}"))
    return frames


def frame_lqr_gains(model: TPGMM, j: int, n_control: int, scenario: Scenario):
    """Finite-horizon LQR of task frame ``j`` over ``n_control`` steps (precomputed), on
    the GMR of the scenario's ``gmr_covariance`` convention."""
    t = np.linspace(0.0, 100.0, n_control)
    mu, sigma = model.frame_trajectory(j, t, covariance=scenario.conventions.gmr_covariance)
    return finite_horizon_lqr(mu, sigma, 1.0 / scenario.control_rate_hz, scenario.rho)


def add_controllers(builder, scenario: Scenario, model: TPGMM, n_control: int, task_frames: list, x_WE):
    """The scenario's controller; returns its command port ``u_W`` (6).

    ``inf``: one InfLqrController over every frame. ``dual``: a FrameLqrController per
    frame into a PrecisionWeightedCombiner, or with ``dual_end_state=moving_frame`` one
    MovingFrameDualLqrController (it fits the run's gains from the target at its
    initialization). ``single``: the target frame's alone. Every one
    takes the scenario's frame transform, GMR covariance and time index conventions;
    InfLQR its ``inf_frame`` too (the world, or the authors' start frame)."""
    s, conv = scenario, scenario.conventions
    opts = {"transform": conv.frame_transform, "time_index": conv.time_index_rule}
    (_, x_WS, _), (_, x_WT, _) = task_frames[:2]
    if s.controller == "inf":
        names = [name for _, _, name in task_frames]
        ctrl = builder.AddNamedSystem(
            "inf_lqr",
            InfLqrController(
                model,
                s.control_rate_hz,
                n_control,
                s.rho,
                frame_names=names,
                covariance=conv.gmr_covariance,
                frame=conv.inf_frame,
                **opts,
            ),
        )
        builder.Connect(x_WE, ctrl.get_x_WE_input_port())
        for j, port, _ in task_frames:
            builder.Connect(port, ctrl.get_x_WF_input_port(j))
        return ctrl.get_u_W_output_port()
    if s.controller == "dual" and conv.dual_end_state == "moving_frame":
        ctrl = builder.AddNamedSystem(
            "dual_moving_frame",
            MovingFrameDualLqrController(
                model, s.control_rate_hz, n_control, s.rho, covariance=conv.gmr_covariance, **opts
            ),
        )
        builder.Connect(x_WE, ctrl.get_x_WE_input_port())
        builder.Connect(x_WS, ctrl.get_x_WS_input_port())
        builder.Connect(x_WT, ctrl.get_x_WT_input_port())
        return ctrl.get_u_W_output_port()
    lqrs = []
    for j, port, name in task_frames[1:2] if s.controller == "single" else task_frames:
        c = builder.AddNamedSystem(
            f"lqr_{name}", FrameLqrController(frame_lqr_gains(model, j, n_control, s), s.control_rate_hz, name, **opts)
        )
        builder.Connect(x_WE, c.get_x_WE_input_port())
        builder.Connect(port, c.get_x_WF_input_port())
        lqrs.append(c)
    if len(lqrs) == 1:
        return lqrs[0].get_u_W_output_port()
    comb = builder.AddNamedSystem("combiner", PrecisionWeightedCombiner(len(lqrs)))
    for j, c in enumerate(lqrs):
        builder.Connect(c.get_u_W_output_port(), comb.get_u_input_port(j))
        builder.Connect(c.get_d_W_output_port(), comb.get_d_input_port(j))
    return comb.get_u_W_output_port()


def add_pose_command(builder, scenario: Scenario, x_WE, u_W, X_WE_desired, initial_pose=(0.0,) * 6) -> PoseCommand:
    """PoseCommand (``x + dt u``, the arm's hold) from ``x_WE`` and ``u_W`` into the scene's
    ``X_WE_desired`` input, holding ``initial_pose`` (its default parameter) until the first
    control instant."""
    cmd = builder.AddNamedSystem(
        "pose_command",
        PoseCommand(scenario.control_rate_hz, scenario.compute_delay_s, scenario.arm.hold, initial_pose),
    )
    builder.Connect(x_WE, cmd.get_x_WE_input_port())
    builder.Connect(u_W, cmd.get_u_W_input_port())
    builder.Connect(cmd.get_X_WE_desired_output_port(), X_WE_desired)
    return cmd


def add_loggers(builder, period_s: float, ports: dict) -> dict:
    """``LogVectorOutput`` every ``period_s`` on each port of ``{name: port}``, each sink
    named ``log_<name>``; returns ``{name: sink}``."""
    logs = {}
    for name, port in ports.items():
        logs[name] = sink = LogVectorOutput(port, builder, period_s)
        sink.set_name(f"log_{name}")
    return logs


def add_reference(builder, scenario: Scenario, model: TPGMM, n_control: int, task_frames: list):
    """GmrTrajectorySource over the task frames (the scenario's conventions); returns its
    ``{mu_W_S, mu_W_T}`` ports."""
    names = [name for _, _, name in task_frames]
    c = scenario.conventions
    ref = builder.AddNamedSystem(
        "gmr_reference",
        GmrTrajectorySource(
            model,
            scenario.control_rate_hz,
            n_control,
            frame_names=names,
            transform=c.frame_transform,
            covariance=c.gmr_covariance,
            time_index=c.time_index_rule,
        ),
    )
    for j, port, _ in task_frames:
        builder.Connect(port, ref.get_x_WF_input_port(j))
    return {f"mu_W_{name}": ref.get_mu_W_F_output_port(j) for j, name in enumerate(("S", "T"))}
