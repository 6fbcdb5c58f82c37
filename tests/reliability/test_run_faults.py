"""Faults during a run: unreachable goals, a stuck differential IK, a NaN target (R-rows)."""

import json
import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from drake_duallqr.poses import relative_pose
from drake_duallqr.protocol import START_Q
from drake_duallqr.rig import Rig
from drake_duallqr.scenario import Run, preset
from drake_duallqr.ur5e.constants import UR5E_DH
from drake_duallqr.ur5e.plant import tool_frame

# Reachable at rest (0.92 m from the shoulder) but not while oscillating along its y axis.
EDGE_GOAL = "0.5382,0.2603,-0.133,0.0047,0.0069,1.4632"


@pytest.fixture(scope="module")
def dual():
    return Rig(preset("paper", controller="dual"))


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if a run is simulated: refusals must come first."""

    def refuse(*a, **k):
        raise AssertionError("Rig.run was called for a refused run")

    monkeypatch.setattr(Rig, "run", refuse)


@pytest.mark.parametrize(
    "goal, extra, message",
    [
        (
            "1.5,0,0,0,0,0",
            [],
            r"^duallqr simulate: error: the goal is out of the UR5e's reach: 1\.90 m from the shoulder \(at most 1\.01 m\)$",
        ),
        (
            EDGE_GOAL,
            ["--axis", "y", "--amplitude", "high"],
            r"^duallqr simulate: error: the oscillating target at t = 3\.93 s is out of the UR5e's reach: 1\.02 m from the shoulder",
        ),
    ],
    ids=["goal", "oscillation"],
)
def test_unreachable_goal_is_refused_before_simulating(tmp_path, cli_main, no_simulation, goal, extra, message):
    replay, samples = tmp_path / "replay.html", tmp_path / "samples.parquet"
    replay.write_text("previous replay")
    line = cli_main("simulate", f"--goal={goal}", *extra, "--record", replay, "--out", samples).one_line_error()
    assert re.search(message, line), line
    assert replay.read_text() == "previous replay" and not samples.exists()


def test_the_edge_goal_itself_is_reachable(dual):
    dual.check_reachable(Run(goal=[float(v) for v in EDGE_GOAL.split(",")], axis="x", amplitude="high"))


def _sigma_min(plant, q):
    from pydrake.multibody.tree import JacobianWrtVariable

    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    E = tool_frame(plant)
    J = plant.CalcJacobianSpatialVelocity(
        ctx, JacobianWrtVariable.kQDot, E, np.zeros(3), plant.world_frame(), plant.world_frame()
    )
    return np.linalg.svd(J, compute_uv=False).min()


def test_differential_ik_stuck_at_a_singularity_finishes_with_a_status(dual):
    """A caller that skips check_reachable: the target 2.3 m out along the central goal's
    direction pulls the arm straight, through the elbow singularity. The run finishes,
    says ik_stuck, and every logged signal is finite."""
    shoulder = np.array([0.0, 0.0, UR5E_DH.d[0]])
    x = dual.target_default_pose("central")
    x[:3] = shoulder + 4.0 * (x[:3] - shoulder)
    r = dual.run(Run(goal=list(relative_pose(dual.x_WS, x)), axis="none", amplitude="none"))
    assert r.status == "ik_stuck"
    assert r.metrics["ik_error_max_m"] > 0.02
    for name in ("x_WE", "x_WE_desired", "u_W", "x_TE"):
        assert np.all(np.isfinite(getattr(r, name))), name
    q = dual.scene.ik.get_output_port().Eval(dual.scene.ik.GetMyContextFromRoot(dual.context))
    assert np.all(np.isfinite(q))
    assert _sigma_min(dual.scene.plant, q) < 0.2 * _sigma_min(dual.scene.plant, START_Q)  # near singular
    # The Rig is not damaged: the next run is normal.
    assert dual.run(Run(axis="none", amplitude="none")).status == "ok"


# ----------------------------------------------------------------------------- NaN target
# A target source that reports NaN for 5 s <= t < 6 s (a dropped tracker), run in a
# subprocess because Drake may abort the process (see docs/reliability.md).
NAN_SCRIPT = textwrap.dedent(
    """
    import json, sys
    import numpy as np
    from drake_duallqr.systems import oscillating_apple as OA

    _calc = OA.OscillatingApple._calc_x_WT
    fault = [True]

    def calc(self, context, output):
        _calc(self, context, output)
        if fault[0] and 5.0 <= context.get_time() < 6.0:
            output.get_mutable_value()[:] = np.nan

    OA.OscillatingApple._calc_x_WT = calc
    from drake_duallqr.scenario import Run, preset
    from drake_duallqr.rig import Rig

    st = Rig(preset("paper", controller=sys.argv[1]))
    r = st.run(Run(axis="x", amplitude="high"))
    window = (r.t > 5.0 + 1e-6) & (r.t < 6.0 - 1e-6)
    fault[0] = False
    print(json.dumps({
        "status": r.status,
        "finite": {k: bool(np.all(np.isfinite(getattr(r, k)))) for k in ("x_WE", "x_WE_desired", "u_W")},
        "held_spread": float(np.ptp(r.x_WE_desired[window], axis=0).max()),
        "u_in_window": float(np.abs(r.u_W[window]).max()),
        "after_ok": st.run(Run(axis="x", amplitude="high")).status,
    }))
    """
)


def _nan_run(controller):
    p = subprocess.run([sys.executable, "-c", NAN_SCRIPT, controller], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, f"exit {p.returncode}: {p.stderr.strip().splitlines()[-1:] if p.stderr.strip() else ''}"
    return json.loads(p.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("controller", ["dual", "single", "inf"])
def test_nan_target_mid_run_holds_and_flags_the_run(controller):
    out = _nan_run(controller)
    assert out["status"] == "target_nan"
    assert all(out["finite"].values()), out
    assert out["held_spread"] < 1e-9  # the commanded pose is held while the target is unknown
    assert out["u_in_window"] == 0.0
    assert out["after_ok"] == "ok"  # the next run on the same Rig is clean


def test_pose_command_holds_on_a_non_finite_command():
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from drake_duallqr.systems.pose_command import PoseCommand

    for hold in ("zero_order", "first_order"):
        b = DiagramBuilder()
        cmd = b.AddSystem(PoseCommand(6.0, 0.0, hold=hold))
        x0 = np.array([0.3, -0.2, 0.6, 0.0, 0.1, 0.2])
        b.Connect(b.AddSystem(ConstantVectorSource(x0)).get_output_port(), cmd.get_x_WE_input_port())
        u = b.AddSystem(ConstantVectorSource(np.full(6, np.nan)))
        b.Connect(u.get_output_port(), cmd.get_u_W_input_port())
        sim = Simulator(b.Build())
        ctx = cmd.GetMyMutableContextFromRoot(sim.get_mutable_context())
        cmd.set_initial_pose(ctx, x0)
        sim.AdvanceTo(0.45)  # three control instants (0, 1/6, 1/3), all with a NaN command
        np.testing.assert_array_equal(cmd.get_x_WE_desired_output_port().Eval(ctx), x0)
        np.testing.assert_array_equal(cmd.get_u_W_sampled_output_port().Eval(ctx), np.zeros(6))
        assert cmd.held_steps(ctx) == 3
