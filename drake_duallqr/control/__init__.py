"""Control maths (pure numpy/scipy, no pydrake): finite- and infinite-horizon LQR for
the pose-space integrator ``x[k+1] = x[k] + dt u[k]``, one task frame's step and
DualLQR's precision-weighted combination (:mod:`drake_duallqr.control.lqr`, which
defines the notation). (The model of the UR controller's servoJ filter is the arm's:
:mod:`drake_duallqr.ur5e.servoj`.)

Every per-step fast path sits beside its reference and is tested against it:
``TaskFrameLqr`` (``frame_control``), ``PoseInfiniteHorizonLqr``
(``infinite_horizon_control``), ``combine_commands`` (``precision_weighted_combination``).
"""

from drake_duallqr.control.combination import combine_commands, precision_weighted_combination
from drake_duallqr.control.dare import (
    PoseInfiniteHorizonLqr,
    dare_eigenvalues,
    dare_identity_dynamics,
    infinite_horizon_control,
)
from drake_duallqr.control.lqr import FiniteHorizonLqr, finite_horizon_lqr
from drake_duallqr.control.task_frame import TaskFrameLqr, diagonal_precision_in_world, frame_control

__all__ = [
    "FiniteHorizonLqr",
    "finite_horizon_lqr",
    "TaskFrameLqr",
    "frame_control",
    "diagonal_precision_in_world",
    "dare_eigenvalues",
    "dare_identity_dynamics",
    "infinite_horizon_control",
    "PoseInfiniteHorizonLqr",
    "precision_weighted_combination",
    "combine_commands",
]
