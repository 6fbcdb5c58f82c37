"""The paper preset's world: the joints follow differential IK exactly; the target is the
sinusoidal :class:`~drake_duallqr.systems.oscillating_apple.OscillatingApple`."""

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_duallqr.scenario import KinematicArm, Run, Scenario, Sinusoid
from drake_duallqr.scenes import Scene
from drake_duallqr.scenes.ur5e import add_ur5e_ik
from drake_duallqr.systems.oscillating_apple import OscillatingApple
from drake_duallqr.systems.tool_pose import ToolPose
from drake_duallqr.ur5e.plant import arm_plant, tool_frame

__all__ = ["KinematicScene"]


class KinematicScene(Scene):
    """A :class:`~drake_duallqr.scenes.Scene` for ``arm: KinematicArm``, ``target: Sinusoid``.

    ``diagram`` exports ``X_WE_desired`` (input, RigidTransform), ``q`` (6), ``x_WE`` (6),
    ``x_WT`` (6, the true target pose); no suction cup (``pressure``, ``grasped`` None) and
    no monitor. Also ``plant`` (the shared arm-only plant at the scenario's base pose,
    ``ur5e.plant.arm_plant(base_pose=...)``), ``q0`` (the start joints),
    ``ik`` (differential IK, or the authors' position-level IK: ``Scenario.conventions.ik``),
    ``apple``, ``start_state`` (a ConstantVectorSource: the start configuration and zero
    velocities, its value a parameter, wired to the IK's ``robot_state`` input, from
    which the IK's initialization event starts it).
    """

    def __init__(self, scenario: Scenario):
        if not (isinstance(scenario.arm, KinematicArm) and isinstance(scenario.target, Sinusoid)):
            raise ValueError(
                f"KinematicScene takes arm: !KinematicArm and target: !Sinusoid, got {type(scenario.arm).__name__} and {type(scenario.target).__name__}"
            )
        builder = DiagramBuilder()
        self.plant = plant = arm_plant(base_pose=scenario.base_pose)
        self.q0 = scenario.start_joints()
        tool = tool_frame(plant)
        # The IK steps when the commands arrive: a compute delay later than the control instants.
        self.ik = add_ur5e_ik(
            builder,
            plant,
            tool,
            scenario.arm.ik_rate_hz,
            scenario.conventions.ik,
            scenario.compute_delay_s,
            q_nominal=self.q0,
            base_pose=scenario.base_pose,
        )
        self.start_state = builder.AddNamedSystem("start_state", ConstantVectorSource(np.r_[self.q0, np.zeros(6)]))
        builder.Connect(self.start_state.get_output_port(), self.ik.GetInputPort("robot_state"))
        fk = builder.AddNamedSystem("tool_pose", ToolPose(plant, tool))
        builder.Connect(self.ik.get_output_port(), fk.get_input_port())
        self.apple = builder.AddNamedSystem("apple", OscillatingApple())
        self.X_WE_desired = self.ik.GetInputPort("X_AE_desired")
        self.q = self.ik.get_output_port()
        self.x_WE = fk.get_output_port()
        self.x_WT = self.apple.get_output_port()
        self._export(builder, "station")

    def reset(self, root_context, run: Run, oscillation: dict) -> None:
        """The target's oscillation from the run (a parameter); the arm starts at
        ``start_state`` when the simulator initialises."""
        self.apple.set_oscillation(self.apple.GetMyMutableContextFromRoot(root_context), **oscillation)
