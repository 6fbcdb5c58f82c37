"""Unknown options and out-of-range values: one line, exit 2 (argparse) or 1 (checks) (O-rows)."""

import re

import pytest

# (id, argv, expected exit status, expected message regex)
CASES = [
    (
        "unknown_option",
        ["demos", "--frobnicate"],
        2,
        r"^duallqr demos: error: unrecognized arguments: --frobnicate \(see duallqr demos --help\)$",
    ),
    (
        "mistyped_option",
        ["simulate", "--contoller", "inf"],
        2,
        r"^duallqr simulate: error: unrecognized arguments: --contoller inf \(did you mean --controller\?\)$",
    ),
    ("unknown_command", ["frobnicate"], 2, r"^duallqr: error: unknown command 'frobnicate' \(the commands: demos, "),
    ("mistyped_command", ["simulte"], 2, r"^duallqr: error: unknown command 'simulte' \(did you mean 'simulate'\?\)$"),
    (
        "rho_out_of_range",
        ["simulate", "--rho", "11", "--no-replay"],
        1,
        r"^duallqr simulate: error: --rho: rho must be a finite number in \[-10, 10\], got 11\.0$",
    ),
    ("rho_nan", ["simulate", "--rho", "nan"], 2, r"argument --rho: expected a finite number, got nan"),
    ("rho_text", ["simulate", "--rho", "abc"], 2, r"argument --rho: expected a number, got 'abc'"),
    (
        "sweep_rho_out_of_range",
        ["sweep", "--rho", "11"],
        1,
        r"^duallqr sweep: error: rho values must be finite in \[-10, 10\], got \[11\.0\]$",
    ),
    (
        "sweep_rho_range_reversed",
        ["sweep", "--rho=1:0:1"],
        2,
        r"argument --rho: expected start <= stop and step > 0, got '1:0:1'",
    ),
    (
        "amplitude_too_large",
        ["simulate", "--amplitude", "5", "--no-replay"],
        1,
        r"^duallqr simulate: error: amplitude must be in \[0, 1\] \(m or rad\), got 5\.0$",
    ),
    (
        "amplitude_negative",
        ["simulate", "--amplitude", "-0.1", "--no-replay"],
        1,
        r"amplitude must be in \[0, 1\] \(m or rad\), got -0\.1$",
    ),
    (
        "amplitude_unknown_level",
        ["simulate", "--amplitude", "huge"],
        2,
        r"argument --amplitude: amplitude must be none, low, medium, high or a number, got 'huge'",
    ),
    (
        "frequency_too_high",
        ["simulate", "--frequency", "100", "--no-replay"],
        1,
        r"^duallqr simulate: error: frequency must be in \[0, 20\] rad/s, got 100\.0$",
    ),
    (
        "frequency_negative",
        ["simulate", "--frequency", "-1", "--no-replay"],
        1,
        r"frequency must be in \[0, 20\] rad/s, got -1\.0$",
    ),
    (
        "frequency_inf",
        ["simulate", "--frequency", "inf"],
        2,
        r"argument --frequency: expected a finite number, got inf",
    ),
    (
        "latency_too_long",
        ["simulate", "--latency", "5", "--no-replay"],
        1,
        r"--latency: latency\.delay_s must be in \(0, 1\] s \(latency: null for none\), got 5\.0$",
    ),
    (
        "unknown_goal",
        ["simulate", "--goal", "moon", "--no-replay"],
        1,
        r"unknown goal 'moon' \(expected one of central, x\+",
    ),
    (
        "goal_three_numbers",
        ["simulate", "--goal", "1,2,3"],
        2,
        r"argument --goal: a goal needs six numbers x,y,z,roll,pitch,yaw, got 3",
    ),
    ("unknown_axis", ["simulate", "--axis", "w"], 2, r"argument --axis: invalid choice: 'w'"),
    ("K_zero", ["train", "--components", "0"], 2, r"argument --components/-K: expected a positive integer, got 0"),
    ("K_fraction", ["train", "-K", "2.5"], 2, r"argument --components/-K: expected an integer, got '2\.5'"),
    (
        "K_too_large",
        ["train", "--components", "80", "--out", "{tmp}/m.npz"],
        1,
        r"^duallqr train: error: number of components must be in 1\.\.48 for 96 samples per demonstration, got 80$",
    ),
    (
        "K_range_reversed",
        ["train", "--select", "--k-min", "5", "--k-max", "2"],
        1,
        r"--k-min/--k-max must satisfy 1 <= k-min <= k-max, got 5, 2",
    ),
    ("samples_too_few", ["train", "--samples", "5", "--out", "{tmp}/m.npz"], 1, r"n_samples must be >= 10, got 5"),
    ("workers_zero", ["sweep", "--workers", "0"], 2, r"argument --workers: expected a positive integer, got 0"),
    (
        "sweep_unknown_controller",
        ["sweep", "--controllers", "best"],
        1,
        r"unknown controllers \['best'\] \(expected some of dual, inf, single\)",
    ),
    ("sweep_unknown_axis", ["sweep", "--axes", "w"], 1, r"unknown axes \['w'\]"),
    ("sweep_unknown_amplitude", ["sweep", "--amplitudes", "huge"], 1, r"unknown amplitudes \['huge'\]"),
    ("sweep_unknown_goal", ["sweep", "--goals", "moon"], 1, r"unknown goals \['moon'\]"),
    ("demos_one", ["demos", "--n", "1", "--out", "{tmp}/d.csv"], 1, r"n_demos must be >= 2, got 1"),
    ("demos_rate_zero", ["demos", "--rate", "0"], 2, r"argument --rate: expected a positive finite number, got 0"),
    (
        "demos_output_type",
        ["demos", "--out", "{tmp}/d.json"],
        1,
        r"unsupported output type '\.json' \(expected \.csv or \.parquet\)",
    ),
]


@pytest.mark.parametrize("argv, status, message", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_option_gives_one_line(tmp_path, cli_main, argv, status, message):
    r = cli_main(*[a.replace("{tmp}", str(tmp_path)) for a in argv])
    line = r.one_line_error()
    assert r.rc == status, (r.rc, line)
    assert re.search(message, line), line
    assert not any(tmp_path.iterdir())  # nothing written on a refusal


def test_sweep_out_is_a_file(tmp_path, cli_main):
    f = tmp_path / "results"
    f.write_text("keep me")
    line = cli_main(
        "sweep",
        "--controllers",
        "dual",
        "--rho",
        "0",
        "--axes",
        "x",
        "--amplitudes",
        "high",
        "--goals",
        "central",
        "--quiet",
        "--out",
        f,
    ).one_line_error()
    assert re.search(r"--out '.*results' exists and is not a directory", line), line  # the path is quoted now
    assert f.read_text() == "keep me"


@pytest.mark.parametrize(
    "argv, message",
    [
        # The values parse; the command then stops at a later, unrelated check.
        (["sweep", "--rho", "-1,0,1", "--goals", "moon"], r"unknown goals \['moon'\]"),
        (["sweep", "--rho", "-3:0:1.5", "--goals", "moon"], r"unknown goals \['moon'\]"),
        (["simulate", "--goal", "-0.2,0.3,-0.3,0,0,1.4", "--rho", "50", "--no-replay"], r"rho must be a finite number"),
    ],
    ids=["rho_list", "rho_range", "goal_vector"],
)
def test_negative_values_are_values_not_options(cli_main, argv, message):
    """argparse takes '-1,0,1' for an option ('expected one argument'); '--rho=-1,0,1' works."""
    line = cli_main(*argv).one_line_error()
    assert re.search(message, line), line
