"""Your own cell: the start joints (``Scenario.start_q``) and the UR5e's base pose
(``Scenario.base_pose``), validated, round-tripped, simulated, checked for reach and
given on the command line."""

import subprocess
import sys

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform

from drake_duallqr.cli.parser import build_parser
from drake_duallqr.poses import compose_pose, pose_to_matrix, to_rigid_transform
from drake_duallqr.protocol import START_Q
from drake_duallqr.rig import Rig, check_reachable, start_frame
from drake_duallqr.scenario import Run, Scenario, preset
from drake_duallqr.systems.position_ik import PositionIk
from drake_duallqr.ur5e.kinematics import tool_pose
from drake_duallqr.ur5e.plant import arm_plant, start_tool_pose, tool_frame

#: A start of one's own: the paper's with the shoulder turned and the elbow opened a little.
MY_Q = [-0.3, -1.7, 1.7, -3.1, -2.4, 0.2]
SHIFT = [0.15, -0.1, 0.0, 0.0, 0.0, 0.0]
#: The arm straight up: the central goal, given in its start frame, is out of reach.
UPRIGHT_Q = [0.0, -1.5708, 0.0, -1.5708, 0.0, 0.0]


# ------------------------------------------------------------------ the scenario
def test_the_defaults_are_the_papers_cell():
    s = preset("paper")
    assert s.start_q is None and s.base_pose is None
    assert s.start_joints() is START_Q
    assert "start_q" not in s.to_yaml() and "base_pose" not in s.to_yaml()  # old files read the same


def test_good_values_are_kept_as_floats_and_round_trip_through_yaml(tmp_path):
    s = preset("grasp", start_q=MY_Q, base_pose=[0.2, 0, 0.1, 0, 0, 0.5])
    assert s.start_q == MY_Q and all(isinstance(v, float) for v in s.base_pose)
    np.testing.assert_array_equal(s.start_joints(), MY_Q)
    path = tmp_path / "mine.yaml"
    path.write_text(s.to_yaml())
    assert Scenario.from_yaml(path) == s
    path.write_text("preset: paper\nstart_q: [-0.3, -1.7, 1.7, -3.1, -2.4, 0.2]\nbase_pose: [0.15, -0.1, 0, 0, 0, 0]\n")
    loaded = Scenario.from_yaml(path)
    assert loaded.start_q == MY_Q and loaded.base_pose == SHIFT
    assert preset("paper").with_yaml("{start_q: null}").start_q is None


@pytest.mark.parametrize(
    "field, value, says",
    [
        ("start_q", [0.0] * 5, "start_q must be 6 finite"),
        ("start_q", [0.0] * 5 + [float("nan")], "start_q must be 6 finite"),
        ("start_q", [0.0] * 5 + [7.0], "joint limits"),
        ("start_q", [True] * 6, "start_q must be 6 finite"),
        ("base_pose", [0.0, 0.0, 0.0], "base_pose must be 6 finite"),
        ("base_pose", [0.0] * 5 + [float("inf")], "base_pose must be 6 finite"),
    ],
)
def test_bad_values_are_one_line_naming_the_field(field, value, says):
    with pytest.raises(ValueError, match=says) as exc:
        preset("paper", **{field: value})
    assert "\n" not in str(exc.value)
    s = preset("paper")
    setattr(s, field, value)  # as a YAML file would set it
    with pytest.raises(ValueError, match=field):
        s.validate()


def test_a_yaml_value_out_of_the_limits_is_refused_with_the_file_named(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("start_q: [0, 0, 0, 0, 0, 9]\n")
    with pytest.raises(ValueError, match=r"bad\.yaml: start_q must be within the UR5e's joint limits"):
        Scenario.from_yaml(path)


# ------------------------------------------------------------------ the arm plant
def test_the_arm_plant_is_cached_per_base_pose():
    assert arm_plant() is arm_plant(base_pose=None) is arm_plant(False, None)
    moved = arm_plant(base_pose=SHIFT)
    assert moved is arm_plant(base_pose=tuple(SHIFT)) and moved is not arm_plant()
    assert arm_plant(reflected_inertia=True, base_pose=SHIFT) is not moved
    X = [
        p.world_frame().CalcPoseInWorld(p.CreateDefaultContext())  # (the weld is the base body's pose)
        for p in (arm_plant(), moved)
    ]
    pose = [p.GetFrameByName("base").CalcPoseInWorld(p.CreateDefaultContext()) for p in (arm_plant(), moved)]
    assert X[0].IsExactlyIdentity() and X[1].IsExactlyIdentity()
    np.testing.assert_allclose(pose[1].translation() - pose[0].translation(), SHIFT[:3], atol=1e-15)
    np.testing.assert_array_equal(pose[1].rotation().matrix(), pose[0].rotation().matrix())


def test_the_start_frame_is_the_tool_at_the_start_joints_with_the_base_where_it_is():
    np.testing.assert_allclose(start_tool_pose(MY_Q), tool_pose(np.array(MY_Q)), atol=1e-12)
    base = [0.2, -0.1, 0.3, 0.0, 0.0, 0.7]
    np.testing.assert_allclose(
        start_tool_pose(MY_Q, base), compose_pose(np.array(base), tool_pose(np.array(MY_Q))), atol=1e-12
    )
    np.testing.assert_array_equal(start_frame(preset("paper")), start_tool_pose())


# ------------------------------------------------------------------ runs
def test_a_run_from_another_start_starts_where_forward_kinematics_says_and_completes():
    r = Rig(preset("paper", start_q=MY_Q)).run(Run(goal="x+", axis="x", amplitude="high"))
    # (the goal is in the start frame: the approach is the paper's from elsewhere)
    assert r.status == "ok" and r.metrics["accuracy"] >= 0.88
    np.testing.assert_allclose(r.q[0], MY_Q, atol=1e-12)
    np.testing.assert_allclose(r.x_WE[0], tool_pose(np.array(MY_Q)), atol=1e-9)


def test_a_shifted_base_moves_the_whole_run_rigidly():
    """Translated base, goals in the start frame: the same run moved by the shift. The
    joints and the tool in the target frame agree to round-off (measured: 1e-15); the
    metrics to 1e-6 (rotation_rad sums arccos of near-identity rotations, which turns
    1e-16 into ~1e-8 per step; measured 4e-7)."""
    run = Run(goal="x+", axis="x", amplitude="high")
    a = Rig(preset("paper")).run(run)
    b = Rig(preset("paper", base_pose=SHIFT)).run(run)
    assert a.status == b.status == "ok"
    np.testing.assert_allclose(b.q, a.q, atol=1e-12)
    np.testing.assert_allclose(
        b.x_WE[:, :3] - a.x_WE[:, :3], np.broadcast_to(SHIFT[:3], a.x_WE[:, :3].shape), atol=1e-12
    )
    np.testing.assert_allclose(b.x_TE, a.x_TE, atol=1e-12)
    assert a.metrics.keys() == b.metrics.keys()
    for k, v in a.metrics.items():
        assert b.metrics[k] == (v if v is None else pytest.approx(v, rel=1e-6, abs=1e-6)), k


def test_the_grasp_scene_starts_at_the_start_joints_in_a_cell_of_its_own():
    """A short grasp-preset run (0.1 s): the dynamic arm, its IK and servoJ filter start
    at rest at ``start_q``, the base shifted."""
    st = Rig(preset("grasp", start_q=MY_Q, base_pose=SHIFT))
    st.reset(Run())
    st.simulator.AdvanceTo(0.1)
    r = st.result(Run(), 0.0)
    np.testing.assert_allclose(r.q[0], MY_Q, atol=1e-9)
    np.testing.assert_allclose(r.x_WE[0], start_tool_pose(MY_Q, SHIFT), atol=1e-9)
    np.testing.assert_allclose(st.x_WS, start_tool_pose(MY_Q, SHIFT), atol=0)
    assert np.all(np.isfinite(r.x_WE))


def test_a_start_whose_goals_leave_the_reach_is_refused_in_one_line():
    s = preset("paper", start_q=UPRIGHT_Q)
    with pytest.raises(
        ValueError, match=r"the goal .* is not reachable by the UR5e .*, from start_q \[0, -1.571"
    ) as exc:
        check_reachable(s, Run())
    assert "\n" not in str(exc.value)
    check_reachable(preset("paper", start_q=MY_Q), Run(axis="x", amplitude="high"))  # a sensible start is fine


def test_a_start_below_the_floor_is_refused():
    low = preset("paper", base_pose=[0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    for refuse in (lambda: check_reachable(low, Run()), lambda: Rig(low)):
        with pytest.raises(ValueError, match=r"below the floor: z = -0\.36\d m in the world") as exc:
            refuse()
        assert "with base_pose [0, 0, -1, 0, 0, 0]" in str(exc.value)


def test_the_position_ik_solves_in_the_bases_frame():
    """The authors' IK (numpy, in base_link) with the base moved: the same joints for the
    same tool pose relative to the base."""
    base = np.array([0.2, -0.1, 0.05, 0.0, 0.0, 0.4])
    X_BE = RigidTransform(pose_to_matrix(tool_pose(np.array(MY_Q))))
    q = []
    for pose, X in ((None, X_BE), (base, to_rigid_transform(base) @ X_BE)):
        ik = PositionIk(0.1, base_pose=pose)
        ctx = ik.CreateDefaultContext()
        ik.SetPositions(ctx, np.array(MY_Q) + 0.05)  # (near: one solve converges)
        ik.get_X_AE_desired_input_port().FixValue(ctx, AbstractValue.Make(X))
        ctx.get_mutable_discrete_state().SetFrom(ik.EvalUniquePeriodicDiscreteUpdate(ctx))
        assert ik.failures(ctx) == 0
        q.append(ik.get_joint_positions_output_port().Eval(ctx))
    np.testing.assert_allclose(q[1], q[0], atol=1e-9)
    plant = arm_plant(base_pose=base)
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q[1])  # the plant at that base agrees (to the solve's tolerance, E < 1e-6)
    np.testing.assert_allclose(
        tool_frame(plant).CalcPoseInWorld(ctx).translation(), (to_rigid_transform(base) @ X_BE).translation(), atol=1e-4
    )


def test_a_hardware_station_refuses_a_simulated_cell():
    from drake_duallqr.hardware_rig import HardwareRig, hardware_scenario

    for field in ("start_q", "base_pose"):
        with pytest.raises(ValueError, match=f"{field} is for simulation"):
            HardwareRig(hardware_scenario(**{field: MY_Q if field == "start_q" else SHIFT}), None, None)


# ------------------------------------------------------------------ the command line
def test_the_options_parse_six_numbers():
    args = build_parser().parse_args(
        ["simulate", "--start-q=-0.3,-1.7,1.7,-3.1,-2.4,0.2", "--base-pose", "0.15,-0.1,0,0,0,0"]
    )
    assert args.start_q == MY_Q and args.base_pose == SHIFT
    args = build_parser().parse_args(["simulate"])
    assert args.start_q is None and args.base_pose is None
    # a first angle below zero may follow the option after a space, as --rho's values do
    from drake_duallqr.cli.entry import _join_negative_values

    argv = _join_negative_values(
        ["simulate", "--start-q", "-0.3,-1.7,1.7,-3.1,-2.4,0.2", "--base-pose", "-0.1,0,0,0,0,0"]
    )
    args = build_parser().parse_args(argv)
    assert args.start_q == MY_Q and args.base_pose == [-0.1, 0.0, 0.0, 0.0, 0.0, 0.0]


def _simulate(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "drake_duallqr.cli", "simulate", *args, "--no-replay"],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def test_bad_cell_options_give_one_line_and_a_non_zero_exit(tmp_path):
    for args, msg, code in [
        (("--start-q", "1,2"), "expected six finite numbers", 2),
        (("--base-pose", "0,0,0,0,0,nan"), "expected six finite numbers", 2),
        (("--start-q=0,0,0,0,0,7",), "joint limits", 1),
        (("--start-q=0,-1.5708,0,-1.5708,0,0",), "not reachable by the UR5e", 1),
        (("--base-pose=0,0,-1,0,0,0",), "below the floor", 1),
    ]:
        r = _simulate(*args, cwd=tmp_path)
        assert r.returncode == code, r.stderr
        lines = [line for line in r.stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and msg in lines[0] and lines[0].startswith("duallqr simulate: error:"), r.stderr


def test_simulate_runs_in_a_cell_of_ones_own(tmp_path):
    r = _simulate("--start-q=-0.3,-1.7,1.7,-3.1,-2.4,0.2", "--base-pose", "0.15,-0.1,0,0,0,0", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert '"status": "ok"' in r.stdout


def test_the_app_runs_in_a_cell_of_ones_own():
    from drake_duallqr import app as A
    from drake_duallqr.visualization import make_meshcat

    app = A.App(
        make_meshcat(), "paper", realtime_rate=0.0, clicks=lambda name: 0, cell={"start_q": MY_Q, "base_pose": SHIFT}
    )
    assert app.station.scenario.start_q == MY_Q and app.station.scenario.base_pose == SHIFT
    result = app.run()
    np.testing.assert_allclose(result.x_WE[0], start_tool_pose(MY_Q, SHIFT), atol=1e-9)
    assert result.status == "ok"
    args = build_parser().parse_args(
        ["app", "--start-q=-0.3,-1.7,1.7,-3.1,-2.4,0.2", "--base-pose", "0.15,-0.1,0,0,0,0"]
    )
    assert args.start_q == MY_Q and args.base_pose == SHIFT
