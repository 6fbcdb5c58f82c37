"""Tests of drake_duallqr.scenes.grasp: the dynamic UR5e + suction cup + apple pendulum."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
import scipy.linalg
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactModel, DiscreteContactApproximation, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus
from pydrake.systems.primitives import LogVectorOutput

from drake_duallqr import models as M
from drake_duallqr.poses import compose_pose, relative_pose, to_rigid_transform
from drake_duallqr.protocol import START_Q
from drake_duallqr.rig import Rig
from drake_duallqr.scenario import (
    BellowsCupParameters,
    CupParameters,
    Pendulum,
    Run,
    ServoArm,
    ServoJ,
    Sinusoid,
    goal_pose,
    preset,
)
from drake_duallqr.scenes.grasp import GRASP_HOLD_S, GraspScene
from drake_duallqr.ur5e.plant import start_tool_pose
from drake_duallqr.ur5e.servoj import servoj_delay

X_WS = start_tool_pose()
# Small-angle period of the pendulum (apple_pendulum.sdf): 2 pi sqrt(I_p / (m g L)).
_I_P = M.APPLE_MASS * M.APPLE_ROD_LENGTH**2 + 0.4 * M.APPLE_MASS * M.APPLE_RADIUS**2
PERIOD = 2.0 * np.pi * np.sqrt(_I_P / (M.APPLE_MASS * 9.81 * M.APPLE_ROD_LENGTH))
AMPLITUDE_TAU = 12.0  # s, the model's designed amplitude time constant


@dataclass
class World:
    scene: GraspScene
    diagram: object
    simulator: Simulator
    context: object
    logs: dict
    default: object

    def reset(self, x_WT_rest, release_angle=0.0, x_WE_desired=X_WS):
        ctx = self.context  # as Rig.reset: the default Context, the run, Initialize
        ctx.SetTimeStateAndParametersFrom(self.default)
        self.scene.reset(ctx, Run(release_angle=release_angle), {"x_WT_default": np.asarray(x_WT_rest, float)})
        self.command(x_WE_desired)
        for log in self.logs.values():
            log.FindMutableLog(ctx).Clear()
        self.simulator.Initialize()

    def command(self, x_WE_desired):
        self.diagram.get_input_port().FixValue(self.context, AbstractValue.Make(to_rigid_transform(x_WE_desired)))

    def log(self, name):
        log = self.logs[name].FindLog(self.context)
        return log.sample_times().copy(), log.data().T.copy()

    def eval(self, port):
        return port.Eval(port.get_system().GetMyContextFromRoot(self.context)).copy()


def _build(servo="explicit", servoj=True, cup=None, pivot="universal") -> World:
    builder = DiagramBuilder()
    target = Pendulum(pivot=pivot, cup=cup if cup is not None else BellowsCupParameters())
    scene = GraspScene(preset("grasp", arm=ServoArm(servo=servo, servoj=ServoJ() if servoj else None), target=target))
    station = builder.AddSystem(scene.diagram)
    builder.ExportInput(station.GetInputPort("X_WE_desired"), "X_WE_desired")
    h = scene.time_step
    names = ("x_WE", "x_WT", "q", "pressure", "grasped")  # the scene's exported outputs
    logs = {name: LogVectorOutput(station.GetOutputPort(name), builder, h) for name in names}
    diagram = builder.Build()
    simulator = Simulator(diagram)
    return World(scene, diagram, simulator, simulator.get_mutable_context(), logs, diagram.CreateDefaultContext())


@pytest.fixture(scope="module")
def world() -> World:
    return _build()


@pytest.fixture(scope="module")
def first_order_world() -> World:
    """The earlier arm (the 30 ms first-order servo, no servoJ) and the rigid cup on a hinge."""
    return _build(servoj=False, cup=CupParameters(), pivot="hinge")


def _goal(name="central"):
    return compose_pose(X_WS, goal_pose(name))


def test_time_step_is_tied_to_the_control_rate(world):
    assert world.scene.time_step == pytest.approx(1.0 / 1200.0, rel=1e-15)
    assert world.scene.plant.time_step() == world.scene.time_step


@pytest.mark.parametrize("which", ["world", "first_order_world"])
def test_servo_gains_are_stable_at_the_plant_step_and_give_the_designed_lag(which, request):
    scene = request.getfixturevalue(which).scene
    arm = preset("grasp").arm
    lag = arm.servoj.tracking_lag_s if which == "world" else arm.lag_s
    np.testing.assert_allclose(scene.kd / scene.kp, lag, rtol=1e-12)
    pc = scene.plant.CreateDefaultContext()
    scene.plant.SetPositions(pc, scene.plant.GetModelInstanceByName("ur5e"), START_Q)
    arm = slice(0, 6)  # the arm's velocities come first (added first)
    mass = scene.plant.CalcMassMatrix(pc)[arm, arm]
    h = scene.time_step
    # The explicit PD, discretised at h: damping and stiffness rates inside stability
    # (symplectic Euler: h c / m < 2, (h w)^2 < 4); the servoJ arm's stiff PD is 3.75x the
    # bandwidth of the first-order one.
    assert h * scipy.linalg.eigvals(np.diag(scene.kd), mass).real.max() < 1.0
    assert h**2 * scipy.linalg.eigvals(np.diag(scene.kp), mass).real.max() < 0.5


@pytest.mark.parametrize("which", ["world", "first_order_world"])
def test_the_default_context_is_the_start_and_the_ik_starts_at_the_arm(which, request):
    w = request.getfixturevalue(which)
    scene, ctx = w.scene, w.diagram.CreateDefaultContext()
    pc = scene.plant.GetMyMutableContextFromRoot(ctx)
    arm = scene.plant.GetModelInstanceByName("ur5e")
    np.testing.assert_array_equal(scene.plant.GetPositions(pc, arm), START_Q)
    np.testing.assert_array_equal(scene.plant.GetVelocities(pc), np.zeros(scene.plant.num_velocities()))
    if scene.servoj is not None:
        servoj = scene.servoj.GetMyContextFromRoot(ctx).get_discrete_state_vector().get_value()
        np.testing.assert_array_equal(servoj, np.r_[START_Q, START_Q])
    assert scene.pressure.Eval(scene.cup.GetMyContextFromRoot(ctx))[0] == scene.cup.params.ambient_bar
    assert scene.grasped.Eval(scene.cup.GetMyContextFromRoot(ctx))[0] == 0.0
    assert scene.grasp_clock.GetMyContextFromRoot(ctx).get_discrete_state_vector().GetAtIndex(0) == 0.0
    # The IK's initialization event starts it where the arm is, wherever that is.
    q1 = START_Q + 0.05
    scene.plant.SetPositions(pc, arm, q1)
    w.diagram.ExecuteInitializationEvents(ctx)
    np.testing.assert_array_equal(scene.ik.get_output_port().Eval(scene.ik.GetMyContextFromRoot(ctx)), q1)


def test_arm_holds_start_q_while_the_apple_swings(world):
    world.reset(_goal(), release_angle=0.3)
    world.simulator.AdvanceTo(1.0)
    _, q = world.log("q")
    assert np.abs(q - START_Q).max() < 1e-4  # rad: well under 1 mm at the tool
    t, x_WE = world.log("x_WE")
    assert np.linalg.norm(x_WE[:, :3] - X_WS[:3], axis=1).max() < 1e-3
    _, x_WT = world.log("x_WT")
    assert np.ptp(relative_pose(_goal(), x_WT)[:, 0]) > 0.15  # the apple did swing, +-0.1 m


def test_reset_twice_puts_the_target_exactly_at_each_goal(world):
    for name in ("central", "x+", "yaw-"):
        goal = _goal(name)
        world.reset(goal, release_angle=0.0)
        np.testing.assert_allclose(relative_pose(goal, world.eval(world.scene.x_WT)), np.zeros(6), atol=1e-12)
        np.testing.assert_allclose(world.eval(world.scene.q), START_Q, atol=0)
        assert world.eval(world.scene.pressure)[0] == 1.0
        assert world.eval(world.scene.grasped)[0] == 0.0
        world.simulator.AdvanceTo(0.05)
    # Released from 0.3 rad: displaced along -X_T by L sin(0.3) = 0.10 m, up by L (1 - cos).
    world.reset(_goal("central"), release_angle=0.3)
    x_TT0 = relative_pose(_goal("central"), world.eval(world.scene.x_WT))
    L = M.APPLE_ROD_LENGTH
    np.testing.assert_allclose(x_TT0, [-L * np.sin(0.3), 0, L * (1 - np.cos(0.3)), 0, 0.3, 0], atol=1e-12)


def test_pendulum_swings_along_x_T_and_decays(world):
    goal = _goal()
    world.reset(goal, release_angle=0.3)
    world.simulator.AdvanceTo(3.0 * PERIOD)
    t, x_WT = world.log("x_WT")
    x_TT = relative_pose(goal, x_WT)

    def amplitude(t0):
        k = (t >= t0) & (t < t0 + PERIOD)
        return 0.5 * np.ptp(x_TT[k, 0])

    a0, a2 = amplitude(0.0), amplitude(2.0 * PERIOD)  # same phase of the swing
    assert a0 == pytest.approx(0.10, abs=0.003)
    # The swing stays in the X-Z plane of T: exactly on the hinge; on the universal pivot
    # to within the sway of a T whose Z is 7 mrad off the vertical (goal roll and pitch):
    # the rod hangs truly vertical, 0.34 m x 5 mrad = 1.7 mm from T's plane.
    assert np.abs(x_TT[:, 1]).max() < 2.5e-3
    assert 0.5 * np.ptp(x_TT[t < PERIOD, 4]) == pytest.approx(0.30, abs=0.01)  # pitch
    assert a2 / a0 == pytest.approx(np.exp(-2.0 * PERIOD / AMPLITUDE_TAU), abs=0.01)
    crossings = t[1:][(x_TT[:-1, 0] < 0) & (x_TT[1:, 0] >= 0)]
    assert np.diff(crossings).mean() == pytest.approx(PERIOD, rel=0.01)


def test_pendulum_on_a_hinge_stays_in_its_plane(first_order_world):
    world = first_order_world
    goal = _goal()
    world.reset(goal, release_angle=0.3)
    world.simulator.AdvanceTo(PERIOD)
    _, x_WT = world.log("x_WT")
    assert np.abs(relative_pose(goal, x_WT)[:, 1]).max() < 1e-9


def _step_the_command(world, dx, t_step=0.1, duration=0.4):
    """Hold the start pose, then command it ``dx`` (m) further along x at ``t_step``."""
    world.reset(_goal(), release_angle=0.0)
    world.simulator.AdvanceTo(t_step)
    x1 = X_WS.copy()
    x1[0] += dx
    world.command(x1)
    world.simulator.AdvanceTo(t_step + duration)


def test_servoj_arm_lags_the_ik_targets_by_the_filters_34_ms(world):
    """The arm's joints follow the IK's joint targets with the servoJ filter's delay (the
    centroid of the step response, int (1 - y) dt: 34 ms at look-ahead 0.03 s, gain 600);
    the stiff PD behind it, with the filter's velocity fed forward, adds none."""
    t_step = 0.1
    _step_the_command(world, 0.005, t_step)
    ik = world.scene.ik
    q_target = ik.get_output_port().Eval(ik.GetMyContextFromRoot(world.context)).copy()
    t, q = world.log("q")
    # The IK steps to its target at the first 120 Hz tick after t_step (within one step
    # for 5 mm, under its velocity limit): that tick is where the target steps.
    t_target = np.ceil(t_step * 120.0 - 1e-9) / 120.0
    joint = int(np.argmax(np.abs(q_target - START_Q)))
    y = (q[:, joint] - START_Q[joint]) / (q_target[joint] - START_Q[joint])
    after = t >= t_target
    h = t[1] - t[0]
    delay = float(np.sum(1.0 - y[after]) * h)
    assert delay == pytest.approx(servoj_delay(0.03, 600.0), abs=0.002)
    assert y[after].max() < 1.02 and y[-1] == pytest.approx(1.0, abs=1e-3)


def test_first_order_arm_lag_of_a_2cm_step(first_order_world):
    """63 % rise of the tool after a 2 cm step of the desired pose: 25-60 ms.

    Design: the PD's critically damped 63 % time is 1.07 lag_s = 32 ms; the IK adds a
    tick or two (its joint velocity limit spreads a 2 cm step over two 120 Hz ticks).
    """
    world = first_order_world
    t_step = 0.1
    _step_the_command(world, 0.02, t_step)
    t, x_WE = world.log("x_WE")
    after = t >= t_step
    rise = (x_WE[after, 0] - X_WS[0]) / 0.02
    t63 = t[after][np.argmax(rise >= 1.0 - np.exp(-1.0))] - t_step
    assert 0.025 <= t63 <= 0.060
    assert rise.max() < 1.02  # no overshoot to speak of
    assert rise[-1] == pytest.approx(1.0, abs=0.005)


def test_the_bellows_grasps_an_apple_resting_at_the_cup_mouth(world):
    world.reset(X_WS, release_angle=0.0)  # target frame == tool frame: the lip ring on the apple
    world.simulator.AdvanceTo(0.1)
    t_grasp = world.scene.grasp_time(world.context)
    # The chamber reaches 0.9 bar after 0.1 ln(0.6 / 0.5) = 18.2 ms of seal, a little
    # later here: the suction draws the apple in and the bellows, compressing, pumps.
    assert 0.0182 <= t_grasp <= 0.024
    metrics = world.scene.run_metrics(world.context)
    assert set(metrics) == {"contacts", "bounces", "longest_contact_s", "contact_time_s"} and metrics["bounces"] == 0


def test_grasp_when_the_apple_rests_at_the_rigid_cup_mouth(first_order_world):
    world = first_order_world
    world.reset(X_WS, release_angle=0.0)  # target frame == tool frame: the mouth touches
    world.simulator.set_monitor(world.scene.monitor)
    try:
        status = world.simulator.AdvanceTo(1.0)
    finally:
        world.simulator.clear_monitor()
    t_grasp = world.scene.grasp_time(world.context)
    assert t_grasp is not None and t_grasp < 0.5
    # The chamber reaches 0.9 bar after 0.1 ln(0.7 / 0.6) = 15.4 ms of continuous seal.
    assert t_grasp == pytest.approx(0.0154, abs=0.002)
    assert status.reason() == status.ReturnReason.kReachedTerminationCondition
    assert world.context.get_time() == pytest.approx(t_grasp + GRASP_HOLD_S, abs=2 * world.scene.time_step)
    t, grasped = world.log("grasped")
    assert t[np.argmax(grasped[:, 0] > 0.5)] == pytest.approx(t_grasp, abs=2 * world.scene.time_step)
    _, pressure = world.log("pressure")
    assert pressure[-1, 0] < 0.4
    _, x_WE = world.log("x_WE")
    _, x_WT = world.log("x_WT")
    assert np.linalg.norm(relative_pose(x_WE[-1], x_WT[-1])[:3]) < 1e-3  # held at the mouth
    # A reset clears the grasp.
    world.reset(_goal(), release_angle=0.3)
    assert world.scene.grasp_time(world.context) is None
    assert world.scene.monitor(world.context).severity() == EventStatus.Severity.kSucceeded


@pytest.mark.parametrize("servoj", [True, False])
def test_implicit_servo_grasps_too(servoj):
    w = _build(servo="implicit", servoj=servoj, cup=CupParameters())
    w.reset(X_WS, release_angle=0.0)
    w.simulator.AdvanceTo(0.1)
    assert w.scene.grasp_time(w.context) == pytest.approx(0.0154, abs=0.002)
    _, q = w.log("q")
    assert np.abs(q - START_Q).max() < 1e-3
    assert w.scene.run_metrics(w.context) == {}  # the rigid cup keeps no contact book


def test_the_scene_takes_its_settings_from_the_scenario():
    lag, cup = 0.05, CupParameters(max_lateral=0.02, suction_efficiency=0.2)
    plant = MultibodyPlantConfig(time_step=1.0 / 600.0, contact_model="point", discrete_contact_approximation="sap")
    scene = GraspScene(preset("grasp", arm=ServoArm(lag_s=lag), target=Pendulum(cup=cup), plant_config=plant))
    assert scene.servoj is None and scene.bellows is None
    np.testing.assert_allclose(scene.kd / scene.kp, lag, rtol=1e-12)
    assert scene.time_step == scene.plant.time_step() == 1.0 / 600.0  # Scenario.plant_config, through AddMultibodyPlant
    assert scene.plant.get_discrete_contact_approximation() == DiscreteContactApproximation.kSap
    assert GraspScene(preset("grasp")).plant.get_contact_model() == ContactModel.kPoint
    assert (scene.cup.params.max_lateral, scene.cup.params.suction_efficiency) == (0.02, 0.2)
    assert scene.cup.params.max_gap == 0.005  # not overridden: SuctionCupParams' default
    bellows = GraspScene(
        preset("grasp").with_yaml(
            "{target: !Pendulum {pivot: hinge, cup: !BellowsCupParameters {lip_tolerance: 0.004}}}"
        )
    )
    assert bellows.cup.params.lip_tolerance == 0.004 and bellows.bellows.params is bellows.cup.params
    assert bellows.plant.GetJointByName("apple_pivot").num_positions() == 1 and bellows.servoj is not None
    sinusoid = GraspScene(preset("grasp", target=Sinusoid()))
    assert sinusoid.x_WT.get_system() is sinusoid.apple  # the paper's target, pendulum parked
    with pytest.raises(ValueError, match="ServoArm"):
        GraspScene(preset("paper"))
    with pytest.raises(ValueError, match="SuctionCupParams.max_gap"):
        GraspScene(preset("grasp", target=Pendulum(cup=CupParameters(max_gap=-1.0))))


def test_unknown_servo_is_refused():
    with pytest.raises(ValueError, match="servo"):
        preset("grasp", arm=ServoArm(servo="magic"))


def test_station_grasps_the_swinging_apple_end_to_end():
    station = Rig(preset("grasp", rho=-1.2))
    assert station.scene.monitor is not None  # the Rig installs the scene's monitor
    result = station.run(Run(goal="central", release_angle=0.3))
    t_grasp = station.scene.grasp_time(station.context)
    assert result.status == "ok"
    assert t_grasp is not None and t_grasp < station.duration
    assert station.context.get_time() == pytest.approx(t_grasp + GRASP_HOLD_S, abs=2 * station.scene.time_step)
    assert result.grasped[-1]
    assert result.metrics["accuracy"] >= 0.88
    assert result.metrics["contacts"] >= 0 and result.metrics["bounces"] >= 0  # the contact book in the run's metrics
