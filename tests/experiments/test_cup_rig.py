"""The bellows cup in the plant, on the scripted rig (a stiff carrier driven at the
pendulum apple): an aligned slow approach seals; a 2 cm misalignment does not, the lip
pushes the apple away and the bellows springs back; a fast approach rebounds (off a
misaligned apple in one throw, off an aligned one when the contact is shorter than the
evacuation)."""

import pytest

from drake_duallqr.cup.params import BellowsCupParams
from drake_duallqr.experiments.cup_rig import CupRig, approach, misalignment_tolerance


@pytest.fixture(scope="module")
def rig():
    return CupRig.build()


def test_an_aligned_slow_approach_seals(rig):
    r = approach(rig, lateral_m=0.0, speed_mps=0.02)
    assert r["grasped"] and r["bounces"] == 0 and r["contacts"] <= 1
    # The lip's ring seals within its 2 mm reach, before the carrier stops pressing.
    assert r["t_grasp_s"] < r["ramp_s"]
    # Then the vacuum pulls the apple in and the bellows contracts (its "lifting effect").
    assert r["compression_end_m"] > 0.004


def test_a_centimetre_off_the_axis_still_seals(rig):
    """The paper's tolerance: the ring, touching on one side, closes on the apple."""
    r = approach(rig, lateral_m=0.01, speed_mps=0.02)
    assert r["grasped"] and r["bounces"] == 0


def test_a_2cm_misalignment_does_not_seal_and_the_bellows_springs_back(rig):
    r = approach(rig, lateral_m=0.02, speed_mps=0.02)
    assert not r["grasped"]
    assert r["contacts"] >= 1 and r["bounces"] >= 1  # the lip touched and the apple left it
    assert r["apple_speed_mps"] > 0.01  # pushed away
    assert abs(r["compression_end_m"]) < 1e-4  # the bellows is back at its rest length


def test_a_fast_approach_rebounds(rig):
    """Just outside the ring (1.3 cm), a slow approach nudges the apple off several
    times at the lip's pace; a fast one throws it off in a single contact, faster than
    the cup came in, and the compressed bellows springs back; neither seals."""
    slow = approach(rig, lateral_m=0.013, speed_mps=0.02)
    fast = approach(rig, lateral_m=0.013, speed_mps=0.3)
    assert not slow["grasped"] and not fast["grasped"]
    assert slow["contacts"] >= 2 and slow["apple_speed_mps"] < 0.05
    assert fast["contacts"] == 1 and fast["bounces"] == 1 and fast["apple_speed_mps"] > 0.3
    assert fast["compression_max_m"] > 0.002 and abs(fast["compression_end_m"]) < 1e-4
    assert fast["longest_contact_s"] < 0.05


def test_an_aligned_fast_hit_rebounds_when_the_contact_is_shorter_than_the_evacuation():
    """The seal must last the evacuation. With the default chamber (18 ms to 0.9 bar) an
    aligned hit at 0.3 m/s grasps during its 20 ms contact; with a chamber three times
    slower (55 ms) the apple rebounds off the bellows first and is grasped when it swings
    back, while a slow approach still grasps at once."""
    default = approach(CupRig.build(), lateral_m=0.0, speed_mps=0.3)
    assert default["grasped"] and default["bounces"] == 0
    slow_chamber = CupRig.build(BellowsCupParams(seal_time_constant=0.3))
    fast = approach(slow_chamber, lateral_m=0.0, speed_mps=0.3)
    slow = approach(slow_chamber, lateral_m=0.0, speed_mps=0.02)
    assert fast["bounces"] >= 1 and fast["longest_contact_s"] < 0.055
    assert slow["grasped"] and slow["bounces"] == 0


def test_bad_speed_is_refused(rig):
    with pytest.raises(ValueError, match="speed_mps"):
        approach(rig, speed_mps=0.0)


def test_the_tolerance_is_about_a_centimetre_as_the_paper_reports(rig):
    assert 0.009 <= misalignment_tolerance(rig, speed_mps=0.05, step_m=0.002, limit_m=0.02) <= 0.014
