"""Infinite-horizon LQR for ``A = I``, ``B = dt I``, ``R = 10**rho I`` (InfLQR), closed form.

Notation as in :mod:`drake_duallqr.control.lqr`. With ``Q = V diag(q) V'`` the DARE
``Q = dt^2 P (r I + dt^2 P)^-1 P`` decouples in the eigenbasis of ``Q`` into the scalar
``dt^2 p^2 - dt^2 q p - q r = 0`` per eigenvalue, whose positive root is the stabilising
solution; the gain ``K = (R + B'PB)^-1 B'PA`` shares the eigenvectors::

    p = q/2 + sqrt(q^2/4 + q r / dt^2),    k = dt p / (r + dt^2 p),    u = K (mu - x)

* :func:`dare_eigenvalues` is that scalar solution (the one home of the formula);
* :func:`dare_identity_dynamics` and :func:`infinite_horizon_control` are the validated,
  batched reference functions;
* :class:`PoseInfiniteHorizonLqr` is InfLQR's per-step fast path for one pose vector: the
  same operations as ``infinite_horizon_control(..., wrap_angles=True)`` without the
  checks and numpy's per-call overhead on 6-vectors.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from drake_duallqr.control._checks import check_dt, control_weight, spd_eigh
from drake_duallqr.poses import wrap_angle, wrap_angle_scalar

__all__ = [
    "dare_eigenvalues",
    "dare_identity_dynamics",
    "infinite_horizon_control",
    "PoseInfiniteHorizonLqr",
]


def dare_eigenvalues(q, dt, r):
    """Per-eigenvalue DARE solution and gain for ``A = I``, ``B = dt I``, ``R = r I``.

    Parameters
    ----------
    q : float or ndarray, shape (...,)
        Eigenvalues of the state cost ``Q``, > 0.
    dt : float
        Time step, > 0.
    r : float
        Control weight ``10**rho``, > 0.

    Returns
    -------
    p : same shape as ``q``
        Eigenvalues of the stabilising DARE solution ``P``.
    k : same shape as ``q``
        Eigenvalues of the gain ``K``; the closed loop ``1 - dt k = r / (r + dt^2 p)``
        lies in (0, 1).
    """
    # Both terms are positive, so the root is free of cancellation.
    p = 0.5 * q + np.sqrt(0.25 * q * q + q * (r / (dt * dt)))
    k = dt * p / (r + dt * dt * p)
    return p, k


def dare_identity_dynamics(Q, dt, rho):
    """Closed-form infinite-horizon LQR for ``A = I``, ``B = dt I``, ``R = 10**rho I``.

    With ``Q = V diag(q) V'`` the stabilising DARE solution and gain are
    ``P = V diag(p) V'`` and ``K = V diag(k) V'`` with ``p, k`` from
    :func:`dare_eigenvalues`.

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
    dt = check_dt(dt)
    r = control_weight(rho)
    q, V = spd_eigh(Q, "Q")
    p, k = dare_eigenvalues(q, dt, r)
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
    dt = check_dt(dt)
    r = control_weight(rho)
    s, V = spd_eigh(sigma, "sigma")
    D = s.shape[-1]
    e = np.asarray(mu, dtype=float) - np.asarray(x, dtype=float)
    if e.shape[-1] != D:
        raise ValueError(
            f"mu and x must end in D = {D} (from sigma {np.shape(sigma)}), got mu {np.shape(mu)} and x {np.shape(x)}"
        )
    if wrap_angles:
        if D != 6:
            raise ValueError(f"wrap_angles needs pose vectors (D = 6), got D = {D}")
        e = e.copy()
        e[..., 3:6] = wrap_angle(e[..., 3:6])
    _, k = dare_eigenvalues(1.0 / s, dt, r)
    coeff = np.einsum("...ji,...j->...i", V, e)
    return np.einsum("...ij,...j->...i", V, k * coeff)


class PoseInfiniteHorizonLqr:
    """InfLQR's per-step control for one pose vector: ``u = K (mu - x)``, angles wrapped.

    The same maths as ``infinite_horizon_control(mu, sigma, x, dt, rho,
    wrap_angles=True)`` for ``D = 6``, with ``dt`` and ``rho`` checked once here and no
    per-call checks: LAPACK's ``dsyevd`` called directly (the routine
    ``numpy.linalg.eigh`` calls, without its wrapper) and the error ``mu - x`` on Python
    floats. Agrees with the reference to round-off (tested to 1e-12).

    Parameters
    ----------
    dt : float
        Time step, > 0.
    rho : float
        Control cost exponent (``R = 10**rho I``).
    """

    __slots__ = ("dt", "rho", "r")

    def __init__(self, dt, rho):
        self.dt = check_dt(dt)
        self.r = control_weight(rho)
        self.rho = float(rho)

    def control(self, mu, sigma, x):
        """Command ``u (6,)`` for reference ``mu (6,)``, ``sigma (6, 6)`` (SPD) and pose ``x (6,)``.

        Raises
        ------
        ValueError
            If ``sigma`` is not positive definite (or not finite).
        """
        s, V, info = lapack.dsyevd(sigma, compute_v=1, lower=1)
        if info != 0 or not s[0] > 0.0:  # also catches NaN
            raise ValueError(f"sigma must be symmetric positive definite; smallest eigenvalue {s[0]:.6g}")
        _, gain = dare_eigenvalues(1.0 / s, self.dt, self.r)
        m, p = mu.tolist(), x.tolist()
        wrap = wrap_angle_scalar
        e = np.array([m[0] - p[0], m[1] - p[1], m[2] - p[2], wrap(m[3] - p[3]), wrap(m[4] - p[4]), wrap(m[5] - p[5])])
        return V @ (gain * (e @ V))
