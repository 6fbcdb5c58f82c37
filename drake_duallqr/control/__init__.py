"""Control maths (pure numpy/scipy, no pydrake): finite- and infinite-horizon LQR for
the pose-space integrator ``x[k+1] = x[k] + dt u[k]`` and DualLQR's precision-weighted
combination. See :mod:`drake_duallqr.control.lqr` for the notation."""

from drake_duallqr.control.lqr import (
    FiniteHorizonLqr,
    dare_identity_dynamics,
    diagonal_precision_in_world,
    finite_horizon_lqr,
    infinite_horizon_control,
    precision_weighted_combination,
)

__all__ = [
    "FiniteHorizonLqr",
    "finite_horizon_lqr",
    "dare_identity_dynamics",
    "infinite_horizon_control",
    "precision_weighted_combination",
    "diagonal_precision_in_world",
]
