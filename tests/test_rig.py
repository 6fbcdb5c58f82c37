"""The Rig end to end: presets, controllers, reuse, latency, hold, reachability."""

import numpy as np
import pytest
from pydrake.systems.analysis import ExtractSimulatorConfig

from drake_duallqr.poses import relative_pose
from drake_duallqr.rig import Rig
from drake_duallqr.scenario import KinematicArm, Latency, Predictor, Run, SimulatorConfig, preset
from drake_duallqr.scenario.drake_configs import same_config
from drake_duallqr.ur5e.plant import start_tool_pose


@pytest.fixture(scope="module")
def dual():
    return Rig(preset("paper", controller="dual", rho=0.0))


def test_paper_preset_dual_lqr_without_oscillation_meets_the_requirement(dual):
    r = dual.run(Run(axis="none", amplitude="none"))
    assert r.status == "ok"
    assert r.metrics["accuracy"] >= 0.88
    assert r.metrics["n_final"] > 20
    # Logged at 30 Hz over the model's 16 s, starting at the start pose.
    assert len(r.t) == pytest.approx(16 * 30 + 1, abs=1)
    np.testing.assert_allclose(r.x_WE[0], start_tool_pose(), atol=1e-9)
    # Ends at the target: in the target frame, within a few millimetres.
    assert np.linalg.norm(r.x_TE[-1, :3]) < 0.01


def test_the_simulator_is_the_scenarios_simulator_config():
    config = SimulatorConfig(max_step_size=0.05, publish_every_time_step=True, target_realtime_rate=4.0)
    station = Rig(preset("paper", simulator_config=config))
    assert same_config(ExtractSimulatorConfig(station.simulator), config)
    station.reset(Run())  # the scenario's realtime rate, unless the run sets its own
    assert station.simulator.get_target_realtime_rate() == 4.0
    station.reset(Run(), realtime_rate=0.0)
    assert station.simulator.get_target_realtime_rate() == 0.0


def test_reusing_the_station_gives_identical_runs(dual):
    a = dual.run(Run(goal="x+", axis="yaw", amplitude="medium"))
    dual.run(Run(goal="central", axis="x", amplitude="high"))
    b = dual.run(Run(goal="x+", axis="yaw", amplitude="medium"))
    np.testing.assert_array_equal(a.x_WE, b.x_WE)
    assert a.metrics == b.metrics


def test_target_follows_the_run(dual):
    r = dual.run(Run(goal="y-", axis="z", amplitude=0.05))
    x_rest = dual.target_default_pose("y-")
    # The disturbance is along the target's own z axis: a sin(t).
    d = relative_pose(x_rest, r.x_WT)
    np.testing.assert_allclose(d[:, 2], 0.05 * np.sin(r.t), atol=1e-9)
    np.testing.assert_allclose(d[:, [0, 1, 3, 4, 5]], 0.0, atol=1e-9)


@pytest.mark.parametrize("controller", ["inf", "single"])
def test_baselines_run_and_reach_the_goal(controller):
    st = Rig(preset("paper", controller=controller, rho=-0.3))
    r = st.run(Run(axis="none", amplitude="none"))
    assert r.metrics["accuracy"] >= 0.88
    assert np.linalg.norm(r.x_TE[-1, :3]) < 0.02


def test_latency_delays_the_measured_target():
    st = Rig(preset("paper", latency=Latency(0.1, 1 / 60)))
    r = st.run(Run(axis="x", amplitude="high"))
    # The measured target is the true one 0.1 s (3 log samples at 30 Hz) late, up to the
    # delay's 1/60 s sampling: 0.15 m/s peak speed x 1/60 s = 2.5 mm.
    np.testing.assert_allclose(r.x_WT_measured[10:], r.x_WT[7:-3], atol=2.6e-3)
    assert np.abs(r.x_WT_measured[10:] - r.x_WT[10:]).max() > 0.01  # and it is late
    np.testing.assert_allclose(r.x_WT_measured[0], r.x_WT[0], atol=1e-12)  # initialised, not zero


def test_reset_initialises_the_delay_predictor_and_moving_frame_dual_from_the_run():
    """Nothing but the systems' own initialization events starts them: the delay's
    register, the predictor's filters and the moving-frame DualLQR's target at t = 0 are
    the run's true target then, run after run on one Context."""
    st = Rig(preset("authors").with_yaml("{latency: {delay_s: 0.1, period_s: 0.016666666666666666}, predictor: {}}"))
    named = {s.get_name(): s for s in st.systems()}
    delay, predictor, dual = named["target_delay"], named["target_predictor"], named["dual_moving_frame"]
    for goal in ("central", "x+"):
        ctx = st.reset(Run(goal=goal, axis="x", amplitude="high"))
        x_WT0 = st.scene.x_WT.Eval(st.scene.x_WT.get_system().GetMyContextFromRoot(ctx))
        np.testing.assert_array_equal(
            delay.GetMyContextFromRoot(ctx).get_discrete_state_vector().get_value(), np.tile(x_WT0, 7)
        )
        estimate = predictor.estimate(predictor.GetMyContextFromRoot(ctx))
        assert estimate["initialized"]
        np.testing.assert_array_equal(estimate["c"], x_WT0)
        np.testing.assert_array_equal(dual.GetMyContextFromRoot(ctx).get_discrete_state(0).get_value(), x_WT0)
        np.testing.assert_array_equal(dual.GetMyContextFromRoot(ctx).get_discrete_state(1).get_value(), st.x_WS)
        np.testing.assert_allclose(dual.kernel(dual.GetMyContextFromRoot(ctx)).moving_frame(x_WT0), st.x_WS, atol=1e-12)


def test_the_predictor_compensates_the_latency():
    run = Run(axis="x", amplitude="high")
    delayed = Rig(preset("paper", latency=Latency(0.1, 1 / 600)))
    predicted = Rig(preset("paper", latency=Latency(0.1, 1 / 600), predictor=Predictor()))
    names = {s.get_name() for s in predicted.systems()}
    assert {"target_delay", "target_predictor"} <= names
    assert "target_predictor" not in {s.get_name() for s in delayed.systems()}
    a, b = delayed.run(run), predicted.run(run)
    np.testing.assert_array_equal(a.x_WT_measured, b.x_WT_measured)  # the same delay line
    assert a.metrics["accuracy"] < 0.9 and b.metrics["accuracy"] >= 0.95  # measured 0.80 and 1.00


def test_compute_delay_costs_accuracy():
    base = Rig(preset("paper")).run(Run(axis="roll", amplitude="high"))
    slow = Rig(preset("paper", compute_delay_s=0.1)).run(Run(axis="roll", amplitude="high"))
    assert slow.metrics["accuracy"] < base.metrics["accuracy"]


def test_first_order_hold_ramps_the_command_and_costs_accuracy():
    # IK at 60 Hz, so the arm sees the ramp between the 6 Hz control instants.
    run = Run(axis="x", amplitude="high")
    zoh = Rig(preset("paper", arm=KinematicArm(ik_rate_hz=60.0))).run(run)
    foh = Rig(preset("paper", arm=KinematicArm(ik_rate_hz=60.0, hold="first_order"))).run(run)
    step = {
        name: np.linalg.norm(np.diff(r.x_WE_desired[:, :3], axis=0), axis=1) for name, r in (("zoh", zoh), ("foh", foh))
    }
    # Zero-order: one jump per control period, constant between (4 of 5 log steps at 30 Hz).
    assert np.mean(step["zoh"] < 1e-9) == pytest.approx(0.8, abs=0.01)
    # First-order: the desired pose moves at every log sample, in steps a fifth of the size.
    assert np.all(step["foh"] > 1e-9)
    assert step["foh"].max() < 0.4 * step["zoh"].max()
    # Trailing the target by a period costs the high position oscillation its accuracy.
    assert zoh.metrics["accuracy"] == 1.0
    assert foh.metrics["accuracy"] < 0.95


def test_unreachable_goal_is_refused_with_the_reason(dual):
    with pytest.raises(ValueError, match="reach"):
        dual.check_reachable(Run(goal=[1.5, 0.0, 0.0, 0.0, 0.0, 0.0]))
    dual.check_reachable(Run(goal="central", axis="x", amplitude="high"))  # the protocol's goals are fine


def test_the_moving_frame_dual_fits_its_kernel_once_per_run(monkeypatch):
    """The run's end-frame LQR is fitted at the first control step only: the kernel's cache
    entry depends on the poses kept at initialization, not on an input that every step
    invalidates (which once cost 96 fits a run, the authors' DualLQR 6 times slower)."""
    from drake_duallqr.systems.moving_frame_dual import MovingFrameDualLqrController

    fits = []
    kernel_for = MovingFrameDualLqrController.kernel_for
    monkeypatch.setattr(
        MovingFrameDualLqrController, "kernel_for", lambda self, *a: fits.append(1) or kernel_for(self, *a)
    )
    st = Rig(preset("authors"))
    for goal in ("central", "x+"):
        assert st.run(Run(goal=goal, axis="x", amplitude="high")).status == "ok"
    assert len(fits) == 2
