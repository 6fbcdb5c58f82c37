import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.analysis import Simulator
from pydrake.systems.primitives import ConstantVectorSource

from drake_duallqr.poses import from_rigid_transform
from drake_duallqr.systems.pose_command import PoseCommand


def simulate(u, x0, t_end, delay=0.0):
    b = DiagramBuilder()
    cmd = b.AddSystem(PoseCommand(6.0, delay))
    b.Connect(b.AddSystem(ConstantVectorSource(x0)).get_output_port(), cmd.GetInputPort("x_WE"))
    b.Connect(b.AddSystem(ConstantVectorSource(u)).get_output_port(), cmd.GetInputPort("u_W"))
    d = b.Build()
    sim = Simulator(d)
    ctx = sim.get_mutable_context()
    cmd.set_initial_pose(cmd.GetMyMutableContextFromRoot(ctx), x0)
    sim.AdvanceTo(t_end)
    c = cmd.GetMyContextFromRoot(ctx)
    return cmd.GetOutputPort("x_WE_desired").Eval(c), from_rigid_transform(cmd.GetOutputPort("X_WE_desired").Eval(c))


def test_integrates_x_plus_dt_u_with_a_first_order_hold():
    x0 = np.array([0.3, -0.2, 0.6, 0.0, 0.1, 0.2])
    u = np.array([0.6, 0.0, -0.3, 0.0, 0.0, 0.6])
    # The command sampled at t = 0 is reached at t = 1/6, halfway at 1/12.
    x_half, X_half = simulate(u, x0, 1 / 12)
    np.testing.assert_allclose(x_half, x0 + u / 12, atol=1e-12)
    np.testing.assert_allclose(X_half, x_half, atol=1e-12)
    x_end, _ = simulate(u, x0, 1 / 6 - 1e-9)
    np.testing.assert_allclose(x_end, x0 + u / 6, atol=1e-8)


def test_compute_delay_holds_the_previous_pose():
    x0 = np.zeros(6)
    u = np.ones(6)
    x, _ = simulate(u, x0, 0.05, delay=0.06)
    np.testing.assert_allclose(x, x0)
    x, _ = simulate(u, x0, 1 / 6 - 1e-9, delay=0.06)
    np.testing.assert_allclose(x, u / 6, atol=1e-7)
    with pytest.raises(ValueError, match="compute_delay_s"):
        PoseCommand(6.0, 0.2)


def test_zero_order_hold_issues_a_due_command_at_once():
    """Systems updating at the control instant itself already see the new command."""
    cmd = PoseCommand(6.0, 0.0, hold="zero_order")
    ctx = cmd.CreateDefaultContext()
    x0 = np.array([0.3, -0.2, 0.6, 0.0, 0.1, 0.2])
    u = np.array([0.6, 0.0, -0.3, 0.0, 0.0, 0.6])
    cmd.set_initial_pose(ctx, x0)
    cmd.GetInputPort("x_WE").FixValue(ctx, x0)
    cmd.GetInputPort("u_W").FixValue(ctx, u)
    np.testing.assert_allclose(cmd.GetOutputPort("x_WE_desired").Eval(ctx), x0 + u / 6)
    # After the update the command is held from the state until the next instant.
    state = cmd.EvalUniquePeriodicDiscreteUpdate(ctx)
    ctx.SetDiscreteState(state.get_vector().get_value())
    ctx.SetTime(0.1)
    cmd.GetInputPort("x_WE").FixValue(ctx, x0 + 1.0)  # the arm moved: the held command does not
    np.testing.assert_allclose(cmd.GetOutputPort("x_WE_desired").Eval(ctx), x0 + u / 6)
    np.testing.assert_allclose(cmd.GetOutputPort("u_W_sampled").Eval(ctx), u)
    with pytest.raises(ValueError, match="hold"):
        PoseCommand(6.0, hold="linear")
