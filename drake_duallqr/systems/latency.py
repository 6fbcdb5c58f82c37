"""A pure time delay for pose vectors (the experiment's ~45 ms motion-capture + arm latency).

:class:`PoseDelay`, for ``delay_time_steps = N``, ``update_sec = T`` and input size
``n``, behaves as Drake's ``DiscreteTimeDelay`` (measured in Drake 1.51, see
``tests/systems/test_latency.py``), plus an initialization event:

* One discrete state group of size ``(N + 1) * n``: a shift register of ``N + 1``
  samples of the input, OLDEST FIRST: ``state[k n:(k+1) n]`` is the sample taken
  ``N - k`` updates ago.
* A periodic update every ``T`` starting at t = 0 shifts the register by one sample and
  writes the current input into the last slot; the output is the first slot
  ``state[0:n]`` (no direct feedthrough).
* Hence for ``k T < t < (k + 1) T`` the output is the input sampled at ``(k - N) T``;
  for ``k < N`` it is the input at initialization: the initialization event (an
  unrestricted update, the first batch of ``Simulator.Initialize``) fills the whole
  register with the input, a constant history, so the output at t = 0 is the undelayed
  input and the systems downstream, initialised by discrete updates (the next batch),
  read it.

Latency zero: :func:`add_pose_delay` then adds a ``PassThrough`` (direct feedthrough, no
state, no sampling), so the caller wires the result the same way in both cases. A
pass-through has direct feedthrough, so a loop closed only through it would be
algebraic; in this project the controllers are discrete, so that does not arise.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import PassThrough

__all__ = ["delay_steps", "add_pose_delay", "PoseDelay"]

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
    :class:`PoseDelay` of ``round(latency_s / period_s)`` steps of ``period_s``, or,
    for ``latency_s == 0``, a ``PassThrough(size)``. Either has one input and one output port (``get_input_port()``,
    ``get_output_port()``).
    """
    if int(size) != size or size < 1:
        raise ValueError(f"size must be a positive integer, got {size!r}")
    n = delay_steps(latency_s, period_s)
    if n == 0:
        system = PassThrough(int(size))
    else:
        system = PoseDelay(float(period_s), n, int(size))
    system.set_name(name)
    return builder.AddSystem(system)


class PoseDelay(LeafSystem):
    """The input delayed by ``steps`` updates of ``period_s`` (see the module docstring);
    the register starts full of the input at initialization.

    Input port: ``u`` (size). Output port: ``y`` (size), the register's oldest sample.
    State (discrete, ``(steps + 1) * size``): the register, oldest first.
    """

    def __init__(self, period_s: float, steps: int, size: int):
        super().__init__()
        if not (int(steps) == steps and steps >= 1 and int(size) == size and size >= 1):
            raise ValueError(f"PoseDelay needs steps >= 1 and size >= 1 (integers), got {steps!r}, {size!r}")
        self._n = n = int(size)
        self._u = self.DeclareVectorInputPort("u", n)
        self._state = self.DeclareDiscreteState((int(steps) + 1) * n)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=float(period_s), offset_sec=0.0, update=self._shift)
        self.DeclareInitializationUnrestrictedUpdateEvent(update=self._fill)
        self._y = self.DeclareVectorOutputPort(
            "y", n, lambda c, o: o.set_value(c.get_discrete_state(self._state).get_value()[:n]), {self.xd_ticket()}
        )

    def get_u_input_port(self):
        return self._u

    def get_y_output_port(self):
        return self._y

    def _fill(self, context, state):
        register = state.get_mutable_discrete_state(self._state)
        register.set_value(np.tile(self._u.Eval(context), register.size() // self._n))

    def _shift(self, context, discrete_state):
        z = context.get_discrete_state(self._state).get_value()
        discrete_state.set_value(self._state, np.concatenate((z[self._n :], self._u.Eval(context))))
