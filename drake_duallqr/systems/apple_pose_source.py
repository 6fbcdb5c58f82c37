"""ApplePoseSource: the latest measured apple pose and its age, sampled from a pose source
of :mod:`drake_duallqr.drivers.apple_sources` (the pendulum, a replayed log) or
:mod:`drake_duallqr.drivers.natnet_apple` (NatNet)."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

__all__ = ["ApplePoseSource"]

#: The first pose of a run with none: x_WT NaN, age infinite, stamp NaN.
_NO_POSE = np.r_[np.full(6, np.nan), math.inf, math.nan]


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
    Parameter: ``first_pose`` (8), the pose a run starts from (x_WT, age, stamp; default
    none: NaN, inf, NaN), written by :meth:`set_first_pose`; the initialization event
    (an unrestricted update, the first batch, so that systems initialised from the pose
    in the next one see it) writes it into the state.
    """

    def __init__(self, source, period: float, offset: float = 0.0):
        super().__init__()
        if not (math.isfinite(period) and period > 0.0 and 0.0 <= offset < period):
            raise ValueError(f"apple sampling needs period > 0 and 0 <= offset < period (s), got {period}, {offset}")
        self.source = source
        self._x_WT = self.DeclareDiscreteState(np.full(6, np.nan))
        self._age = self.DeclareDiscreteState(np.array([math.inf]))
        self._stamp = self.DeclareDiscreteState(np.array([math.nan]))
        self._first_pose = self.DeclareNumericParameter(BasicVector(_NO_POSE))
        self.DeclareInitializationUnrestrictedUpdateEvent(update=self._initialize)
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

    def set_first_pose(self, context, pose=None) -> None:
        """Start the next run (at ``Initialize()``) from ``pose`` (an ``ApplePose``), or from no pose."""
        value = _NO_POSE if pose is None else np.r_[np.asarray(pose.x_WT, dtype=float), pose.age, pose.stamp]
        context.get_mutable_numeric_parameter(self._first_pose).set_value(value)

    def _initialize(self, context, state):
        first = context.get_numeric_parameter(self._first_pose).get_value()
        for group, value in ((self._x_WT, first[:6]), (self._age, first[6:7]), (self._stamp, first[7:])):
            state.get_mutable_discrete_state(group).set_value(value)

    def _sample(self, context, discrete_state):
        pose = self.source.latest()
        if pose is None:
            return  # keep the last (none yet, or the previous one: it keeps its age)
        discrete_state.set_value(self._x_WT, np.asarray(pose.x_WT, dtype=float))
        discrete_state.set_value(self._age, np.array([pose.age], dtype=float))
        discrete_state.set_value(self._stamp, np.array([pose.stamp], dtype=float))
