"""PrecisionWeightedCombiner: the paper's eq. LQR_weighing for any number of frames."""

from __future__ import annotations

from pydrake.systems.framework import BasicVector, LeafSystem

from drake_duallqr.control.combination import combine_commands

__all__ = ["PrecisionWeightedCombiner"]


class PrecisionWeightedCombiner(LeafSystem):
    """``u = (sum_j D_j)^-1 sum_j D_j u_j`` with diagonal precisions ``D_j``.

    The maths is ``control.combination.combine_commands`` (identical to
    ``precision_weighted_combination``, on Python floats); this system reads the ports.

    Input ports (j = 0 .. n_frames-1):
        u_j (6): command of frame j, in the world.
        d_j (6): diagonal precision of frame j, in the world (positive).
    Output ports:
        u_W (6): combined command.
    """

    def __init__(self, n_frames: int, size: int = 6):
        super().__init__()
        if n_frames < 1:
            raise ValueError(f"n_frames must be >= 1, got {n_frames}")
        self._u = [self.DeclareVectorInputPort(f"u_{j}", size) for j in range(n_frames)]
        self._d = [self.DeclareVectorInputPort(f"d_{j}", size) for j in range(n_frames)]
        self._u_W = self.DeclareVectorOutputPort("u_W", size, self._calc)

    # ------------------------------------------------------------------ ports

    def get_u_input_port(self, j):
        """The input ``u_<j>``: frame j's command."""
        return self._u[j]

    def get_d_input_port(self, j):
        """The input ``d_<j>``: frame j's precision."""
        return self._d[j]

    def get_u_W_output_port(self):
        return self._u_W

    def _calc(self, context, output: BasicVector):
        u = [p.Eval(context).tolist() for p in self._u]
        d = [p.Eval(context).tolist() for p in self._d]
        output.get_mutable_value()[:] = combine_commands(u, d)
