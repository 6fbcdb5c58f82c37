"""The one override language: Python values written as scenario YAML (yaml_text), the
command line's scenario flags as YAML fragments (cli/scenario_flags.py), and the order
the preset, --config, --scenario-text and the flags are applied in."""

import math

import pytest
import yaml

from drake_duallqr.cli.commands import simulate_scenario
from drake_duallqr.cli.parser import build_parser
from drake_duallqr.cli.scenario_flags import SCENARIO_FLAGS, flag_yaml
from drake_duallqr.conventions import AUTHORS
from drake_duallqr.scenario import CupParameters, Latency, Pendulum, ServoArm, preset
from drake_duallqr.scenario.yaml_text import Tag, yaml_text


def _args(*argv):
    return build_parser().parse_args(["simulate", *map(str, argv)])


# ------------------------------------------------------------------------ the emitter
AWKWARD = [1e-300, -0.0, 0.1 + 0.2, 5e-324, 1.7976931348623157e308, 1e16, -2.5e-7, 3.0, 0, -7, True, False, None]
STRINGS = [
    "yes",
    "no",
    "null",
    "~",
    "1.5",
    "0x10",
    "1e3",
    "on",
    "",
    "a: b",
    "#x",
    '"q"',
    "back\\slash",
    "é",
    "\x85",
    "\U0001f34e",
]


@pytest.mark.parametrize("value", AWKWARD + STRINGS, ids=repr)
def test_yaml_text_reads_back_as_the_same_value_and_type(value):
    back = yaml.safe_load(f"{{v: {yaml_text(value)}}}")["v"]
    assert type(back) is type(value) and back == value
    if isinstance(value, float):
        assert math.copysign(1.0, back) == math.copysign(1.0, value)  # -0.0 keeps its sign


def test_yaml_text_writes_floats_exactly_through_pydrakes_loader():
    for x in (1e-300, -0.0, 0.1 + 0.2, 1.0 / 1200.0, 1.0 / 600.0):
        rho = preset("paper").with_yaml(yaml_text({"compute_delay_s": abs(x), "rho": x})).rho
        assert rho == x and math.copysign(1.0, rho) == math.copysign(1.0, x)
    assert yaml_text(math.inf) == ".inf" and yaml_text(-math.inf) == "-.inf" and yaml_text(math.nan) == ".nan"


def test_yaml_text_writes_nesting_tags_and_dataclasses():
    assert (
        yaml_text({"arm": Tag("ServoArm", servoj=None), "yes": [1, 2.5]})
        == '{arm: !ServoArm {servoj: null}, "yes": [1, 2.5]}'
    )
    # A variant's dataclass carries its tag, any other dataclass is a plain mapping.
    s = preset("grasp")
    t = Pendulum(pivot="hinge", cup=CupParameters(max_gap=0.004))
    assert s.with_yaml(yaml_text({"target": t, "latency": Latency(0.1, 0.01)})) == s.override(
        target=t, latency=Latency(0.1, 0.01)
    )
    assert preset("paper").with_yaml(yaml_text({"arm": ServoArm(lag_s=0.05)})).arm == ServoArm(lag_s=0.05)
    with pytest.raises(TypeError, match="cannot write a set"):
        yaml_text({1, 2})


# ---------------------------------------------------------------------- the flags
#: (preset, argv, the YAML the flags stand for): every flag of SCENARIO_FLAGS at least once.
CASES = [
    ("paper", ["--controller", "inf"], "{controller: inf}"),
    ("paper", ["--rho", "0.3"], "{rho: 0.3}"),
    ("paper", ["--rho", "-0.0"], "{rho: -0.0}"),
    ("paper", ["--model", "yes"], '{model: "yes"}'),
    ("paper", ["--latency", "0.045"], "{latency: {delay_s: 0.045, period_s: 0.0008333333333333334}}"),
    ("grasp", ["--latency", "0.1"], "{latency: {delay_s: 0.1}}"),  # the preset's 240 Hz divides it
    ("grasp", ["--latency", "0.045"], "{latency: {delay_s: 0.045, period_s: 0.0008333333333333334}}"),
    ("grasp", ["--latency", "0"], "{latency: null}"),
    ("grasp", ["--predict"], "{predictor: {}}"),
    (
        "paper",
        ["--latency", "0.1", "--predict"],
        "{latency: {delay_s: 0.1, period_s: 0.0008333333333333334}, predictor: {}}",
    ),
    ("paper", ["--extra-frame", "0.1,0,-0.1,0,0,0.5"], "{extra_frames: [[0.1, 0, -0.1, 0, 0, 0.5]]}"),
    (
        "paper",
        ["--conventions", "authors"],
        "{conventions: {frame_transform: mirrored, dual_end_state: moving_frame, gmr_covariance: moment_matched,"
        " em_init: random, n_components: 5, pairing: cross, time_index: authors, phase: random, ik: position,"
        " inf_frame: start}}",
    ),
    (
        "authors",
        ["--convention", "ik=differential", "--convention", "n_components=6"],
        "{conventions: {ik: differential, n_components: 6}}",
    ),
    ("paper", ["--start-q", "0.6,-1.8,1.9,-3.2,-2.5,0"], "{start_q: [0.6, -1.8, 1.9, -3.2, -2.5, 0.0]}"),
    ("paper", ["--base-pose", "0.1,-0.2,0,0,0,0.3"], "{base_pose: [0.1, -0.2, 0.0, 0.0, 0.0, 0.3]}"),
]


@pytest.mark.parametrize("name, argv, text", CASES, ids=[" ".join(c[1]) for c in CASES])
def test_a_flag_and_its_yaml_give_the_same_scenario(name, argv, text):
    assert simulate_scenario(_args("--preset", name, *argv)) == preset(name).with_yaml(text)


def test_every_scenario_flag_has_a_case():  # (and each case parses: each flag is a simulate option)
    flags = {f for f, _ in SCENARIO_FLAGS}
    assert flags == {a for _, argv, _ in CASES for a in argv if a.startswith("--") and a != "--preset"}


def test_the_conventions_flag_is_the_named_set():
    assert simulate_scenario(_args("--conventions", "authors")).conventions == AUTHORS
    assert flag_yaml("--convention", ["n_components=5"], preset("paper")) == "{conventions: {n_components: 5}}"


def test_the_preset_then_the_file_then_the_text_then_the_flags(tmp_path):
    cfg = tmp_path / "s.yaml"
    cfg.write_text("preset: grasp\nrho: -1.0\ncontroller: inf\ncompute_delay_s: 0.01\n")
    text = "{rho: 0.3, controller: single}"
    s = simulate_scenario(_args("--preset", "paper", "--config", cfg, "--scenario-text", text, "--rho", "-0.6"))
    # The file names its preset; the text is written over the file, a flag over the text.
    assert (s.preset, s.compute_delay_s, s.controller, s.rho) == ("grasp", 0.01, "single", -0.6)
    assert simulate_scenario(_args("--config", cfg, "--scenario-text", text)).rho == 0.3


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--predict"], "--predict: the predictor needs a latency to compensate"),
        (["--latency", "5"], r"--latency: latency.delay_s must be in \(0, 1\] s"),
        (["--rho", "11"], r"--rho: rho must be a finite number in \[-10, 10\], got 11.0"),
        (
            ["--extra-frame", "0,0,0,0,0,0", "--convention", "dual_end_state=moving_frame"],
            "--convention: the moving-frame",
        ),
    ],
)
def test_a_flag_that_cannot_apply_is_one_line_naming_it(argv, message):
    with pytest.raises(ValueError, match=message) as info:
        simulate_scenario(_args(*argv))
    assert "\n" not in str(info.value)
