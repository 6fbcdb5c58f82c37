import numpy as np
import pandas as pd
import pytest

from drake_duallqr.learning.demos import (
    COLUMNS,
    default_demonstrations_path,
    demonstration_statistics,
    demonstrations_from_table,
    load_demonstrations,
    read_demonstration_table,
    write_demonstration_table,
)
from drake_duallqr.learning.synthetic import generate_demonstrations
from drake_duallqr.poses import relative_pose
from drake_duallqr.protocol import CENTRAL_GOAL


@pytest.fixture(scope="module")
def shipped():
    return read_demonstration_table(default_demonstrations_path())


def test_shipped_set_is_the_seed0_generator_output(shipped):
    fresh = generate_demonstrations(40, seed=0)
    pd.testing.assert_frame_equal(shipped.reset_index(drop=True), fresh, check_dtype=False)


def test_generator_is_deterministic_and_seeded():
    a = generate_demonstrations(3, seed=7)
    pd.testing.assert_frame_equal(a, generate_demonstrations(3, seed=7))
    assert not np.allclose(a["x"].to_numpy()[:50], generate_demonstrations(3, seed=8)["x"].to_numpy()[:50])


def test_shipped_statistics_match_the_papers_demonstrations(shipped):
    s = demonstration_statistics(shipped)
    assert s["n_demos"] == 40
    # The one statistic the paper publishes: 0.88 of final-approach poses within limits.
    assert abs(s["fraction_within_limits"] - 0.88) <= 0.04
    assert set(s["mad"]) == {"x", "y", "z", "roll", "pitch", "yaw"}
    assert 14.0 <= s["duration_s"]["min"] and s["duration_s"]["max"] <= 18.0


def test_goals_spread_like_the_test_goals(shipped):
    goals = []
    for _, g in shipped.groupby("demo"):
        x = g[["x", "y", "z", "roll", "pitch", "yaw"]].to_numpy()
        goals.append(relative_pose(x[0], x[-1]))
    goals = np.array(goals)
    half = np.array([0.1, 0.2, 0.05, 0.2, 0.05, 0.2])
    dev = np.abs(goals - CENTRAL_GOAL)
    # Start/noise perturbations widen the ranges by a few centimetres/hundredths at most.
    assert np.all(dev.max(axis=0) <= half + 0.06)
    assert np.all(goals.std(axis=0)[[0, 1, 3, 5]] > 0.3 * half[[0, 1, 3, 5]])
    assert goals.std(axis=0)[4] < 0.05


def test_final_approach_runs_along_plus_y_of_the_target(shipped):
    for _, g in list(shipped.groupby("demo"))[:10]:
        x = g[["x", "y", "z", "roll", "pitch", "yaw"]].to_numpy()
        x_TE = relative_pose(x[-1], x)
        n = len(x) // 10
        assert np.all(x_TE[-3 * n : -n, 1] > 0)  # approaching from +Y
        assert np.all(np.diff(x_TE[-3 * n :, 1]) < 0.005)  # and closing in


def test_resampling_and_frames(shipped):
    d = demonstrations_from_table(shipped, n_samples=50)
    assert d.x_W.shape == (40, 50, 6)
    np.testing.assert_allclose(d.time, np.linspace(0, 100, 50))
    local = d.in_frames()
    np.testing.assert_allclose(local[:, 0, 0], 0.0, atol=1e-12)  # start at 0 in the start frame
    np.testing.assert_allclose(local[:, 1, -1], 0.0, atol=1e-12)  # end at 0 in the end frame
    X = d.encoding()
    assert X.shape == (40 * 50, 13)


def test_round_trip_csv_and_parquet(tmp_path):
    df = generate_demonstrations(2, seed=1)
    for name in ["d.csv", "d.parquet"]:
        write_demonstration_table(df, tmp_path / name)
        back = read_demonstration_table(tmp_path / name)
        np.testing.assert_allclose(back[COLUMNS[1:]].to_numpy(), df[COLUMNS[1:]].to_numpy(), rtol=1e-8, atol=1e-9)
    assert load_demonstrations(tmp_path / "d.csv", n_samples=20).n_demos == 2


def _write(tmp_path, df, name="bad.csv"):
    p = tmp_path / name
    df.to_csv(p, index=False)
    return p


def _base():
    return generate_demonstrations(2, seed=3)


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d.drop(columns=["yaw"]), "missing columns: yaw"),
        (lambda d: d.assign(x=d["x"].astype(object).where(d.index != 5, "abc")), "non-numeric value 'abc' at row 5"),
        (lambda d: d.assign(y=d["y"].where(d.index != 7, np.nan)), "NaN/inf at row 7"),
        (lambda d: d.assign(z=d["z"].where(d.index != 9, np.inf)), "NaN/inf at row 9"),
        (lambda d: d[d["demo"] == 0], "at least 2 are needed"),
        (lambda d: pd.concat([d[d["demo"] == 0], d[d["demo"] == 1].head(5)]), "has 5 samples; at least 10"),
        (lambda d: d.assign(t=d["t"].where(d.index != 4, d["t"].iloc[3])), "non-increasing t at sample 4"),
    ],
)
def test_bad_demonstration_files_are_rejected_with_one_clear_message(tmp_path, mutate, message):
    p = _write(tmp_path, mutate(_base()))
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        read_demonstration_table(p)


def test_unreadable_and_missing_files(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_demonstration_table(tmp_path / "nope.csv")
    junk = tmp_path / "junk.parquet"
    junk.write_bytes(b"\x00\x01 not parquet")
    with pytest.raises(ValueError, match="cannot read demonstration file"):
        read_demonstration_table(junk)
    other = tmp_path / "d.json"
    other.write_text("{}")
    with pytest.raises(ValueError, match="unsupported demonstration file type"):
        read_demonstration_table(other)
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(ValueError, match="cannot read"):
        read_demonstration_table(empty)


def test_generator_spreads_are_options_with_the_same_draws():
    from drake_duallqr.learning.demos import POSE_COLUMNS
    from drake_duallqr.learning.synthetic import GOAL_SPREAD, NOMINAL_START_POSE, START_SPREAD

    base = generate_demonstrations(5, seed=2)
    pd.testing.assert_frame_equal(
        base, generate_demonstrations(5, seed=2, start_spread=START_SPREAD.copy(), goal_spread=list(GOAL_SPREAD))
    )
    still = generate_demonstrations(5, seed=2, start_spread=np.zeros(6))
    np.testing.assert_array_equal(still["t"].to_numpy(), base["t"].to_numpy())  # same draws, same timing
    first = still.groupby("demo").head(1)[["x", "y", "z", "roll", "pitch", "yaw"]].to_numpy()
    assert np.all(np.abs(first - NOMINAL_START_POSE) <= [0.001] * 3 + [0.005] * 3)  # only the sensor noise left
    # The goal's pitch in the start frame spans the half-range given (plus sensor noise).
    pitch = []
    for wide in (0.0, 0.3):
        df = generate_demonstrations(30, seed=2, goal_spread=np.r_[GOAL_SPREAD[:4], wide, GOAL_SPREAD[5]])
        pitch.append(
            np.array(
                [
                    relative_pose(g[POSE_COLUMNS].to_numpy()[0], g[POSE_COLUMNS].to_numpy()[-1])[4]
                    for _, g in df.groupby("demo")
                ]
            )
        )
    assert np.abs(pitch[0] - CENTRAL_GOAL[4]).max() < 0.01 and 0.2 < np.abs(pitch[1] - CENTRAL_GOAL[4]).max() <= 0.31


@pytest.mark.parametrize(
    "kw, message",
    [
        (
            {"start_spread": [0.1] * 5},
            r"start_spread must be 6 finite half-ranges >= 0 \(x, y, z, roll, pitch, yaw\), got \[0.1, 0.1, 0.1, 0.1, 0.1\]",
        ),
        ({"goal_spread": [0.1] * 5 + [-0.1]}, "goal_spread must be 6 finite half-ranges >= 0"),
        ({"goal_spread": [np.nan] * 6}, "goal_spread must be 6 finite"),
    ],
)
def test_bad_generator_spreads_are_one_line(kw, message):
    with pytest.raises(ValueError, match=message):
        generate_demonstrations(2, **kw)
