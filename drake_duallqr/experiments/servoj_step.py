"""The joint step response of the grasp preset's arm: UR's servoJ filter (the numpy
model of :mod:`drake_duallqr.ur5e.servoj`, and the simulated arm behind it) against
the earlier 30 ms first-order servo. For docs/reproduction.md (``step_response_figure``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["arm_step_response", "model_step_response", "centroid_delay", "step_response_figure"]

_STEP_M = 0.005  # a 5 mm step of the desired tool pose: the IK takes it in one 120 Hz tick


def centroid_delay(t, y) -> float:
    """``int (1 - y) dt`` over the samples (s): the step response's delay (its centroid)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    return float(np.trapezoid(1.0 - y, t))


def model_step_response(duration: float = 0.25, lookahead_time: float = 0.03, gain: float = 600.0):
    """The numpy ServoJModel's response to a 0.01 rad target step streamed at 120 Hz,
    sampled every 1/1200 s: ``(t (n,), y (n,))``, y the joint over the step."""
    from drake_duallqr.ur5e.servoj import ServoJModel

    model = ServoJModel(np.zeros(6))
    h, target = 1.0 / 1200.0, np.full(6, 0.01)
    t, y = [0.0], [0.0]
    for k in range(1, int(round(duration / h)) + 1):
        if (k - 1) % 10 == 0:
            model.servo(target, lookahead_time, gain)
        model.advance(h)
        t.append(k * h)
        y.append(model.q[0] / 0.01)
    return np.array(t), np.array(y)


def arm_step_response(servoj: bool = True, duration: float = 0.25):
    """The grasp scene's arm: a 5 mm step of the desired tool pose at a 120 Hz tick; the
    joint that moves most, over its IK target: ``(t (n,), y (n,))`` from that tick."""
    from pydrake.common.value import AbstractValue
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import LogVectorOutput

    from drake_duallqr.poses import compose_pose, to_rigid_transform
    from drake_duallqr.protocol import GOALS, START_Q
    from drake_duallqr.scenario import CupParameters, Pendulum, Run, preset
    from drake_duallqr.scenario.yaml_text import Tag, yaml_text
    from drake_duallqr.scenes.grasp import GraspScene
    from drake_duallqr.ur5e.plant import start_tool_pose

    builder = DiagramBuilder()
    scenario = preset("grasp", target=Pendulum(cup=CupParameters(), pivot="hinge"))
    if not servoj:
        scenario = scenario.with_yaml(yaml_text({"arm": Tag("ServoArm", servoj=None)}))
    scene = GraspScene(scenario)
    station = builder.AddSystem(scene.diagram)
    builder.ExportInput(station.GetInputPort("X_WE_desired"), "X_WE_desired")
    log = LogVectorOutput(station.GetOutputPort("q"), builder, scene.time_step)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    x_WS = start_tool_pose()
    scene.reset(context, Run(release_angle=0.0), {"x_WT_default": compose_pose(x_WS, GOALS["central"])})
    diagram.get_input_port().FixValue(context, AbstractValue.Make(to_rigid_transform(x_WS)))
    simulator.Initialize()
    t_step = 0.1  # a 120 Hz tick: the IK takes the new target at once
    simulator.AdvanceTo(t_step - 1e-9)
    x1 = x_WS.copy()
    x1[0] += _STEP_M
    diagram.get_input_port().FixValue(context, AbstractValue.Make(to_rigid_transform(x1)))
    simulator.AdvanceTo(t_step + duration)
    q_target = scene.ik.get_output_port().Eval(scene.ik.GetMyContextFromRoot(context))
    data = log.FindLog(context)
    t, q = data.sample_times(), data.data().T
    joint = int(np.argmax(np.abs(q_target - START_Q)))
    keep = t >= t_step - 1e-9
    return t[keep] - t_step, (q[keep, joint] - START_Q[joint]) / (q_target[joint] - START_Q[joint])


def step_response_figure(path) -> dict:
    """The figure (PNG at ``path``) and the delays (s): the servoJ model, the arm behind
    the servoJ filter, the first-order arm."""
    from drake_duallqr.plots import _pyplot

    plt = _pyplot()  # Agg, and a configuration directory under a read-only HOME

    from drake_duallqr.plots import save_figure
    from drake_duallqr.ur5e.servoj import servoj_delay

    curves = {
        "servoJ model (numpy, 120 Hz targets)": model_step_response(),
        "grasp arm behind the servoJ filter": arm_step_response(servoj=True),
        "earlier arm: 30 ms first-order servo": arm_step_response(servoj=False),
    }
    delays = {name: centroid_delay(t, y) for name, (t, y) in curves.items()}
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    for (name, (t, y)), style in zip(curves.items(), ("-", "--", ":")):
        ax.plot(t * 1e3, y, style, lw=1.8, label=f"{name}: delay {delays[name] * 1e3:.1f} ms")
    ax.axvline(servoj_delay() * 1e3, color="0.5", lw=0.8)
    ax.text(servoj_delay() * 1e3 + 2, 0.1, "34 ms", color="0.4", fontsize="small")
    ax.set_xlabel("time after the target step (ms)")
    ax.set_ylabel("joint / target")
    ax.set_title("joint step response (delay = centroid, int (1 - y) dt)")
    ax.legend(fontsize="small", loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, Path(path), dpi=110)
    return delays
