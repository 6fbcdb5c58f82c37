"""The suction cups' seal geometry (pure numpy, no pydrake): the rigid cup's mouth and the
bellows' lip ring against the apple sphere.

Rigid cup: :func:`seal_geometry` (apple centre against the mouth and the cup axis).
Bellows: :func:`lip_ring_gaps` measures the lip ring of radius ``seal_radius`` (the
centres of the lip's contact spheres, radius ``lip_sphere_radius``) against the apple
sphere: with ``d = p_WC - p_WL``, ``h = d . a`` (the lip axis ``a`` out of the mouth)
and ``e = |d - h a|``, the ring's nearest and farthest points from the centre are at
``sqrt(h^2 + (r -+ e)^2)``; their gaps to the apple surface (less the sphere radius)
are both within ``lip_tolerance`` exactly when the whole ring touches. A ring whose axis
passes through the centre (``e = 0``) sits evenly: this is how the bending bellows
absorbs a lateral misalignment, by tilting the lip until its axis points at the apple.
"""

from __future__ import annotations

import math

import numpy as np

from drake_duallqr.models import APPLE_RADIUS

__all__ = ["seal_geometry", "lip_ring_gaps", "lip_seal", "segment_distance"]


def seal_geometry(p_WE, a_W, p_WC, apple_radius=APPLE_RADIUS):
    """Alignment of the rigid cup's mouth with the apple.

    Parameters
    ----------
    p_WE : (3,) mouth position. a_W : (3,) unit cup axis (out of the mouth, ``-Y_E``).
    p_WC : (3,) apple centre. apple_radius : m.

    Returns
    -------
    (along, lateral, gap, tilt): distance of C along the axis (m, > 0 in front), from the
    axis line (m), ``|p_WC - p_WE| - r`` (m, < 0 when the mouth is inside the sphere),
    and the angle between the axis and ``p_WC - p_WE`` (rad).
    """
    v = np.asarray(p_WC, dtype=float) - np.asarray(p_WE, dtype=float)
    a = np.asarray(a_W, dtype=float)
    along = float(v @ a)
    distance = float(np.sqrt(v @ v))
    lateral = float(np.sqrt(max(distance * distance - along * along, 0.0)))
    tilt = float(np.arctan2(lateral, along))
    return along, lateral, distance - apple_radius, tilt


def lip_ring_gaps(p_WL, a_W, p_WC, seal_radius, apple_radius, sphere_radius=0.0):
    """The lip ring against the apple sphere (see the module docstring).

    Parameters
    ----------
    p_WL : (3,) centre of the lip ring. a_W : (3,) unit lip axis, out of the mouth.
    p_WC : (3,) apple centre. seal_radius, apple_radius, sphere_radius : m (the ring's
    points are the centres of contact spheres of ``sphere_radius``).

    Returns
    -------
    (along, lateral, near, far): ``h`` and ``e`` of the apple centre in the lip's frame
    (m), and the gaps (m, < 0 inside) of the ring's nearest and farthest points.
    """
    d = np.asarray(p_WC, dtype=float) - np.asarray(p_WL, dtype=float)
    h = float(d @ np.asarray(a_W, dtype=float))
    e = math.sqrt(max(float(d @ d) - h * h, 0.0))
    reach = apple_radius + sphere_radius
    near = math.hypot(h, seal_radius - e) - reach
    far = math.hypot(h, seal_radius + e) - reach
    return h, e, near, far


def lip_seal(h: float, near: float, far: float, reach: float, tolerance: float) -> bool:
    """The lip closes on the apple: the apple in front, the ring's nearest point within
    ``reach`` of its surface (at most ``tolerance`` deep) and its farthest within
    ``tolerance`` (``near <= far`` always)."""
    return h > 0.0 and -tolerance <= near <= reach and far <= tolerance


def segment_distance(p_A, p_B, p_Q) -> float:
    """Distance (m) of the point ``p_Q`` from the segment ``p_A p_B`` (all (3,))."""
    a = np.asarray(p_A, dtype=float)
    ab = np.asarray(p_B, dtype=float) - a
    aq = np.asarray(p_Q, dtype=float) - a
    denominator = float(ab @ ab)
    s = 0.0 if denominator == 0.0 else min(max(float(aq @ ab) / denominator, 0.0), 1.0)
    r = aq - s * ab
    return math.sqrt(float(r @ r))
