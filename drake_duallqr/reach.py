"""Reachability of tool poses by the UR5e, checked by inverse kinematics before a run:
near the run's start joints, with the arm's base where the scenario puts it."""

from __future__ import annotations

import functools

import numpy as np
from pydrake.math import RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from drake_duallqr.poses import compose_pose, to_rigid_transform
from drake_duallqr.protocol import START_Q
from drake_duallqr.ur5e.constants import CUP_LENGTH, UR5E_DH
from drake_duallqr.ur5e.plant import arm_plant, tool_frame, vector_key

__all__ = ["solve_tool_ik", "check_reachable"]

# The UR5e's reach is 0.85 m from the shoulder; with the 0.11 m cup, a tool pose further
# than this from the shoulder axis origin is refused without solving.
_MAX_REACH_M = 0.85 + CUP_LENGTH + 0.05


# The paper factorial checks ~800 distinct target poses; a smaller cache thrashes and
# re-solves every run (a third of the sweep's time).
@functools.lru_cache(maxsize=4096)
def _solve(key: tuple, q_nominal: tuple | None = None, base_pose: tuple | None = None):
    plant = arm_plant(base_pose=base_pose)
    q0 = START_Q if q_nominal is None else np.array(q_nominal)
    X = to_rigid_transform(np.array(key))
    E = tool_frame(plant)
    ik = InverseKinematics(plant)
    ik.AddPositionConstraint(E, np.zeros(3), plant.world_frame(), X.translation() - 1e-4, X.translation() + 1e-4)
    ik.AddOrientationConstraint(plant.world_frame(), X.rotation(), E, RotationMatrix(), 1e-3)
    prog = ik.get_mutable_prog()
    prog.AddQuadraticErrorCost(np.eye(6), q0, ik.q())
    prog.SetInitialGuess(ik.q(), q0)
    result = Solve(prog)
    return result.is_success(), tuple(result.GetSolution(ik.q()))


def solve_tool_ik(x_WE, q_nominal=None, base_pose=None):
    """(success, q) of inverse kinematics for the tool pose ``x_WE`` (6,), near
    ``q_nominal`` (default START_Q), ``base_link`` at ``base_pose`` (default the origin)."""
    x = np.asarray(x_WE, dtype=float)
    if not np.all(np.isfinite(x)):
        return False, np.full(6, np.nan)
    ok, q = _solve(tuple(np.round(x, 9)), vector_key(q_nominal), vector_key(base_pose))
    return ok, np.array(q)


def check_reachable(poses, labels, q_nominal=None, base_pose=None) -> None:
    """Raise ValueError naming the first tool pose the UR5e cannot reach, from the start
    joints ``q_nominal`` (default START_Q) with ``base_link`` at ``base_pose`` (default
    the world's origin)."""
    shoulder = np.array([0.0, 0.0, UR5E_DH.d[0]])
    if base_pose is not None:  # (the DH base turns about its z: the shoulder is on it)
        shoulder = compose_pose(np.asarray(base_pose, dtype=float), np.r_[shoulder, 0.0, 0.0, 0.0])[:3]
    for x, label in zip(poses, labels):
        x = np.asarray(x, dtype=float)
        dist = float(np.linalg.norm(x[:3] - shoulder))
        if dist > _MAX_REACH_M:
            raise ValueError(
                f"{label} is out of the UR5e's reach: {dist:.2f} m from the shoulder (at most {_MAX_REACH_M:.2f} m)"
            )
        ok, _ = solve_tool_ik(x, q_nominal, base_pose)
        if not ok:
            raise ValueError(
                f"{label} [{', '.join(f'{v:.3f}' for v in x)}] is not reachable by the UR5e (inverse kinematics failed)"
            )
