"""Tests for drake_duallqr.control.combination: closed forms, convexity, bad input, and
the fast path identical to the reference."""

import numpy as np
import pytest

from drake_duallqr.control import combine_commands, precision_weighted_combination


def test_combination_equal_precisions_is_mean():
    rng = np.random.default_rng(9)
    u = rng.standard_normal((2, 6))
    d = np.tile(rng.uniform(0.5, 3.0, 6), (2, 1))
    np.testing.assert_allclose(precision_weighted_combination(u, d), u.mean(axis=0), rtol=1e-14, atol=1e-15)


def test_combination_dominant_precision_wins_and_is_convex():
    rng = np.random.default_rng(10)
    u = rng.standard_normal((3, 6))
    d = rng.uniform(0.1, 10.0, (3, 6))
    d[1, :3] = 1e9  # frame 1 dominates positions
    d[2, 3:] = 1e9  # frame 2 dominates angles
    out = precision_weighted_combination(u, d)
    np.testing.assert_allclose(out[:3], u[1, :3], atol=1e-6)
    np.testing.assert_allclose(out[3:], u[2, 3:], atol=1e-6)
    for _ in range(20):
        u = rng.standard_normal((3, 6))
        d = np.exp(rng.uniform(-5, 5, (3, 6)))
        out = precision_weighted_combination(u, d)
        assert np.all(out >= u.min(axis=0) - 1e-12)
        assert np.all(out <= u.max(axis=0) + 1e-12)
        assert np.all(out > u.min(axis=0)) or np.allclose(u.min(0), u.max(0))


def test_combination_single_frame_and_hand_example():
    u = np.array([[0.3, -1.0]])
    np.testing.assert_allclose(precision_weighted_combination(u, [[2.0, 7.0]]), u[0])
    # d = [1, 3] on u = [0, 4]: (0 + 12) / 4 = 3.
    out = precision_weighted_combination([[0.0], [4.0]], [[1.0], [3.0]])
    np.testing.assert_allclose(out, [3.0])


@pytest.mark.parametrize(
    "u, d, match",
    [
        (np.zeros((2, 3)), np.ones((2, 2)), r"u \(2, 3\) and d \(2, 2\)"),
        (np.zeros(3), np.ones(3), "same shape"),
        (np.zeros((2, 3)), np.array([[1, 1, 0], [1, 1, 1.0]]), "finite and > 0"),
        (np.zeros((2, 3)), np.array([[1, 1, -1], [1, 1, 1.0]]), "finite and > 0"),
        (np.zeros((2, 3)), np.array([[1, 1, np.inf], [1, 1, 1.0]]), "finite and > 0"),
        (np.zeros((2, 3)), np.array([[1, 1, np.nan], [1, 1, 1.0]]), "finite and > 0"),
        (np.zeros((0, 3)), np.ones((0, 3)), "J >= 1"),
        (np.array([[0, np.nan, 0], [0, 0, 0.0]]), np.ones((2, 3)), "u must be finite"),
    ],
)
def test_combination_rejects_bad_inputs(u, d, match):
    with pytest.raises(ValueError, match=match):
        precision_weighted_combination(u, d)


@pytest.mark.parametrize("J", [1, 2, 3, 5])
def test_fast_path_is_identical_to_the_reference(J):
    rng = np.random.default_rng(40 + J)
    for _ in range(200):
        u = rng.standard_normal((J, 6)) * 10.0 ** rng.uniform(-4, 4, (J, 6))
        d = np.exp(rng.uniform(-15, 15, (J, 6)))
        fast = np.array(combine_commands(u.tolist(), d.tolist()))
        np.testing.assert_array_equal(fast, precision_weighted_combination(u, d))


def test_fast_path_hand_example():
    # d = [1, 3] on u = [0, 4]: (0 + 12) / 4 = 3; equal weights give the mean.
    assert combine_commands([[0.0, 1.0], [4.0, 3.0]], [[1.0, 2.0], [3.0, 2.0]]) == [3.0, 2.0]
