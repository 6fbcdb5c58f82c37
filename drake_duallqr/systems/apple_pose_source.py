"""ApplePoseSource: the latest measured apple pose and its age, sampled from a pose source
of :mod:`drake_duallqr.drivers.apple_sources` (the pendulum, a replayed log) or
:mod:`drake_duallqr.drivers.natnet_apple` (NatNet)."""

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
    State (discrete), one group each: ``x_WT`` (6), ``age`` (1, s), ``stamp`` (1, the
    source's clock, s).
    """

    def __init__(self, source, period: float, offset: float = 0.0):
        super().__init__()
        if not (math.isfinite(period) and period > 0.0 and 0.0 <= offset < period):
            raise ValueError(f"apple sampling needs period > 0 and 0 <= offset < period (s), got {period}, {offset}")
        self.source = source
        self._x_WT = self.DeclareDiscreteState(np.full(6, np.nan))
        self._age = self.DeclareDiscreteState(np.array([math.inf]))
        self._stamp = self.DeclareDiscreteState(np.array([math.nan]))
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=period, offset_sec=offset, update=self._sample)
        xd = {self.xd_ticket()}
        self._x_WT_port = self.DeclareVectorOutputPort(
            "x_WT", 6, lambda c, o: o.set_value(c.get_discrete_state(self._x_WT).get_value()), prerequisites_of_calc=xd
        )
        self._age_port = self.DeclareVectorOutputPort(
            "age", 1, lambda c, o: o.set_value(c.get_discrete_state(self._age).get_value()), prerequisites_of_calc=xd
        )

    # ------------------------------------------------------------------ ports

    def get_x_WT_output_port(self):
        return self._x_WT_port

    def get_age_output_port(self):
        return self._age_port

    def initialize(self, context, pose=None) -> None:
        """Start from ``pose`` (an ``ApplePose``), or from no pose at all."""
        x, age, stamp = (np.full(6, np.nan), math.inf, math.nan) if pose is None else (pose.x_WT, pose.age, pose.stamp)
        for group, value in ((self._x_WT, x), (self._age, [age]), (self._stamp, [stamp])):
            context.get_mutable_discrete_state(group).set_value(np.asarray(value, dtype=float))

    def _sample(self, context, discrete_state):
        pose = self.source.latest()
        if pose is None:
            return  # keep the last (none yet, or the previous one: it keeps its age)
        discrete_state.set_value(self._x_WT, np.asarray(pose.x_WT, dtype=float))
        discrete_state.set_value(self._age, np.array([pose.age], dtype=float))
        discrete_state.set_value(self._stamp, np.array([pose.stamp], dtype=float))
