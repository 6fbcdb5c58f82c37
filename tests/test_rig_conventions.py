"""Each convention end to end through a Rig run: it changes what it should and
nothing else (the kernels' and systems' own tests check the maths)."""

import os
import subprocess
import sys

import numpy as np
import pytest

from drake_duallqr.conventions import AUTHORS, shipped_model_path
from drake_duallqr.learning.demos import Demonstrations, demonstrations_from_table
from drake_duallqr.learning.synthetic import generate_demonstrations
from drake_duallqr.learning.tpgmm import fit_tpgmm
from drake_duallqr.poses import compose_pose, pose_to_matrix
from drake_duallqr.rig import Rig
from drake_duallqr.scenario import Run, preset
from drake_duallqr.systems.moving_frame_dual import MovingFrameDualLqrController
from drake_duallqr.ur5e.ik import pose_error
from drake_duallqr.ur5e.plant import start_tool_pose

GOAL = np.array([0.2171, 0.2657, -0.2621, 0.0047, 0.0069, 1.4632])  # the central goal


def _same_run(a, b):
    for k in ("x_WE", "x_WE_desired", "u_W", "x_WT"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    assert a.metrics == b.metrics


def _differ(a, b, at_least=1e-4):
    assert np.max(np.abs(a.x_WE - b.x_WE)) > at_least


@pytest.fixture(scope="module")
def one_orientation_models():
    """Demonstrations whose start frames all have the start tool pose's orientation and
    whose end frames all have the central goal's, trained both ways."""
    d = demonstrations_from_table(generate_demonstrations(8, seed=3), n_samples=30)
    x = d.x_W.copy()
    x[:, 0, 3:] = start_tool_pose()[3:]
    x[:, -1, 3:] = compose_pose(start_tool_pose(), GOAL)[3:]
    demos = Demonstrations(x_W=x, time=d.time, durations=d.durations, labels=d.labels)
    return {t: fit_tpgmm(demos, n_components=3, seed=0, frame_transform=t) for t in ("proper", "mirrored")}


@pytest.mark.parametrize("controller", ["dual", "inf", "single"])
def test_mirrored_is_proper_while_the_frames_keep_their_demonstrated_orientation(one_orientation_models, controller):
    """The harmless case end to end: no target rotation at run time and one frame
    orientation in the demonstrations, the mirrored transform (trained and run) gives the
    proper transform's run; a rolling target makes them differ."""
    runs = {}
    for t, model in one_orientation_models.items():
        station = Rig(preset("paper", controller=controller, conventions={"frame_transform": t}), model=model)
        runs[t] = [station.run(Run(goal="central", axis=a, amplitude="high")) for a in ("none", "x", "roll")]
    for a, b in zip(runs["proper"][:2], runs["mirrored"][:2]):
        np.testing.assert_allclose(a.x_WE, b.x_WE, atol=1e-9)  # EM on rotated data: round-off only
        np.testing.assert_allclose(a.u_W, b.u_W, atol=1e-7)
        assert a.metrics["accuracy"] == b.metrics["accuracy"]
    _differ(runs["proper"][2], runs["mirrored"][2])


def test_a_run_refuses_a_model_of_other_frame_conventions(one_orientation_models, tmp_path):
    path = tmp_path / "proper.npz"
    one_orientation_models["proper"].save(path)
    with pytest.raises(
        ValueError,
        match=f"^model {path} was trained with frame_transform=proper, but the run's conventions say frame_transform=mirrored",
    ) as info:
        Rig(preset("authors", model=str(path)))
    assert "\n" not in str(info.value)
    with pytest.raises(ValueError, match="was trained with frame_transform=mirrored"):
        Rig(preset("paper"), model=one_orientation_models["mirrored"])
    with pytest.raises(ValueError, match="no shipped model was trained with frame_transform=mirrored, em_init=kbins"):
        Rig(preset("paper", conventions=["frame_transform=mirrored"]))


def test_gmr_covariance_changes_the_gains_only():
    run = Run(goal="central", axis="roll", amplitude="high")
    for controller in ("dual", "inf"):
        paper = Rig(preset("paper", controller=controller))
        mm = Rig(preset("paper", controller=controller, conventions={"gmr_covariance": "moment_matched"}))
        assert sorted(s.get_name() for s in paper.systems()) == sorted(s.get_name() for s in mm.systems())
        _differ(paper.run(run), mm.run(run))
    # With one component there is no spread of means: the same run.
    d = demonstrations_from_table(generate_demonstrations(6, seed=1), n_samples=30)
    model = fit_tpgmm(d, n_components=1)
    _same_run(
        *(
            Rig(preset("paper", controller="dual", conventions={"gmr_covariance": c}), model=model).run(run)
            for c in ("paper", "moment_matched")
        )
    )


def test_the_moving_frame_changes_dual_lqr_only():
    run = Run(goal="x+", axis="pitch", amplitude="high")
    dual = Rig(preset("paper", conventions={"dual_end_state": "moving_frame"}))
    names = {s.get_name() for s in dual.systems()}
    assert isinstance(dual.diagram.GetSubsystemByName("dual_moving_frame"), MovingFrameDualLqrController)
    assert not {"lqr_S", "lqr_T", "combiner"} & names
    _differ(Rig(preset("paper")).run(run), dual.run(run))
    for controller in ("inf", "single"):
        _same_run(
            Rig(preset("paper", controller=controller)).run(run),
            Rig(preset("paper", controller=controller, conventions={"dual_end_state": "moving_frame"})).run(run),
        )


def test_the_moving_frame_gains_follow_the_target_at_t0():
    """Two runs on one Rig with different goals fit different end gains; running the
    first again gives the first run."""
    station = Rig(preset("paper", conventions={"dual_end_state": "moving_frame"}))
    a, b, a2 = (station.run(Run(goal=g, axis="none", amplitude="none")) for g in ("central", "yaw-", "central"))
    _same_run(a, a2)
    _differ(a, b)
    assert a.status == "ok" and np.linalg.norm(a.x_TE[-1, :3]) < 0.02


def test_time_index_changes_every_controller():
    run = Run(goal="central", axis="x", amplitude="high")
    for controller in ("dual", "inf", "single"):
        _differ(
            Rig(preset("paper", controller=controller)).run(run),
            Rig(preset("paper", controller=controller, conventions={"time_index": "authors"})).run(run),
        )


PHASE_CODE = "from drake_duallqr.rig import Rig; from drake_duallqr.scenario import preset, Run; print(repr(Rig(preset('paper', conventions=['phase=random'])).phase(Run(goal='y+', axis='yaw'))))"


def test_the_random_phase_is_the_run_ids_in_any_process():
    station = Rig(preset("paper", conventions={"phase": "random"}))
    run = Run(goal="y+", axis="yaw")
    assert station.run_key(run) == "dual|+0.00|yaw|high|y+"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    other = [
        float(
            subprocess.run(
                [sys.executable, "-c", PHASE_CODE], capture_output=True, text=True, check=True, env=env
            ).stdout
        )
        for _ in range(2)
    ]
    assert other == [station.phase(run)] * 2 and 0.0 < station.phase(run) < 2 * np.pi
    assert station.phase(Run(goal="y-", axis="yaw")) != station.phase(run)
    assert Rig(preset("paper")).phase(run) == 0.0
    # The target starts where its phase says: sin(phase) of the way along its axis.
    r = station.run(Run(goal="central", axis="x", amplitude="high"))
    x_T0 = np.linalg.solve(pose_to_matrix(compose_pose(start_tool_pose(), GOAL)), np.r_[r.x_WT[0, :3], 1.0])[:3]
    np.testing.assert_allclose(
        x_T0, [0.15 * np.sin(station.phase(Run(goal="central", axis="x"))), 0.0, 0.0], atol=1e-12
    )
    with pytest.raises(
        ValueError,
        match="the random-phase convention draws the phase from the run id; the run's own phase must be 0, got 1.0",
    ):
        station.run(Run(phase=1.0))


def test_position_ik_puts_the_tool_on_each_command_at_once():
    station = Rig(preset("paper", conventions={"ik": "position"}))
    assert "position_ik" in {s.get_name() for s in station.systems()}
    r = station.run(Run(goal="central", axis="roll", amplitude="high"))
    assert r.status == "ok"
    # Every 30 Hz sample between control instants (one at an instant is logged before
    # the IK's update there, with the command already new): E = e'e / 2 below the solver's 1e-6.
    between = np.mod(r.t * 6.0 + 1e-6, 1.0) > 1e-3
    assert between.sum() == 4 * 96
    E = [
        0.5 * float(e @ e)
        for e in (
            pose_error(pose_to_matrix(a), pose_to_matrix(d)) for a, d in zip(r.x_WE[between], r.x_WE_desired[between])
        )
    ]
    assert max(E) < 1e-6
    diff = Rig(preset("paper")).run(Run(goal="central", axis="roll", amplitude="high"))
    _differ(diff, r, at_least=1e-5)


def test_the_authors_preset_runs_the_shipped_authors_model():
    station = Rig(preset("authors", controller="inf"))
    assert station.model.training_conventions == {k: v for k, v in AUTHORS.training().items() if k != "n_components"}
    assert station.model.n_components == 5 and station.conventions == AUTHORS
    r = station.run(Run(goal="central", axis="pitch", amplitude="high"))
    assert r.status == "ok" and r.summary()["conventions"] == "authors"
    assert Rig(preset("paper")).run(Run()).summary()["conventions"] == "paper"
    assert shipped_model_path(station.scenario.conventions).name == "model_authors.npz"


def test_the_authors_conventions_run_on_the_simulated_robot_too():
    """The hardware station wires the same controllers: the moving-frame DualLQR gets its
    gains from the measured apple and start pose, the IK is the position-level one."""
    from drake_duallqr.drivers.clocks import SimulatedClock
    from drake_duallqr.drivers.rtde_sim import SimulatedUr5e
    from drake_duallqr.drivers.rtde_sim_interfaces import simulated_interfaces
    from drake_duallqr.hardware_rig import (
        HardwareRig,
        attach_simulated_apple,
        hardware_scenario,
        make_apple_source,
    )
    from drake_duallqr.protocol import START_Q
    from drake_duallqr.systems.position_ik import PositionIk
    from drake_duallqr.ur5e.kinematics import tool_pose

    clock = SimulatedClock()
    robot = SimulatedUr5e(clock=clock)
    source = make_apple_source("sim", clock, tool_pose(START_Q))
    attach_simulated_apple(robot, source)
    station = HardwareRig(
        hardware_scenario(rho=-1.2, conventions="authors"), simulated_interfaces(robot), source, clock=clock
    )
    kinds = {type(s) for s in station.systems()}
    assert {MovingFrameDualLqrController, PositionIk} <= kinds
    result = station.run()
    assert result.fault == "" and result.conventions == "authors" and robot.servo_commands > 1000
