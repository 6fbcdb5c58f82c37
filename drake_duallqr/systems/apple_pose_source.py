"""ApplePoseSource: the latest measured apple pose and its age, sampled from a pose source
of :mod:`drake_duallqr.drivers.apple_sources` (NatNet, a replayed log, the pendulum)."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

__all__ = ["ApplePoseSource"]


class ApplePoseSource(LeafSystem):
    """Samples ``source.latest()`` every ``period`` at ``offset`` into its state.

    The age is the source's latency measurement: how old the pose is when it is sampled
    (motion capture's own latency included where the source reports it). Before the first
    pose the output is NaN and the age infinite (the driver holds the arm then).

    Output ports:
        x_WT (6): the latest measured target pose in the world.
        age (1): its age when sampled, s.
    State (discrete, 8): x_WT (6), age (1), stamp (1, the source's clock, s).
    """

    def __init__(self, source, period: float, offset: float = 0.0):
        super().__init__()
        if not (math.isfinite(period) and period > 0.0 and 0.0 <= offset < period):
            raise ValueError(f"apple sampling needs period > 0 and 0 <= offset < period (s), got {period}, {offset}")
        self.source = source
        self._state = self.DeclareDiscreteState(np.r_[np.full(6, np.nan), math.inf, math.nan])
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period, offset_sec=offset, update=self._sample)
        xd = {self.xd_ticket()}
        self._x_WT = self.DeclareVectorOutputPort(
            "x_WT",
            6,
            lambda c, o: o.set_value(c.get_discrete_state(self._state).get_value()[:6]),
            prerequisites_of_calc=xd,
        )
        self._age = self.DeclareVectorOutputPort(
            "age",
            1,
            lambda c, o: o.set_value(c.get_discrete_state(self._state).get_value()[6:7]),
            prerequisites_of_calc=xd,
        )

    # ------------------------------------------------------------------ ports

    def get_x_WT_output_port(self):
        return self._x_WT

    def get_age_output_port(self):
        return self._age

    def initialize(self, context, pose=None) -> None:
        """Start from ``pose`` (an ``ApplePose``), or from no pose at all."""
        value = (
            np.r_[np.full(6, np.nan), math.inf, math.nan] if pose is None else np.r_[pose.x_WT, pose.age, pose.stamp]
        )
        context.get_mutable_discrete_state(self._state).set_value(value)

    def _sample(self, context, discrete_state):
        pose = self.source.latest()
        if pose is None:
            return  # keep the last (none yet, or the previous one: it keeps its age)
        value = discrete_state.get_mutable_value(int(self._state))
        value[:6] = pose.x_WT
        value[6] = pose.age
        value[7] = pose.stamp
