"""Builds the Drake Diagram of one :class:`~drake_duallqr.scenario.Scenario` and runs it,
many times, by resetting its Context.

The scene (:mod:`drake_duallqr.scenes`) is the arm and the target, one Diagram with
exported ports; :mod:`drake_duallqr.wiring`'s builder functions add what sits between
them: the measurement latency and predictor, the task frames, the controllers, the pose
command and the loggers. :class:`Rig` builds once; :meth:`Rig.run` resets and
runs one :class:`~drake_duallqr.scenario.Run` into a :class:`RunResult`.

A *rig*, not a station: in Drake's vocabulary (``examples/hardware_sim``, the manipulation
course's ``MakeHardwareStation``) the station is the Diagram of the robot and its world,
the same simulated or on hardware; here that is the scene, whose Diagram is named
``station``. The rig is what is built around it and runs it.
"""

from __future__ import annotations

import math
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_duallqr import reach
from drake_duallqr.control.timing import oscillation_phase
from drake_duallqr.conventions import shipped_model_path
from drake_duallqr.learning.tpgmm import TPGMM, load_model
from drake_duallqr.limits import MAX_CONTROL_STEPS
from drake_duallqr.metrics import compute_metrics
from drake_duallqr.poses import compose_pose, relative_pose
from drake_duallqr.run_result import STUCK_POSITION_M, RunResult, settled_samples
from drake_duallqr.scenario import Pendulum, Run, Scenario, goal_pose, resolve_amplitude
from drake_duallqr.scenes import Scene
from drake_duallqr.systems.oscillating_apple import oscillating_pose
from drake_duallqr.ur5e.plant import start_tool_pose
from drake_duallqr.visualization import add_scene_visualizer
from drake_duallqr.wiring import (
    add_controllers,
    add_loggers,
    add_pose_command,
    add_reference,
    add_target_measurement,
    add_task_frames,
    leaf_systems,
    make_scene,
)

__all__ = [
    "RunResult",
    "Rig",
    "check_rig",
    "check_reachable",
    "start_frame",
    "run_oscillation",
    "run_phase",
    "run_key",
    "STUCK_POSITION_M",
]


# ------------------------------------------------------------------------- station
def check_rig(scenario: Scenario, model: TPGMM):
    """What :class:`Rig` refuses before building, without building: the model's
    frames against the scenario's, and the run's length. Returns ``(duration_s, n_control)``."""
    if model.n_frames != 2 + len(scenario.extra_frames):
        raise ValueError(
            f"the model has {model.n_frames} task frames; the scenario gives 2 + {len(scenario.extra_frames)} extra"
        )
    duration = model.n_steps / model.rate_hz
    n_control = int(round(duration * scenario.control_rate_hz))
    if n_control > MAX_CONTROL_STEPS:
        raise ValueError(
            f"{duration:g} s at {scenario.control_rate_hz:g} Hz is {n_control} control steps; at most {MAX_CONTROL_STEPS} (limits.MAX_CONTROL_STEPS)"
        )
    return duration, n_control


def run_key(scenario: Scenario, run: Run) -> str:
    """``controller|rho|axis|level|goal`` (the sweep's run id without its preset): seeds the random phase."""
    level = run.amplitude if isinstance(run.amplitude, str) else f"{float(run.amplitude):g}"
    goal = run.goal if isinstance(run.goal, str) else ",".join(f"{float(v):g}" for v in run.goal)
    return f"{scenario.controller}|{scenario.rho:+.2f}|{run.axis}|{level}|{goal}"


def run_phase(scenario: Scenario, run: Run) -> float:
    """The phase at t = 0 (rad): the run's, or ``timing.oscillation_phase(run_key)`` (random-phase convention)."""
    if scenario.conventions.phase == "zero":
        return run.phase
    if run.phase != 0.0:
        raise ValueError(
            f"the random-phase convention draws the phase from the run id; the run's own phase must be 0, got {run.phase}"
        )
    return oscillation_phase(run_key(scenario, run), "random")


def run_oscillation(scenario: Scenario, run: Run, x_WS) -> dict:
    """Validated keyword arguments of OscillatingApple.set_oscillation for a run."""
    if not (math.isfinite(run.frequency) and 0.0 <= run.frequency <= 20.0):
        raise ValueError(f"frequency must be in [0, 20] rad/s, got {run.frequency}")
    return dict(
        x_WT_default=compose_pose(x_WS, goal_pose(run.goal)),
        axis=run.axis,
        amplitude=resolve_amplitude(run.axis, run.amplitude),
        frequency=run.frequency,
        phase=run_phase(scenario, run),
        decay_tau=run.decay_tau,
        axis2=None if run.axis2 == "none" else run.axis2,
        amplitude2=resolve_amplitude(run.axis2, run.amplitude2),
    )


def start_frame(scenario: Scenario) -> np.ndarray:
    """``x_WS`` (6,): the tool pose at the scenario's start joints (``start_q``, default
    the paper's) with the base where ``base_pose`` puts it; refuses, with the reason, a
    start whose tool is below the floor (z < 0 in the world, the floor the replays draw)."""
    x_WS = start_tool_pose(scenario.start_q, scenario.base_pose)
    if x_WS[2] < 0.0:
        where = "start_q " + _numbers(scenario.start_joints())
        if scenario.base_pose is not None:
            where += " with base_pose " + _numbers(scenario.base_pose)
        raise ValueError(f"{where} puts the tool below the floor: z = {x_WS[2]:.3f} m in the world (must be >= 0)")
    return x_WS


def _numbers(values) -> str:
    return "[" + ", ".join(f"{float(v):.4g}" for v in values) + "]"


def check_reachable(scenario: Scenario, run: Run, x_WS=None) -> None:
    """Refuse, with the reason, a run whose target leaves the UR5e's reach, before any
    Rig is built: the rest pose and eight poses over the first (largest) oscillation
    period, solved from the scenario's start joints with its base pose. ``x_WS``: the
    start tool pose (default :func:`start_frame`, which also refuses a start below the floor)."""
    osc = run_oscillation(scenario, run, start_frame(scenario) if x_WS is None else x_WS)
    period = 2.0 * math.pi / osc["frequency"] if osc["frequency"] > 0 else 0.0
    t = np.linspace(0.0, period, 8, endpoint=False)
    poses = np.vstack([osc["x_WT_default"], oscillating_pose(t, **osc)])
    labels = ["the goal"] + [f"the oscillating target at t = {ti:.2f} s" for ti in t]
    try:
        reach.check_reachable(poses, labels, scenario.start_q, scenario.base_pose)
    except ValueError as exc:
        cell = [
            f"{n} {_numbers(v)}"
            for n, v in (("start_q", scenario.start_q), ("base_pose", scenario.base_pose))
            if v is not None
        ]
        if not cell:
            raise
        raise ValueError(f"{exc}, from {' with '.join(cell)}") from None


class Rig:
    """The Diagram for one :class:`Scenario`, built once; :meth:`run` resets and runs it.

    ``x_WS``: the start frame S in the world (6,), default the tool pose at the start
    joints (the scenario's ``start_q``, default the paper's; with its ``base_pose``:
    :func:`start_frame`). The arm starts at the start joints either way and the goals
    are poses in S, so another ``x_WS`` is a start frame the tool does not start at (e.g.
    a rotated one, for tests of the frames)."""

    def __init__(self, scenario: Scenario, model: TPGMM | None = None, meshcat=None, x_WS=None):
        self.scenario = s = scenario.validate()
        path = None if model is not None else (s.model or shipped_model_path(s.conventions))
        self.model = m = model or load_model(path)
        s.conventions.check_model(m, f"model {path}" if path else "the model")  # refuses another frame transform
        # What the runs really use: the run-time conventions, the model's training ones.
        self.conventions = s.conventions.effective(m)
        self.duration, self.n_control = check_rig(s, m)
        self.x_WS = start_frame(s) if x_WS is None else np.array(x_WS, dtype=float)
        if self.x_WS.shape != (6,) or not np.all(np.isfinite(self.x_WS)):
            raise ValueError(f"x_WS must be 6 finite numbers x,y,z,roll,pitch,yaw, got {x_WS!r}")
        self._build(meshcat)

    #: The Diagram's name: the preset and the controller follow.
    NAME = "duallqr"

    def _make_scene(self) -> Scene:
        """The world the controllers are wired around (:func:`make_scene`; the hardware
        station's is the robot)."""
        return make_scene(self.scenario)

    def _build(self, meshcat) -> None:
        """One Diagram around the scene's exported ports, the same for every scene:
        the measured target, the task frames, the controller, PoseCommand, the loggers."""
        s, b = self.scenario, DiagramBuilder()
        self.scene = scene = self._make_scene()
        station = b.AddSystem(scene.diagram)
        x_WE, x_WT = station.GetOutputPort("x_WE"), station.GetOutputPort("x_WT")
        _, _, x_WT_meas, x_WT_ctrl = add_target_measurement(b, s, x_WT)
        self._frames = frames = add_task_frames(b, self.x_WS, x_WT_ctrl, s.extra_frames)
        u_W = add_controllers(b, s, self.model, self.n_control, frames, x_WE)
        self._cmd = add_pose_command(b, s, x_WE, u_W, station.GetInputPort("X_WE_desired"), self.x_WS)
        logged = {
            "x_WE": x_WE,
            "x_WT": x_WT,
            "x_WT_measured": x_WT_meas,
            "x_WE_desired": self._cmd.get_x_WE_desired_output_port(),
            "u_W": self._cmd.get_u_W_sampled_output_port(),
            "q": station.GetOutputPort("q"),
            **{name: station.GetOutputPort(name) for name in scene.logged},
        }
        if s.log_reference:
            logged.update(add_reference(b, s, self.model, self.n_control, frames))
        self._logs = add_loggers(b, 1.0 / s.log_rate_hz, logged)
        self.visualizer = None
        if meshcat is not None:  # (the scene plant is held: the Diagram refers to it)
            pendulum = s.target if isinstance(s.target, Pendulum) else None  # its rod is drawn
            self.visualizer, self._visual_plant = add_scene_visualizer(
                b,
                meshcat,
                station.GetOutputPort("q"),
                x_WT,
                rod=pendulum is not None,
                target_depth_m=pendulum.target_depth_m if pendulum is not None else 0.0,
                base_pose=s.base_pose,
                q0=s.start_joints(),
            )
        self.diagram = b.Build()
        self.diagram.set_name(f"{self.NAME}_{s.preset}_{s.controller}")
        self.simulator = Simulator(self.diagram)
        ApplySimulatorConfig(s.simulator_config, self.simulator)  # (a run may set its own realtime rate)
        if scene.monitor is not None:  # e.g. the grasp scene ends the run after the grasp
            self.simulator.set_monitor(scene.monitor)
        self.context = self.simulator.get_mutable_context()
        self._default_context = self.diagram.CreateDefaultContext()

    def systems(self) -> list:
        """Every leaf system of the Diagram, the scene's included (depth first)."""
        return leaf_systems(self.diagram)

    # ------------------------------------------------------------------ running
    def target_default_pose(self, goal) -> np.ndarray:
        """World pose of the target at rest for a goal (in the start frame)."""
        return compose_pose(self.x_WS, goal_pose(goal))

    def run_key(self, run: Run) -> str:
        """``controller|rho|axis|level|goal`` (the sweep's run id without its preset): seeds the random phase."""
        return run_key(self.scenario, run)

    def phase(self, run: Run) -> float:
        """The phase at t = 0 (rad): :func:`run_phase`."""
        return run_phase(self.scenario, run)

    def _oscillation(self, run: Run) -> dict:
        return run_oscillation(self.scenario, run, self.x_WS)

    def check_reachable(self, run: Run) -> None:
        """Refuse, with the reason, a run whose target leaves the UR5e's reach
        (:func:`check_reachable` from this station's start pose)."""
        check_reachable(self.scenario, run, self.x_WS)

    def run(self, run: Run | None = None, realtime_rate: float | None = None) -> RunResult:
        """Reset the Context and simulate one run; returns its log, metrics and status.
        ``realtime_rate``: the Simulator's target realtime rate for this run (0: as fast as
        possible), default the scenario's ``simulator_config.target_realtime_rate``."""
        run = run or Run()
        wall = time.perf_counter()
        self.reset(run, realtime_rate)
        self.simulator.AdvanceTo(self.duration)
        # (a scene may end the run early through its simulator monitor, e.g. at the grasp)
        return self._result(run, time.perf_counter() - wall)

    def reset(self, run: Run | None = None, realtime_rate: float | None = None):
        """Reset the Context to the start of ``run`` and initialise the simulator (what
        :meth:`run` does before advancing, ``realtime_rate`` as there); returns the root Context.

        The default Context, the run written into the scene (its parameters: the target's
        oscillation, the apple's rest pose; the pendulum's release), the logs cleared, then
        ``Initialize()``: every system that starts from the run sets itself up in its own
        initialization event (docs/architecture.md, "Build once, run many")."""
        run = run or Run()
        osc = self._oscillation(run)
        ctx = self.context
        ctx.SetTimeStateAndParametersFrom(self._default_context)
        self.scene.reset(ctx, run, osc)
        for sink in self._logs.values():
            sink.FindMutableLog(ctx).Clear()
        if realtime_rate is None:
            realtime_rate = self.scenario.simulator_config.target_realtime_rate
        self.simulator.set_target_realtime_rate(realtime_rate)
        self.simulator.Initialize()
        return ctx

    def result(self, run: Run, wall_time_s: float) -> RunResult:
        """The :class:`RunResult` of ``run`` from the Context as it stands: after
        :meth:`reset` and advancing :attr:`simulator`, to :attr:`duration` or short of it
        (a run advanced in steps and stopped early, as ``duallqr app``'s Stop button does)."""
        return self._result(run, wall_time_s)

    def _result(self, run: Run, wall: float) -> RunResult:
        ctx = self.context
        logs = {k: s.FindLog(ctx) for k, s in self._logs.items()}
        t = logs["x_WE"].sample_times().copy()
        data = {k: v.data().T.copy() for k, v in logs.items()}
        reference = {k: data.pop(k) for k in ("mu_W_S", "mu_W_T") if k in data}
        grasped = data.pop("grasped", None)
        pressure = data.pop("pressure", None)
        n = min(len(t), *(len(d) for d in data.values()))
        t = t[:n]
        data = {k: d[:n] for k, d in data.items()}
        if grasped is not None:
            grasped, pressure = grasped[:n, 0] > 0.5, pressure[:n, 0]
        reference = {k: v[:n] for k, v in reference.items()}
        status = "ok"
        held = self._cmd.held_steps(self._cmd.GetMyContextFromRoot(ctx))
        # The target may be unknown (NaN) for a while; the arm's own signals never may.
        known = np.all(np.isfinite(data["x_WT"]), axis=1)
        x_TE = np.full_like(data["x_WE"], np.nan)
        if not all(np.all(np.isfinite(data[k])) for k in ("x_WE", "x_WE_desired", "u_W")) or not known.any():
            status = "nan"
            metrics = {"accuracy": float("nan")}
        else:
            x_TE[known] = relative_pose(data["x_WT"][known], data["x_WE"][known])
            metrics = compute_metrics(
                t[known], data["x_WE"][known], x_TE[known], None if grasped is None else grasped[known]
            ).as_dict()
            if pressure is not None:
                metrics["min_pressure_bar"] = float(pressure.min())
            metrics["ik_error_max_m"] = self._ik_error_max(t, data["x_WE_desired"], data["x_WE"])
            if metrics["ik_error_max_m"] > STUCK_POSITION_M:
                status = "ik_stuck"
            if held:  # some commands were not finite (a NaN target): the arm held its pose
                status = "target_nan"
        metrics["held_steps"] = held
        run_metrics = getattr(self.scene, "run_metrics", None)
        if run_metrics is not None:  # e.g. the grasp scene's contacts and bounces
            metrics.update(run_metrics(ctx))
        return RunResult(
            self.scenario,
            run,
            t,
            data["x_WE"],
            data["x_WT"],
            data["x_WT_measured"],
            data["x_WE_desired"],
            data["u_W"],
            x_TE,
            metrics,
            status,
            wall,
            pressure,
            grasped,
            reference,
            self.conventions.label,
            self.phase(run),
            data["q"],
        )

    def _ik_error_max(self, t, x_WE_desired, x_WE) -> float:
        """Did the arm follow? The largest distance between desired and achieved tool
        position in the settled half of each control period (:func:`settled_samples`)."""
        s = self.scenario
        settled = settled_samples(t, s.control_rate_hz, s.log_rate_hz)
        err = np.linalg.norm(x_WE_desired[settled, :3] - x_WE[settled, :3], axis=1)
        return float(err.max()) if err.size else 0.0
