"""The worlds a :class:`~drake_duallqr.station.Station` wires its controllers into.

A scene adds the arm and the target to a DiagramBuilder and exposes the ports the
station connects; it knows nothing of the controllers. One protocol, :class:`Scene`:

* :class:`~drake_duallqr.scenes.kinematic.KinematicScene` (``arm: KinematicArm``): the
  paper's mock hardware, joints follow differential IK exactly, a sinusoidal target.
* :class:`~drake_duallqr.scenes.grasp.GraspScene` (``arm: ServoArm``): a dynamic UR5e
  with a suction cup, the pendulum apple or the sinusoid.
"""

from collections.abc import Callable
from typing import Protocol

from pydrake.systems.framework import Context, EventStatus, InputPort, OutputPort

from drake_duallqr.scenario import Run

__all__ = ["Scene"]


class Scene(Protocol):
    """What a station needs from a world.

    Ports (of systems already added to the builder):
    ``X_WE_desired`` input, RigidTransform: the commanded tool pose;
    ``q`` (6) arm positions; ``x_WE`` (6) tool pose; ``x_WT`` (6) the TRUE target pose;
    ``pressure`` (1, bar) and ``grasped`` (1, 0/1): the suction cup's, or None without one.
    ``monitor``: a ``Simulator.set_monitor`` callback that may end a run early, or None.
    A scene may also have ``run_metrics(root_context) -> dict``: more metrics of the run
    just simulated, which the station adds to its own (the grasp scene's contacts).
    """

    X_WE_desired: InputPort
    q: OutputPort
    x_WE: OutputPort
    x_WT: OutputPort
    pressure: OutputPort | None
    grasped: OutputPort | None
    monitor: Callable[[Context], EventStatus] | None

    def reset(self, root_context: Context, run: Run, oscillation: dict) -> None:
        """Put the arm at the start configuration and the target where ``run`` says;
        ``oscillation`` holds the keyword arguments of
        :meth:`~drake_duallqr.systems.oscillating_apple.OscillatingApple.set_oscillation`
        (``x_WT_default`` is the target's rest pose)."""
