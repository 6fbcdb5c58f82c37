"""PrecisionWeightedCombiner: the paper's eq. LQR_weighing for any number of frames."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

__all__ = ["PrecisionWeightedCombiner"]


class PrecisionWeightedCombiner(LeafSystem):
    """``u = (sum_j D_j)^-1 sum_j D_j u_j`` with diagonal precisions ``D_j``.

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
        self.DeclareVectorOutputPort("u_W", size, self._calc)

    def u_input(self, j):
        return self._u[j]

    def d_input(self, j):
        return self._d[j]

    @staticmethod
    def combine(u, d, out):
        """Write ``sum_j d_j u_j / sum_j d_j`` of ``u, d`` (J, size) into ``out`` (size,)."""
        num = d[0] * u[0]
        den = d[0]
        for j in range(1, len(u)):
            num = num + d[j] * u[j]
            den = den + d[j]
        np.divide(num, den, out=out)
        return out

    def _calc(self, context, output: BasicVector):
        # The same operations as combine(), on Python floats: for one 6-vector numpy's
        # per-call overhead is most of the cost.
        num = den = None
        for u_port, d_port in zip(self._u, self._d):
            u, d = u_port.Eval(context).tolist(), d_port.Eval(context).tolist()
            if num is None:
                num = [dj * uj for dj, uj in zip(d, u)]
                den = d
            else:
                num = [n + dj * uj for n, dj, uj in zip(num, d, u)]
                den = [a + dj for a, dj in zip(den, d)]
        output.get_mutable_value()[:] = [n / a for n, a in zip(num, den)]
