"""When things happen in a run: the control-step index rule and the oscillation's phase.

Two conventions, each a pure function with the paper's rule as the default.

Time index (``rule``)
---------------------
* ``"step"`` (the paper, this project): at time ``t`` the controller uses step
  ``k = floor(t * rate)`` clamped to ``0 .. N-1``: one model step per control step.
* ``"authors"`` (their ``timer_callback``): ``time_fraction = t / duration`` with
  ``duration = N / rate``, then ``k = int(time_fraction * (N - 2))`` clipped to
  ``N - 2``. At control instant ``j`` this is ``floor(j (N - 2) / N)``: one step behind
  for ``0 < j <= N/2``, two behind after, and ``N - 2`` at the end instead of ``N - 1``.

Both add the same 1e-6 (in index units) before flooring, so that a control instant
``j / rate`` that floating point puts a hair below the exact value still gets its step.

Oscillation phase (``rule``)
----------------------------
* ``"zero"`` (the paper): ``a sin(w t)`` starts at phase 0.
* ``"random"`` (the authors' code evaluated ``sin(w t)`` on the ROS clock, seconds since
  the epoch, so each run started at an arbitrary phase): a phase in ``[0, 2 pi)`` drawn
  from the run id through SHA-256, the same in every process, on every platform and
  Python version (no ``hash()``).
"""

from __future__ import annotations

import hashlib
import math

__all__ = [
    "TIME_INDEX_RULES",
    "PHASE_RULES",
    "step_index",
    "authors_step_index",
    "time_index",
    "index_function",
    "oscillation_phase",
]

TIME_INDEX_RULES = ("step", "authors")
PHASE_RULES = ("zero", "random")

# Control instants are k / rate; floating-point times land a hair below an exact
# multiple, so round within a tolerance far below any control period.
_STEP_EPS = 1e-6
_TWO_PI = 2.0 * math.pi


def _check(t: float, rate_hz: float, n_steps: int) -> None:
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz must be a finite positive number, got {rate_hz}")
    if n_steps < 2:
        raise ValueError(f"n_steps must be >= 2, got {n_steps}")
    if not math.isfinite(t):
        raise ValueError(f"time must be finite, got {t}")


def step_index(t: float, rate_hz: float, n_steps: int) -> int:
    """The paper's rule: ``floor(t * rate)`` clamped to ``0 .. n_steps - 1``."""
    return min(max(int(math.floor(t * rate_hz + _STEP_EPS)), 0), n_steps - 1)


def authors_step_index(t: float, rate_hz: float, n_steps: int) -> int:
    """The authors' rule: ``int(t / (n_steps / rate) * (n_steps - 2))`` clipped to
    ``0 .. n_steps - 2``."""
    time_fraction = t * rate_hz / n_steps
    return min(max(int(math.floor(time_fraction * (n_steps - 2) + _STEP_EPS)), 0), n_steps - 2)


def time_index(t: float, rate_hz: float, n_steps: int, rule: str = "step") -> int:
    """Model step used at time ``t`` (s) for a model of ``n_steps`` steps run at
    ``rate_hz``, by ``rule`` (``"step"`` or ``"authors"``)."""
    t, rate_hz, n_steps = float(t), float(rate_hz), int(n_steps)
    _check(t, rate_hz, n_steps)
    if rule == "step":
        return step_index(t, rate_hz, n_steps)
    if rule == "authors":
        return authors_step_index(t, rate_hz, n_steps)
    raise ValueError(f"time index rule must be one of {', '.join(TIME_INDEX_RULES)}, got {rule!r}")


def index_function(rule: str = "step"):
    """The unchecked index function ``(t, rate_hz, n_steps) -> int`` of ``rule``, for
    systems that index their tables at every evaluation."""
    if rule not in TIME_INDEX_RULES:
        raise ValueError(f"time index rule must be one of {', '.join(TIME_INDEX_RULES)}, got {rule!r}")
    return step_index if rule == "step" else authors_step_index


def oscillation_phase(run_id: str, rule: str = "zero") -> float:
    """Phase (rad, in ``[0, 2 pi)``) of the run's oscillation at ``t = 0``.

    ``"zero"`` gives 0.0; ``"random"`` the top 53 bits of SHA-256 of the UTF-8 run id,
    as a fraction of ``2 pi``.
    """
    if rule == "zero":
        return 0.0
    if rule != "random":
        raise ValueError(f"oscillation phase rule must be one of {', '.join(PHASE_RULES)}, got {rule!r}")
    if not isinstance(run_id, str) or not run_id:
        raise ValueError(f"run_id must be a non-empty string, got {run_id!r}")
    top53 = int.from_bytes(hashlib.sha256(run_id.encode("utf-8")).digest()[:8], "big") >> 11
    # top53 / 2**53 is exact and at most 1 - 2**-53; times 2 pi it rounds below 2 pi.
    return _TWO_PI * (top53 / 2.0**53)
