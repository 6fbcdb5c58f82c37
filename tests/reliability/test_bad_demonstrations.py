"""Bad demonstration files: one clear line, a non-zero exit, the previous model kept.

Every case goes through ``duallqr train --demos FILE --out MODEL`` with a MODEL that
already exists: a failure must leave its bytes as they were (docs/reliability.md, D-rows).
"""

import re

import numpy as np
import pandas as pd
import pytest

from drake_duallqr.learning.demos import MAX_FILE_BYTES, load_demonstrations, read_demonstration_table


def _csv(tmp_path, df, name="bad.csv"):
    p = tmp_path / name
    df.to_csv(p, index=False)
    return p


def _text(tmp_path, text, name="bad.csv"):
    p = tmp_path / name
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    return p


def _good_csv(df):
    return df.to_csv(index=False)


def _insert_line(text, index, line):
    lines = text.splitlines()
    return "\n".join(lines[:index] + [line] + lines[index:]) + "\n"


def _parquet_bytes(df, tmp_path):
    p = tmp_path / "good.parquet"
    df.to_parquet(p, index=False)
    return p.read_bytes()


# (id, make(tmp_path, df) -> path, expected message: a regular expression)
CASES = [
    (
        "empty_csv",
        lambda tp, df: _text(tp, b""),
        r"cannot read demonstration file .*bad\.csv: EmptyDataError: No columns to parse from file",
    ),
    ("header_only", lambda tp, df: _text(tp, "demo,t,x,y,z,roll,pitch,yaw\n"), r"bad\.csv: no rows"),
    (
        "empty_parquet",
        lambda tp, df: _text(tp, b"", "bad.parquet"),
        r"cannot read demonstration file .*bad\.parquet: ArrowInvalid: .*size is 0 bytes",
    ),
    (
        "truncated_parquet",
        lambda tp, df: _text(tp, _parquet_bytes(df, tp)[: len(_parquet_bytes(df, tp)) // 2], "bad.parquet"),
        r"cannot read demonstration file .*: ArrowInvalid: .*magic bytes not found",
    ),
    (
        "csv_named_parquet",
        lambda tp, df: _text(tp, _good_csv(df), "bad.parquet"),
        r"cannot read demonstration file .*: ArrowInvalid",
    ),
    (
        "truncated_csv",
        lambda tp, df: _text(tp, _good_csv(df)[: len(_good_csv(df)) // 2 + 7]),
        r"column '(y|z|roll|pitch|yaw)' has NaN/inf at row \d+ \(demo 1\)",
    ),
    (
        "binary_csv",
        lambda tp, df: _text(tp, bytes(range(128, 256)) * 20),
        r"cannot read demonstration file .*: UnicodeDecodeError",
    ),
    (
        "utf16_csv",
        lambda tp, df: _text(tp, _good_csv(df).encode("utf-16")),
        r"cannot read demonstration file .*: UnicodeDecodeError",
    ),
    (
        "ragged_row",
        lambda tp, df: _text(tp, _insert_line(_good_csv(df), 6, "0,1,2,3,4,5,6,7,8,9")),
        r"ParserError: Error tokenizing data\. C error: Expected 8 fields in line 7, saw 10",
    ),
    (
        "ragged_first_row",
        lambda tp, df: _text(tp, _insert_line(_good_csv(df), 1, "0,1,2,3,4,5,6,7,8,9")),
        r"the first row has more fields than the header's 8 columns",
    ),
    (
        "unterminated_quote",
        lambda tp, df: _text(tp, '"demo,t\n' + _good_csv(df)),
        r"ParserError: Error tokenizing data\. C error: EOF inside string",
    ),
    (
        "semicolons",
        lambda tp, df: _text(tp, _good_csv(df).replace(",", ";")),
        r"missing columns: demo, t, x, y, z, roll, pitch, yaw \(expected demo, t, x, y, z, roll, pitch, yaw\)",
    ),
    ("wrong_column_name", lambda tp, df: _csv(tp, df.rename(columns={"x": "X"})), r"missing columns: x \(expected"),
    ("missing_column", lambda tp, df: _csv(tp, df.drop(columns=["yaw"])), r"missing columns: yaw"),
    (
        "duplicated_column",
        lambda tp, df: _text(
            tp, "\n".join(l + ("," + l.split(",")[2]) for l in _good_csv(df).strip().splitlines()) + "\n"
        ),
        r"duplicated columns: x$",
    ),
    ("duplicated_after_strip", lambda tp, df: _csv(tp, df.assign(**{" x": df["x"]})), r"duplicated columns: x$"),
    (
        "non_numeric",
        lambda tp, df: _csv(tp, df.assign(x=df["x"].astype(object).where(df.index != 5, "abc"))),
        r"column 'x' has a non-numeric value 'abc' at row 5",
    ),
    (
        "nan",
        lambda tp, df: _csv(tp, df.assign(y=df["y"].where(df.index != 7, np.nan))),
        r"column 'y' has NaN/inf at row 7 \(demo 0\)",
    ),
    (
        "inf",
        lambda tp, df: _csv(tp, df.assign(z=df["z"].where(df.index != 9, np.inf))),
        r"column 'z' has NaN/inf at row 9 \(demo 0\)",
    ),
    (
        "nan_label",
        lambda tp, df: _csv(tp, df.assign(demo=df["demo"].astype(float).where(df.index != 5, np.nan))),
        r"column 'demo' has empty labels \(first at row 5\)",
    ),
    (
        "duplicate_timestamp",
        lambda tp, df: _csv(tp, df.assign(t=df["t"].where(df.index != 4, df["t"].iloc[3]))),
        r"demo 0 has non-increasing t at sample 4 \(0\.15 -> 0\.15\)",
    ),
    (
        "decreasing_timestamp",
        lambda tp, df: _csv(tp, df.assign(t=df["t"].where(df.index != 3, df["t"].iloc[2] - 0.01))),
        r"demo 0 has non-increasing t at sample 3 \(0\.1 -> 0\.09\)",
    ),
    ("one_demonstration", lambda tp, df: _csv(tp, df[df["demo"] == 0]), r"1 demonstration\(s\); at least 2 are needed"),
    (
        "too_short_demonstration",
        lambda tp, df: _csv(tp, pd.concat([df[df["demo"] == 0], df[df["demo"] == 1].head(5)])),
        r"demo 1 has 5 samples; at least 10 are needed",
    ),
    (
        "millimetres",
        lambda tp, df: _csv(tp, df.assign(**{c: df[c] * 1000 for c in "xyz"})),
        r"column 'x' has \d+\.?\d* at row 0; positions are in metres and \|x\| must be at most 100 \(millimetres\?\)",
    ),
    (
        "absurd_value",
        lambda tp, df: _csv(tp, df.assign(z=df["z"].where(df.index != 10, 1e300))),
        r"column 'z' has 1e\+300 at row 10; positions are in metres",
    ),
    (
        "unsupported_suffix",
        lambda tp, df: _text(tp, _good_csv(df), "bad.json"),
        r"unsupported demonstration file type '\.json' \(expected \.csv or \.parquet\)",
    ),
    ("missing_file", lambda tp, df: tp / "nowhere.csv", r"demonstration file not found: .*nowhere\.csv"),
    (
        "directory",
        lambda tp, df: (tp / "d.csv").mkdir() or tp / "d.csv",
        r"demonstration file is a directory: .*d\.csv",
    ),
]


@pytest.mark.parametrize("make, message", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_demonstration_file_gives_one_line_and_keeps_the_model(tmp_path, demos_df, cli_main, make, message):
    path = make(tmp_path, demos_df)
    model = tmp_path / "model.npz"
    model.write_bytes(b"previous model, must survive")
    line = cli_main("train", "--demos", path, "--components", "2", "--samples", "20", "--out", model).one_line_error()
    assert line.startswith("duallqr train: error: ")
    assert re.search(message, line), line
    assert model.read_bytes() == b"previous model, must survive"
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []  # no temporary left


def test_a_very_large_file_is_refused_before_reading(tmp_path, cli_main):
    big = tmp_path / "big.csv"
    with open(big, "wb") as f:  # sparse: no disk or memory used
        f.truncate(MAX_FILE_BYTES + 1)
    line = cli_main("demos", "--demos", big, "--stats").one_line_error()
    assert re.search(
        r"big\.csv is 1\.07 GB; at most 1\.07 GB is read \(record at a lower rate or split the set\)", line
    ), line


def test_a_large_legal_file_loads(tmp_path, cli_main):
    """Two demonstrations recorded at 4 kHz (128,000 rows, ~20 MB) are read and resampled."""
    from drake_duallqr.learning.demos import write_demonstration_table
    from drake_duallqr.learning.synthetic import generate_demonstrations

    df = generate_demonstrations(2, seed=5, rate_hz=4000.0)
    path = write_demonstration_table(df, tmp_path / "big.csv")
    assert len(df) > 100_000 and path.stat().st_size > 10e6
    r = cli_main("demos", "--demos", path, "--json")
    assert r.rc == 0, r.err
    assert '"n_demos": 2' in r.out


def test_demonstrations_of_very_different_lengths_are_resampled_and_train(tmp_path, cli_main):
    """0.45 s at 20 Hz (10 samples) next to 14.5 s at 2 kHz (29,000): both become N = 96."""
    from drake_duallqr.learning.synthetic import generate_demonstrations

    short = generate_demonstrations(2, seed=3).query("demo == 0").iloc[:10]
    long = generate_demonstrations(2, seed=4, rate_hz=2000.0).query("demo == 1")
    path = tmp_path / "lengths.csv"
    pd.concat([short, long]).to_csv(path, index=False)
    d = load_demonstrations(path, 96)
    assert d.x_W.shape == (2, 96, 6) and np.all(np.isfinite(d.x_W))
    assert d.durations[0] < 1.0 < 14.0 < d.durations[1]
    r = cli_main("train", "--demos", path, "--components", "3", "--out", tmp_path / "m.npz", "--json")
    assert r.rc == 0, r.err
    assert (tmp_path / "m.npz").is_file()


def test_interleaved_rows_are_grouped_by_label(tmp_path, demos_df):
    """Rows of one demonstration split around another's: grouped by label, order kept."""
    d0, d1 = demos_df[demos_df["demo"] == 0], demos_df[demos_df["demo"] == 1]
    path = _csv(tmp_path, pd.concat([d0.iloc[:20], d1, d0.iloc[20:]]))
    a = load_demonstrations(path, 40)
    b = load_demonstrations(_csv(tmp_path, demos_df, "ok.csv"), 40)
    np.testing.assert_array_equal(a.x_W, b.x_W)


def test_library_raises_value_error_not_other_types(tmp_path, demos_df):
    """The library behind the CLI: every malformed case above is a ValueError (or
    FileNotFoundError / IsADirectoryError), never a pandas/pyarrow exception."""
    for name, make, message in CASES:
        sub = tmp_path / name
        sub.mkdir()
        path = make(sub, demos_df)
        with pytest.raises((ValueError, FileNotFoundError, IsADirectoryError), match=message):
            read_demonstration_table(path)
