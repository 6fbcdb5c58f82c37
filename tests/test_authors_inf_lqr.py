"""InfLQR under the authors' frame convention (``inf_frame=start``) against a replica of
their tick (benchmarks/_authors_code.py ``inf_tick``, written operation by operation from
their ``timer_callback``), on the logged states of closed-loop runs with a rotated start
frame: every control step's goal to round-off."""

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drake_duallqr.poses import pose_to_matrix
from drake_duallqr.rig import Rig
from drake_duallqr.scenario import Run, preset
from drake_duallqr.systems.inf_lqr import INF_FRAMES, InfLqrController

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from _authors_code import TOOL_QUAT, inf_tick, quat2mat, time_index  # noqa: E402

# The start frame: the paper's start position, turned well away from the tool's start
# orientation, so S-frame and world computations cannot agree by accident.
X_WS_ROTATED = np.array([0.3164029, -0.27635444, 0.63992271, 0.25, -0.2, 0.6])


def _tf(X):
    """A TF transform (translation, quaternion w x y z) of a 4x4 matrix, through scipy
    (not the project's pose code)."""
    x, y, z, w = Rotation.from_matrix(X[:3, :3]).as_quat()
    return X[:3, 3].copy(), (w, x, y, z)


def _replica_goals(model, res, x_WS, rate_hz):
    """The replica's goal (4x4, in the world, for the tool frame E) at every control
    instant of the run, from the logged tool and target poses; and the instants' log rows.

    The position IK applies each goal at its instant and the arm holds between instants,
    so the tool pose the controller saw at instant ``j`` is the one logged over the
    period before it (a log sample that floating point puts a hair after the instant
    already shows the new pose); the target moves continuously and is taken at the
    instant's row."""
    tool = np.eye(4)
    tool[:3, :3] = quat2mat(TOOL_QUAT)
    X_WS = pose_to_matrix(x_WS)
    X_SW = np.linalg.inv(X_WS)
    N = model.n_steps
    j = np.round(res.t * rate_hz)
    rows = np.flatnonzero(np.abs(res.t * rate_hz - j) < 1e-9)
    goals = []
    for i in rows:
        t = j[i] / rate_hz
        assert time_index(t, N) == int(j[i]) * (N - 2) // N or time_index(t, N) == N - 2
        seen = res.x_WE[max(i - 1, 0)]
        if i > 0:  # the arm held over the period (the logged samples between instants)
            np.testing.assert_array_equal(res.x_WE[max(i - 4, 0) : i], np.broadcast_to(seen, (min(i, 4), 6)))
        tf_SE = _tf(X_SW @ pose_to_matrix(seen))
        tf_ST = _tf(X_SW @ pose_to_matrix(res.x_WT[i]))
        identity = (np.zeros(3), (1.0, 0.0, 0.0, 0.0))  # tf_MS: only rotates their log of u
        goal, _, _ = inf_tick(model, np.zeros(6), model.time_axis, t, tf_SE, tf_ST, identity, _tf(X_WS), [])
        goals.append(goal @ tool)  # their goal is for the flange through tool_ik_transform
    return rows, np.array(goals)


@pytest.fixture(scope="module")
def station():
    return Rig(preset("authors", controller="inf"), x_WS=X_WS_ROTATED)


@pytest.mark.parametrize(
    "run",
    [
        Run(goal="central", axis="roll", amplitude="high"),
        Run(goal="yaw-", axis="x", amplitude="medium"),
        Run(goal="z+", axis="pitch", amplitude="high"),
    ],
)
def test_every_goal_is_the_authors_tick_on_the_logged_states(station, run):
    assert station.conventions.inf_frame == "start" and station.conventions.label == "authors"
    res = station.run(run)
    assert np.all(np.isfinite(res.x_WE))
    rows, goals = _replica_goals(station.model, res, station.x_WS, station.scenario.control_rate_hz)
    assert rows.size == station.n_control + 1  # every control instant, 0 to the end time
    ours = pose_to_matrix(res.x_WE_desired[rows])  # the commanded goal, logged at the instant
    # Positions relative to the run's scale (metres), rotations absolute (orthonormal).
    scale = np.max(np.abs(goals[:, :3, 3]))
    assert np.max(np.abs(ours[:, :3, 3] - goals[:, :3, 3])) <= 1e-9 * scale
    assert np.max(np.abs(ours[:, :3, :3] - goals[:, :3, :3])) <= 1e-9
    # The tool moves: the goals are not the start pose held.
    assert np.max(np.abs(np.diff(goals[:, :3, 3], axis=0))) > 1e-3


def test_every_goal_is_the_authors_tick_with_the_protocols_start_frame():
    """The factorial's own set-up: S is the tool's start pose (the tool starts at S)."""
    station = Rig(preset("authors", controller="inf"))
    res = station.run(Run(goal="x+", axis="yaw", amplitude="high"))
    rows, goals = _replica_goals(station.model, res, station.x_WS, station.scenario.control_rate_hz)
    assert rows.size == station.n_control + 1
    ours = pose_to_matrix(res.x_WE_desired[rows])
    assert np.max(np.abs(ours[:, :3, 3] - goals[:, :3, 3])) <= 1e-9 * np.max(np.abs(goals[:, :3, 3]))
    assert np.max(np.abs(ours[:, :3, :3] - goals[:, :3, :3])) <= 1e-9


def test_the_world_convention_is_not_the_authors_tick_in_a_rotated_start_frame(station):
    """The check above can fail: InfLQR in the world (everything else the authors') misses
    their goals by far more than round-off once S is rotated."""
    world = Rig(preset("authors", controller="inf", conventions={"inf_frame": "world"}), x_WS=X_WS_ROTATED)
    res = world.run(Run(goal="central", axis="roll", amplitude="high"))
    rows, goals = _replica_goals(world.model, res, world.x_WS, world.scenario.control_rate_hz)
    assert np.max(np.abs(pose_to_matrix(res.x_WE_desired[rows])[:, :3, 3] - goals[:, :3, 3])) > 1e-3


def test_the_start_frame_is_the_world_when_s_is_the_world_frame(station):
    """Closed form: with S at the world's origin and unrotated, ``x_SF = x_WF`` and
    ``x_SE = x_WE``, so both frames give the same reference and command (the same
    arithmetic up to the exact relative poses' round-off)."""
    model = station.model
    kw = dict(transform="mirrored", covariance="moment_matched", time_index="authors")
    ctrl = {f: InfLqrController(model, 6.0, model.n_steps, 0.0, frame=f, **kw) for f in INF_FRAMES}
    rng = np.random.default_rng(1)
    for _ in range(5):
        x_WT = np.r_[rng.uniform(-0.5, 0.5, 3), rng.uniform(-1.0, 1.0, 3)]
        x_WE = np.r_[rng.uniform(-0.5, 0.5, 3), rng.uniform(-1.0, 1.0, 3)]
        out = {}
        for f, c in ctrl.items():
            frames = c.frame_poses([np.zeros(6), x_WT])
            mu, sigma = c.product_gmr.regress(50.0, frames)
            out[f] = (mu, sigma, c.goal(mu, sigma, x_WE, np.zeros(6))[0])
        for a, b in zip(out["world"], out["start"]):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_an_unknown_frame_is_refused(station):
    with pytest.raises(ValueError, match="InfLQR's frame must be one of world, start, got 'base'"):
        InfLqrController(station.model, 6.0, 30, 0.0, frame="base")
