"""DualLQR's precision-weighted combination of the frames' commands (eq. LQR_weighing).

``u = (sum_j D_j)^-1 sum_j D_j u_j`` with ``D_j`` the diagonal of frame ``j``'s
precision, every ``u_j`` and ``D_j`` already in one common frame (the world): per
dimension a convex combination of the frames' commands.

* :func:`precision_weighted_combination` is the validated, batched reference;
* :func:`combine_commands` is the per-step fast path for one command on Python floats:
  the same products, sums (frame 0 first) and division, so the same numbers bit for bit
  (numpy reduces the frame axis in that order too), without numpy's per-call overhead,
  which is most of the cost for one 6-vector.
"""

from __future__ import annotations

import numpy as np

__all__ = ["precision_weighted_combination", "combine_commands"]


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
        raise ValueError(f"u and d must have the same shape (..., J, D), got u {u.shape} and d {d.shape}")
    if u.shape[-2] < 1:
        raise ValueError(f"need at least one frame (J >= 1), got u {u.shape}")
    if not np.all(np.isfinite(d)) or np.any(d <= 0.0):
        raise ValueError(f"precisions d must be finite and > 0, got {d.tolist()}")
    if not np.all(np.isfinite(u)):
        raise ValueError(f"commands u must be finite, got {u.tolist()}")
    return np.sum(d * u, axis=-2) / np.sum(d, axis=-2)


def combine_commands(u, d):
    """:func:`precision_weighted_combination` of one command, unchecked, on Python floats.

    Parameters
    ----------
    u : iterable of J >= 1 sequences of D floats
        The frames' commands (e.g. ``[port.Eval(context).tolist() for ...]``).
    d : iterable of J sequences of D floats
        Their diagonal precisions, > 0.

    Returns
    -------
    list of D floats
        Identical to ``precision_weighted_combination(u, d)``.
    """
    rows = zip(u, d)
    u0, den = next(rows)
    num = [dj * uj for dj, uj in zip(den, u0)]
    for uj_row, dj_row in rows:
        num = [n + dj * uj for n, dj, uj in zip(num, dj_row, uj_row)]
        den = [a + dj for a, dj in zip(den, dj_row)]
    return [n / a for n, a in zip(num, den)]
