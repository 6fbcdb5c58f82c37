"""Validation gaps (V-rows): inputs that were accepted silently, crashed, or were refused
with another program's message, and the command that created files before refusing."""

import re
import shutil

import numpy as np
import pandas as pd
import pytest

from drake_duallqr.learning.synthetic import generate_demonstrations
from drake_duallqr.learning.tpgmm import default_model_path
from drake_duallqr.scenario import Scenario


@pytest.fixture
def model_out(tmp_path, refused):
    """An existing model.npz a refused ``train`` must leave as it is."""
    p = tmp_path / "model.npz"
    shutil.copy(default_model_path(), p)
    return p


def test_angles_in_degrees_are_refused_like_millimetres(tmp_path, model_out, refused):
    df = generate_demonstrations(3, seed=1)
    df[["roll", "pitch", "yaw"]] = np.degrees(df[["roll", "pitch", "yaw"]])
    df.to_csv(tmp_path / "deg.csv", index=False)
    line = refused("train", "--demos", tmp_path / "deg.csv", "--out", model_out, keep=[tmp_path])
    assert re.search(
        r"deg\.csv: column '(roll|pitch|yaw)' has -?[\d.]+ at row \d+; angles are in radians and \|\1\| must be at most 2 pi = 6\.283 \(degrees\?\)",
        line,
    ), line


def test_unwrapped_angles_within_two_pi_still_train(tmp_path, cli_main, model_out):
    df = generate_demonstrations(3, seed=1)
    df["yaw"] += 2.0  # past pi, as an unwrapped tracker gives them
    df.to_csv(tmp_path / "ok.csv", index=False)
    assert cli_main("train", "--demos", tmp_path / "ok.csv", "--out", model_out, "--quiet").rc == 0


@pytest.mark.parametrize("labels", [lambda n: [[1, 2]] * n, lambda n: [{"a": 1}] * n], ids=["lists", "dicts"])
def test_a_demo_column_holding_lists_is_one_line(tmp_path, model_out, labels, refused):
    """Before: 'internal error: TypeError: unhashable type: numpy.ndarray'."""
    df = generate_demonstrations(2, seed=1)
    df["demo"] = labels(len(df))
    df.to_parquet(tmp_path / "bad.parquet")
    line = refused("train", "--demos", tmp_path / "bad.parquet", "--out", model_out, keep=[tmp_path])
    assert re.search(
        r"bad\.parquet: column 'demo' holds (ndarray|dict) values \(first at row 0\); a label must be one value", line
    ), line


@pytest.fixture(scope="module")
def arrays():
    with np.load(default_model_path(), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("rate_hz", np.inf, r"'rate_hz' must be a finite number, got inf"),
        ("n_data", np.inf, r"'n_data' must be a finite number, got inf"),
        ("seed", np.inf, r"'seed' must be a finite number, got inf"),
        ("log_likelihood", np.inf, r"'log_likelihood' must be finite \(or NaN when unknown\), got inf"),
        ("reg_covar", -np.inf, r"'reg_covar' must be a finite number, got -inf"),
        ("n_data", 2.5, r"'n_data' must be a whole number >= 0, got 2\.5"),
    ],
    ids=["inf_rate", "inf_n_data", "inf_seed", "inf_log_likelihood", "inf_reg_covar", "fractional_n_data"],
)
def test_a_model_scalar_that_is_not_finite_is_one_line_in_show(tmp_path, cli_main, arrays, field, value, message):
    """Before: inf n_data / seed crashed show (OverflowError, exit 70); inf rate_hz showed a
    0 s task and hung simulate."""
    np.savez(tmp_path / "m.npz", **{**arrays, field: np.array(value)})
    line = cli_main("show", tmp_path / "m.npz").one_line_error()
    assert re.search(message, line), line


def test_a_model_with_a_huge_unused_array_is_read_without_decompressing_it(tmp_path, cli_main, arrays, monkeypatch):
    """Before: every array of the file was decompressed on load, known or not."""
    np.savez_compressed(tmp_path / "m.npz", **arrays, junk=np.zeros(50_000_000))  # 400 MB, a few hundred kB on disk
    read = []
    real = np.lib.npyio.NpzFile.__getitem__
    monkeypatch.setattr(np.lib.npyio.NpzFile, "__getitem__", lambda self, k: (read.append(k), real(self, k))[1])
    r = cli_main("show", tmp_path / "m.npz", "--json")
    assert r.rc == 0, r.err
    assert "junk" not in read and set(read) <= set(arrays)


@pytest.mark.parametrize(
    "text", ["", "\n\n", "# only a comment\n", "---\n"], ids=["empty", "blank_lines", "comment", "document_marker"]
)
def test_an_empty_scenario_file_is_one_line_naming_it(tmp_path, cli_main, text):
    p = tmp_path / "s.yaml"
    p.write_text(text)
    line = cli_main("simulate", "--config", p, "--no-replay").one_line_error()
    assert re.search(r"s\.yaml: the file is empty \(expected a mapping of scenario fields\)$", line), line


def test_extra_frames_load_from_yaml(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("extra_frames: [[0.1, 0.1, -0.1, 0, 0, 0], [0, 0.2, 0, 0, 0, 0.5]]\n")
    s = Scenario.from_yaml(p)
    assert s.extra_frames == [[0.1, 0.1, -0.1, 0.0, 0.0, 0.0], [0.0, 0.2, 0.0, 0.0, 0.0, 0.5]]
    p.write_text(s.to_yaml())  # and back: every field written out
    assert Scenario.from_yaml(p).extra_frames == s.extra_frames


@pytest.mark.parametrize(
    "text, key",
    [("rho: 1.0\nrho: -2.0\n", "rho"), ("preset: grasp\narm: !ServoArm {lag_s: 0.03, lag_s: 0.5}\n", "lag_s")],
    ids=["top_level", "inside_a_variant"],
)
def test_a_scenario_key_given_twice_is_refused(tmp_path, cli_main, text, key):
    """Before: YAML kept the last value without a word."""
    p = tmp_path / "s.yaml"
    p.write_text(text)
    line = cli_main("simulate", "--config", p, "--no-replay").one_line_error()
    assert re.search(rf"s\.yaml: '{key}' is given twice \(line 2\); give each field once$", line), line


@pytest.fixture(scope="module")
def interrupted_sweep(tmp_path_factory):
    """18 runs (3 controllers x rho 0, 1.5 x none / x high / roll high), of which the
    last 4 are lost, as if the sweep had been killed."""
    from drake_duallqr.experiments.sweep import run_sweep
    from drake_duallqr.experiments.sweep_design import sweep_spec

    out = tmp_path_factory.mktemp("sweep") / "s"
    run_sweep(
        sweep_spec("paper", rhos=(0.0, 1.5), axes=("x", "roll"), amplitudes=("high",), goals=("central",)),
        out,
        workers=2,
    )
    f = next(out.glob("results-*.parquet"))
    pd.read_parquet(f).iloc[:14].to_parquet(f)
    return out


def test_report_on_an_interrupted_sweep_says_runs_are_missing(tmp_path, interrupted_sweep, refused):
    """Before: the report was written from 14 of 18 runs without a word."""
    out = tmp_path / "s"
    shutil.copytree(interrupted_sweep, out)
    line = refused("report", out, keep=[tmp_path])
    assert re.search(
        r"results '.*s' are incomplete: 4 of 18 planned runs are missing \(an interrupted sweep: rerun the same duallqr sweep "
        r"command to finish it, or report the 14 runs there are with --partial\)$",
        line,
    ), line


def test_a_partial_report_says_how_many_runs_it_lacks(tmp_path, cli_main, interrupted_sweep):
    out = tmp_path / "s"
    shutil.copytree(interrupted_sweep, out)
    r = cli_main("report", out, "--partial", "--json")
    assert r.rc == 0, r.err
    assert (
        "**Partial report**: 4 of the sweep's 18 planned runs are missing"
        in (out / "_report" / "report.md").read_text()
    )
    counts = __import__("json").loads(r.out.splitlines()[-1])["counts"]
    assert (counts["planned"], counts["missing"], counts["total"]) == (18, 4, 14)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--rho", "50"], r"rho must be a finite number in \[-10, 10\], got 50\.0"),
        (["--trials", "5000"], r"trials must be an integer in 1\.\.1000"),
        (["--model", "{tmp}/missing.npz"], r"model file not found: .*missing\.npz"),
    ],
    ids=["rho", "trials", "model"],
)
def test_grasp_creates_nothing_before_refusing_its_options(tmp_path, argv, message, refused):
    """Before: results/grasp (here g) was created, then the rho was refused."""
    line = refused(
        "grasp", *[a.replace("{tmp}", str(tmp_path)) for a in argv], "--out", tmp_path / "g", "--quiet", keep=[tmp_path]
    )
    assert re.search(message, line), line


def test_sweep_with_a_missing_model_creates_nothing(tmp_path, refused):
    """Before: the directory and its manifest were made, then every chunk failed."""
    line = refused(
        "sweep",
        "--rho=0",
        "--goals",
        "central",
        "--model",
        tmp_path / "missing.npz",
        "--out",
        tmp_path / "s",
        keep=[tmp_path],
    )
    assert re.search(r"model file not found: .*missing\.npz", line), line


def test_a_rho_grid_never_goes_beyond_its_stop(refused):
    """Before: round((stop - start) / step) + 1 values, so 0:1:0.35 gave 0, 0.35, 0.7 and 1.05,
    and -10:10:7 ended at 11 (then refused as out of range)."""
    from drake_duallqr.cli.options import _rho_range

    assert _rho_range("0:1:0.35") == (0.0, 0.35, 0.7)
    assert _rho_range("-10:10:7") == (-10.0, -3.0, 4.0)
    assert _rho_range("-3:3:0.3") == tuple(
        round(-3.0 + 0.3 * i, 1) for i in range(21)
    )  # the paper's grid, stop included
    assert _rho_range("0:0.3:0.1") == (0.0, 0.1, 0.2, 0.3)  # 0.3 / 0.1 = 2.9999999999999996


@pytest.mark.parametrize(
    "argv",
    [
        ["demos", "--seed", "-1", "--out", "{tmp}/d.csv"],
        ["train", "--seed", "-1", "--out", "{tmp}/m.npz"],
        ["train", "--seed", "9999999999999", "--out", "{tmp}/m.npz"],
        ["grasp", "--seed", "-1", "--rho=0", "--out", "{tmp}/g"],
    ],
    ids=["demos_negative", "train_negative", "train_too_large", "grasp_negative"],
)
def test_a_seed_numpy_or_scikit_learn_cannot_take_is_refused_by_the_parser(tmp_path, refused, argv):
    """Before: numpy's 'expected non-negative integer' (grasp after creating its directory),
    or scikit-learn's 'random_state parameter of GaussianMixture ...' after reading the data."""
    line = refused(*[a.replace("{tmp}", str(tmp_path)) for a in argv], keep=[tmp_path], status=2)
    assert re.search(r"argument --seed: expected an integer in 0\.\.4294967295, got (-1|9999999999999)", line), line
