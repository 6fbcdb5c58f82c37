import numpy as np
import pytest

from drake_duallqr.systems.combiner import PrecisionWeightedCombiner


def combine(us, ds):
    sys = PrecisionWeightedCombiner(len(us))
    ctx = sys.CreateDefaultContext()
    for j, (u, d) in enumerate(zip(us, ds)):
        sys.get_u_input_port(j).FixValue(ctx, u)
        sys.get_d_input_port(j).FixValue(ctx, d)
    return sys.get_u_W_output_port().Eval(ctx)


def test_equal_precisions_give_the_mean():
    u = [np.arange(6.0), -np.arange(6.0) + 2]
    np.testing.assert_allclose(combine(u, [np.ones(6), np.ones(6)]), (u[0] + u[1]) / 2)


def test_one_dominant_precision_gives_that_input():
    u = [np.ones(6), -np.ones(6)]
    d = [np.full(6, 1e9), np.full(6, 1e-3)]
    np.testing.assert_allclose(combine(u, d), u[0], atol=1e-9)


def test_per_dimension_weighting_and_three_frames():
    u = [np.zeros(6), np.ones(6), 2 * np.ones(6)]
    d = [np.array([1, 0.001, 1, 1, 1, 1.0]), np.array([1, 1000, 1, 1, 1, 1.0]), np.array([2, 0.001, 1, 1, 1, 1.0])]
    out = combine(u, d)
    assert abs(out[1] - 1.0) < 1e-5
    np.testing.assert_allclose(out[0], (0 + 1 + 4) / 4)
    assert np.all(out >= 0) and np.all(out <= 2)


def test_single_frame_passes_through_and_zero_frames_rejected():
    u = np.linspace(-1, 1, 6)
    np.testing.assert_allclose(combine([u], [np.full(6, 3.0)]), u)
    with pytest.raises(ValueError):
        PrecisionWeightedCombiner(0)
