"""InfLqrController: the InfLQR baseline (Calinon et al.), everything online."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from drake_duallqr.control.lqr import infinite_horizon_control
from drake_duallqr.learning.gaussians import gmr, product_of_gaussians
from drake_duallqr.learning.tpgmm import TPGMM
from drake_duallqr.poses import task_parameters
from drake_duallqr.systems._common import step_index

__all__ = ["InfLqrController"]


class InfLqrController(LeafSystem):
    """At every control step: move each frame's marginal GMM to the world with the
    frames' current poses, multiply them per component (product of Gaussians), regress
    on the current time (GMR) and apply the infinite-horizon LQR gain of the DARE for
    ``Q_t = inv(Sigma_t)``: ``u = K_t (mu_t - x_t)``.

    Input ports:
        x_WE (6): end-effector pose in the world.
        x_W<frame> (6) for each frame name: the frame poses in the world.
    Output ports:
        u_W (6): command in the world.
        mu_W (6): the regressed reference pose at this step (for logging).
    """

    def __init__(self, model: TPGMM, rate_hz: float, n_steps: int, rho: float, frame_names=("S", "T")):
        super().__init__()
        if len(frame_names) != model.n_frames:
            raise ValueError(f"{len(frame_names)} frame names for a model of {model.n_frames} frames")
        self._priors = model.priors
        marg = [model.marginal(j) for j in range(model.n_frames)]
        self._means = np.stack([m for m, _ in marg])  # (J, K, 7)
        self._covs = np.stack([c for _, c in marg])  # (J, K, 7, 7)
        self._time = np.linspace(0.0, 100.0, n_steps)
        self._rate = float(rate_hz)
        self._dt = 1.0 / self._rate
        self._rho = float(rho)
        self._x_WE = self.DeclareVectorInputPort("x_WE", 6)
        self._frames = [self.DeclareVectorInputPort(f"x_W{name}", 6) for name in frame_names]
        # The product + GMR depends on time and the frame poses only: compute it once per
        # step for both outputs.
        self._ref = self.DeclareCacheEntry(
            description="reference",
            value_producer=ValueProducer(allocate=AbstractValue.Make(_Reference()).Clone, calc=self._calc_reference),
            prerequisites_of_calc={self.time_ticket()} | {self.input_port_ticket(p.get_index()) for p in self._frames},
        )
        self.DeclareVectorOutputPort("u_W", 6, self._calc_u)
        self.DeclareVectorOutputPort("mu_W", 6, self._calc_mu)

    def frame_input(self, j):
        return self._frames[j]

    def reference(self, context):
        """(mu (6,), sigma (6, 6)) of the product GMM regressed at this step."""
        r = self._ref.Eval(context)
        return r.mu, r.sigma

    def _calc_reference(self, context, value):
        ref = value.get_mutable_value()
        k = step_index(context.get_time(), self._rate, self._time.size)
        A, b = task_parameters(np.stack([p.Eval(context) for p in self._frames]))  # (J,7,7), (J,7)
        means = np.einsum("jab,jkb->jka", A, self._means) + b[:, None, :]
        covs = A[:, None] @ self._covs @ np.swapaxes(A, -1, -2)[:, None]
        m, c = product_of_gaussians(means, covs)
        mu, sigma = gmr(self._priors, m, c, self._time[k])
        ref.mu, ref.sigma = mu[0], sigma[0]

    def _calc_u(self, context, output: BasicVector):
        mu, sigma = self.reference(context)
        output.set_value(infinite_horizon_control(mu, sigma, self._x_WE.Eval(context), self._dt, self._rho, wrap_angles=True))

    def _calc_mu(self, context, output: BasicVector):
        output.set_value(self.reference(context)[0])


class _Reference:
    __slots__ = ("mu", "sigma")

    def __init__(self):
        self.mu = np.zeros(6)
        self.sigma = np.eye(6)
