"""Meshcat: the arm and the apple in a browser, live or as a self-contained replay.

The scene (:func:`add_scene_visualizer`) is the arm, the apple with its target frame's
triad, a floor at the arm's base and, for the pendulum apple, its rod; after a run
:func:`draw_tool_path` adds the tool's path. Each has a colour of its own (the
``*_RGBA`` constants), which the screenshot tests look for.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydrake.geometry import (
    Box,
    Cylinder,
    Meshcat,
    MeshcatParams,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    Role,
    SceneGraph,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from drake_duallqr import models as M
from drake_duallqr._atomic import atomic_path
from drake_duallqr.protocol import CENTRAL_GOAL, START_Q
from drake_duallqr.systems.scene_positions import ScenePositions
from drake_duallqr.ur5e.plant import add_ur5e, arm_plant, goal_world_pose, tool_frame

__all__ = [
    "make_meshcat",
    "add_scene_visualizer",
    "draw_tool_path",
    "show_run",
    "pivot_positions",
    "frame_camera",
    "write_replay",
    "write_log_replay",
    "FLOOR_RGBA",
    "ROD_RGBA",
    "TOOL_PATH_RGBA",
    "TOOL_PATH",
]

#: The camera looks at the scene from the front-left, above the table (a direction in W).
VIEW_DIRECTION = np.array([1.05, -1.2, 0.65]) / np.linalg.norm([1.05, -1.2, 0.65])
#: Meshcat's default perspective camera: vertical field of view (deg); the width-to-height
#: ratio of the view a replay is framed for (a 4:3 window; wider ones show more).
CAMERA_FOV_DEG = 75.0
ASPECT = 4.0 / 3.0

#: The floor: a thin grass-green box whose top is the UR5e base's plane (z = 0 in W;
#: 5 mm below it, so Meshcat's grid at z = 0 stays visible), 2 m square.
FLOOR_RGBA = (0.30, 0.55, 0.20, 1.0)
FLOOR_SIZE = (2.0, 2.0, 0.02)
FLOOR_TOP_Z = -0.005
#: The pendulum apple's rod, from the apple's top to the pivot (yellow, thicker than
#: the grasp scene's 1.5 mm one so that it shows at a replay's distance), and its pivot.
ROD_RGBA = (0.95, 0.80, 0.10, 1.0)
ROD_RADIUS = 0.004
#: The tool's path after a run (Meshcat.SetLine at :data:`TOOL_PATH`), magenta.
TOOL_PATH_RGBA = (1.0, 0.0, 1.0, 1.0)
TOOL_PATH = "/duallqr/tool_path"
#: The target frame T's triad (x red, y green, z blue), on the apple.
TRIAD_LENGTH_M, TRIAD_RADIUS_M = 0.08, 0.003


def make_meshcat(port: int | None = None) -> Meshcat:
    """A Meshcat server on localhost (port None: the first free one from 7000)."""
    params = MeshcatParams()
    params.host = "localhost"
    if port is not None:
        params.port = port
    return Meshcat(params)


def add_scene_visualizer(
    builder,
    meshcat: Meshcat,
    q_port,
    x_WT_port,
    publish_period: float = 1.0 / 30.0,
    rod: bool = False,
    target_depth_m: float = 0.0,
    base_pose=None,
    q0=None,
):
    """Add a geometry-only scene (arm + free apple + floor) driven by ``q`` and ``x_WT``.

    The scene plant is never simulated: its positions come from the arm's joint
    positions and the target pose, through ``MultibodyPositionToGeometryPose``. It has
    the floor (:data:`FLOOR_RGBA`) and the triad of the target frame T. ``rod``: the
    apple hangs on the pendulum (the grasp preset): its rod (:data:`ROD_RGBA`) runs from
    the apple's top to the pivot along the apple's +Z, rigid with the apple as on the
    pendulum, so it swings with it; ``target_depth_m``: the pendulum's
    ``target_depth_m`` (``x_WT`` is then that far inside the apple along -Y_T).
    Returns (visualizer, scene plant); keep the plant alive as long as the Diagram.
    """
    # (named apart from the grasp scene's own SceneGraph, "scene_graph")
    scene_graph = builder.AddNamedSystem("visual_scene_graph", SceneGraph())
    plant = MultibodyPlant(0.0)
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    add_ur5e(plant, base_pose=base_pose)
    apple = M.add_free_apple(plant)
    _add_floor(plant)
    if rod:
        _add_rod(plant, plant.GetBodyByName("apple", apple))
    plant.Finalize()
    target = M.target_frame(plant, apple)
    X_AT = target.GetFixedPoseInBodyFrame() @ RigidTransform([0.0, -float(target_depth_m), 0.0])
    X_TApple = X_AT.inverse()
    from pydrake.visualization import AddFrameTriadIllustration

    AddFrameTriadIllustration(
        scene_graph=scene_graph,
        plant=plant,
        frame=target,
        name="target_triad",
        length=TRIAD_LENGTH_M,
        radius=TRIAD_RADIUS_M,
        opacity=1.0,
        X_FT=RigidTransform([0.0, -float(target_depth_m), 0.0]),
    )
    positions = builder.AddNamedSystem("scene_positions", ScenePositions(X_TApple))
    builder.Connect(q_port, positions.get_q_input_port())
    builder.Connect(x_WT_port, positions.get_x_WT_input_port())
    to_pose = builder.AddNamedSystem(
        "scene_to_pose", MultibodyPositionToGeometryPose(plant, input_multibody_state=False)
    )
    builder.Connect(positions.get_output_port(), to_pose.get_input_port())
    builder.Connect(to_pose.get_output_port(), scene_graph.get_source_pose_port(plant.get_source_id()))
    # Frame the arm at the start and the apple on the central goal (a run can refine it).
    frame_camera(meshcat, plant, q0, x_WT=goal_world_pose(CENTRAL_GOAL, q0, base_pose)[None])
    params = MeshcatVisualizerParams()
    params.publish_period = publish_period
    params.role = Role.kIllustration
    return MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params), plant


def _add_floor(plant) -> None:
    """The floor under the arm: :data:`FLOOR_SIZE`, its top at :data:`FLOOR_TOP_Z`."""
    X_WF = RigidTransform([0.0, 0.0, FLOOR_TOP_Z - FLOOR_SIZE[2] / 2.0])
    plant.RegisterVisualGeometry(plant.world_body(), X_WF, Box(*FLOOR_SIZE), "floor", np.array(FLOOR_RGBA))


def _add_rod(plant, apple_body) -> None:
    """The pendulum's rod on the free apple (origin at its centre): from the apple's top
    (z = r) to the pivot (z = L) along +Z, as ``apple_pendulum.sdf``'s, and a ball at
    the pivot (a ball: it looks the same however the apple turns)."""
    r, L = M.APPLE_RADIUS, M.APPLE_ROD_LENGTH
    rgba = np.array(ROD_RGBA)
    plant.RegisterVisualGeometry(
        apple_body, RigidTransform([0.0, 0.0, (L + r) / 2.0]), Cylinder(ROD_RADIUS, L - r), "rod", rgba
    )
    plant.RegisterVisualGeometry(apple_body, RigidTransform([0.0, 0.0, L]), Sphere(0.012), "pivot", rgba)


def draw_tool_path(meshcat: Meshcat, x_WE, path: str = TOOL_PATH) -> None:
    """The tool's path (``x_WE`` (n, 6), NaN rows skipped) as a :data:`TOOL_PATH_RGBA`
    line at ``path`` (fewer than 2 points: the path is removed). WebGL draws lines one
    pixel wide whatever width is asked for."""
    p = np.atleast_2d(np.asarray(x_WE, dtype=float))[:, :3]
    p = p[np.all(np.isfinite(p), axis=1)]
    if len(p) < 2:
        meshcat.Delete(path)
        return
    meshcat.SetLine(path, np.asfortranarray(p.T), 3.0, Rgba(*TOOL_PATH_RGBA))


def pivot_positions(x_WT, target_depth_m: float = 0.0) -> np.ndarray:
    """The pendulum's pivot in W (n, 3) for target poses ``x_WT`` (n, 6): the top of the
    rod :func:`add_scene_visualizer` draws, ``(0, -r + depth, L)`` in the target frame."""
    from drake_duallqr.poses import compose_pose

    x_WT = np.atleast_2d(np.asarray(x_WT, dtype=float))
    x_TP = np.array([0.0, -M.APPLE_RADIUS + float(target_depth_m), M.APPLE_ROD_LENGTH, 0.0, 0.0, 0.0])
    return compose_pose(x_WT, np.broadcast_to(x_TP, x_WT.shape))[:, :3]


def show_run(meshcat: Meshcat, result, frame: bool = True) -> None:
    """After a run (a :class:`~drake_duallqr.run_result.RunResult`): its tool path drawn
    and, with ``frame``, the camera on the arm, both paths and (the pendulum apple) its
    pivot."""
    draw_tool_path(meshcat, result.x_WE)
    if frame:
        target = result.scenario.target
        depth = getattr(target, "target_depth_m", None)  # a Pendulum's
        known = result.x_WT[np.all(np.isfinite(result.x_WT), axis=1)]
        pivot = pivot_positions(known, depth) if depth is not None and len(known) else None
        q0 = getattr(result.scenario, "start_q", None)  # (a scenario of your own cell's)
        plant = arm_plant(base_pose=getattr(result.scenario, "base_pose", None))
        frame_camera(meshcat, plant, q0, x_WE=result.x_WE, x_WT=result.x_WT, p_W=pivot)


def frame_camera(meshcat: Meshcat, plant=None, q=None, x_WE=None, x_WT=None, margin: float = 1.15, p_W=None) -> tuple:
    """Point the camera (from :data:`VIEW_DIRECTION`) at the arm and the apple, close
    enough that they fill the view: the bounding sphere of the arm's link origins at the
    joints ``q`` ((n, 6); default START_Q), the tool path ``x_WE`` and the apple path
    ``x_WT`` ((n, 6) each, NaN rows ignored) and any other points ``p_W`` ((n, 3)), padded by the apple's radius, fit both
    fields of view of a :data:`ASPECT` window with ``margin``. ``plant``: a finalised plant with the ``ur5e`` model
    (the scene plant of :func:`add_scene_visualizer`; None: the arm-only plant at the world's origin). Returns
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
    if p_W is not None:
        points.append(np.atleast_2d(np.asarray(p_W, dtype=float)))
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
    linearly (angles unwrapped first); samples with a non-finite value are skipped. The
    tool's path is drawn from ``q`` (the scene plant's forward kinematics)."""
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
    context = plant.CreateDefaultContext()
    arm, tool = plant.GetModelInstanceByName("ur5e"), tool_frame(plant)
    x_WE = []
    for qi in q:
        plant.SetPositions(context, arm, qi)
        x_WE.append(np.r_[tool.CalcPoseInWorld(context).translation(), np.zeros(3)])
    draw_tool_path(meshcat, x_WE)
    frame_camera(meshcat, plant, q, None, x_WT)
    return write_replay(meshcat, path)
