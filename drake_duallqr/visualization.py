"""Meshcat: the arm and the apple in a browser, live or as a self-contained replay."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams, MeshcatVisualizer, MeshcatVisualizerParams, Role, SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from drake_duallqr import models as M
from drake_duallqr._atomic import atomic_path
from drake_duallqr.protocol import CENTRAL_GOAL, START_Q
from drake_duallqr.systems.scene_positions import ScenePositions
from drake_duallqr.ur5e.plant import add_ur5e, arm_plant, goal_world_pose

__all__ = ["make_meshcat", "add_scene_visualizer", "frame_camera", "write_replay", "write_log_replay"]

#: The camera looks at the scene from the front-left, above the table (a direction in W).
VIEW_DIRECTION = np.array([1.05, -1.2, 0.65]) / np.linalg.norm([1.05, -1.2, 0.65])
#: Meshcat's default perspective camera: vertical field of view (deg); the width-to-height
#: ratio of the view a replay is framed for (a 4:3 window; wider ones show more).
CAMERA_FOV_DEG = 75.0
ASPECT = 4.0 / 3.0


def make_meshcat(port: int | None = None) -> Meshcat:
    """A Meshcat server on localhost (port None: the first free one from 7000)."""
    params = MeshcatParams()
    params.host = "localhost"
    if port is not None:
        params.port = port
    return Meshcat(params)


def add_scene_visualizer(builder, meshcat: Meshcat, q_port, x_WT_port, publish_period: float = 1.0 / 30.0):
    """Add a geometry-only scene (arm + free apple) driven by ``q`` and ``x_WT``.

    The scene plant is never simulated: its positions come from the arm's joint
    positions and the target pose, through ``MultibodyPositionToGeometryPose``.
    Returns (visualizer, scene plant); keep the plant alive as long as the Diagram.
    """
    # (named apart from the grasp scene's own SceneGraph, "scene_graph")
    scene_graph = builder.AddNamedSystem("visual_scene_graph", SceneGraph())
    plant = MultibodyPlant(0.0)
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    add_ur5e(plant)
    apple = M.add_free_apple(plant)
    plant.Finalize()
    X_TApple = M.target_frame(plant, apple).GetFixedPoseInBodyFrame().inverse()
    positions = builder.AddNamedSystem("scene_positions", ScenePositions(X_TApple))
    builder.Connect(q_port, positions.get_q_input_port())
    builder.Connect(x_WT_port, positions.get_x_WT_input_port())
    to_pose = builder.AddNamedSystem(
        "scene_to_pose", MultibodyPositionToGeometryPose(plant, input_multibody_state=False)
    )
    builder.Connect(positions.get_output_port(), to_pose.get_input_port())
    builder.Connect(to_pose.get_output_port(), scene_graph.get_source_pose_port(plant.get_source_id()))
    # Frame the arm at the start and the apple on the central goal (a run can refine it).
    frame_camera(meshcat, plant, x_WT=goal_world_pose(CENTRAL_GOAL)[None])
    params = MeshcatVisualizerParams()
    params.publish_period = publish_period
    params.role = Role.kIllustration
    return MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params), plant


def frame_camera(meshcat: Meshcat, plant=None, q=None, x_WE=None, x_WT=None, margin: float = 1.15) -> tuple:
    """Point the camera (from :data:`VIEW_DIRECTION`) at the arm and the apple, close
    enough that they fill the view: the bounding sphere of the arm's link origins at the
    joints ``q`` ((n, 6); default START_Q), the tool path ``x_WE`` and the apple path
    ``x_WT`` ((n, 6) each, NaN rows ignored), padded by the apple's radius, fit both
    fields of view of a :data:`ASPECT` window with ``margin``. ``plant``: a finalised plant with the ``ur5e`` model
    (the scene plant of :func:`add_scene_visualizer`; None: one is made). Returns
    ``(camera, target)`` in the world, (3,) each."""
    if plant is None:
        plant = arm_plant()
    points = [np.zeros((1, 3))]
    context = plant.CreateDefaultContext()
    arm = plant.GetModelInstanceByName("ur5e")
    bodies = [plant.get_body(i) for i in plant.GetBodyIndices(arm)]
    q = np.atleast_2d(START_Q if q is None else np.asarray(q, dtype=float))
    for qi in q[:: max(1, len(q) // 20)]:  # 20 configurations are plenty for a bound
        if np.all(np.isfinite(qi)):
            plant.SetPositions(context, arm, qi)
            points.append(np.array([plant.EvalBodyPoseInWorld(context, b).translation() for b in bodies]))
    for x in (x_WE, x_WT):
        if x is not None:
            p = np.atleast_2d(np.asarray(x, dtype=float))[:, :3]
            points.append(p[np.all(np.isfinite(p), axis=1)])
    p = np.vstack(points)
    target = 0.5 * (p.min(axis=0) + p.max(axis=0))
    # In the camera's axes (right, up, towards the camera), each point needs the camera at
    # least this far along the view direction to be inside both fields of view.
    right = np.cross(-VIEW_DIRECTION, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -VIEW_DIRECTION)
    rel = p - target
    tan_v = np.tan(np.radians(CAMERA_FOV_DEG) / 2.0)
    tan_h = tan_v * ASPECT
    pad = M.APPLE_RADIUS  # link origins and the apple centre: pad by a body's size
    need = rel @ VIEW_DIRECTION + np.maximum((np.abs(rel @ right) + pad) / tan_h, (np.abs(rel @ up) + pad) / tan_v)
    camera = target + margin * float(need.max()) * VIEW_DIRECTION
    meshcat.SetCameraPose(camera, target)
    return camera, target


def write_replay(meshcat: Meshcat, path) -> Path:
    """Write the Meshcat scene and its recorded animation as one self-contained HTML."""
    path = Path(path)
    html = meshcat.StaticHtml()
    with atomic_path(path) as tmp:
        tmp.write_text(html)
    return path


def write_log_replay(path, t, q, x_WT, meshcat: Meshcat | None = None) -> Path:
    """The self-contained Meshcat replay of a logged run (a robot's, or any 30 Hz log):
    joints ``q`` (n, 6) and the apple ``x_WT`` (n, 6) at times ``t`` (n,), interpolated
    linearly (angles unwrapped first); samples with a non-finite value are skipped."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    from drake_duallqr.poses import unwrap_pose_angles

    t, q, x_WT = np.asarray(t, dtype=float), np.asarray(q, dtype=float), np.asarray(x_WT, dtype=float)
    ok = np.isfinite(t) & np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(x_WT), axis=1)
    t, q, x_WT = t[ok], q[ok], unwrap_pose_angles(x_WT[ok])
    if len(t) < 2 or np.any(np.diff(t) <= 0):
        raise ValueError(f"a replay needs at least 2 samples at increasing times, got {len(t)} usable samples")
    meshcat = meshcat if meshcat is not None else make_meshcat()
    builder = DiagramBuilder()
    q_src = builder.AddNamedSystem("q_log", TrajectorySource(PiecewisePolynomial.FirstOrderHold(t - t[0], q.T)))
    x_src = builder.AddNamedSystem("x_WT_log", TrajectorySource(PiecewisePolynomial.FirstOrderHold(t - t[0], x_WT.T)))
    visualizer, plant = add_scene_visualizer(builder, meshcat, q_src.get_output_port(), x_src.get_output_port())
    simulator = Simulator(builder.Build())
    visualizer.StartRecording()
    simulator.AdvanceTo(t[-1] - t[0])
    visualizer.StopRecording()
    visualizer.PublishRecording()
    frame_camera(meshcat, plant, q, None, x_WT)
    return write_replay(meshcat, path)
