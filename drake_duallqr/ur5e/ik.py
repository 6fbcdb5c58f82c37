"""The UR5e's position-level inverse kinematics: Levenberg-Marquardt on the numpy
kinematics of :mod:`drake_duallqr.ur5e.kinematics` (the authors' solver, below).

IK convention (the authors' code)
---------------------------------
The paper's simulation sends each commanded pose through differential IK with the
UR5e's velocity limits. The authors' code instead solved each goal pose to convergence
with roboticstoolbox's ``ik_LM`` (30 iterations per search, 100 searches, tolerance
1e-6, ``k = 0.1``, Chan's damping, no joint limits) and sent the joints to a mock
controller that applied them at once. :func:`solve_ik` is that solver, written here:

* error ``e = [p_goal - p, angle-axis of R_goal R^T]`` (world frame),
  ``E = e'e / 2``; a search stops when ``E < tol`` (so ``|e|`` up to ``sqrt(2 tol)``:
  1.4 mm / 1.4 mrad for 1e-6), checked before every step;
* step ``q += (J'J + k E I)^-1 J'e`` with ``J`` the world-frame geometric Jacobian;
* the first search starts at the seed, later ones at uniform random joints in
  ``+-restart_limit`` (a seeded ``numpy.random.Generator``; rtb's are unseeded).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.spatial.transform import Rotation

from drake_duallqr.poses import pose_to_matrix
from drake_duallqr.ur5e.constants import UR5E_POSITION_LIMIT, X_TOOL0_TOOL
from drake_duallqr.ur5e.kinematics import (
    as_joints,
    frames_jacobian,
    frames_jacobian_batch,
    joint_frames,
    joint_frames_batch,
)

__all__ = ["pose_error", "IkResult", "solve_ik"]

_EYE6 = np.eye(6)
_EYE6.setflags(write=False)


def pose_error(X, X_goal) -> np.ndarray:
    """``e`` (6,): ``p_goal - p`` and the angle-axis vector of ``R_goal R^T`` (world frame),
    for 4x4 transforms ``X`` and ``X_goal``."""
    e = np.empty(6)
    e[:3] = X_goal[:3, 3] - X[:3, 3]
    R = X_goal[:3, :3] @ X[:3, :3].T
    li = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    n = math.sqrt(float(li @ li))
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if n >= 1e-6:
        e[3:] = math.atan2(n, tr - 1.0) * li / n
    elif tr > 0.0:  # a rotation below 1e-6 rad: R - R^T = 2 [w]x up to O(|w|^3)
        e[3:] = 0.5 * li
    else:  # near a half turn the skew part vanishes too
        e[3:] = Rotation.from_matrix(R).as_rotvec()
    return e


class IkResult(NamedTuple):
    """Result of :func:`solve_ik`."""

    q: np.ndarray  # (6,) joint angles (the last iterate if not successful)
    success: bool
    iterations: int  # steps taken over all searches
    searches: int  # searches started
    residual: float  # E = e'e / 2 at q


def solve_ik(
    x_WE_goal,
    q_seed,
    max_iterations: int = 30,
    max_searches: int = 100,
    tol: float = 1e-6,
    damping: float = 0.1,
    restart_limit: float = UR5E_POSITION_LIMIT,
    rng=None,
) -> IkResult:
    """Position-level IK of the tool to ``x_WE_goal`` by Levenberg-Marquardt (module
    docstring), starting at ``q_seed`` (6,).

    ``x_WE_goal``: a pose vector (6,) or a transform (4, 4). ``rng``: a
    ``numpy.random.Generator`` or seed for the restarts (default seed 0).

    The searches are the sequential ones of the module docstring, and the answer is
    theirs bit for bit (:func:`_solve_ik_sequential` is that loop, kept as the
    reference): the first search, from the seed, runs alone; if it fails, the restarts
    run side by side, one batched Levenberg-Marquardt step per iteration
    (:func:`_restarts_batched`, the same floating-point operations per search), and the
    answer is the first restart, in order, that converges. A Generator passed as ``rng``
    is left where the sequential searches would leave it.
    """
    X_goal, q = _check_ik_args(x_WE_goal, q_seed, max_iterations, max_searches, tol, damping)
    q, ok, i, E = _search(q, X_goal, max_iterations, tol, damping)
    if ok or max_searches == 1:
        return IkResult(q, ok, i, 1, E)
    rng = np.random.default_rng(
        0 if rng is None else rng
    )  # only now: making one costs ~26 us, a tenth of a one-step search
    state = rng.bit_generator.state
    starts = rng.uniform(-restart_limit, restart_limit, (max_searches - 1, 6))
    q_r, ok_r, used, total_r, E_r = _restarts_batched(starts, X_goal, max_iterations, tol, damping)
    # Leave the Generator where drawing one restart at a time would have left it.
    rng.bit_generator.state = state
    rng.uniform(-restart_limit, restart_limit, (used, 6))
    return IkResult(q_r, ok_r, i + total_r, 1 + used, E_r)


def _check_ik_args(x_WE_goal, q_seed, max_iterations, max_searches, tol, damping):
    X_goal = np.asarray(x_WE_goal, dtype=float)
    if X_goal.shape == (6,):
        X_goal = pose_to_matrix(X_goal)
    if X_goal.shape != (4, 4) or not np.all(np.isfinite(X_goal)):
        raise ValueError(
            f"x_WE_goal must be a finite pose vector (6,) or transform (4, 4), got shape {np.shape(x_WE_goal)}"
        )
    q = as_joints(q_seed).copy()
    if max_iterations < 1 or max_searches < 1 or not tol > 0 or not damping >= 0:
        raise ValueError(
            f"need max_iterations >= 1, max_searches >= 1, tol > 0 and damping >= 0, got {max_iterations}, {max_searches}, {tol}, {damping}"
        )
    return X_goal, q


def _search(q, X_goal, max_iterations, tol, damping):
    """One search from ``q``: ``(q, converged, steps, E)``; the steps a failed search
    counts (a singular step counts as one), as :func:`_solve_ik_sequential` adds them."""
    E = math.inf
    for i in range(max_iterations + 1):
        frames = joint_frames(q)
        X = frames[6] @ X_TOOL0_TOOL
        e = pose_error(X, X_goal)
        E = 0.5 * float(e @ e)
        if E < tol:
            return q, True, i, E
        if i == max_iterations:
            break
        J = frames_jacobian(frames, X[:3, 3])
        try:
            q = q + np.linalg.solve(J.T @ J + damping * E * _EYE6, J.T @ e)
        except np.linalg.LinAlgError:  # a singular step: abandon this search, as rtb does
            i += 1
            break
    return q, False, i, E


def _solve_ik_sequential(
    x_WE_goal,
    q_seed,
    max_iterations: int = 30,
    max_searches: int = 100,
    tol: float = 1e-6,
    damping: float = 0.1,
    restart_limit: float = UR5E_POSITION_LIMIT,
    rng=None,
) -> IkResult:
    """:func:`solve_ik` one search after another (the reference the batched restarts
    are tested against, tests/ur5e/test_ik.py)."""
    X_goal, q = _check_ik_args(x_WE_goal, q_seed, max_iterations, max_searches, tol, damping)
    rng = np.random.default_rng(0 if rng is None else rng)
    total, E = 0, math.inf
    for search in range(1, max_searches + 1):
        if search > 1:
            q = rng.uniform(-restart_limit, restart_limit, 6)
        q, ok, i, E = _search(q, X_goal, max_iterations, tol, damping)
        if ok:
            return IkResult(q, True, total + i, search, E)
        total += i
    return IkResult(q, False, total, max_searches, E)


# ------------------------------------------------------------------ batched restarts
# Each function below evaluates, for a stack of n searches, exactly the floating-point
# operations its one-search counterpart does (as the kinematics' *_batch functions do),
# so that every search's iterates are the sequential ones bit for bit.
# tests/ur5e/test_ik.py checks this.


def _dot_rows(a) -> np.ndarray:
    """``a[k] @ a[k]`` for every row of ``a`` (n, m). numpy's matmul of a (1, m) by an
    (m, 1) stack calls its 1-D dot per pair, as ``a[k] @ a[k]`` does."""
    return np.matmul(a[:, None, :], a[:, :, None])[:, 0, 0]


def _pose_error_batched(X, X_goal) -> np.ndarray:
    """:func:`pose_error` of transforms (n, 4, 4) against one goal (4, 4): (n, 6)."""
    n = X.shape[0]
    e = np.empty((n, 6))
    e[:, :3] = X_goal[:3, 3] - X[:, :3, 3]
    R = X_goal[:3, :3] @ np.swapaxes(X[:, :3, :3], 1, 2)
    li = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=1)
    norm = np.sqrt(_dot_rows(li))
    tr = R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2]
    angle = np.fromiter(map(math.atan2, norm.tolist(), (tr - 1.0).tolist()), float, n)
    e[:, 3:] = angle[:, None] * li / norm[:, None]
    for k in np.flatnonzero(~(norm >= 1e-6)):  # below 1e-6 rad, or near a half turn
        e[k, 3:] = 0.5 * li[k] if tr[k] > 0.0 else Rotation.from_matrix(R[k]).as_rotvec()
    return e


def _restarts_batched(starts, X_goal, max_iterations, tol, damping):
    """The restarts from ``starts`` (m, 6), side by side. Returns ``(q, converged,
    searches used, steps over them, E)`` of what :func:`_solve_ik_sequential` returns
    after its first search: the first restart in order that converges, or the last one's
    final iterate."""
    m = starts.shape[0]
    q = starts.copy()
    E = np.full(m, math.inf)
    steps = np.full(m, max_iterations)  # what a search that fails counts
    done_at = np.full(m, -1)  # the iteration at which a search converged
    active = np.ones(m, dtype=bool)
    eye = _EYE6
    for i in range(max_iterations + 1):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        every = idx.size == m  # (the usual case on a goal out of reach: no gathers)
        frames = joint_frames_batch(q if every else q[idx])
        X = frames[:, 6] @ X_TOOL0_TOOL
        e = _pose_error_batched(X, X_goal)
        Ea = 0.5 * _dot_rows(e)
        E[idx] = Ea
        conv = Ea < tol
        if conv.any():
            done_at[idx[conv]], steps[idx[conv]] = i, i
            active[idx[conv]] = False
            s = idx[conv][0]
            active[s + 1 :] = False  # a later search cannot be the answer any more
            if not active[:s].any():
                break  # every search before the first converged one has failed: the answer is known
            keep = ~conv
            idx, e, Ea, frames, X, every = idx[keep], e[keep], Ea[keep], frames[keep], X[keep], False
        if i == max_iterations:
            break
        J = frames_jacobian_batch(frames, X[:, :3, 3])
        Jt = np.swapaxes(J, 1, 2)
        lhs = Jt @ J + (damping * Ea)[:, None, None] * eye
        rhs = Jt @ e[:, :, None]  # (n, 6, 1): numpy 2 solves (..., M, K) right-hand sides
        try:
            if every:
                q = q + np.linalg.solve(lhs, rhs)[:, :, 0]
            else:
                q[idx] = q[idx] + np.linalg.solve(lhs, rhs)[:, :, 0]
        except np.linalg.LinAlgError:  # some step is singular: that search is abandoned, one step counted
            for k, row in enumerate(idx):
                try:
                    q[row] = q[row] + np.linalg.solve(lhs[k], rhs[k, :, 0])
                except np.linalg.LinAlgError:
                    active[row], steps[row] = False, i + 1
    first = np.flatnonzero(done_at >= 0)
    if first.size:
        s = first[0]
        return q[s], True, s + 1, int(steps[:s].sum()) + int(done_at[s]), float(E[s])
    return q[m - 1], False, m, int(steps.sum()), float(E[m - 1])
