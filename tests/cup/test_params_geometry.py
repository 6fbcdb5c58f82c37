"""drake_duallqr.cup.params and cup.geometry: the cups' parameters (datasheet figures,
derived rates, validation) and the lip ring's geometry, closed-form and against a sampled
ring."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_duallqr.cup.geometry import lip_ring_gaps, lip_seal, segment_distance
from drake_duallqr.cup.params import SPB1_30, BellowsCupParams, SuctionCupParams, pressure_decays
from drake_duallqr.protocol import GRASP_PRESSURE_BAR

R, RHO = 0.04, 0.0015


def _sampled_gaps(p_WL, a_W, p_WC, r, n=20000):
    """Independent: sample the ring and measure every point's gap to the sphere."""
    a = np.asarray(a_W, float) / np.linalg.norm(a_W)
    u = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    theta = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    ring = np.asarray(p_WL) + r * (np.cos(theta)[:, None] * u + np.sin(theta)[:, None] * v)
    gaps = np.linalg.norm(ring - p_WC, axis=1) - (R + RHO)
    return gaps.min(), gaps.max()


def test_the_datasheet_figures_and_what_is_derived_from_them():
    p = BellowsCupParams()
    assert p.suction_area == pytest.approx(20.7 / 0.6e5) and p.stroke == 0.013
    assert p.axial_stiffness == pytest.approx(20.7 / 0.013)  # 1592 N/m: full stroke at the rated vacuum
    d_mean = 0.5 * (SPB1_30["d2_m"] + SPB1_30["ds_m"])
    assert p.bend_stiffness == pytest.approx(p.axial_stiffness * d_mean**2 / 8.0)  # EJMA angular rate
    assert p.vacuum_bar == pytest.approx(0.4) and p.grasp_threshold_bar == GRASP_PRESSURE_BAR
    assert p.seal_radius + p.lip_sphere_radius <= p.lip_outer_radius
    assert SPB1_30["min_convex_radius_m"] < p.apple_radius  # the apple is within the cup's reach
    assert SuctionCupParams().grasp_threshold_bar == GRASP_PRESSURE_BAR


def test_evacuation_reaches_the_threshold_in_18_ms():
    p = BellowsCupParams()
    t = p.seal_time_constant * math.log((p.ambient_bar - p.vacuum_bar) / (p.grasp_threshold_bar - p.vacuum_bar))
    assert t == pytest.approx(0.0182, abs=1e-4)
    sealed, leak = pressure_decays(1.0 / 1200.0, p)
    assert sealed == pytest.approx(math.exp(-1.0 / 120.0)) and leak == pytest.approx(math.exp(-1.0 / 24.0))


@pytest.mark.parametrize(
    "field, value",
    [
        ("stroke", 0.0),
        ("lip_mass", -1.0),
        ("axial_damping", -0.1),
        ("lip_tolerance", math.nan),
        ("vacuum_bar", 0.95),
        ("seal_radius", 0.05),
        ("max_bend", 2.0),
        ("chamber_volume", 0.0),
    ],
)
def test_bad_bellows_parameters_are_refused_by_name(field, value):
    with pytest.raises(ValueError, match=field if field not in ("vacuum_bar",) else "vacuum_bar < grasp_threshold_bar"):
        BellowsCupParams(**{field: value})


def test_a_seated_ring_touches_everywhere():
    p = BellowsCupParams()
    h = math.sqrt((R + RHO) ** 2 - p.seal_radius**2)
    along, lateral, near, far = lip_ring_gaps([0, 0, 0], [0, 0, 1], [0, 0, h], p.seal_radius, R, RHO)
    assert (along, lateral) == (pytest.approx(h), pytest.approx(0.0))
    assert near == pytest.approx(0.0, abs=1e-15) and far == pytest.approx(0.0, abs=1e-15)
    # Tilted until its axis points at the centre, an off-axis ring sits as evenly.
    axis = np.array([0.3, 0.0, 1.0]) / np.hypot(0.3, 1.0)
    _, lateral, near, far = lip_ring_gaps(
        [0.01, 0.02, 0.0], axis, np.array([0.01, 0.02, 0.0]) + h * axis, p.seal_radius, R, RHO
    )
    assert lateral == pytest.approx(0.0, abs=1e-12) and near == pytest.approx(far, abs=1e-12)


def test_the_identified_tolerance_puts_the_limit_near_1_cm():
    """With the ring's nearest point on the apple, its farthest is 5.8 mm off at 1 cm of
    lateral misalignment and 10.9 mm at 2 cm; the 6 mm tolerance seals the first only."""
    p = BellowsCupParams()
    gaps = {}
    for e in (0.01, 0.02):
        h = math.sqrt((R + RHO) ** 2 - (p.seal_radius - e) ** 2)  # nearest point touching
        gaps[e] = lip_ring_gaps([0, 0, 0], [0, 0, 1], [e, 0, h], p.seal_radius, R, RHO)
    assert gaps[0.01][2] == pytest.approx(0.0, abs=1e-12) and gaps[0.01][3] == pytest.approx(0.0058, abs=1e-4)
    assert gaps[0.02][3] == pytest.approx(0.0109, abs=1e-4)
    assert lip_seal(*_h_near_far(gaps[0.01]), p.lip_reach, p.lip_tolerance)
    assert not lip_seal(*_h_near_far(gaps[0.02]), p.lip_reach, p.lip_tolerance)


def _h_near_far(g):
    return g[0], g[2], g[3]


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-0.03, 0.03), min_size=3, max_size=3),
    st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(lambda a: np.linalg.norm(a) > 0.2),
    st.floats(0.0, 0.06),
)
def test_nearest_and_farthest_points_match_a_sampled_ring(p_WC_offset, axis, lift):
    axis = np.asarray(axis) / np.linalg.norm(axis)
    p_WL = np.array([0.01, -0.02, 0.03])
    p_WC = p_WL + np.asarray(p_WC_offset) + lift * axis
    _, _, near, far = lip_ring_gaps(p_WL, axis, p_WC, 0.01285, R, RHO)
    lo, hi = _sampled_gaps(p_WL, axis, p_WC, 0.01285)
    assert near == pytest.approx(lo, abs=2e-6) and far == pytest.approx(hi, abs=2e-6)


def test_lip_seal_needs_the_apple_in_front_within_reach_and_tolerance():
    assert lip_seal(0.04, 0.001, 0.005, 0.002, 0.006)
    assert not lip_seal(-0.04, 0.001, 0.005, 0.002, 0.006)  # behind the mouth
    assert not lip_seal(0.04, 0.003, 0.005, 0.002, 0.006)  # not close enough anywhere
    assert not lip_seal(0.04, 0.0, 0.007, 0.002, 0.006)  # the far side open
    assert not lip_seal(0.04, -0.007, 0.0, 0.002, 0.006)  # pressed too deep


def test_segment_distance():
    assert segment_distance([0, 0, 0], [1, 0, 0], [0.5, 2, 0]) == pytest.approx(2.0)
    assert segment_distance([0, 0, 0], [1, 0, 0], [-3, 4, 0]) == pytest.approx(5.0)  # beyond an end
    assert segment_distance([1, 1, 1], [1, 1, 1], [1, 1, 2]) == pytest.approx(1.0)  # a point
