"""Bounds and sanity of a model file's scalars and timing, checked before any maths.

:func:`check_timing` (also what ``duallqr train`` checks before reading its data) bounds
the time axis, the rate and the task they make (:mod:`drake_duallqr.limits`);
:func:`check_scalars` wants every scalar of a loaded file finite and every count whole.
"""

from __future__ import annotations

import math

from drake_duallqr.limits import MAX_MODEL_RATE_HZ, MAX_MODEL_STEPS, MAX_TASK_DURATION_S, MIN_MODEL_RATE_HZ

__all__ = ["check_timing", "check_scalars"]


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
