"""Time-index rules and the oscillation phase (control/timing.py)."""

import hashlib
import math
import subprocess
import sys

import numpy as np
import pytest

from drake_duallqr.control.timing import (
    _TWO_PI,
    PHASE_RULES,
    TIME_INDEX_RULES,
    oscillation_phase,
    step_index,
    time_index,
)

N, RATE = 96, 6.0


def test_step_rule_is_one_model_step_per_control_step():
    # At instant j / rate (and a hair below it, as floating point lands) the step is j,
    # clamped to 0 .. N - 1; between instants it holds; the default rule is this one.
    for j in range(N + 10):
        expect = min(j, N - 1)
        for t in (j / RATE, j / RATE - 1e-12, (j + 0.5) / RATE):
            assert step_index(t, RATE, N) == time_index(t, RATE, N) == expect
    assert step_index(-1.0, RATE, N) == 0


def test_authors_rule_at_the_control_instants():
    """At instant j: floor(j (N - 2) / N): j at 0, j - 1 up to N/2, j - 2 after, N - 2 at the end."""
    got = [time_index(j / RATE, RATE, N, "authors") for j in range(N + 10)]
    expect = [0] + [j - 1 for j in range(1, N // 2 + 1)] + [j - 2 for j in range(N // 2 + 1, N)] + [N - 2] * 10
    assert got == expect
    assert got == [min((j * (N - 2)) // N, N - 2) for j in range(N + 10)]


def test_where_the_two_rules_differ():
    step = np.array([time_index(j / RATE, RATE, N) for j in range(N)])
    authors = np.array([time_index(j / RATE, RATE, N, "authors") for j in range(N)])
    lag = step - authors
    assert lag[0] == 0
    assert set(lag[1 : N // 2 + 1]) == {1} and set(lag[N // 2 + 1 :]) == {2}
    # At the end the paper holds step N - 1, the authors step N - 2 (its v[N-1] still
    # enters through Kv v[t + 1]).
    assert time_index(100.0, RATE, N) == N - 1 and time_index(100.0, RATE, N, "authors") == N - 2


def test_authors_rule_between_instants_follows_the_fraction():
    for t in np.linspace(0.0, 16.0, 501):
        frac = t / (N / RATE)
        assert time_index(t, RATE, N, "authors") == min(int(frac * (N - 2) + 1e-6), N - 2)


def test_bad_rule_and_values_are_one_clear_error():
    with pytest.raises(ValueError, match="time index rule must be one of step, authors, got 'pbd'"):
        time_index(0.0, RATE, N, "pbd")
    with pytest.raises(ValueError, match="rate_hz must be a finite positive number, got 0.0"):
        time_index(0.0, 0.0, N)
    with pytest.raises(ValueError, match="n_steps must be >= 2, got 1"):
        time_index(0.0, RATE, 1)
    with pytest.raises(ValueError, match="time must be finite, got nan"):
        time_index(float("nan"), RATE, N)
    assert TIME_INDEX_RULES == ("step", "authors")


def test_zero_phase_is_zero():
    assert oscillation_phase("dual|+0.00|x|high|central") == 0.0
    assert oscillation_phase("anything", "zero") == 0.0


def test_random_phase_is_sha256_of_the_run_id():
    run_id = "inf|-0.30|roll|medium|yaw+"
    top53 = int(hashlib.sha256(run_id.encode()).hexdigest()[:16], 16) >> 11
    assert oscillation_phase(run_id, "random") == 2.0 * math.pi * top53 / 2**53


def test_random_phase_is_in_range_and_spread():
    phases = np.array([oscillation_phase(f"run-{i}", "random") for i in range(4000)])
    assert phases.min() >= 0.0 and phases.max() < 2.0 * np.pi
    hist, _ = np.histogram(phases, bins=8, range=(0.0, 2.0 * np.pi))
    assert hist.min() > 400 and hist.max() < 600  # 500 expected per bin
    assert _TWO_PI * ((2**53 - 1) / 2.0**53) < _TWO_PI  # the largest possible draw


def test_random_phase_is_the_same_in_another_process():
    ids = ["dual|+0.00|x|high|central", "single|-0.30|none|none|z-", "é-unicode"]
    code = f"from drake_duallqr.control.timing import oscillation_phase as f; print([f(i, 'random').hex() for i in {ids!r}])"
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={"PYTHONHASHSEED": "123", **_env()},
    )
    assert out.stdout.strip() == str([oscillation_phase(i, "random").hex() for i in ids])


def _env():
    import os

    return {k: v for k, v in os.environ.items() if k != "PYTHONHASHSEED"}


def test_bad_phase_rule_or_run_id():
    with pytest.raises(ValueError, match="oscillation phase rule must be one of zero, random, got 'ros'"):
        oscillation_phase("x", "ros")
    with pytest.raises(ValueError, match="run_id must be a non-empty string, got ''"):
        oscillation_phase("", "random")
    assert PHASE_RULES == ("zero", "random")
