"""Bounds and sanity of a model file's arrays, scalars and timing, checked before any maths.

:func:`check_arrays` wants the model's arrays of the right dimensions and consistent
shapes, finite, the priors a distribution, the covariances SPD and the time axis
increasing; :func:`check_timing` (also what ``duallqr train`` checks before reading its
data) bounds the time axis, the rate and the task they make (:mod:`drake_duallqr.limits`);
:func:`check_scalars` wants every scalar of a loaded file finite and every count whole.
"""

from __future__ import annotations

import math

import numpy as np

from drake_duallqr.learning.gaussians import check_spd
from drake_duallqr.limits import MAX_MODEL_RATE_HZ, MAX_MODEL_STEPS, MAX_TASK_DURATION_S, MIN_MODEL_RATE_HZ

__all__ = ["check_arrays", "check_timing", "check_scalars"]


def check_timing(n_steps: int, rate_hz: float, where: str = "model") -> None:
    """Refuse a model whose time axis or rate gives a task no simulation should run:
    ``n_steps`` at most :data:`~drake_duallqr.limits.MAX_MODEL_STEPS`, ``rate_hz`` in
    ``[MIN_MODEL_RATE_HZ, MAX_MODEL_RATE_HZ]``, ``n_steps / rate_hz`` at most
    :data:`~drake_duallqr.limits.MAX_TASK_DURATION_S`."""
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"{where}: rate_hz must be > 0 and finite, got {rate_hz:g}")
    if not MIN_MODEL_RATE_HZ <= rate_hz <= MAX_MODEL_RATE_HZ:
        raise ValueError(
            f"{where}: rate_hz must be in [{MIN_MODEL_RATE_HZ:g}, {MAX_MODEL_RATE_HZ:g}] Hz (limits), got {rate_hz:g}"
        )
    if n_steps > MAX_MODEL_STEPS:
        raise ValueError(f"{where}: {n_steps} time steps; at most {MAX_MODEL_STEPS} (limits.MAX_MODEL_STEPS)")
    if n_steps / rate_hz > MAX_TASK_DURATION_S:
        raise ValueError(
            f"{where}: {n_steps} steps at {rate_hz:g} Hz last {n_steps / rate_hz:.0f} s; a task may last at most "
            f"{MAX_TASK_DURATION_S:g} s (limits.MAX_TASK_DURATION_S): a rate of at least {n_steps / MAX_TASK_DURATION_S:.3g} Hz"
        )


def check_arrays(data: dict, where: str) -> None:
    """The model's arrays (priors, means, covariances, time_axis): dimensions, shapes
    (K,), (K, D), (K, D, D), finite entries, priors positive summing to 1, covariances
    SPD, the time axis increasing with at least 2 steps."""
    for k, ndim in (("priors", 1), ("means", 2), ("covariances", 3), ("time_axis", 1)):
        if data[k].ndim != ndim:
            raise ValueError(f"{where}: '{k}' must have {ndim} dimension(s), got shape {data[k].shape}")
    K, D = data["means"].shape
    if data["priors"].shape != (K,) or data["covariances"].shape != (K, D, D):
        raise ValueError(
            f"{where}: inconsistent model shapes: priors {data['priors'].shape}, means {data['means'].shape}, "
            f"covariances {data['covariances'].shape} (expected (K,), (K, D), (K, D, D))"
        )
    for k in ("priors", "means", "covariances", "time_axis"):
        if not np.all(np.isfinite(data[k])):
            raise ValueError(f"{where}: '{k}' has NaN/inf entries")
    priors = data["priors"].astype(float)
    if np.any(priors <= 0) or abs(priors.sum() - 1.0) > 1e-6:
        raise ValueError(f"{where}: priors must be positive and sum to 1 (sum {priors.sum():.6g})")
    try:
        check_spd(data["covariances"], "covariance")
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    t = data["time_axis"].astype(float)
    if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError(f"{where}: time_axis must be increasing with at least 2 steps")


def check_scalars(data: dict, where: str) -> None:
    """Every scalar finite where it must be (log_likelihood may be NaN: unknown), counts
    whole and >= 0, the timing within :func:`check_timing`'s bounds."""
    for k in ("rate_hz", "reg_covar", "n_data", "seed", "n_frames"):
        if k in data and not math.isfinite(float(data[k])):
            raise ValueError(f"{where}: '{k}' must be a finite number, got {float(data[k])}")
    if "log_likelihood" in data and math.isinf(float(data["log_likelihood"])):
        raise ValueError(
            f"{where}: 'log_likelihood' must be finite (or NaN when unknown), got {float(data['log_likelihood'])}"
        )
    for k in ("n_data", "seed", "n_frames"):
        if k in data and (float(data[k]) < 0 or float(data[k]) != int(data[k])):
            raise ValueError(f"{where}: '{k}' must be a whole number >= 0, got {float(data[k]):g}")
    if "reg_covar" in data and float(data["reg_covar"]) < 0:
        raise ValueError(f"{where}: 'reg_covar' must be >= 0, got {float(data['reg_covar']):g}")
    if not float(data["rate_hz"]) > 0:
        raise ValueError(f"{where}: rate_hz must be > 0")
    check_timing(int(data["time_axis"].shape[0]), float(data["rate_hz"]), where)
