"""FramePose: the world pose vector of one plant frame, read from the plant's body poses."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import BasicVector, LeafSystem

__all__ = ["FramePose"]


class FramePose(LeafSystem):
    """``x_WF`` of a frame F fixed to a body of a (dynamic) MultibodyPlant.

    Unlike :class:`~drake_duallqr.systems.tool_pose.ToolPose` it needs no scratch
    Context: it reads the body pose the plant has already computed
    (``plant.get_body_poses_output_port()``) and composes the frame's fixed offset in
    its body, so any frame of any model instance works, including frames whose body
    is welded through a parameterised frame.

    Parameters
    ----------
    plant : the finalised MultibodyPlant the body poses come from.
    frame : a frame of ``plant`` fixed to its body (``GetFixedPoseInBodyFrame``).
    output_name : name of the output port, in frame notation (default ``"x_WF"``).

    Input ports:
        body_poses : abstract ``list[RigidTransform]``, indexed by BodyIndex.
    Output ports:
        ``output_name`` (6): pose vector of ``frame`` in the world.
    """

    def __init__(self, plant, frame, output_name: str = "x_WF"):
        super().__init__()
        if not plant.is_finalized():
            raise ValueError("FramePose needs a finalised MultibodyPlant")
        self._body_index = int(frame.body().index())
        self._X_BF = frame.GetFixedPoseInBodyFrame()
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._x_WF = self.DeclareVectorOutputPort(
            output_name, 6, self._calc, prerequisites_of_calc={self._poses.ticket()}
        )

    # ------------------------------------------------------------------ ports

    def get_body_poses_input_port(self):
        return self._poses

    def get_x_WF_output_port(self):
        """The output ``output_name`` (``x_WF`` by default): the frame's pose."""
        return self._x_WF

    def _calc(self, context, output: BasicVector):
        X_WF = self._poses.Eval(context)[self._body_index] @ self._X_BF
        out = output.get_mutable_value()
        out[:3] = X_WF.translation()
        out[3:] = RollPitchYaw(X_WF.rotation()).vector()
