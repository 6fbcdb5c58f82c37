import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_duallqr.poses import from_rigid_transform
from drake_duallqr.systems.pose_command import PoseCommand


def simulate(u, x0, t_end, delay=0.0):
    b = DiagramBuilder()
    cmd = b.AddSystem(PoseCommand(6.0, delay))
    b.Connect(b.AddSystem(ConstantVectorSource(x0)).get_output_port(), cmd.get_x_WE_input_port())
    b.Connect(b.AddSystem(ConstantVectorSource(u)).get_output_port(), cmd.get_u_W_input_port())
    d = b.Build()
    sim = Simulator(d)
    ctx = sim.get_mutable_context()
    cmd.set_initial_pose(cmd.GetMyMutableContextFromRoot(ctx), x0)
    sim.AdvanceTo(t_end)
    c = cmd.GetMyContextFromRoot(ctx)
    return cmd.get_x_WE_desired_output_port().Eval(c), from_rigid_transform(cmd.get_X_WE_desired_output_port().Eval(c))


def test_integrates_x_plus_dt_u_with_a_first_order_hold():
    x0 = np.array([0.3, -0.2, 0.6, 0.0, 0.1, 0.2])
    u = np.array([0.6, 0.0, -0.3, 0.0, 0.0, 0.6])
    # The command sampled at t = 0 is reached at t = 1/6, halfway at 1/12.
    x_half, X_half = simulate(u, x0, 1 / 12)
    np.testing.assert_allclose(x_half, x0 + u / 12, atol=1e-12)
    np.testing.assert_allclose(X_half, x_half, atol=1e-12)
    x_end, _ = simulate(u, x0, 1 / 6 - 1e-9)
    np.testing.assert_allclose(x_end, x0 + u / 6, atol=1e-8)


def test_compute_delay_shifts_the_whole_first_order_ramp_by_the_delay():
    """The stream is the undelayed one, d later: the ramp of the command sampled at t_k
    runs over [t_k + d, t_{k+1} + d]. (Before the compute-delay fix the ramp was squeezed into
    [t_k + d, t_{k+1}], so an IK sampling at the control instants saw no delay at all.)"""
    x0, u, d = np.zeros(6), np.ones(6), 0.06
    x, _ = simulate(u, x0, 0.05, delay=d)
    np.testing.assert_allclose(x, x0)
    x, _ = simulate(u, x0, d + 1 / 12, delay=d)
    np.testing.assert_allclose(x, x0 + u / 12, atol=1e-12)
    undelayed, _ = simulate(u, x0, 0.11)
    x, _ = simulate(u, x0, 0.11 + d, delay=d)
    np.testing.assert_allclose(x, undelayed, atol=1e-12)
    # After the next control instant the previous ramp still runs until 1/6 + d.
    x, _ = simulate(u, x0, 1 / 6 + 0.03, delay=d)
    np.testing.assert_allclose(x, x0 + u * (1 / 6 + 0.03 - d), atol=1e-12)
    with pytest.raises(ValueError, match="compute_delay_s"):
        PoseCommand(6.0, 0.2)


def test_compute_delay_issues_a_zero_order_command_at_t_k_plus_d():
    d = 0.05
    cmd = PoseCommand(6.0, d, hold="zero_order")
    ctx = cmd.CreateDefaultContext()
    x0, u = np.array([0.3, -0.2, 0.6, 0.0, 0.1, 0.2]), np.array([0.6, 0.0, -0.3, 0.0, 0.0, 0.6])
    cmd.set_initial_pose(ctx, x0)
    cmd.get_x_WE_input_port().FixValue(ctx, x0)
    cmd.get_u_W_input_port().FixValue(ctx, u)
    np.testing.assert_array_equal(cmd.get_x_WE_desired_output_port().Eval(ctx), x0)  # no feedthrough with a delay
    ctx.SetDiscreteState(cmd.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector().get_value())
    for t, expected in ((d - 1e-6, x0), (d, x0 + u / 6), (1 / 6, x0 + u / 6)):
        ctx.SetTime(t)
        np.testing.assert_allclose(cmd.get_x_WE_desired_output_port().Eval(ctx), expected, atol=1e-15)
    # The next instant: the previous command holds until 1/6 + d.
    cmd.get_x_WE_input_port().FixValue(ctx, x0 + u / 6)
    ctx.SetTime(1 / 6)
    ctx.SetDiscreteState(cmd.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector().get_value())
    ctx.SetTime(1 / 6 + d / 2)
    np.testing.assert_allclose(cmd.get_x_WE_desired_output_port().Eval(ctx), x0 + u / 6, atol=1e-15)
    ctx.SetTime(1 / 6 + d)
    np.testing.assert_allclose(cmd.get_x_WE_desired_output_port().Eval(ctx), x0 + u / 3, atol=1e-15)


def test_zero_order_hold_issues_a_due_command_at_once():
    """Systems updating at the control instant itself already see the new command."""
    cmd = PoseCommand(6.0, 0.0, hold="zero_order")
    ctx = cmd.CreateDefaultContext()
    x0 = np.array([0.3, -0.2, 0.6, 0.0, 0.1, 0.2])
    u = np.array([0.6, 0.0, -0.3, 0.0, 0.0, 0.6])
    cmd.set_initial_pose(ctx, x0)
    cmd.get_x_WE_input_port().FixValue(ctx, x0)
    cmd.get_u_W_input_port().FixValue(ctx, u)
    np.testing.assert_allclose(cmd.get_x_WE_desired_output_port().Eval(ctx), x0 + u / 6)
    # After the update the command is held from the state until the next instant.
    state = cmd.EvalUniquePeriodicDiscreteUpdate(ctx)
    ctx.SetDiscreteState(state.get_vector().get_value())
    ctx.SetTime(0.1)
    cmd.get_x_WE_input_port().FixValue(ctx, x0 + 1.0)  # the arm moved: the held command does not
    np.testing.assert_allclose(cmd.get_x_WE_desired_output_port().Eval(ctx), x0 + u / 6)
    np.testing.assert_allclose(cmd.get_u_W_sampled_output_port().Eval(ctx), u)
    with pytest.raises(ValueError, match="hold"):
        PoseCommand(6.0, hold="linear")
