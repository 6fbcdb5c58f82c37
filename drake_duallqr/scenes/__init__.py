"""The worlds a :class:`~drake_duallqr.rig.Rig` wires its controllers into.

A scene is the arm and the target as one Diagram with exported ports, which the
station wires its controllers around; it knows nothing of the controllers. One base,
:class:`Scene`:

* :class:`~drake_duallqr.scenes.kinematic.KinematicScene` (``arm: KinematicArm``): the
  paper's mock hardware, joints follow differential IK exactly, a sinusoidal target.
* :class:`~drake_duallqr.scenes.grasp.GraspScene` (``arm: ServoArm``): a dynamic UR5e
  with a suction cup, the pendulum apple or the sinusoid.
* :class:`~drake_duallqr.scenes.hardware.HardwareScene`: a UR5e over ur_rtde and a
  measured apple, the same ports.
"""

from collections.abc import Callable

from pydrake.systems.framework import Context, Diagram, DiagramBuilder, EventStatus, InputPort, OutputPort

from drake_duallqr.scenario import Run

__all__ = ["Scene", "OUTPUTS"]

#: The output ports every scene's Diagram exports (``pressure`` and ``grasped`` only a
#: scene with a suction cup); its one input is ``X_WE_desired``.
OUTPUTS = ("q", "x_WE", "x_WT", "pressure", "grasped")


class Scene:
    """What a station is built around: a world as one Diagram, ``diagram``, with the same
    exported ports in every scene, in Drake's hardware-station pattern.

    Exported ports: input ``X_WE_desired`` (RigidTransform), the commanded tool pose;
    outputs ``q`` (6) arm positions, ``x_WE`` (6) tool pose, ``x_WT`` (6) the target pose
    (the TRUE one in simulation, the measured one on hardware), and, with a suction cup,
    ``pressure`` (1, bar) and ``grasped`` (1, 0/1). ``logged``: the names of the outputs,
    beyond the station's own, that a run logs (the cup's; on hardware the commanded joints
    and the apple pose's age too).

    ``monitor``: a ``Simulator.set_monitor`` callback that may end a run early, or None.
    A scene may also have ``run_metrics(root_context) -> dict``: more metrics of the run
    just simulated, which the station adds to its own (the grasp scene's contacts).

    A subclass adds its systems to a DiagramBuilder of its own, sets the attributes of
    the ports to export (ports of its systems: ``X_WE_desired``, ``q``, ...), and calls
    :meth:`_export`; its systems' Contexts are reached from the root Context with
    ``GetMyMutableContextFromRoot``, so :meth:`reset` works inside any enclosing Diagram.
    """

    X_WE_desired: InputPort
    q: OutputPort
    x_WE: OutputPort
    x_WT: OutputPort
    pressure: OutputPort | None = None
    grasped: OutputPort | None = None
    monitor: Callable[[Context], EventStatus] | None = None
    diagram: Diagram
    logged: tuple = ()

    def _export(self, builder: DiagramBuilder, name: str, extra: tuple = (), logged: tuple | None = None) -> Diagram:
        """Export ``X_WE_desired``, the :data:`OUTPUTS` this scene has and the ``extra``
        output attributes under their names, build ``diagram`` and name it ``name``.
        ``logged`` (default: the cup's outputs and ``extra``) sets :attr:`logged`."""
        builder.ExportInput(self.X_WE_desired, "X_WE_desired")
        names = [n for n in OUTPUTS if getattr(self, n) is not None] + list(extra)
        for n in names:
            builder.ExportOutput(getattr(self, n), n)
        self.logged = tuple(n for n in names if n not in ("q", "x_WE", "x_WT")) if logged is None else tuple(logged)
        self.diagram = builder.Build()
        self.diagram.set_name(name)
        return self.diagram

    def reset(self, root_context: Context, run: Run, oscillation: dict) -> None:
        """Write ``run`` into ``root_context``, restored to the default Context: the
        target's parameters (where ``run`` puts it); ``oscillation`` holds the keyword
        arguments of
        :meth:`~drake_duallqr.systems.oscillating_apple.OscillatingApple.set_oscillation`
        (``x_WT_default`` is the target's rest pose). The arm's start is the default
        Context's, and the systems that start from it (the IK) do so in their
        initialization events, at ``Simulator.Initialize()``."""
        raise NotImplementedError
