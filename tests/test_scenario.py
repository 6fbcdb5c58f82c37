"""Scenario: packaged presets, overrides, validation and YAML loading of every variant."""

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

from drake_duallqr import protocol
from drake_duallqr.cup.params import BellowsCupParams, SuctionCupParams
from drake_duallqr.scenario import (
    BellowsCupParameters,
    CupParameters,
    KinematicArm,
    Latency,
    MultibodyPlantConfig,
    Pendulum,
    Predictor,
    Run,
    Scenario,
    ServoArm,
    ServoJ,
    SimulatorConfig,
    Sinusoid,
    goal_pose,
    preset,
    resolve_amplitude,
)
from drake_duallqr.scenario.drake_configs import (
    CONTACT_MODELS,
    CONTACT_SURFACE_REPRESENTATIONS,
    DISCRETE_CONTACT_APPROXIMATIONS,
    plant_steps_per_control,
    same_config,
)
from drake_duallqr.scenario.yaml_text import Tag, yaml_text


def _load(tmp_path, text):
    p = tmp_path / "s.yaml"
    p.write_text(text)
    return Scenario.from_yaml(p)


def _one_line_error(tmp_path, text, match):
    with pytest.raises(ValueError, match=match) as info:
        _load(tmp_path, text)
    assert "\n" not in str(info.value)
    return str(info.value)


# ---------------------------------------------------------------------- presets
def test_paper_preset_is_the_default_scenario_with_the_protocol_numbers():
    s = preset("paper")
    assert s == Scenario()
    assert (s.control_rate_hz, s.log_rate_hz, s.arm.ik_rate_hz) == (
        protocol.CONTROL_RATE_HZ,
        protocol.LOG_RATE_HZ,
        protocol.CONTROL_RATE_HZ,
    )
    assert s.arm == KinematicArm(hold="zero_order") and s.target == Sinusoid()
    assert s.latency is None and s.predictor is None and s.model is None and s.extra_frames == []


def test_grasp_preset_has_the_grasp_protocol_numbers():
    s = preset("grasp")
    assert s.preset == "grasp"
    assert s.control_rate_hz == protocol.GRASP_CONTROL_RATE_HZ
    # The real chain: two motion-capture frames at 240 Hz, then UR's servoJ filter.
    assert s.latency == Latency(delay_s=1.0 / 120.0, period_s=1.0 / 240.0)
    servoj = ServoJ(
        lookahead_s=protocol.GRASP_SERVOJ_LOOKAHEAD_S, gain=protocol.GRASP_SERVOJ_GAIN, tracking_lag_s=0.008
    )
    assert s.arm == ServoArm(
        ik_rate_hz=protocol.GRASP_CONTROL_RATE_HZ,
        hold="first_order",
        lag_s=0.03,
        servo="explicit",
        servoj=servoj,
    )
    # The plant: ten steps per control period, point contact, SAP's lagged approximation.
    p = s.plant_config
    assert (p.time_step, p.contact_model, p.discrete_contact_approximation) == (1.0 / 1200.0, "point", "lagged")
    assert plant_steps_per_control(p.time_step, s.control_rate_hz) == 10
    assert isinstance(s.target, Pendulum) and s.target.pivot == "universal" and s.target.target_depth_m == 0.0
    assert s.target.cup == BellowsCupParameters() and s.target.cup.overrides() == {}
    assert s.log_rate_hz == protocol.LOG_RATE_HZ


def test_the_real_chain_adds_up_to_the_papers_45_ms():
    from drake_duallqr.ur5e.servoj import servoj_delay

    s = preset("grasp")
    mocap = s.latency.delay_s + 0.5 * s.latency.period_s  # the frame hold adds half a frame on average
    assert mocap + servoj_delay(s.arm.servoj.lookahead_s, s.arm.servoj.gain) == pytest.approx(
        protocol.GRASP_LATENCY_S, abs=0.001
    )
    lumped = preset("grasp").with_yaml(
        "{arm: !ServoArm {servoj: null}, latency: {delay_s: 0.045, period_s: 0.0008333333333333334}}"
    )
    assert lumped.arm.servoj is None and lumped.latency == Latency(0.045, 1.0 / 1200.0)


def test_presets_are_independent_copies():
    a = preset("grasp")
    a.arm.lag_s = 1.0
    a.extra_frames.append([0.0] * 6)
    b = preset("grasp")
    assert b.arm.lag_s == 0.03 and b.extra_frames == []


def test_override_takes_typed_fields():
    s = preset("paper", controller="inf", rho=-1.5, latency=Latency(0.045, 1.0 / 600.0), predictor=Predictor())
    assert (s.controller, s.rho) == ("inf", -1.5)
    assert s.latency == Latency(0.045, 1.0 / 600.0) and s.predictor == Predictor()
    g = preset("grasp", latency=None, target=Sinusoid(), model=None)
    assert g.latency is None and g.target == Sinusoid() and g.model is None
    assert preset("paper", arm=KinematicArm(hold="first_order")).arm.hold == "first_order"
    assert preset("grasp", predictor=Predictor()).override(predictor=None).predictor is None
    with pytest.raises(ValueError, match="unknown scenario field.*latency_ms"):
        preset("paper", latency_ms=45)


@pytest.mark.parametrize(
    "name, value, yaml",
    [
        ("latency_s", 0.045, "{latency: {delay_s: SECONDS}}"),
        ("latency_period_s", 0.01, "{latency: {period_s: SECONDS}}"),
        ("predict_latency", True, "{predictor: {}}"),
        ("servoj", False, "{arm: !ServoArm {servoj: {}}} (or servoj: null)"),
        ("pivot", "hinge", "{target: !Pendulum {pivot: hinge}}"),
        ("cup", "rigid", "{target: !Pendulum {cup: !CupParameters {}}}"),
        ("target_depth_m", 0.01, "{target: !Pendulum {target_depth_m: METRES}}"),
        ("arm", "servo", "{arm: !ServoArm {}}"),
        ("target", "pendulum", "{target: !Pendulum {}}"),
    ],
)
def test_the_flat_names_are_refused_with_the_yaml_that_replaces_them(name, value, yaml):
    with pytest.raises(ValueError, match=re.escape(yaml)) as info:
        preset("grasp", **{name: value})
    assert "with_yaml" in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize(
    "overrides, match",
    [
        ({"controller": "pid"}, "unknown controller 'pid'"),
        ({"rho": math.nan}, "rho must be"),
        ({"rho": 11.0}, "rho must be"),
        ({"control_rate_hz": 0.0}, "control_rate_hz must be"),
        ({"compute_delay_s": -0.1}, "compute_delay_s"),
        ({"target": Pendulum()}, "needs arm: !ServoArm"),
        ({"predictor": Predictor()}, "predictor needs a latency"),
        ({"latency": Latency(delay_s=0.0)}, "latency.delay_s must be in"),
        ({"latency": Latency(period_s=-1.0)}, "latency.period_s"),
        ({"arm": KinematicArm(hold="linear")}, "arm.hold must be one of"),
        ({"arm": KinematicArm(ik_rate_hz=math.inf)}, "arm.ik_rate_hz"),
        ({"arm": ServoArm(servo="magic")}, "arm.servo must be one of"),
        ({"arm": ServoArm(), "plant_config": MultibodyPlantConfig(time_step=0.007)}, "divide the control period"),
        ({"plant_config": MultibodyPlantConfig(time_step=0.0)}, "plant_config.time_step must be at least"),
        ({"plant_config": MultibodyPlantConfig(contact_model="soft")}, "unknown plant_config.contact_model 'soft'"),
        ({"plant_config": MultibodyPlantConfig(stiction_tolerance=-1.0)}, "plant_config.stiction_tolerance"),
        ({"simulator_config": SimulatorConfig(accuracy=-1.0)}, "simulator_config.accuracy"),
        ({"simulator_config": SimulatorConfig(start_time=1.0)}, "simulator_config.start_time must be 0"),
        ({"simulator_config": SimulatorConfig(target_realtime_rate=-1.0)}, "target_realtime_rate"),
        ({"arm": ServoArm(lag_s=0.0)}, "arm.lag_s"),
        ({"extra_frames": [[0.0] * 5]}, "6 finite numbers"),
        ({"extra_frames": [[0.0] * 5 + [math.nan]]}, "6 finite numbers"),
        ({"arm": ServoArm(), "target": Pendulum(release_angle_range_rad=[0.4, 0.2])}, "release_angle_range_rad"),
        ({"latency": Latency(), "predictor": Predictor(min_frequency=5.0, max_frequency=1.0)}, "min_frequency"),
        ({"arm": ServoArm(servoj=ServoJ(lookahead_s=0.01))}, "servoj.lookahead_s must be in"),
        ({"arm": ServoArm(servoj=ServoJ(gain=5000.0))}, "servoj.gain must be in"),
        ({"arm": ServoArm(servoj=ServoJ(tracking_lag_s=0.0))}, "servoj.tracking_lag_s"),
        ({"arm": ServoArm(), "target": Pendulum(pivot="ball")}, "target.pivot must be one of"),
        ({"arm": ServoArm(), "target": Pendulum(target_depth_m=0.1)}, "target_depth_m"),
    ],
)
def test_validation_names_the_value_in_one_line(overrides, match):
    with pytest.raises(ValueError, match=match) as info:
        preset("paper", **overrides)
    assert "\n" not in str(info.value)


def test_unknown_preset():
    with pytest.raises(ValueError, match="unknown preset 'fast'"):
        preset("fast")


# ------------------------------------------------------------------------- YAML
def test_yaml_fields_override_the_named_preset(tmp_path):
    s = _load(tmp_path, "preset: paper\ncontroller: single\nrho: 1.5\n")
    assert (s.controller, s.rho, s.control_rate_hz) == ("single", 1.5, 6.0)
    g = _load(tmp_path, "preset: grasp\nrho: -1.2\nmodel: mine.npz\n")
    assert g == preset("grasp", rho=-1.2, model=str(tmp_path / "mine.npz"))  # the file's folder


def test_yaml_loads_every_arm_variant(tmp_path):
    s = _load(tmp_path, "arm: !KinematicArm {ik_rate_hz: 60.0, hold: first_order}\n")
    assert s.arm == KinematicArm(ik_rate_hz=60.0, hold="first_order")
    s = _load(tmp_path, "preset: grasp\narm: !ServoArm {servo: implicit, lag_s: 0.05}\n")
    # A tag matching the preset's variant merges into it: the other servo fields stay.
    assert s.arm == ServoArm(servo="implicit", lag_s=0.05, servoj=ServoJ())
    s = _load(tmp_path, "preset: grasp\narm: !ServoArm {lag_s: 0.05}\ntarget: !Sinusoid {}\nlatency: null\n")
    assert s.arm.lag_s == 0.05 and s.target == Sinusoid() and s.latency is None


def test_yaml_loads_every_target_variant_and_the_cup(tmp_path):
    s = _load(
        tmp_path,
        "preset: grasp\ntarget: !Pendulum\n  release_angle_range_rad: [0.1, 0.2]\n  cup: !CupParameters {max_lateral: 0.015, react_on_tool: false}\n",
    )
    assert s.target.release_angle_range_rad == [0.1, 0.2]
    assert s.target.cup.overrides() == {"max_lateral": 0.015, "react_on_tool": False}
    b = _load(
        tmp_path, "preset: grasp\ntarget: !Pendulum {pivot: hinge, target_depth_m: 0.02, cup: {lip_tolerance: 0.004}}\n"
    )
    assert (
        b.target.pivot == "hinge"
        and b.target.target_depth_m == 0.02
        and b.target.cup == BellowsCupParameters(lip_tolerance=0.004)
    )
    assert _load(tmp_path, "target: !Sinusoid {}\n").target == Sinusoid()


def test_yaml_sets_or_removes_the_servoj_filter(tmp_path):
    s = _load(tmp_path, "preset: grasp\narm: !ServoArm {servoj: {lookahead_s: 0.05}}\n")
    assert s.arm.servoj == ServoJ(lookahead_s=0.05)
    assert _load(tmp_path, "preset: grasp\narm: !ServoArm {servoj: null}\n").arm.servoj is None


def test_yaml_over_the_grasp_world():
    s = preset("grasp").with_yaml(
        "{arm: !ServoArm {servoj: null}, target: !Pendulum {pivot: hinge, target_depth_m: 0.01,"
        " cup: !BellowsCupParameters {lip_tolerance: 0.004, axial_stiffness: 800}}}"
    )
    assert s.arm.servoj is None and s.target.pivot == "hinge" and s.target.target_depth_m == 0.01
    assert s.target.cup == BellowsCupParameters(lip_tolerance=0.004, axial_stiffness=800.0)
    assert s.with_yaml("{arm: !ServoArm {servoj: {}}}").arm.servoj == ServoJ()
    with pytest.raises(ValueError, match="max_lateral"):
        preset("grasp").with_yaml("{target: !Pendulum {cup: !BellowsCupParameters {max_lateral: 0.02}}}")
    # A field of another variant than the preset's is one line naming the tag it needs.
    with pytest.raises(ValueError, match=r"servoj.*arm: !ServoArm"):
        preset("paper").with_yaml("{arm: {servoj: null}}")


def test_yaml_loads_latency_predictor_and_extra_frames(tmp_path):
    s = _load(
        tmp_path,
        "latency: {delay_s: 0.1, period_s: 0.01}\npredictor: {extra_periods: 0.5}\nextra_frames:\n  - [0.1, 0.2, -0.1, 0, 0, 0.5]\n  - [0, 0, 0, 0, 0, 0]\n",
    )
    assert s.latency == Latency(0.1, 0.01) and s.predictor == Predictor(extra_periods=0.5)
    assert s.extra_frames == [[0.1, 0.2, -0.1, 0.0, 0.0, 0.5], [0.0] * 6]
    assert _load(tmp_path, "preset: grasp\nlatency: null\n").latency is None


def test_to_yaml_round_trips(tmp_path):
    custom = preset(
        "grasp",
        rho=-0.3,
        predictor=Predictor(),
        extra_frames=[[0.1, 0, 0, 0, 0, 0]],
        model=str(tmp_path / "m.npz"),  # a relative path would be read relative to the file
        target=Pendulum(cup=CupParameters(max_gap=0.004)),
    )
    custom.plant_config.time_step, custom.plant_config.contact_model = 1.0 / 2400.0, "hydroelastic_with_fallback"
    custom.simulator_config.publish_every_time_step = True
    for s in (preset("paper"), preset("grasp"), custom.validate()):
        assert _load(tmp_path, s.to_yaml()) == s
    assert _load(tmp_path, custom.to_yaml()) != preset("grasp")  # (Drake's structs compared by value)


# ------------------------------------------------------------- Drake's config structs
def test_a_scenario_file_sets_drakes_simulator_and_plant_configs(tmp_path):
    s = _load(
        tmp_path,
        "preset: grasp\ncontrol_rate_hz: 100\nsimulator_config: {max_step_size: 0.01}\n"
        "plant_config: {time_step: 0.0005, contact_model: hydroelastic_with_fallback}\n",
    )
    assert s.simulator_config.max_step_size == 0.01 and s.simulator_config.integration_scheme == "runge_kutta3"
    p = s.plant_config  # the fields left out keep the preset's
    assert (p.time_step, p.contact_model, p.discrete_contact_approximation) == (
        0.0005,
        "hydroelastic_with_fallback",
        "lagged",
    )
    assert plant_steps_per_control(p.time_step, s.control_rate_hz) == 20


def test_the_simulator_defaults_are_the_simulators_own():
    from pydrake.systems.analysis import ExtractSimulatorConfig, Simulator
    from pydrake.systems.primitives import ConstantVectorSource

    made = ExtractSimulatorConfig(Simulator(ConstantVectorSource([1.0])))
    assert same_config(Scenario().simulator_config, made)


@pytest.mark.parametrize(
    "name, known",
    [
        ("contact_model", CONTACT_MODELS),
        ("discrete_contact_approximation", DISCRETE_CONTACT_APPROXIMATIONS),
        ("contact_surface_representation", CONTACT_SURFACE_REPRESENTATIONS),
    ],
)
def test_the_plant_names_the_scenario_accepts_are_the_ones_drake_accepts(name, known):
    from pydrake.multibody.plant import AddMultibodyPlant
    from pydrake.systems.framework import DiagramBuilder

    for value in known:
        AddMultibodyPlant(MultibodyPlantConfig(**{name: value}), DiagramBuilder())
    with pytest.raises(RuntimeError, match="Unknown"):
        AddMultibodyPlant(MultibodyPlantConfig(**{name: "bogus"}), DiagramBuilder())


@pytest.mark.parametrize(
    "text, match",
    [
        ("", "empty"),
        ("# only a comment\n", "empty"),
        ("- 1\n- 2\n", "expected a mapping"),
        ("controler: single\n", "controler"),
        ("arm: !KinematicArm {ik_rate: 60}\n", "ik_rate"),
        ("preset: grasp\narm: {servo: implicit}\n", "servo"),  # untagged = the first variant, KinematicArm
        ("arm: !Robot {}\n", "Robot"),
        ("rho: abc\n", "abc|float"),
        ("controller: [dual\n", "not valid YAML"),
        ("preset: fast\n", "unknown preset 'fast'"),
        ("target: !Pendulum {}\n", "needs arm: !ServoArm"),
        ("extra_frames: [[1, 2, 3]]\n", "6 finite numbers"),
        ("arm: !KinematicArm {hold: linear}\n", "arm.hold"),
        ("plant_config: {time_step: -0.001}\n", "plant_config.time_step must be at least"),
        ("plant_config: {contact_model: soft}\n", "unknown plant_config.contact_model 'soft'"),
        ("plant_config: {time_stp: 0.001}\n", "time_stp"),
        ("simulator_config: {integration_scheme: rk9}\n", "unknown simulator_config.integration_scheme 'rk9'"),
        ("simulator_config: {max_step_size: 0}\n", "simulator_config.max_step_size"),
        ("preset: grasp\nplant_config: {time_step: 0.0007}\n", "divide the control period 1/120 s"),
    ],
)
def test_bad_yaml_is_one_line_value_error_naming_the_file(tmp_path, text, match):
    message = _one_line_error(tmp_path, text, match)
    assert message.startswith(str(tmp_path / "s.yaml"))


def test_missing_file():
    with pytest.raises(FileNotFoundError, match="scenario file not found"):
        Scenario.from_yaml("/nonexistent/s.yaml")


def test_cup_parameters_mirror_the_suction_cup_params():
    assert [f.name for f in dataclasses.fields(BellowsCupParameters)] == BellowsCupParams.field_names()
    assert BellowsCupParams(**BellowsCupParameters(lip_tolerance=0.004).overrides()).lip_tolerance == 0.004
    assert [f.name for f in dataclasses.fields(CupParameters)] == [f.name for f in dataclasses.fields(SuctionCupParams)]
    params = SuctionCupParams(**CupParameters(max_lateral=0.02, hold_at_grasp_pose=False).overrides())
    assert params.max_lateral == 0.02 and params.hold_at_grasp_pose is False
    assert params.max_gap == SuctionCupParams().max_gap


# -------------------------------------------------------------------------- run
def test_goals_and_amplitudes():
    np.testing.assert_allclose(goal_pose("yaw-") - goal_pose("central"), [0, 0, 0, 0, 0, -0.2])
    np.testing.assert_array_equal(goal_pose([0.1, 0, 0, 0, 0, 0]), [0.1, 0, 0, 0, 0, 0])
    assert resolve_amplitude("roll", "medium") == 0.30 and resolve_amplitude("x", "medium") == 0.10
    assert resolve_amplitude("none", "high") == 0.0 and resolve_amplitude("y", 0.07) == 0.07
    with pytest.raises(ValueError, match="unknown goal"):
        goal_pose("moon")
    with pytest.raises(ValueError, match="6 finite numbers"):
        goal_pose([0, 0, math.nan, 0, 0, 0])
    with pytest.raises(ValueError, match="amplitude"):
        resolve_amplitude("x", "huge")
    with pytest.raises(ValueError, match="unknown axis"):
        resolve_amplitude("w", "high")


def test_run_defaults_are_the_protocols():
    r = Run()
    assert (r.goal, r.axis, r.amplitude, r.frequency, r.phase, r.decay_tau) == (
        "central",
        "x",
        "high",
        protocol.FREQUENCY,
        0.0,
        math.inf,
    )


def test_the_earlier_grasp_preset_is_one_yaml_text():
    """The grasp preset before its bellows-cup rework (the lumped 45 ms, the 30 ms first-order servo, the
    rigid cup on a hinged pendulum), as the ablation and the predictor measurement use it."""
    from drake_duallqr.experiments.grasp import LATENCY_MODELS

    lumped = yaml_text({**LATENCY_MODELS["lumped"], "target": Tag("Pendulum", cup=Tag("CupParameters"), pivot="hinge")})
    s = preset("grasp").with_yaml(lumped)
    assert s.arm == ServoArm() and s.latency == Latency() and s.target == Pendulum(pivot="hinge", cup=CupParameters())


def test_scenario_text_is_yaml_written_over_a_scenario():
    base = preset("grasp")
    s = base.with_yaml("{rho: 0.3, controller: inf, target: !Pendulum {pivot: hinge}}", "--scenario-text")
    assert (s.rho, s.controller, s.target.pivot) == (0.3, "inf", "hinge")
    # A variant's fields given are written over the preset's variant; the rest are kept.
    assert s.target.cup == base.target.cup and s.target.release_angle_range_rad == base.target.release_angle_range_rad
    assert s.arm == base.arm and s.latency == base.latency
    # The same as the scenario file saying the same over its preset.
    assert preset("paper").with_yaml("arm: !KinematicArm {ik_rate_hz: 30}").arm.ik_rate_hz == 30.0
    for text, message in (
        ("{rho: nan}", "--scenario-text: rho must be a finite number"),
        ("{bogus: 1}", "--scenario-text: .*bogus"),
        ("preset: grasp", "'preset' names the base"),
        ("[1, 2]", "--scenario-text"),
    ):
        with pytest.raises(ValueError, match=message):
            base.with_yaml(text, "--scenario-text")


def test_a_scenario_files_model_path_is_relative_to_the_file(tmp_path, monkeypatch):
    (tmp_path / "cell").mkdir()
    (tmp_path / "cell" / "mine.yaml").write_text("preset: paper\nmodel: models/mine.npz\n")
    monkeypatch.chdir(tmp_path)  # run from elsewhere: the path still means the file's folder
    s = Scenario.from_yaml("cell/mine.yaml")
    assert Path(s.model) == Path("cell") / "models" / "mine.npz"
    absolute = tmp_path / "abs.npz"
    (tmp_path / "abs.yaml").write_text(f"model: {absolute}\n")
    assert Scenario.from_yaml(tmp_path / "abs.yaml").model == str(absolute)
    assert Scenario.from_yaml(tmp_path / "cell" / "mine.yaml").to_yaml()  # still a valid scenario


def test_a_scenario_pickles_with_its_drake_configs():
    """A sweep's workers send their results back with the scenario: pydrake's config
    structs do not pickle by themselves; the scenario takes them apart and back."""
    import copy
    import pickle

    s = preset("grasp").with_yaml(
        "{plant_config: {penetration_allowance: 0.002}, simulator_config: {target_realtime_rate: 0.5}}"
    )
    back = pickle.loads(pickle.dumps(s))
    assert back == s and back is not s
    assert back.plant_config.penetration_allowance == 0.002 and back.simulator_config.target_realtime_rate == 0.5
    assert copy.deepcopy(s) == s
