"""ToolPose: forward kinematics of the tool (suction-cup mouth) frame from joint angles."""

from __future__ import annotations

from pydrake.systems.framework import BasicVector, LeafSystem

__all__ = ["ToolPose"]


class ToolPose(LeafSystem):
    """``x_WE`` of a plant frame from the plant's positions.

    The system keeps a scratch Context of ``plant`` (not part of the Diagram's state: it is
    overwritten from the input at every evaluation, so the output depends on the input only).

    Input ports:
        q (n): joint positions of the plant (all of its positions).
    Output ports:
        x_WE (6): pose vector of ``frame`` in the world.
    """

    def __init__(self, plant, frame):
        super().__init__()
        self._plant = plant
        self._frame = frame
        self._scratch = plant.CreateDefaultContext()
        self._q = self.DeclareVectorInputPort("q", plant.num_positions())
        # Depends on q only (not on time): cached between control steps.
        self._x_WE = self.DeclareVectorOutputPort(
            "x_WE", 6, self._calc, prerequisites_of_calc={self.input_port_ticket(self._q.get_index())}
        )

    # ------------------------------------------------------------------ ports

    def get_q_input_port(self):
        return self._q

    def get_x_WE_output_port(self):
        return self._x_WE

    def _calc(self, context, output: BasicVector):
        self._plant.SetPositions(self._scratch, self._q.Eval(context))
        X = self._frame.CalcPoseInWorld(self._scratch)
        out = output.get_mutable_value()
        out[:3] = X.translation()
        out[3:] = X.rotation().ToRollPitchYaw().vector()  # = RollPitchYaw(R), one pybind call fewer
