"""Argument checks shared by the control modules (private to ``control/``)."""

from __future__ import annotations

import numpy as np

# Relative tolerance on ``|M - M'|`` before a "symmetric" matrix is rejected. GMR and
# products of Gaussians leave round-off asymmetry far below this.
_SYMMETRY_RTOL = 1e-8


def control_weight(rho):
    """``r`` of ``R = r I`` from the control cost ``rho`` (finite scalar)."""
    rho = float(rho)
    if not np.isfinite(rho):
        raise ValueError(f"rho must be finite, got {rho}")
    return 10.0**rho


def check_dt(dt):
    """``dt`` as a float, finite and > 0."""
    dt = float(dt)
    if not (np.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be a finite positive number, got {dt}")
    return dt


def symmetrised(M, name):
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


def spd_eigh(M, name):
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
    M = symmetrised(M, name)
    w, V = np.linalg.eigh(M)
    if np.any(w[..., 0] <= 0.0):
        lead = M.shape[:-2]
        smallest = w[..., 0]
        idx = np.unravel_index(np.argmin(smallest), lead) if lead else ()
        where = name + "".join(f"[{int(i)}]" for i in idx)
        raise ValueError(
            f"{name} must be symmetric positive definite; {where} has smallest eigenvalue {np.min(smallest):.6g}"
        )
    return w, V
