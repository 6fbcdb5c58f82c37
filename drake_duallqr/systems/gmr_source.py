"""GmrTrajectorySource: each frame's GMR reference at the current control step."""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_duallqr.control.timing import index_function
from drake_duallqr.learning.tpgmm import TPGMM
from drake_duallqr.poses import decode_from_frame, frame_transform_parameters

__all__ = ["GmrTrajectorySource"]


class GmrTrajectorySource(LeafSystem):
    """The per-frame GMR mean and covariance of a TP-GMM on the control grid, regressed
    once at construction (the trajectories DualLQR's gains were fitted to).

    Conventions: ``transform`` (how a frame's mean and covariance go to the world:
    ``"proper"`` or ``"mirrored"``), ``covariance`` (the GMR covariance: ``"paper"`` or
    ``"moment_matched"``) and ``time_index`` (``"step"`` or ``"authors"``).

    Input ports (one per frame j):
        x_W<name_j> (6): pose of frame j in the world.
    Output ports (one set per frame j):
        mu_<name_j> (6): GMR mean in frame j.
        sigma_<name_j> (36): GMR covariance in frame j, row-major.
        mu_W_<name_j> (6): the mean moved to the world through frame j's pose.
        sd_W_<name_j> (6): standard deviations of the covariance expressed in the world.
    """

    def __init__(
        self,
        model: TPGMM,
        rate_hz: float,
        n_steps: int,
        frame_names=("S", "T"),
        transform: str = "proper",
        covariance: str = "paper",
        time_index: str = "step",
    ):
        super().__init__()
        if len(frame_names) != model.n_frames:
            raise ValueError(f"{len(frame_names)} frame names for a model of {model.n_frames} frames")
        t = np.linspace(0.0, 100.0, n_steps)
        traj = [model.frame_trajectory(j, t, covariance=covariance) for j in range(model.n_frames)]
        frame_transform_parameters(np.zeros(6), transform)  # checks the name
        self._transform = transform
        self._index = index_function(time_index)
        self._mu = np.stack([m for m, _ in traj])  # (J, n, 6)
        self._sigma = np.stack([s for _, s in traj])  # (J, n, 6, 6)
        self._rate = float(rate_hz)
        self._n = n_steps
        self._frames, self._mu_F, self._sigma_F, self._mu_W_F, self._sd_W_F = [], [], [], [], []
        for j, name in enumerate(frame_names):
            self._frames.append(self.DeclareVectorInputPort(f"x_W{name}", 6))
            port = self.DeclareVectorOutputPort(
                f"mu_{name}",
                6,
                lambda c, o, j=j: o.set_value(self._mu[j, self._k(c)]),
                prerequisites_of_calc={self.time_ticket()},
            )
            self._mu_F.append(port)
            port = self.DeclareVectorOutputPort(
                f"sigma_{name}",
                36,
                lambda c, o, j=j: o.set_value(self._sigma[j, self._k(c)].ravel()),
                prerequisites_of_calc={self.time_ticket()},
            )
            self._sigma_F.append(port)
            port = self.DeclareVectorOutputPort(f"mu_W_{name}", 6, lambda c, o, j=j: self._calc_mu_W(c, o, j))
            self._mu_W_F.append(port)
            port = self.DeclareVectorOutputPort(f"sd_W_{name}", 6, lambda c, o, j=j: self._calc_sd_W(c, o, j))
            self._sd_W_F.append(port)

    # ------------------------------------------------------------------ ports
    # One port of each per frame j (``frame_names[j]``, written F in the getters' names).

    def get_x_WF_input_port(self, j):
        """The input ``x_W<name_j>``: frame j's pose."""
        return self._frames[j]

    def get_mu_F_output_port(self, j):
        """The output ``mu_<name_j>``."""
        return self._mu_F[j]

    def get_sigma_F_output_port(self, j):
        """The output ``sigma_<name_j>``."""
        return self._sigma_F[j]

    def get_mu_W_F_output_port(self, j):
        """The output ``mu_W_<name_j>``."""
        return self._mu_W_F[j]

    def get_sd_W_F_output_port(self, j):
        """The output ``sd_W_<name_j>``."""
        return self._sd_W_F[j]

    def _k(self, context) -> int:
        return self._index(context.get_time(), self._rate, self._n)

    def _calc_mu_W(self, context, output: BasicVector, j: int):
        output.set_value(
            decode_from_frame(self._mu[j, self._k(context)], self._frames[j].Eval(context), self._transform)
        )

    def _calc_sd_W(self, context, output: BasicVector, j: int):
        A, _ = frame_transform_parameters(self._frames[j].Eval(context), self._transform, with_time=False)
        S = A @ self._sigma[j, self._k(context)] @ A.T
        output.set_value(np.sqrt(np.diagonal(S)))
