"""The UR5e's position-level LM IK (drake_duallqr/ur5e/ik.py): the authors' solver, its
batched restarts against the searches one by one, and its answers on the Drake plant."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drake_duallqr.poses import pose_to_matrix
from drake_duallqr.protocol import GOALS, START_Q
from drake_duallqr.ur5e.ik import pose_error, solve_ik
from drake_duallqr.ur5e.kinematics import forward_kinematics, jacobian, tool_pose
from drake_duallqr.ur5e.plant import goal_world_pose, tool_frame


def _drake_tool(arm, q):
    plant, instance, context = arm
    plant.SetPositions(context, instance, q)
    return tool_frame(plant, instance).CalcPoseInWorld(context)


def test_pose_error_is_position_difference_and_rotation_vector():
    rng = np.random.default_rng(3)
    for _ in range(20):
        X = pose_to_matrix(np.r_[rng.normal(size=3), rng.uniform(-1, 1, 3)])
        rv = rng.normal(size=3)
        rv *= rng.uniform(0.0, 3.0) / np.linalg.norm(rv)
        G = np.eye(4)
        G[:3, :3] = Rotation.from_rotvec(rv).as_matrix() @ X[:3, :3]
        G[:3, 3] = X[:3, 3] + rng.normal(size=3)
        e = pose_error(X, G)
        np.testing.assert_allclose(e[:3], G[:3, 3] - X[:3, 3], atol=1e-15)
        np.testing.assert_allclose(e[3:], rv, atol=1e-9)
    X = np.eye(4)
    np.testing.assert_array_equal(pose_error(X, X), np.zeros(6))
    tiny = np.array([3e-7, -2e-7, 5e-8])  # below 1e-6 rad: the small-angle branch
    G = np.eye(4)
    G[:3, :3] = Rotation.from_rotvec(tiny).as_matrix()
    np.testing.assert_allclose(pose_error(X, G)[3:], tiny, rtol=1e-9, atol=1e-20)
    G = np.diag([1.0, -1.0, -1.0, 1.0])  # a half turn about x: the skew part vanishes
    np.testing.assert_allclose(np.abs(pose_error(X, G)[3:]), [np.pi, 0, 0], atol=1e-12)


@pytest.mark.parametrize("name", list(GOALS))
def test_ik_converges_on_the_protocols_goals_from_the_start_joints(arm, name):
    """The authors' settings (30 iterations, 100 searches, tol 1e-6, k 0.1): converged in
    the first search, and the Drake plant at the solution is at the goal within
    sqrt(2 tol) per component of the error."""
    x_goal = goal_world_pose(GOALS[name])
    res = solve_ik(x_goal, START_Q)
    assert res.success and res.searches == 1 and res.residual < 1e-6
    e = pose_error(_drake_tool(arm, res.q).GetAsMatrix4(), pose_to_matrix(x_goal))
    assert 0.5 * e @ e < 1e-6
    assert np.max(np.abs(res.q - START_Q)) < 2.0  # the same arm posture, not another branch


def test_ik_from_the_goal_itself_takes_no_step():
    q = START_Q + 0.1
    res = solve_ik(tool_pose(q), q)
    assert res.success and res.iterations == 0 and res.searches == 1
    np.testing.assert_array_equal(res.q, q)


def test_one_ik_step_is_the_damped_least_squares_step():
    q0 = np.array(START_Q)
    goal = pose_to_matrix(tool_pose(q0) + np.r_[0.05, -0.03, 0.02, 0.05, 0.0, -0.05])
    res = solve_ik(goal, q0, max_iterations=1, max_searches=1)
    e = pose_error(forward_kinematics(q0), goal)
    E = 0.5 * e @ e
    J = jacobian(q0)
    np.testing.assert_allclose(res.q, q0 + np.linalg.inv(J.T @ J + 0.1 * E * np.eye(6)) @ J.T @ e, atol=1e-12)
    assert not res.success and res.iterations == 1


def test_unreachable_goal_uses_every_search_and_is_seeded():
    far = np.r_[3.0, 0.0, 0.5, 0.0, 0.0, 0.0]
    a = solve_ik(far, START_Q, max_searches=3, rng=5)
    b = solve_ik(far, START_Q, max_searches=3, rng=5)
    assert not a.success and a.searches == 3 and a.iterations == 90 and a.residual > 1.0
    np.testing.assert_array_equal(a.q, b.q)


def _ik_cases():
    """Goals of every kind the searches meet: reached by the first search, reached by a
    restart, and out of reach (every search to the iteration cap)."""
    rng = np.random.default_rng(11)
    x0 = tool_pose(START_Q)
    cases = []
    for k in range(24):
        q = START_Q + rng.normal(0.0, 0.3, 6)
        kind = k % 3
        if kind == 0:
            goal = tool_pose(START_Q + rng.normal(0.0, 0.05, 6))
        elif kind == 1:
            goal = tool_pose(rng.uniform(-3.0, 3.0, 6))
        else:
            goal = x0 + np.r_[rng.normal(0.0, 1.5, 3), rng.normal(0.0, 1.0, 3)]
        cases.append((goal, q))
    return cases


def test_the_batched_restarts_are_the_searches_one_by_one_bit_for_bit():
    """solve_ik runs its restarts side by side; the answer (joints, success, steps,
    searches, residual) is the one-search-after-another loop's exactly, on first-search
    successes, restart successes and goals out of reach."""
    from drake_duallqr.ur5e.ik import _solve_ik_sequential

    kinds = set()
    for goal, q in _ik_cases():
        a, b = _solve_ik_sequential(goal, q), solve_ik(goal, q)
        np.testing.assert_array_equal(a.q, b.q)
        assert (a.success, a.iterations, a.searches, a.residual) == (b.success, b.iterations, b.searches, b.residual)
        kinds.add("first" if a.success and a.searches == 1 else "restart" if a.success else "failed")
    assert kinds == {"first", "restart", "failed"}  # the cases cover all three
    # Fewer searches and iterations: the stopping rule is the same at every cap.
    goal, q = _ik_cases()[2]
    for its, searches in ((1, 2), (5, 7), (30, 3)):
        a, b = (
            _solve_ik_sequential(goal, q, max_iterations=its, max_searches=searches),
            solve_ik(goal, q, max_iterations=its, max_searches=searches),
        )
        np.testing.assert_array_equal(a.q, b.q)
        assert (a.success, a.iterations, a.searches, a.residual) == (b.success, b.iterations, b.searches, b.residual)


def test_a_generator_is_left_where_the_searches_one_by_one_leave_it():
    from drake_duallqr.ur5e.ik import _solve_ik_sequential

    for goal, q in _ik_cases()[:6]:
        g1, g2 = np.random.default_rng(3), np.random.default_rng(3)
        _solve_ik_sequential(goal, q, rng=g1)
        solve_ik(goal, q, rng=g2)
        assert g1.bit_generator.state == g2.bit_generator.state


def test_a_singular_step_abandons_that_restart_only(monkeypatch):
    """Where np.linalg.solve refuses a step, the one-by-one loop abandons that search and
    counts the step; the batched restarts do the same for the one restart."""
    from drake_duallqr.ur5e import ik as K

    goal, q = _ik_cases()[2]
    real = np.linalg.solve
    calls = {"n": 0}

    def flaky(a, b):  # every matrix whose (0, 0) entry has a given last bit is singular
        bad = (a[..., 0, 0].view(np.int64) & 7) == 3
        if np.any(bad):
            raise np.linalg.LinAlgError("singular")
        calls["n"] += 1
        return real(a, b)

    monkeypatch.setattr(K.np.linalg, "solve", flaky)
    a, b = K._solve_ik_sequential(goal, q), K.solve_ik(goal, q)
    np.testing.assert_array_equal(a.q, b.q)
    assert (a.success, a.iterations, a.searches, a.residual) == (b.success, b.iterations, b.searches, b.residual)
    assert a.iterations < 30 * 100  # some searches were abandoned early


def test_bad_inputs_are_one_clear_error():
    with pytest.raises(ValueError, match="x_WE_goal must be a finite pose vector"):
        solve_ik(np.zeros(5), START_Q)
    with pytest.raises(ValueError, match="q must be 6 finite joint angles"):
        solve_ik(np.zeros(6), np.r_[START_Q[:5], np.nan])
    with pytest.raises(ValueError, match="need max_iterations >= 1"):
        solve_ik(np.zeros(6), START_Q, max_iterations=0)
