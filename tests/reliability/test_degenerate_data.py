"""Degenerate demonstrations (G rows): a set with no variation cannot give a TP-GMM its
covariances, so train refuses it in one line instead of writing a model that then gives
ik_stuck or accuracy 0."""

import numpy as np
import pandas as pd
import pytest

from drake_duallqr.learning.demos import demonstrations_from_table
from drake_duallqr.learning.synthetic import generate_demonstrations
from drake_duallqr.learning.tpgmm import fit_tpgmm

POSE = ["x", "y", "z", "roll", "pitch", "yaw"]


@pytest.fixture(scope="module")
def one_demo():
    df = generate_demonstrations(2, seed=1)
    return df[df["demo"] == df["demo"].iloc[0]]


def _constant(df):
    df = df.copy()
    df[POSE] = [0.4, 0.1, 0.3, 0.0, 0.0, 0.5]
    return df


CASES = {
    "all_constant": (
        lambda g: pd.concat([_constant(g).assign(demo=i) for i in range(10)]),
        "none of the 10 demonstrations moves (each holds one pose throughout): there is no motion to learn",
    ),
    "constant_but_at_other_poses": (
        lambda g: pd.concat([_constant(g).assign(demo=i, x=0.3 + 0.01 * i) for i in range(10)]),
        "none of the 10 demonstrations moves",
    ),
    "one_demonstration_repeated": (
        lambda g: pd.concat([g.assign(demo=i) for i in range(10)]),
        "the 10 demonstrations are one trajectory repeated (identical after resampling): a TP-GMM "
        "learns its variances from how demonstrations differ; at least 2 different ones are needed",
    ),
    "repeated_slower_and_later": (
        lambda g: pd.concat([g.assign(demo=1), g.assign(demo=2, t=g["t"] * 2), g.assign(demo=3, t=g["t"] + 5)]),
        "the 3 demonstrations are one trajectory repeated",
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_set_without_variation_is_refused_in_one_line(tmp_path, refused, one_demo, case):
    """Before: exit 0, nothing said (EM did not converge, covariances held up by reg_covar)."""
    make, message = CASES[case]
    make(one_demo).to_csv(tmp_path / "d.csv", index=False)
    line = refused("train", "--demos", tmp_path / "d.csv", "--out", tmp_path / "m.npz", keep=[tmp_path])
    assert message in line, line


def test_the_library_refuses_it_too(one_demo):
    demos = demonstrations_from_table(CASES["one_demonstration_repeated"][0](one_demo))
    with pytest.raises(ValueError, match="one trajectory repeated"):
        fit_tpgmm(demos)


def test_one_still_demonstration_among_moving_ones_trains(tmp_path, cli_main, one_demo):
    """Variation is there: the set trains (a still recording among real ones is the user's call)."""
    df = generate_demonstrations(3, seed=2)
    still = _constant(df[df["demo"] == df["demo"].iloc[0]]).assign(demo="still")
    pd.concat([df, still]).to_csv(tmp_path / "d.csv", index=False)
    r = cli_main("train", "--demos", tmp_path / "d.csv", "--out", tmp_path / "m.npz", "--quiet", "-K", "3")
    assert r.rc == 0, r.err


def test_two_demonstrations_that_differ_by_a_little_train(tmp_path, cli_main, one_demo):
    other = one_demo.assign(demo="b", x=one_demo["x"] + np.linspace(0, 0.01, len(one_demo)))
    pd.concat([one_demo, other]).to_csv(tmp_path / "d.csv", index=False)
    assert cli_main("train", "--demos", tmp_path / "d.csv", "--out", tmp_path / "m.npz", "--quiet", "-K", "3").rc == 0
