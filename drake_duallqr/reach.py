"""Reachability of tool poses by the UR5e, checked by inverse kinematics before a run."""

from __future__ import annotations

import functools

import numpy as np
from pydrake.math import RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from drake_duallqr.poses import to_rigid_transform
from drake_duallqr.protocol import START_Q
from drake_duallqr.ur5e.constants import CUP_LENGTH, UR5E_DH
from drake_duallqr.ur5e.plant import arm_plant, tool_frame

__all__ = ["solve_tool_ik", "check_reachable"]

# The UR5e's reach is 0.85 m from the shoulder; with the 0.11 m cup, a tool pose further
# than this from the shoulder axis origin is refused without solving.
_MAX_REACH_M = 0.85 + CUP_LENGTH + 0.05


# The paper factorial checks ~800 distinct target poses; a smaller cache thrashes and
# re-solves every run (a third of the sweep's time).
@functools.lru_cache(maxsize=4096)
def _solve(key: tuple):
    plant = arm_plant()
    X = to_rigid_transform(np.array(key))
    E = tool_frame(plant)
    ik = InverseKinematics(plant)
    ik.AddPositionConstraint(E, np.zeros(3), plant.world_frame(), X.translation() - 1e-4, X.translation() + 1e-4)
    ik.AddOrientationConstraint(plant.world_frame(), X.rotation(), E, RotationMatrix(), 1e-3)
    prog = ik.get_mutable_prog()
    prog.AddQuadraticErrorCost(np.eye(6), START_Q, ik.q())
    prog.SetInitialGuess(ik.q(), START_Q)
    result = Solve(prog)
    return result.is_success(), tuple(result.GetSolution(ik.q()))


def solve_tool_ik(x_WE):
    """(success, q) of inverse kinematics for the tool pose ``x_WE`` (6,), near START_Q."""
    x = np.asarray(x_WE, dtype=float)
    if not np.all(np.isfinite(x)):
        return False, np.full(6, np.nan)
    ok, q = _solve(tuple(np.round(x, 9)))
    return ok, np.array(q)


def check_reachable(poses, labels) -> None:
    """Raise ValueError naming the first tool pose the UR5e cannot reach."""
    shoulder = np.array([0.0, 0.0, UR5E_DH.d[0]])
    for x, label in zip(poses, labels):
        x = np.asarray(x, dtype=float)
        dist = float(np.linalg.norm(x[:3] - shoulder))
        if dist > _MAX_REACH_M:
            raise ValueError(
                f"{label} is out of the UR5e's reach: {dist:.2f} m from the shoulder (at most {_MAX_REACH_M:.2f} m)"
            )
        ok, _ = solve_tool_ik(x)
        if not ok:
            raise ValueError(
                f"{label} [{', '.join(f'{v:.3f}' for v in x)}] is not reachable by the UR5e (inverse kinematics failed)"
            )
