"""A pure time delay for pose vectors (the experiment's ~45 ms motion-capture + arm latency).

Built on :class:`pydrake.systems.primitives.DiscreteTimeDelay`. Its behaviour in Drake
1.51, measured (see ``tests/systems/test_latency.py``), for ``delay_time_steps = N``,
``update_sec = T`` and input size ``n``:

* One discrete state group of size ``(N + 1) * n``: a shift register of ``N + 1``
  samples of the input, OLDEST FIRST: ``state[k n:(k+1) n]`` is the sample taken
  ``N - k`` updates ago.
* A periodic update every ``T`` starting at t = 0 shifts the register by one sample and
  writes the current input into the last slot; the output is the first slot
  ``state[0:n]`` (no direct feedthrough).
* Hence for ``k T < t < (k + 1) T`` the output is the input sampled at ``(k - N) T``;
  for ``k < N`` it is what the buffer was initialised with (zeros by default; use
  :func:`initialize_delay`).

Latency zero: :func:`add_pose_delay` then adds a ``PassThrough`` (direct feedthrough, no
state, no sampling), so the caller wires the result the same way in both cases and
:func:`initialize_delay` is a no-op on it. A pass-through has direct feedthrough, so a
loop closed only through it would be algebraic; in this project the controllers are
discrete, so that does not arise.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.primitives import DiscreteTimeDelay, PassThrough

__all__ = ["delay_steps", "add_pose_delay", "initialize_delay"]

_REL_TOL = 1e-9


def delay_steps(latency_s: float, period_s: float) -> int:
    """Number of update periods ``N = latency_s / period_s``; ValueError unless an integer.

    The quotient must be an integer within ``1e-9`` relative (of ``latency_s``).
    """
    latency_s = float(latency_s)
    period_s = float(period_s)
    if not np.isfinite(period_s) or period_s <= 0.0:
        raise ValueError(f"period_s must be finite and > 0, got {period_s}")
    if not np.isfinite(latency_s) or latency_s < 0.0:
        raise ValueError(f"latency_s must be finite and >= 0, got {latency_s}")
    n = int(round(latency_s / period_s))
    if abs(n * period_s - latency_s) > _REL_TOL * latency_s:
        raise ValueError(
            f"latency_s = {latency_s!r} s is not an integer multiple of period_s = "
            f"{period_s!r} s: ratio {latency_s / period_s!r}, nearest {n} steps = "
            f"{n * period_s!r} s (relative tolerance {_REL_TOL})"
        )
    return n


def add_pose_delay(builder, latency_s: float, period_s: float, size: int = 6, name: str = "pose_delay"):
    """Add a delay of ``latency_s`` for a ``size``-vector to ``builder`` and return it.

    Parameters
    ----------
    builder : DiagramBuilder.
    latency_s : delay (s), >= 0, an integer multiple of ``period_s`` (1e-9 relative).
    period_s : sampling period of the delay (s), > 0.
    size : vector size (6 for a pose vector).
    name : system name.

    Returns
    -------
    DiscreteTimeDelay with ``delay_time_steps = round(latency_s / period_s)`` and
    ``update_sec = period_s``, or, for ``latency_s == 0``, a ``PassThrough(size)``.
    Either has one input and one output port (``get_input_port()``,
    ``get_output_port()``).
    """
    if int(size) != size or size < 1:
        raise ValueError(f"size must be a positive integer, got {size!r}")
    n = delay_steps(latency_s, period_s)
    if n == 0:
        system = PassThrough(int(size))
    else:
        system = DiscreteTimeDelay(float(period_s), n, int(size))
    system.set_name(name)
    return builder.AddSystem(system)


def initialize_delay(delay, context_of_delay, x0) -> None:
    """Fill the whole buffer of ``delay`` with ``x0`` so it does not start at zero.

    ``context_of_delay`` is the delay's own Context (e.g.
    ``delay.GetMyMutableContextFromRoot(root_context)``); ``x0`` has the delay's input
    size. The output is then ``x0`` until the first real sample has travelled through.
    A ``PassThrough`` (latency 0) has no buffer: nothing is done.
    """
    if isinstance(delay, PassThrough):
        return
    if not isinstance(delay, DiscreteTimeDelay):
        raise ValueError(f"expected a DiscreteTimeDelay or PassThrough, got {type(delay)!r}")
    x0 = np.asarray(x0, dtype=float).ravel()
    n = delay.get_input_port().size()
    if x0.shape != (n,):
        raise ValueError(f"x0 must have shape ({n},), got {x0.shape}")
    state = context_of_delay.get_mutable_discrete_state(0)
    if state.size() % n != 0:
        raise ValueError(f"unexpected DiscreteTimeDelay state size {state.size()} for vector size {n}")
    state.SetFromVector(np.tile(x0, state.size() // n))
