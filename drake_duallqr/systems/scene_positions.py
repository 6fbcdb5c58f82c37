"""ScenePositions: the visualised scene's plant positions from the arm and the target."""

from __future__ import annotations

from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import BasicVector, LeafSystem

__all__ = ["ScenePositions"]


class ScenePositions(LeafSystem):
    """Positions of a scene plant with the arm (6) and a free apple body (7: quaternion
    w, x, y, z then position), for ``MultibodyPositionToGeometryPose``.

    Input ports:
        q (6): arm joint positions.
        x_WT (6): target (apple surface frame) pose in the world.
    Output ports:
        positions (13): the scene plant's positions.
    """

    def __init__(self, X_TApple: RigidTransform):
        super().__init__()
        self._X_TA = X_TApple
        self._q = self.DeclareVectorInputPort("q", 6)
        self._x_WT = self.DeclareVectorInputPort("x_WT", 6)
        self._positions = self.DeclareVectorOutputPort("positions", 13, self._calc)

    # ------------------------------------------------------------------ ports

    def get_q_input_port(self):
        return self._q

    def get_x_WT_input_port(self):
        return self._x_WT

    def get_positions_output_port(self):
        return self._positions

    def _calc(self, context, output: BasicVector):
        x = self._x_WT.Eval(context)
        X_WA = RigidTransform(RollPitchYaw(x[3:]), x[:3]) @ self._X_TA
        out = output.get_mutable_value()
        out[:6] = self._q.Eval(context)
        out[6:10] = X_WA.rotation().ToQuaternion().wxyz()
        out[10:] = X_WA.translation()
