"""Finite-horizon tracking LQR for a first-order integrator in pose space (pure numpy/scipy).

Notation shared by the control package (the paper's eqs. lqr-* and LQR_weighing)
-------------------------------------------------------------------------------
* System per frame: ``x[k+1] = A x[k] + B u[k]`` with ``A = I`` and ``B = dt I``
  (``D``-dimensional; ``D = 6`` for a pose vector ``[px, py, pz, roll, pitch, yaw]``).
* Control cost ``R = 10**rho I``, tracking precision ``Q_k = inverse(Sigma_k)``.
* Finite horizon over ``N`` reference points ``k = 0 .. N-1`` minimises
  ``sum_{k=0}^{N-1} (x_k - mu_k)' Q_k (x_k - mu_k) + sum_{k=0}^{N-2} u_k' R u_k``
  with the backward recursion ``S_{N-1} = Q_{N-1}``, ``v_{N-1} = Q_{N-1} mu_{N-1}``::

      Kv_k = (R + B' S_{k+1} B)^-1 B'
      Kp_k = Kv_k S_{k+1} A
      S_k  = A' S_{k+1} (A - B Kp_k) + Q_k
      v_k  = (A - B Kp_k)' v_{k+1} + Q_k mu_k
      u_k  = -Kp_k x_k + Kv_k v_{k+1}  =  -Kp_k x_k + ff_k

  (this module).
* One task frame's step, world -> frame -> command -> world, and its precision in the
  world: :mod:`drake_duallqr.control.task_frame`.
* Infinite horizon (InfLQR): the stabilising DARE solution ``P`` for ``(A, B, Q, R)``,
  ``K = (R + B' P B)^-1 B' P A`` and ``u = K (mu - x)``, in closed form:
  :mod:`drake_duallqr.control.dare`.
* DualLQR combination: ``u = (sum_j D_j)^-1 sum_j D_j u_j`` with ``D_j`` the diagonal of
  frame ``j``'s precision, every ``u_j`` and ``D_j`` already in one common frame:
  :mod:`drake_duallqr.control.combination`.

Because ``A = I`` and ``B = dt I`` commute with everything, the gains only need
``(r I + dt^2 S)^-1`` and the DARE has a closed form in the eigenbasis of ``Q``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from drake_duallqr.control._checks import check_dt, control_weight, symmetrised
from drake_duallqr.poses import wrap_angle

__all__ = ["FiniteHorizonLqr", "finite_horizon_lqr"]


def _precisions(sigma):
    """Precisions ``Q_k = inv(sigma_k)`` by Cholesky, with a step-naming error."""
    sigma = symmetrised(sigma, "sigma")
    N, D, _ = sigma.shape
    Q = np.empty_like(sigma)
    eye = np.eye(D)
    for k in range(N):
        try:
            c = scipy.linalg.cho_factor(sigma[k], lower=True, check_finite=False)
        except np.linalg.LinAlgError:
            lam = np.linalg.eigvalsh(sigma[k])[0]
            raise ValueError(
                f"sigma[{k}] (step {k} of {N}) is not positive definite: smallest eigenvalue {lam:.6g}"
            ) from None
        Qk = scipy.linalg.cho_solve(c, eye, check_finite=False)
        Q[k] = 0.5 * (Qk + Qk.T)
    return Q


def _frozen(a):
    a = np.ascontiguousarray(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class FiniteHorizonLqr:
    """Finite-horizon LQR tracking gains for ``A = I``, ``B = dt I``, ``R = 10**rho I``.

    Build it with :func:`finite_horizon_lqr` (or :meth:`fit`). Arrays are read-only.

    Indexing and the last step
    --------------------------
    ``N`` reference points give ``N - 1`` optimal control steps ``k = 0 .. N-2``
    (``u_k`` moves ``x_k`` to ``x_{k+1}``). The stored arrays still have length ``N``:
    row ``N - 1`` is the gain computed from the terminal cost alone
    (``S = Q_{N-1}``, ``v = Q_{N-1} mu_{N-1}``), which equals row ``N - 2`` exactly.
    Any step ``k >= N - 1`` uses that row, i.e. ``u = Kp[N-1] (mu_{N-1} - x)``: a
    regulator that holds the final mean (its fixed point is ``mu_{N-1}``). For
    ``N = 1`` this hold gain is the only one.

    Attributes
    ----------
    dt : float
        Time step.
    rho : float
        Control cost exponent.
    mu : ndarray, shape (N, D)
        Reference means.
    Q : ndarray, shape (N, D, D)
        Precisions ``inv(sigma_k)``.
    Kp : ndarray, shape (N, D, D)
        Feedback gains (row ``N - 1`` = row ``N - 2``, see above).
    ff : ndarray, shape (N, D)
        Feed-forward terms ``Kv_k v_{k+1}``; ``u_k = -Kp[k] @ x_k + ff[k]``.
    S : ndarray, shape (N, D, D)
        Cost-to-go matrices, ``S[N-1] = Q[N-1]``.
    v : ndarray, shape (N, D)
        Cost-to-go linear terms, ``v[N-1] = Q[N-1] mu[N-1]``.
    c : ndarray, shape (N,)
        Cost-to-go constants: the optimal cost from state ``x`` at step ``k`` is
        ``x' S[k] x - 2 x' v[k] + c[k]``.
    """

    dt: float
    rho: float
    mu: np.ndarray
    Q: np.ndarray
    Kp: np.ndarray
    ff: np.ndarray
    S: np.ndarray
    v: np.ndarray
    c: np.ndarray

    @classmethod
    def fit(cls, mu, sigma, dt, rho):
        """Same as :func:`finite_horizon_lqr`."""
        dt = check_dt(dt)
        r = control_weight(rho)
        mu = np.asarray(mu, dtype=float)
        sigma = np.asarray(sigma, dtype=float)
        if mu.ndim != 2 or mu.shape[0] < 1:
            raise ValueError(f"mu must have shape (N, D) with N >= 1, got {mu.shape}")
        N, D = mu.shape
        if sigma.shape != (N, D, D):
            raise ValueError(f"sigma must have shape (N, D, D) = {(N, D, D)} to match mu {mu.shape}, got {sigma.shape}")
        if not np.all(np.isfinite(mu)):
            raise ValueError("mu contains non-finite values")

        Q = _precisions(sigma)
        Kp = np.empty((N, D, D))
        ff = np.empty((N, D))
        S = np.empty((N, D, D))
        v = np.empty((N, D))
        c = np.empty(N)
        eye_r = r * np.eye(D)
        rhs = np.empty((D, D + 1))

        S[-1] = Q[-1]
        v[-1] = Q[-1] @ mu[-1]
        c[-1] = mu[-1] @ v[-1]

        def gains(S_next, v_next):
            # Kv = (r I + dt^2 S)^-1 dt: one Cholesky solve gives Kp and ff together.
            cf = scipy.linalg.cho_factor(eye_r + (dt * dt) * S_next, check_finite=False)
            rhs[:, :D] = S_next
            rhs[:, D] = v_next
            X = scipy.linalg.cho_solve(cf, rhs, check_finite=False)
            return dt * X[:, :D], dt * X[:, D]

        # Hold rule: the terminal cost alone defines row N-1 (== row N-2 below).
        Kp[-1], ff[-1] = gains(S[-1], v[-1])
        for k in range(N - 2, -1, -1):
            S1, v1 = S[k + 1], v[k + 1]
            Kp[k], ff[k] = gains(S1, v1)
            # A'S(A - BKp) = S - dt S Kp; symmetrise against round-off drift.
            Sk = S1 - dt * (S1 @ Kp[k]) + Q[k]
            S[k] = 0.5 * (Sk + Sk.T)
            v[k] = v1 - dt * (Kp[k].T @ v1) + Q[k] @ mu[k]
            # Completing the square: min_u leaves -dt^2 v'(rI + dt^2 S)^-1 v = -dt v'ff.
            c[k] = c[k + 1] + mu[k] @ Q[k] @ mu[k] - dt * (v1 @ ff[k])

        return cls(
            dt=dt,
            rho=float(rho),
            mu=_frozen(mu),
            Q=_frozen(Q),
            Kp=_frozen(Kp),
            ff=_frozen(ff),
            S=_frozen(S),
            v=_frozen(v),
            c=_frozen(c),
        )

    @property
    def n_points(self):
        """Number of reference points ``N``."""
        return self.mu.shape[0]

    @property
    def dim(self):
        """State dimension ``D``."""
        return self.mu.shape[1]

    @property
    def precision_diagonal(self):
        """``diag(Q_k)`` per step, shape (N, D): the combiner's weights in this frame."""
        return np.diagonal(self.Q, axis1=1, axis2=2).copy()

    def index(self, k):
        """Row of the gain arrays used at step ``k`` (``min(k, N-1)``, ``k >= 0``)."""
        k = int(k)
        if k < 0:
            raise ValueError(f"step k must be >= 0, got {k}")
        return min(k, self.n_points - 1)

    def _nearest_angles(self, i, x):
        # The control is affine in x, so a 2 pi shift of an angle changes u: use the
        # representative of x's angles nearest the step's reference.
        if self.dim != 6:
            raise ValueError(f"wrap_angles needs pose vectors (D = 6), got D = {self.dim}")
        x = np.array(x, dtype=float, copy=True)
        ref = self.mu[i, 3:6]
        x[..., 3:6] = ref + wrap_angle(x[..., 3:6] - ref)
        return x

    def control(self, k, x, wrap_angles=False):
        """Control at step ``k``: ``u = -Kp[i] x + ff[i]`` with ``i = min(k, N-1)``.

        Parameters
        ----------
        k : int
            Time step, >= 0.
        x : array_like, shape (D,)
            State in this LQR's frame.
        wrap_angles : bool, default False
            Pose vectors only: move x's angles by multiples of 2 pi to the nearest of
            ``mu[i, 3:6]`` first.

        Returns
        -------
        u : ndarray, shape (D,)
        """
        i = self.index(k)
        x = np.asarray(x, dtype=float)
        if x.shape != (self.dim,):
            raise ValueError(f"x must have shape ({self.dim},), got {x.shape}")
        if wrap_angles:
            x = self._nearest_angles(i, x)
        return self.ff[i] - self.Kp[i] @ x

    def controls(self, x_seq, start=0, wrap_angles=False):
        """Vectorised :meth:`control`: row ``j`` of ``x_seq`` is step ``start + j``.

        Parameters
        ----------
        x_seq : array_like, shape (M, D)
        start : int, default 0

        Returns
        -------
        u : ndarray, shape (M, D)
        """
        x_seq = np.asarray(x_seq, dtype=float)
        if x_seq.ndim != 2 or x_seq.shape[1] != self.dim:
            raise ValueError(f"x_seq must have shape (M, {self.dim}), got {x_seq.shape}")
        idx = np.minimum(self.index(start) + np.arange(x_seq.shape[0]), self.n_points - 1)
        if wrap_angles:
            if self.dim != 6:
                raise ValueError(f"wrap_angles needs pose vectors (D = 6), got D = {self.dim}")
            x_seq = x_seq.copy()
            ref = self.mu[idx, 3:6]
            x_seq[:, 3:6] = ref + wrap_angle(x_seq[:, 3:6] - ref)
        return self.ff[idx] - np.einsum("kij,kj->ki", self.Kp[idx], x_seq)

    def rollout(self, x0, n_steps=None):
        """Closed-loop nominal run ``x_{k+1} = x_k + dt u_k`` from ``x0``.

        Parameters
        ----------
        x0 : array_like, shape (D,)
        n_steps : int, optional
            Number of control steps; default ``N - 1`` (ends at the last reference
            point). Steps past ``N - 2`` use the hold rule.

        Returns
        -------
        x : ndarray, shape (n_steps + 1, D)
        u : ndarray, shape (n_steps, D)
        """
        n = self.n_points - 1 if n_steps is None else int(n_steps)
        if n < 0:
            raise ValueError(f"n_steps must be >= 0, got {n}")
        x = np.empty((n + 1, self.dim))
        u = np.empty((n, self.dim))
        x[0] = np.asarray(x0, dtype=float)
        for k in range(n):
            u[k] = self.control(k, x[k])
            x[k + 1] = x[k] + self.dt * u[k]
        return x, u

    def cost_to_go(self, k, x):
        """Optimal remaining cost ``x' S_k x - 2 x' v_k + c_k`` from ``x`` at step ``k``.

        Counts ``(x_j - mu_j)' Q_j (x_j - mu_j)`` for ``j = k .. N-1`` and
        ``u_j' R u_j`` for ``j = k .. N-2``; ``k`` in ``0 .. N-1``.
        """
        k = int(k)
        if not 0 <= k < self.n_points:
            raise ValueError(f"k must be in [0, {self.n_points - 1}], got {k}")
        x = np.asarray(x, dtype=float)
        return float(x @ self.S[k] @ x - 2.0 * x @ self.v[k] + self.c[k])


def finite_horizon_lqr(mu, sigma, dt, rho):
    """Finite-horizon LQR gains tracking ``mu`` with precisions ``inv(sigma)``.

    Parameters
    ----------
    mu : array_like, shape (N, D)
        Reference means, one per time step (``N >= 1``).
    sigma : array_like, shape (N, D, D)
        Reference covariances, symmetric positive definite.
    dt : float
        Time step, > 0.
    rho : float
        Control cost exponent, ``R = 10**rho I``.

    Returns
    -------
    FiniteHorizonLqr
        Gains ``Kp (N, D, D)`` and feed-forward ``ff (N, D)``; see its docstring for
        the last-step rule.

    Raises
    ------
    ValueError
        On shape mismatch, or if a ``sigma[k]`` is not symmetric positive definite (the
        message names the step and its smallest eigenvalue).
    """
    return FiniteHorizonLqr.fit(mu, sigma, dt, rho)
