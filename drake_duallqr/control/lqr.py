"""LQR maths for a first-order integrator in pose space (pure numpy/scipy).

Notation shared by everything in this module (the paper's eqs. lqr-* and LQR_weighing)
-------------------------------------------------------------------------------------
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

* Infinite horizon (InfLQR): the stabilising DARE solution ``P`` for ``(A, B, Q, R)``,
  ``K = (R + B' P B)^-1 B' P A`` and ``u = K (mu - x)``.
* DualLQR combination: ``u = (sum_j D_j)^-1 sum_j D_j u_j`` with ``D_j`` the diagonal of
  frame ``j``'s precision, every ``u_j`` and ``D_j`` already in one common frame.

Because ``A = I`` and ``B = dt I`` commute with everything, the gains only need
``(r I + dt^2 S)^-1`` and the DARE has a closed form in the eigenbasis of ``Q``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from drake_duallqr.poses import wrap_angle

__all__ = [
    "FiniteHorizonLqr",
    "finite_horizon_lqr",
    "dare_identity_dynamics",
    "infinite_horizon_control",
    "precision_weighted_combination",
    "diagonal_precision_in_world",
]

# Relative tolerance on ``|M - M'|`` before a "symmetric" matrix is rejected. GMR and
# products of Gaussians leave round-off asymmetry far below this.
_SYMMETRY_RTOL = 1e-8


def _control_weight(rho):
    """``r`` of ``R = r I`` from the control cost ``rho`` (finite scalar)."""
    rho = float(rho)
    if not np.isfinite(rho):
        raise ValueError(f"rho must be finite, got {rho}")
    return 10.0**rho


def _check_dt(dt):
    dt = float(dt)
    if not (np.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be a finite positive number, got {dt}")
    return dt


def _symmetrised(M, name):
    """Check ``M (..., D, D)`` is finite and symmetric; return ``(M + M') / 2``."""
    M = np.asarray(M, dtype=float)
    if M.ndim < 2 or M.shape[-1] != M.shape[-2]:
        raise ValueError(f"{name} must have shape (..., D, D), got {M.shape}")
    if not np.all(np.isfinite(M)):
        raise ValueError(f"{name} contains non-finite values")
    Mt = np.swapaxes(M, -1, -2)
    scale = np.max(np.abs(M), axis=(-1, -2), keepdims=True)
    bad = np.abs(M - Mt) > _SYMMETRY_RTOL * scale
    if np.any(bad):
        where = np.argwhere(bad.any(axis=(-1, -2)))
        raise ValueError(
            f"{name} is not symmetric (first offending index {tuple(where[0])}, "
            f"max |M - M'| = {np.max(np.abs(M - Mt)):.3g})"
        )
    return 0.5 * (M + Mt)


def _spd_eigh(M, name):
    """Eigen-decomposition ``M = V diag(w) V'`` of symmetric positive definite ``M``.

    Parameters
    ----------
    M : array_like, shape (..., D, D)

    Returns
    -------
    w : ndarray, shape (..., D)
        Eigenvalues, all > 0.
    V : ndarray, shape (..., D, D)
        Orthonormal eigenvectors in the columns.
    """
    M = _symmetrised(M, name)
    w, V = np.linalg.eigh(M)
    if np.any(w[..., 0] <= 0.0):
        lead = M.shape[:-2]
        smallest = w[..., 0]
        idx = np.unravel_index(np.argmin(smallest), lead) if lead else ()
        where = name + "".join(f"[{int(i)}]" for i in idx)
        raise ValueError(
            f"{name} must be symmetric positive definite; {where} has smallest "
            f"eigenvalue {np.min(smallest):.6g}"
        )
    return w, V


def _dare_eigenvalues(q, dt, r):
    """Per-eigenvalue DARE solution and gain for ``A = I``, ``B = dt I``, ``R = r I``.

    In the eigenbasis of ``Q`` the DARE ``Q = dt^2 P (r I + dt^2 P)^-1 P`` decouples into
    the scalar ``dt^2 p^2 - dt^2 q p - q r = 0``; its positive root is the stabilising
    one (closed loop ``1 - dt k = r / (r + dt^2 p)`` lies in (0, 1)).
    """
    # Both terms are positive, so the root is free of cancellation.
    p = 0.5 * q + np.sqrt(0.25 * q * q + q * (r / (dt * dt)))
    k = dt * p / (r + dt * dt * p)
    return p, k


def dare_identity_dynamics(Q, dt, rho):
    """Closed-form infinite-horizon LQR for ``A = I``, ``B = dt I``, ``R = 10**rho I``.

    With ``Q = V diag(q) V'`` the stabilising DARE solution and gain are
    ``P = V diag(p) V'``, ``p = q/2 + sqrt(q^2/4 + q r / dt^2)``, and
    ``K = (R + B'PB)^-1 B'PA = V diag(dt p / (r + dt^2 p)) V'``.

    Parameters
    ----------
    Q : array_like, shape (D, D) or (M, D, D)
        Symmetric positive definite state cost(s) (precision matrices).
    dt : float
        Time step, > 0.
    rho : float
        Control cost exponent.

    Returns
    -------
    P : ndarray, same shape as ``Q``
        DARE solution(s).
    K : ndarray, same shape as ``Q``
        Feedback gain(s); the optimal control is ``u = K (mu - x)``.

    Raises
    ------
    ValueError
        If ``Q`` is not symmetric positive definite, or ``dt``/``rho`` are invalid.
    """
    dt = _check_dt(dt)
    r = _control_weight(rho)
    q, V = _spd_eigh(Q, "Q")
    p, k = _dare_eigenvalues(q, dt, r)
    Vt = np.swapaxes(V, -1, -2)
    P = (V * p[..., None, :]) @ Vt
    K = (V * k[..., None, :]) @ Vt
    return 0.5 * (P + np.swapaxes(P, -1, -2)), 0.5 * (K + np.swapaxes(K, -1, -2))


def infinite_horizon_control(mu, sigma, x, dt, rho, wrap_angles=False):
    """InfLQR control ``u = K (mu - x)`` with ``K`` from the DARE for ``Q = inv(sigma)``.

    ``sigma`` is eigen-decomposed directly (``q = 1 / s`` share its eigenvectors), so no
    matrix is inverted and ``K`` is never formed.

    Parameters
    ----------
    mu : array_like, shape (..., D)
        Reference mean(s).
    sigma : array_like, shape (..., D, D)
        Reference covariance(s), symmetric positive definite.
    x : array_like, shape (..., D)
        Current state(s), same frame as ``mu``.
    dt : float
        Time step, > 0.
    rho : float
        Control cost exponent (``R = 10**rho I``).
    wrap_angles : bool, default False
        The state is a pose vector (``D = 6``, angles at ``3:6``): wrap the angle part of
        ``mu - x`` to (-pi, pi] so the error takes the short way round.

    Returns
    -------
    u : ndarray, shape (..., D)
    """
    dt = _check_dt(dt)
    r = _control_weight(rho)
    s, V = _spd_eigh(sigma, "sigma")
    D = s.shape[-1]
    e = np.asarray(mu, dtype=float) - np.asarray(x, dtype=float)
    if e.shape[-1] != D:
        raise ValueError(
            f"mu and x must end in D = {D} (from sigma {np.shape(sigma)}), "
            f"got mu {np.shape(mu)} and x {np.shape(x)}"
        )
    if wrap_angles:
        if D != 6:
            raise ValueError(f"wrap_angles needs pose vectors (D = 6), got D = {D}")
        e = e.copy()
        e[..., 3:6] = wrap_angle(e[..., 3:6])
    _, k = _dare_eigenvalues(1.0 / s, dt, r)
    coeff = np.einsum("...ji,...j->...i", V, e)
    return np.einsum("...ij,...j->...i", V, k * coeff)


def _precisions(sigma):
    """Precisions ``Q_k = inv(sigma_k)`` by Cholesky, with a step-naming error."""
    sigma = _symmetrised(sigma, "sigma")
    N, D, _ = sigma.shape
    Q = np.empty_like(sigma)
    eye = np.eye(D)
    for k in range(N):
        try:
            c = scipy.linalg.cho_factor(sigma[k], lower=True, check_finite=False)
        except np.linalg.LinAlgError:
            lam = np.linalg.eigvalsh(sigma[k])[0]
            raise ValueError(
                f"sigma[{k}] (step {k} of {N}) is not positive definite: smallest "
                f"eigenvalue {lam:.6g}"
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
        dt = _check_dt(dt)
        r = _control_weight(rho)
        mu = np.asarray(mu, dtype=float)
        sigma = np.asarray(sigma, dtype=float)
        if mu.ndim != 2 or mu.shape[0] < 1:
            raise ValueError(f"mu must have shape (N, D) with N >= 1, got {mu.shape}")
        N, D = mu.shape
        if sigma.shape != (N, D, D):
            raise ValueError(
                f"sigma must have shape (N, D, D) = {(N, D, D)} to match mu {mu.shape}, "
                f"got {sigma.shape}"
            )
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
                raise ValueError(
                    f"wrap_angles needs pose vectors (D = 6), got D = {self.dim}"
                )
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


def precision_weighted_combination(u, d):
    """DualLQR's combination ``(sum_j d_j)^-1 sum_j d_j u_j``, per dimension.

    Parameters
    ----------
    u : array_like, shape (..., J, D)
        Commands of ``J >= 1`` frames, all expressed in the same frame.
    d : array_like, shape (..., J, D)
        Matching diagonal precisions, finite and > 0.

    Returns
    -------
    ndarray, shape (..., D)
        Per dimension a convex combination of the ``u_j``.
    """
    u = np.asarray(u, dtype=float)
    d = np.asarray(d, dtype=float)
    if u.ndim < 2 or u.shape != d.shape:
        raise ValueError(
            f"u and d must have the same shape (..., J, D), got u {u.shape} and "
            f"d {d.shape}"
        )
    if u.shape[-2] < 1:
        raise ValueError(f"need at least one frame (J >= 1), got u {u.shape}")
    if not np.all(np.isfinite(d)) or np.any(d <= 0.0):
        raise ValueError(f"precisions d must be finite and > 0, got {d.tolist()}")
    if not np.all(np.isfinite(u)):
        raise ValueError(f"commands u must be finite, got {u.tolist()}")
    return np.sum(d * u, axis=-2) / np.sum(d, axis=-2)


def diagonal_precision_in_world(precision_local, R):
    """Diagonal of ``A P A'`` for ``A = blockdiag(R, I3)`` without forming ``A``.

    A frame's pose-space covariance maps to the world as ``A Sigma A'``; ``A`` is
    orthogonal, so the world precision is ``A P A'`` as well: positions rotate, angles
    (offset only, eq. tp-transform) keep their precision.

    Parameters
    ----------
    precision_local : array_like, shape (..., 6, 6)
        Precision ``P`` in the frame.
    R : array_like, shape (..., 3, 3)
        Rotation of the frame in the world, ``R_WF``.

    Returns
    -------
    ndarray, shape (..., 6)
    """
    P = np.asarray(precision_local, dtype=float)
    R = np.asarray(R, dtype=float)
    if P.shape[-2:] != (6, 6) or R.shape[-2:] != (3, 3):
        raise ValueError(
            f"precision_local must be (..., 6, 6) and R (..., 3, 3), got {P.shape} "
            f"and {R.shape}"
        )
    pos = np.einsum("...ij,...jk,...ik->...i", R, P[..., :3, :3], R)
    ang = np.diagonal(P[..., 3:, 3:], axis1=-2, axis2=-1)
    lead = np.broadcast_shapes(pos.shape[:-1], ang.shape[:-1])
    out = np.empty(lead + (6,))
    out[..., :3] = pos
    out[..., 3:] = ang
    return out
