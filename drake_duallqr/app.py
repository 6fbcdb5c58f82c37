"""``duallqr app``: a live Meshcat page that runs the controllers one run at a time.

In the pattern of the manipulation course's interactive examples: the page's controls
(``Meshcat.AddSlider`` / ``AddButton``) are polled in a loop with a short sleep
(:meth:`App.serve`, one pass :meth:`App.poll`). A Run press runs one run in real time
on a :class:`~drake_duallqr.rig.Rig` drawn in the page, rebuilt only when the
controller or rho change (the goal and the oscillation are per-run settings, as in a
sweep). The run advances in steps of :attr:`App.step_s` simulated seconds; between
steps the app shows the time, draws the tool path so far, and reads the Stop and Push
buttons. The scene (floor, target triad, the pendulum's rod) is the station's
visualizer's (:func:`~drake_duallqr.visualization.add_scene_visualizer`).

Meshcat's controls are sliders and buttons only, with no text. So the settings chosen
and the last run's result are the labels of two buttons that do nothing when pressed
(:data:`NEXT`, :data:`LAST`: deleted and added again with a new label), and the
simulated time and the last accuracy are sliders the app sets (dragging them changes
nothing); each run's full metrics go to :attr:`App.log` (``duallqr app`` prints them on
stderr).

Push the apple (:meth:`App.push`), deterministic: the sinusoid's amplitude grows by
:data:`PUSH_POSITION_M` (position axes) or :data:`PUSH_ANGLE_RAD` (orientation axes),
its phase set so that the apple stays where it is and keeps its direction, so its speed
jumps (no oscillation yet: it starts one along the target's x); the pendulum's swing
rate grows by :data:`PUSH_SWING_RAD_S` in its direction of travel (about 0.1 rad more
swing).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import SimulatorStatus

from drake_duallqr.conventions import shipped_model_path
from drake_duallqr.learning.tpgmm import load_model
from drake_duallqr.protocol import AMPLITUDE_LEVELS, AXES, CONTROLLERS, GOAL_NAMES, GRASP_RHOS, OSCILLATION_AXES, RHOS
from drake_duallqr.rig import Rig
from drake_duallqr.scenario import Pendulum, Run, preset
from drake_duallqr.ur5e.plant import arm_plant
from drake_duallqr.visualization import draw_tool_path, frame_camera, pivot_positions

__all__ = ["App", "Settings", "CONTROLS", "RUN", "STOP", "PUSH", "SIM_TIME", "ACCURACY", "NEXT", "LAST"]

# The controls, in the order the page shows them.
CONTROLLER, RHO, AXIS, AMPLITUDE, GOAL = "controller", "rho", "axis", "amplitude", "goal"
RUN, STOP, PUSH = "Run (R)", "Stop (S)", "Push the apple (P)"
SIM_TIME, ACCURACY = "sim time (s)", "last accuracy"
#: The prefixes of the two read-only label buttons.
NEXT, LAST = "next: ", "last: "
#: Choice sliders: name -> the values its integer positions stand for.
CHOICES = {CONTROLLER: CONTROLLERS, AXIS: AXES, AMPLITUDE: AMPLITUDE_LEVELS, GOAL: GOAL_NAMES}
CONTROLS = (CONTROLLER, RHO, AXIS, AMPLITUDE, GOAL, RUN, STOP, PUSH, SIM_TIME, ACCURACY)

#: Push the apple: the sinusoid's amplitude step (m, rad) and the pendulum's rate step (rad/s).
PUSH_POSITION_M = 0.05
PUSH_ANGLE_RAD = 0.15
PUSH_SWING_RAD_S = 0.5


@dataclass(frozen=True)
class Settings:
    """What the page's sliders choose for the next run."""

    controller: str = "dual"
    rho: float = 0.0
    axis: str = "x"
    amplitude: str = "high"
    goal: str = "central"

    def label(self, pendulum: bool = False) -> str:
        """``dual, rho 0.0, x high, central`` (the pendulum: ``pendulum`` for the oscillation)."""
        motion = "pendulum" if pendulum else f"{self.axis} {self.amplitude}"
        return f"{self.controller}, rho {self.rho:.1f}, {motion}, {self.goal}"


class App:
    """The live page on ``meshcat`` (see the module docstring).

    ``preset``: the scenario the runs start from (paper, grasp, authors); ``model``: a
    model file (None: the shipped one of the preset's conventions). ``realtime_rate``:
    1 paces the runs by the wall clock (0: as fast as they go, for tests). ``clicks``:
    where button presses are read, ``name -> count`` (default ``meshcat.GetButtonClicks``;
    tests pass their own). ``log``: called with one text per event (a run's metrics, a
    refusal). ``cell``: Scenario overrides of your own cell (``start_q``, ``base_pose``).
    Adding the controls shows the scene at rest."""

    def __init__(
        self, meshcat, preset_name="paper", model=None, step_s=0.1, realtime_rate=1.0, clicks=None, log=None, cell=None
    ):
        self.meshcat = meshcat
        self.base = preset(preset_name, **(cell or {}))
        path = model or shipped_model_path(self.base.conventions)
        self.model = load_model(path)
        self.base.conventions.check_model(self.model, f"model {path}")
        self.pendulum = isinstance(self.base.target, Pendulum)
        self.rhos = GRASP_RHOS if self.pendulum else RHOS
        self.step_s, self.realtime_rate = float(step_s), float(realtime_rate)
        self._clicks = clicks if clicks is not None else meshcat.GetButtonClicks
        self.log = log if log is not None else (lambda text: None)
        self.station, self._key, self.builds, self.runs = None, None, 0, 0
        self.last, self.stopped, self.pushes = None, False, 0
        self._labels = {NEXT: None, LAST: None}
        self._shown = None
        self._add_controls()
        self._seen = {b: self._clicks(b) for b in (RUN, STOP, PUSH)}
        self.poll()  # builds the station and shows the scene at rest

    # ------------------------------------------------------------------ controls
    def _add_controls(self) -> None:
        m, base = self.meshcat, self.base
        m.AddSlider(CONTROLLER, 0, len(CONTROLLERS) - 1, 1, CONTROLLERS.index(base.controller))
        rho = min(self.rhos, key=lambda r: abs(r - base.rho))
        m.AddSlider(RHO, min(self.rhos), max(self.rhos), 0.3, rho)
        if not self.pendulum:  # the pendulum is the oscillation
            m.AddSlider(AXIS, 0, len(AXES) - 1, 1, AXES.index("x"))
            m.AddSlider(AMPLITUDE, 0, len(AMPLITUDE_LEVELS) - 1, 1, AMPLITUDE_LEVELS.index("high"))
        m.AddSlider(GOAL, 0, len(GOAL_NAMES) - 1, 1, 0)
        m.AddButton(RUN, "KeyR")
        m.AddButton(STOP, "KeyS")
        m.AddButton(PUSH, "KeyP")
        duration = self.model.n_steps / self.model.rate_hz
        m.AddSlider(SIM_TIME, 0.0, duration, 0.01, 0.0)
        m.AddSlider(ACCURACY, 0.0, 1.0, 0.001, 0.0)
        self._set_labels(next_text=self.settings().label(self.pendulum), last_text="no run yet: press Run")

    def _choice(self, name: str) -> str:
        values = CHOICES[name]
        return values[int(np.clip(round(self.meshcat.GetSliderValue(name)), 0, len(values) - 1))]

    def settings(self) -> Settings:
        """The sliders' settings now."""
        rho = self.meshcat.GetSliderValue(RHO)
        rho = min(self.rhos, key=lambda r: abs(r - rho))  # the slider's steps are floats
        motion = {} if self.pendulum else {"axis": self._choice(AXIS), "amplitude": self._choice(AMPLITUDE)}
        return Settings(controller=self._choice(CONTROLLER), rho=rho, goal=self._choice(GOAL), **motion)

    def _set_labels(self, next_text=None, last_text=None) -> None:
        """The two label buttons, both added again (in order) when either changes."""
        texts = dict(self._labels)
        if next_text is not None:
            texts[NEXT] = NEXT + next_text
        if last_text is not None:
            texts[LAST] = LAST + last_text
        if texts == self._labels:
            return
        for old in self._labels.values():
            if old is not None:
                self.meshcat.DeleteButton(old)
        for text in texts.values():
            self.meshcat.AddButton(text)
        self._labels = texts

    def labels(self) -> dict:
        """The label buttons' texts now: ``{NEXT: "next: ...", LAST: "last: ..."}``."""
        return dict(self._labels)

    def _pressed(self, button: str) -> bool:
        """Whether ``button`` was pressed since last asked (several presses count once)."""
        n = self._clicks(button)
        pressed, self._seen[button] = n > self._seen[button], n
        return pressed

    # ------------------------------------------------------------------ the loop
    def poll(self) -> str | None:
        """One pass of the loop: a Run press runs one run (returns ``"run"``); new
        settings show the scene at rest at their goal (``"settings"``); else None.
        Stop and Push pressed between runs are ignored."""
        s = self.settings()
        changed = s != self._shown
        if changed:
            self._shown = s
            self._set_labels(next_text=s.label(self.pendulum))
        if self._pressed(RUN):
            self.run(s)
            return "run"
        self._pressed(STOP)  # (presses between runs are dropped)
        self._pressed(PUSH)
        if changed:
            self.show_rest(s)
            return "settings"
        return None

    def serve(self, sleep_s: float = 0.05, until=None) -> None:
        """:meth:`poll` every ``sleep_s`` until ``until()`` is true (None: forever, until
        Ctrl-C)."""
        while until is None or not until():
            self.poll()
            time.sleep(sleep_s)

    # ------------------------------------------------------------------ runs
    def station_for(self, settings: Settings) -> Rig:
        """The station of the settings' controller and rho: the current one, or a new
        one when either changed (the goal and the oscillation need no rebuild)."""
        key = (settings.controller, settings.rho)
        if self.station is None or key != self._key:
            scenario = self.base.override(controller=settings.controller, rho=settings.rho)
            self.station = None  # (the old Diagram and its visualizer go first)
            self.station = Rig(scenario, model=self.model, meshcat=self.meshcat)
            self._key, self.builds = key, self.builds + 1
            self.frame()  # (the station's visualizer framed the paper's scene as it was built)
        return self.station

    def frame(self) -> tuple:
        """The camera on the arm at its start, the apple on the central goal and (the
        pendulum) its pivot; returns ``(camera, target)`` (:func:`frame_camera`)."""
        x_WT = self.station.target_default_pose("central")[None]
        pivot = pivot_positions(x_WT, self.base.target.target_depth_m) if self.pendulum else None
        plant = arm_plant(base_pose=self.base.base_pose)
        self.camera = frame_camera(self.meshcat, plant, self.base.start_q, x_WT=x_WT, p_W=pivot)
        return self.camera

    def make_run(self, settings: Settings) -> Run:
        if self.pendulum:
            return Run(goal=settings.goal)
        return Run(goal=settings.goal, axis=settings.axis, amplitude=settings.amplitude)

    def show_rest(self, settings: Settings | None = None) -> None:
        """The arm at its start and the apple at rest on the settings' goal."""
        settings = settings or self.settings()
        station = self.station_for(settings) if self.station is None else self.station
        ctx = station.reset(self.make_run(settings))
        station.visualizer.ForcedPublish(station.visualizer.GetMyContextFromRoot(ctx))
        self.meshcat.SetSliderValue(SIM_TIME, 0.0)

    def run(self, settings: Settings | None = None, until_s: float | None = None, realtime_rate: float | None = None):
        """One run with ``settings`` (default the sliders'), to the model's duration or
        ``until_s``, or until Stop; returns its RunResult (None: refused, the target out
        of reach). Draws the tool path, sets the time, the accuracy and the labels."""
        settings = settings or self.settings()
        station = self.station_for(settings)
        run = self.make_run(settings)
        try:
            station.check_reachable(run)
        except ValueError as exc:
            self._set_labels(last_text=f"refused: {settings.goal} out of reach")
            self.log(f"refused: {exc}")
            return None
        self._set_labels(last_text=f"running {settings.label(self.pendulum)}")
        rate = self.realtime_rate if realtime_rate is None else realtime_rate
        end = station.duration if until_s is None else min(float(until_s), station.duration)
        self.stopped, self.pushes = False, 0
        wall = time.perf_counter()
        ctx = station.reset(run, rate)
        self._pressed(STOP)  # presses before the run do not count
        self._pressed(PUSH)
        done, trail, step = SimulatorStatus.ReturnReason.kReachedBoundaryTime, [], 0
        while ctx.get_time() < end:
            step += 1  # (times as multiples of the step: no rounding short of the end)
            status = station.simulator.AdvanceTo(min(step * self.step_s, end))
            self._show_progress(station, trail)
            if status.reason() != done:  # the scene ended the run (the grasp's hold)
                break
            if self._pressed(PUSH):
                self.push()
            if self._pressed(STOP):
                self.stopped = True
                break
        station.visualizer.ForcedPublish(station.visualizer.GetMyContextFromRoot(ctx))
        result = station.result(run, time.perf_counter() - wall)
        self.last, self.runs = result, self.runs + 1
        self._show_result(result, ctx.get_time())
        return result

    def _show_progress(self, station: Rig, trail: list) -> None:
        """The time, and the tool path so far (a point per step; the 30 Hz log at the end)."""
        ctx, scene = station.context, station.scene.diagram
        self.meshcat.SetSliderValue(SIM_TIME, ctx.get_time())
        trail.append(scene.GetOutputPort("x_WE").Eval(scene.GetMyContextFromRoot(ctx)).copy())
        draw_tool_path(self.meshcat, trail)

    def _show_result(self, result, t_end: float) -> None:
        acc = float(result.metrics.get("accuracy", float("nan")))
        approached = result.metrics.get("n_final", 1) > 0 and math.isfinite(acc)
        draw_tool_path(self.meshcat, result.x_WE)
        self.meshcat.SetSliderValue(ACCURACY, acc if approached else 0.0)
        how = f"stopped at {t_end:.1f} s" if self.stopped else result.status
        pushed = f", {self.pushes} push{'es' if self.pushes > 1 else ''}" if self.pushes else ""
        score = f"accuracy {acc:.3f}" if approached else "no final approach yet"
        self._set_labels(last_text=f"{how}, {score}{pushed}")
        self.log(result)

    # ------------------------------------------------------------------ push
    def push(self) -> None:
        """Push the apple of the run under way (see the module docstring)."""
        station = self.station
        scene, ctx = station.scene, station.context
        if getattr(scene, "sinusoid", True):
            _push_sinusoid(scene.apple, scene.apple.GetMyMutableContextFromRoot(ctx), ctx.get_time())
        else:
            _push_pendulum(scene.plant, scene.plant.GetMyMutableContextFromRoot(ctx))
        self.pushes += 1


def _push_sinusoid(apple, context, t: float) -> None:
    """The amplitude of ``apple``'s first oscillation one step larger at time ``t``, the
    phase chosen so that its displacement is the same and its direction of travel too."""
    p = apple.get_parameters(context)
    k, a, phase, w, rate = int(round(p[6])), p[7], p[8], p[12], p[13]
    if w <= 0.0:  # no oscillation to push
        return
    if k < 0:  # at rest: an oscillation along the target's x, starting from where it is
        k, a, phase = 0, 0.0, -w * t
    envelope = math.exp(-rate * t)
    theta = w * t + phase
    now = a * envelope * math.sin(theta)
    a_new = min(a + (PUSH_POSITION_M if k < 3 else PUSH_ANGLE_RAD) / envelope, 1.0 / envelope)
    s = float(np.clip(now / (a_new * envelope), -1.0, 1.0))
    theta_new = math.asin(s) if math.cos(theta) >= 0.0 else math.pi - math.asin(s)
    k2 = int(round(p[9]))
    apple.set_oscillation(
        context,
        p[:6],
        axis=OSCILLATION_AXES[k],
        amplitude=a_new,
        frequency=w,
        phase=theta_new - w * t,
        decay_tau=math.inf if rate == 0.0 else 1.0 / rate,
        axis2=OSCILLATION_AXES[k2] if k2 >= 0 else None,
        amplitude2=p[10],
        phase2=p[11],
    )


def _push_pendulum(plant, context) -> None:
    """The pendulum's swing rate :data:`PUSH_SWING_RAD_S` faster, in its direction of travel."""
    joint = plant.GetJointByName("apple_pivot")
    if hasattr(joint, "get_angular_rates"):  # universal: (about X_T, about Y_T); it swings about Y_T
        rates = np.array(joint.get_angular_rates(context), dtype=float)
        rates[1] += math.copysign(PUSH_SWING_RAD_S, rates[1])
        joint.set_angular_rates(context, rates)
    else:
        rate = joint.get_angular_rate(context)
        joint.set_angular_rate(context, rate + math.copysign(PUSH_SWING_RAD_S, rate))
