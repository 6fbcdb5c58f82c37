"""InfLqrController: the InfLQR baseline (Calinon et al.), everything online."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer
from scipy.linalg import lapack

from drake_duallqr.control.lqr import _dare_eigenvalues
from drake_duallqr.learning.gaussians import spd_inverse
from drake_duallqr.learning.tpgmm import TPGMM
from drake_duallqr.poses import rpy_to_rows, wrap_angle_scalar
from drake_duallqr.systems._common import step_index

__all__ = ["InfLqrController"]


class InfLqrController(LeafSystem):
    """At every control step: move each frame's marginal GMM to the world with the
    frames' current poses, multiply them per component (product of Gaussians), regress
    on the current time (GMR) and apply the infinite-horizon LQR gain of the DARE for
    ``Q_t = inv(Sigma_t)``: ``u = K_t (mu_t - x_t)``.

    The step is the maths of ``learning.gaussians`` (``lintrans``,
    ``product_of_gaussians``, ``gmr``) and ``control.lqr.infinite_horizon_control``,
    written for one time and batched over frames and components. The one thing taken
    out of the loop is the frames' local precisions ``P_jk = inv(Sigma_jk)``: a frame
    moves its Gaussians by an orthogonal ``A_j``, so its world precision is
    ``A_j P_jk A_j^T`` without a factorisation (the components' product still needs one
    Cholesky inverse per component per step, and the gain one eigen-decomposition).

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
        self._priors = np.asarray(model.priors, dtype=float)
        marg = [model.marginal(j) for j in range(model.n_frames)]
        self._means = np.stack([m for m, _ in marg])  # (J, K, 7)
        self._precisions = spd_inverse(np.stack([c for _, c in marg]))  # (J, K, 7, 7)
        self._log_priors = np.log(self._priors)
        self._time = np.linspace(0.0, 100.0, n_steps)
        self._rate = float(rate_hz)
        self._dt = 1.0 / self._rate
        self._rho = float(rho)
        self._r = 10.0**self._rho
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

    # ------------------------------------------------------------------ the maths
    def regress(self, k: int, x_frames):
        """Reference (mu (6,), sigma (6, 6)) at step ``k`` for frame poses ``x_frames`` (J, 6)."""
        J = len(x_frames)
        A = np.zeros((J, 7, 7))
        b = np.zeros((J, 7))
        for j, x in enumerate(x_frames):
            x = x.tolist()
            A[j, 0, 0] = 1.0
            A[j, 1:4, 1:4] = rpy_to_rows(x[3], x[4], x[5])
            A[j, 4, 4] = A[j, 5, 5] = A[j, 6, 6] = 1.0
            b[j, 1:] = x
        # Each frame's Gaussians in the world (lintrans) and their product per component.
        means = np.einsum("jab,jkb->jka", A, self._means) + b[:, None, :]  # (J, K, 7)
        P = A[:, None] @ self._precisions @ np.swapaxes(A, -1, -2)[:, None]  # (J, K, 7, 7)
        lam = P.sum(axis=0)
        eta = np.einsum("jkab,jkb->ka", P, means)
        cov = _spd_inverse(lam)
        mean = np.einsum("kab,kb->ka", cov, eta)  # (K, 7)
        # GMR on time, log-space activations (learning.gaussians.gmr for one time).
        s_ii = cov[:, 0, 0]
        s_oi = cov[:, 1:, 0]
        d = self._time[k] - mean[:, 0]
        logp = self._log_priors - 0.5 * (np.log(2.0 * np.pi * s_ii) + d * d / s_ii)
        h = np.exp(logp - logp.max())
        h /= h.sum()
        mu = h @ (mean[:, 1:] + (d / s_ii)[:, None] * s_oi)
        cond = cov[:, 1:, 1:] - s_oi[:, :, None] * s_oi[:, None, :] / s_ii[:, None, None]
        sigma = np.einsum("k,kop->op", h, cond)
        return mu, 0.5 * (sigma + sigma.T)

    def feedback(self, mu, sigma, x_WE):
        """``u = K (mu - x_WE)`` (6,), the DARE gain of ``Q = inv(sigma)`` (control.lqr)."""
        # LAPACK's dsyevd, as numpy.linalg.eigh calls it (the same numbers), without
        # numpy's ~7 us of wrapper.
        s, V, info = lapack.dsyevd(sigma, compute_v=1, lower=1)
        if info != 0 or not s[0] > 0.0:  # also catches NaN
            raise ValueError(f"InfLQR: the regressed covariance is not positive definite (smallest eigenvalue {s[0]:.6g})")
        _, gain = _dare_eigenvalues(1.0 / s, self._dt, self._r)
        m, x = mu.tolist(), x_WE.tolist()
        wrap = wrap_angle_scalar
        e = np.array([m[0] - x[0], m[1] - x[1], m[2] - x[2], wrap(m[3] - x[3]), wrap(m[4] - x[4]), wrap(m[5] - x[5])])
        return V @ (gain * (e @ V))

    def control(self, k: int, x_WE, x_frames):
        """One control step without Drake: u_W (6,) at step ``k``."""
        mu, sigma = self.regress(k, x_frames)
        return self.feedback(mu, sigma, x_WE)

    # ------------------------------------------------------------------ ports
    def reference(self, context):
        """(mu (6,), sigma (6, 6)) of the product GMM regressed at this step."""
        r = self._ref.Eval(context)
        return r.mu, r.sigma

    def _calc_reference(self, context, value):
        ref = value.get_mutable_value()
        k = step_index(context.get_time(), self._rate, self._time.size)
        x_WF = [p.Eval(context) for p in self._frames]
        if not all(np.all(np.isfinite(x)) for x in x_WF):  # a NaN frame pose: no reference
            ref.mu, ref.sigma = np.full(6, np.nan), np.full((6, 6), np.nan)
            return
        ref.mu, ref.sigma = self.regress(k, x_WF)

    def _calc_u(self, context, output: BasicVector):
        mu, sigma = self.reference(context)
        x = self._x_WE.Eval(context)
        if not (np.all(np.isfinite(mu)) and np.all(np.isfinite(x))):
            output.set_value(np.full(6, np.nan))  # PoseCommand holds the last pose
            return
        output.set_value(self.feedback(mu, sigma, x))

    def _calc_mu(self, context, output: BasicVector):
        output.set_value(self.reference(context)[0])


_EYE7 = np.eye(7)


def _spd_inverse(M):
    """``learning.gaussians.spd_inverse`` of (K, 7, 7) matrices, calling LAPACK directly.

    The same Cholesky factorisation and solve (potrf, potrs) as scipy's cho_factor and
    cho_solve, so the same numbers, without their ~30 us of argument checks per matrix."""
    out = np.empty_like(M)
    for i in range(M.shape[0]):
        c, info = lapack.dpotrf(M[i], lower=1, clean=0)
        if info != 0:
            raise ValueError(f"InfLQR: the product of Gaussians of component {i} is not positive definite")
        out[i], info = lapack.dpotrs(c, _EYE7, lower=1)
    return 0.5 * (out + np.swapaxes(out, -1, -2))


class _Reference:
    __slots__ = ("mu", "sigma")

    def __init__(self):
        self.mu = np.zeros(6)
        self.sigma = np.eye(6)


