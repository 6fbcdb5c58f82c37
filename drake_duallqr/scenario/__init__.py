"""What a simulation is: typed dataclasses, loadable from YAML, and the packaged presets.

A :class:`Scenario` fixes what changes the Diagram's structure or its precomputed gains
(controller, rho, rates, the arm, the target, the latency, the model); a :class:`Run`
holds what a sweep varies per run without rebuilding (goal, oscillation, release).
Variants follow the manipulation course's scenario types: a field typed as a union of
dataclasses is written in YAML with the variant's tag, e.g.::

    preset: grasp            # the preset supplies every field the file leaves out
    rho: -1.2
    arm: !ServoArm {servo: implicit, servoj: {lookahead_s: 0.05}}   # servoj: null for the 30 ms servo
    target: !Pendulum {cup: !BellowsCupParameters {lip_tolerance: 0.002}}
    latency: {delay_s: 0.045}   # or null for none (an Optional takes no tag)
    extra_frames: [[0.1, 0.1, -0.1, 0, 0, 0]]
    simulator_config: {max_step_size: 0.01}   # pydrake's SimulatorConfig
    plant_config: {contact_model: hydroelastic_with_fallback}   # pydrake's MultibodyPlantConfig
    start_q: [-0.6324, -1.7991, 1.8902, -3.2281, -2.5102, 0.0066]   # null: the paper's
    base_pose: [0.2, 0, 0, 0, 0, 0]   # base_link in the world; null: at its origin

Data, nothing that builds a system: as in Drake's ``examples/hardware_sim`` the scenario
holds pydrake's config structs, ``simulator_config`` and ``plant_config``
(:mod:`drake_duallqr.scenario.drake_configs`: their defaults and checks), so importing
this module imports those two structs' pydrake modules; pydrake's YAML loader is
imported only inside :meth:`Scenario.from_yaml` / :meth:`Scenario.to_yaml`. The variants live in
:mod:`drake_duallqr.scenario.variants`, the runs in :mod:`drake_duallqr.scenario.run`
(both re-exported here), the checks of a file's YAML in
:mod:`drake_duallqr.scenario.yaml_checks`. Numbers of the paper's protocol come from
:mod:`drake_duallqr.protocol`; the presets (``presets/*.yaml``) choose the variants and
state only what differs from the defaults.
"""

# (No ``from __future__ import annotations``: pydrake's YAML loader reads the field types.)
import copy
import dataclasses
import functools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np

from drake_duallqr.conventions import Conventions, as_conventions
from drake_duallqr.limits import (
    MAX_CONTROL_RATE_HZ,
    MAX_EXTRA_FRAMES,
    MAX_IK_RATE_HZ,
    MAX_LOG_RATE_HZ,
    MIN_LATENCY_PERIOD_S,
)
from drake_duallqr.protocol import CONTROL_RATE_HZ, CONTROLLERS, LOG_RATE_HZ, START_Q
from drake_duallqr.scenario.drake_configs import (
    MultibodyPlantConfig,
    SimulatorConfig,
    check_plant_config,
    check_simulator_config,
    default_plant_config,
    plant_steps_per_control,
    same_config,
)
from drake_duallqr.scenario.run import Run, goal_pose, resolve_amplitude
from drake_duallqr.scenario.variants import (
    _FLAT,
    HOLDS,
    PIVOTS,
    SERVOS,
    VARIANT_NAMES,
    BellowsCupParameters,
    CupParameters,
    KinematicArm,
    Latency,
    Pendulum,
    Predictor,
    ServoArm,
    ServoJ,
    Sinusoid,
    _check,
    _positive,
    _six_finite,
)
from drake_duallqr.scenario.yaml_checks import read_mapping, yaml_error

__all__ = [
    "KinematicArm",
    "ServoJ",
    "ServoArm",
    "Sinusoid",
    "Pendulum",
    "CupParameters",
    "BellowsCupParameters",
    "PIVOTS",
    "Latency",
    "Predictor",
    "Scenario",
    "SimulatorConfig",
    "MultibodyPlantConfig",
    "PRESETS",
    "preset",
    "Run",
    "goal_pose",
    "resolve_amplitude",
]

_PRESET_DIR = Path(__file__).resolve().parent.parent / "presets"
#: The packaged presets (``drake_duallqr/presets/NAME.yaml``); ``authors`` is ``paper``
#: with every convention the authors' (:mod:`drake_duallqr.conventions`).
PRESETS = ("paper", "grasp", "authors")


# ------------------------------------------------------------------------ scenario
@dataclass
class Scenario:
    """What fixes a Diagram. The defaults are the paper preset."""

    preset: str = "paper"
    controller: str = "dual"
    rho: float = 0.0
    model: str | None = None  # model file (.npz); None = the shipped model
    control_rate_hz: float = CONTROL_RATE_HZ
    log_rate_hz: float = LOG_RATE_HZ
    # A controller computing inside the real-time loop: its command reaches the arm late.
    compute_delay_s: float = 0.0
    arm: KinematicArm | ServoArm = field(default_factory=KinematicArm)
    target: Sinusoid | Pendulum = field(default_factory=Sinusoid)
    latency: Latency | None = None
    predictor: Predictor | None = None
    log_reference: bool = False  # also log each frame's GMR mean in the world
    # More task frames (beyond the paper): fixed poses x, y, z, roll, pitch, yaw in the
    # start frame, one per model frame after the start and end frames.
    extra_frames: list[list[float]] = field(default_factory=list)
    # Where the authors' code departs from the paper's equations, one switch each.
    conventions: Conventions = field(default_factory=Conventions)
    # Drake's own structs: the Simulator's settings (its integrator, publishing and target
    # realtime rate; a run may set the rate) and the dynamic arm's MultibodyPlant (the
    # grasp scene's; the kinematic arm has no plant in the loop).
    simulator_config: SimulatorConfig = field(default_factory=SimulatorConfig)
    plant_config: MultibodyPlantConfig = field(default_factory=default_plant_config)

    # Your own cell: the six start joint angles (rad; None: the paper's START_Q) and the
    # pose x, y, z, roll, pitch, yaw (m, rad) of the UR5e's base_link in the world (None:
    # at the world's origin, the world is base_link). The start frame S is the tool pose
    # there, so goals given in S move with them.
    start_q: list[float] | None = None
    base_pose: list[float] | None = None

    def __eq__(self, other):  # (the dataclass's, with pydrake's structs compared by value)
        if other.__class__ is not self.__class__:
            return NotImplemented
        return all(same_config(getattr(self, f.name), getattr(other, f.name)) for f in dataclasses.fields(self))

    def __getstate__(self):  # pydrake's config structs do not pickle (a sweep's workers send
        state = dict(self.__dict__)  # results back with their scenario); their fields do
        for name in _DRAKE_CONFIGS:
            config = state[name]
            state[name] = (type(config), {f.name: getattr(config, f.name) for f in type(config).__fields__})
        return state

    def __setstate__(self, state):
        state = dict(state)
        for name in _DRAKE_CONFIGS:
            cls, fields = state[name]
            state[name] = cls(**fields)
        self.__dict__.update(state)

    def start_joints(self):
        """The start joint angles (6,) as an array: :attr:`start_q`, or the paper's START_Q."""
        return START_Q if self.start_q is None else np.array(self.start_q, dtype=float)

    def validate(self) -> "Scenario":
        """Check every field; ValueError with one line naming the value. Returns self."""
        _check(self.preset in PRESETS, f"unknown preset '{self.preset}' (expected one of {', '.join(PRESETS)})")
        _check(
            self.controller in CONTROLLERS,
            f"unknown controller '{self.controller}' (expected one of {', '.join(CONTROLLERS)})",
        )
        _check(
            isinstance(self.rho, (int, float)) and math.isfinite(self.rho) and -10.0 <= self.rho <= 10.0,
            f"rho must be a finite number in [-10, 10], got {self.rho}",
        )
        _check(
            self.model is None or (isinstance(self.model, str) and self.model != ""),
            f"model must be a file name or None (the shipped model), got {self.model!r}",
        )
        for name, top in (("control_rate_hz", MAX_CONTROL_RATE_HZ), ("log_rate_hz", MAX_LOG_RATE_HZ)):
            _positive(name, getattr(self, name))
            _check(
                getattr(self, name) <= top, f"{name} must be at most {top:g} Hz (limits), got {getattr(self, name):g}"
            )
        _check(
            math.isfinite(self.compute_delay_s) and self.compute_delay_s >= 0,
            f"compute_delay_s must be >= 0 s, got {self.compute_delay_s}",
        )
        check_simulator_config(self.simulator_config)
        check_plant_config(self.plant_config)
        self._validate_arm()
        self._validate_target()
        if self.latency is not None:
            _check(isinstance(self.latency, Latency), f"latency must be a Latency or None, got {self.latency!r}")
            d = self.latency.delay_s
            _check(
                math.isfinite(d) and 0.0 < d <= 1.0,
                f"latency.delay_s must be in (0, 1] s (latency: null for none), got {d}",
            )
            _positive("latency.period_s", self.latency.period_s)
            _check(
                self.latency.period_s >= MIN_LATENCY_PERIOD_S,
                f"latency.period_s must be at least {MIN_LATENCY_PERIOD_S:g} s (limits: the delay line holds delay / period samples), got {self.latency.period_s:g}",
            )
        if self.predictor is not None:
            p = self.predictor
            _check(isinstance(p, Predictor), f"predictor must be a Predictor or None, got {p!r}")
            _check(
                self.latency is not None,
                "the predictor needs a latency to compensate (set latency, or predictor: null)",
            )
            _check(
                math.isfinite(p.extra_periods) and p.extra_periods >= 0,
                f"predictor.extra_periods must be >= 0, got {p.extra_periods}",
            )
            _check(
                0 < p.min_frequency < p.max_frequency < math.inf,
                f"predictor frequencies must satisfy 0 < min_frequency < max_frequency, got {p.min_frequency}, {p.max_frequency}",
            )
        _check(
            len(self.extra_frames) <= MAX_EXTRA_FRAMES,
            f"at most {MAX_EXTRA_FRAMES} extra frames (limits.MAX_EXTRA_FRAMES), got {len(self.extra_frames)}",
        )
        _check(
            isinstance(self.conventions, Conventions) and self.conventions.validate(),
            f"conventions must be a Conventions record, got {self.conventions!r}",
        )
        _check(
            not (self.extra_frames and self.conventions.dual_end_state == "moving_frame"),
            "the moving-frame DualLQR (dual_end_state=moving_frame) has two task frames; it takes no extra frames",
        )
        for f in self.extra_frames:
            _check(
                len(f) == 6 and all(isinstance(v, (int, float)) and math.isfinite(v) for v in f),
                f"each extra frame must be 6 finite numbers x,y,z,roll,pitch,yaw in the start frame, got {f}",
            )
        self._validate_cell()
        return self

    def _validate_cell(self) -> None:
        from drake_duallqr.ur5e.constants import UR5E_POSITION_LIMIT  # (numbers only, like protocol)

        if self.start_q is not None:
            q = self.start_q
            _check(
                _six_finite(q),
                f"start_q must be 6 finite joint angles in rad (or null for the paper's), got {q!r}",
            )
            _check(
                all(abs(v) <= UR5E_POSITION_LIMIT for v in q),
                f"start_q must be within the UR5e's joint limits +-{UR5E_POSITION_LIMIT:.4f} rad, got {q!r}",
            )
        _check(
            self.base_pose is None or _six_finite(self.base_pose),
            f"base_pose must be 6 finite numbers x,y,z,roll,pitch,yaw (m, rad) or null, got {self.base_pose!r}",
        )

    def _validate_arm(self) -> None:
        a = self.arm
        _check(isinstance(a, (KinematicArm, ServoArm)), f"arm must be a KinematicArm or a ServoArm, got {a!r}")
        _positive("arm.ik_rate_hz", a.ik_rate_hz)
        _check(
            a.ik_rate_hz <= MAX_IK_RATE_HZ,
            f"arm.ik_rate_hz must be at most {MAX_IK_RATE_HZ:g} Hz (limits), got {a.ik_rate_hz:g}",
        )
        _check(a.hold in HOLDS, f"arm.hold must be one of {', '.join(HOLDS)}, got {a.hold!r}")
        if isinstance(a, ServoArm):
            _positive("arm.lag_s", a.lag_s)
            _check(a.servo in SERVOS, f"arm.servo must be one of {', '.join(SERVOS)}, got {a.servo!r}")
            if a.servoj is not None:
                j = a.servoj
                _check(isinstance(j, ServoJ), f"arm.servoj must be a ServoJ or None, got {j!r}")
                _check(
                    math.isfinite(j.lookahead_s) and 0.03 <= j.lookahead_s <= 0.2,
                    f"arm.servoj.lookahead_s must be in [0.03, 0.2] s (UR's range), got {j.lookahead_s}",
                )
                _check(
                    math.isfinite(j.gain) and 100.0 <= j.gain <= 2000.0,
                    f"arm.servoj.gain must be in [100, 2000] (UR's range), got {j.gain}",
                )
                _positive("arm.servoj.tracking_lag_s", j.tracking_lag_s)
            plant_steps_per_control(self.plant_config.time_step, self.control_rate_hz)  # (the plant's, in the loop)

    def _validate_target(self) -> None:
        t = self.target
        _check(isinstance(t, (Sinusoid, Pendulum)), f"target must be a Sinusoid or a Pendulum, got {t!r}")
        if isinstance(t, Pendulum):
            _check(
                isinstance(self.arm, ServoArm),
                "the Pendulum target needs arm: !ServoArm (the apple is a body of the servo arm's plant)",
            )
            r = t.release_angle_range_rad
            _check(
                len(r) == 2 and all(math.isfinite(v) for v in r) and 0.0 <= r[0] <= r[1] < math.pi / 2,
                f"target.release_angle_range_rad must be [low, high] with 0 <= low <= high < pi/2, got {r}",
            )
            _check(
                isinstance(t.cup, (BellowsCupParameters, CupParameters)),
                f"target.cup must be BellowsCupParameters or CupParameters, got {t.cup!r}",
            )
            _check(t.pivot in PIVOTS, f"target.pivot must be one of {', '.join(PIVOTS)}, got {t.pivot!r}")
            _check(
                math.isfinite(t.target_depth_m) and 0.0 <= t.target_depth_m <= 0.08,
                f"target.target_depth_m must be in [0, 0.08] m (the apple's diameter), got {t.target_depth_m}",
            )

    def override(self, **fields) -> "Scenario":
        """A validated copy with ``fields``, each a Scenario field and a value of its type
        (``dataclasses.replace``; ``conventions`` also takes a named set, or switches to
        change on top of the current ones, as :func:`~drake_duallqr.conventions.as_conventions`).
        A nested field's part is written in YAML instead (:meth:`with_yaml`); the flat
        names earlier versions took (``latency_s``, ``servoj``, ``arm="servo"``, ...) are
        refused with the YAML that replaces them."""
        for name in fields:
            _check(name not in _FLAT, f"override({name}=...) is gone: write {_FLAT.get(name)} with Scenario.with_yaml")
        unknown = sorted(set(fields) - {f.name for f in dataclasses.fields(Scenario)})
        _check(not unknown, f"unknown scenario field(s) {', '.join(unknown)}")
        for name, variants in VARIANT_NAMES.items():
            if isinstance(fields.get(name), str):  # a variant's name, as earlier versions took
                cls = variants.get(fields[name])
                tags = " or ".join(f"!{c.__name__} {{}}" for c in ([cls] if cls else variants.values()))
                raise ValueError(
                    f"{name}={fields[name]!r}: write {{{name}: {tags}}} with Scenario.with_yaml, or pass the dataclass"
                )
        for name in ("start_q", "base_pose"):  # as floats; anything else validate() refuses
            if fields.get(name) is not None and _six_finite(fields[name]):
                fields[name] = [float(v) for v in fields[name]]
        if "conventions" in fields:  # a record, a named set, or switches over the current ones
            fields["conventions"] = as_conventions(fields["conventions"], self.conventions)
        return dataclasses.replace(copy.deepcopy(self), **fields).validate()

    @classmethod
    def from_yaml(cls, path) -> "Scenario":
        """Load and validate a scenario file.

        The named ``preset`` (default paper) supplies every field the file leaves out;
        unknown keys, an empty file or anything but a mapping is a one-line ValueError. A
        relative ``model`` path is the file's own: relative to the folder the YAML is in
        (not to where the command runs), so a scenario and its model travel together."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"scenario file not found: {path}")
        scenario = _load(path.read_text(), str(path))
        if scenario.model is not None and not Path(scenario.model).is_absolute():
            scenario.model = str(path.parent / scenario.model)
        return scenario

    def with_yaml(self, text: str, where: str = "scenario text") -> "Scenario":
        """A validated copy with the YAML mapping ``text`` written over this scenario,
        Drake's ``--scenario_text`` pattern (``examples/hardware_sim``): the one override
        language, the same fields and variant tags as a scenario file, e.g.
        ``{rho: 0.3, arm: !KinematicArm {ik_rate_hz: 30}}``. A ``preset`` key is refused
        (the preset is the base this text is written over); errors are one ValueError
        line naming ``where``."""
        raw = read_mapping(text, where)
        _check("preset" not in raw, f"{where}: 'preset' names the base of a scenario file; it cannot be overridden")
        return _load(text, where, defaults=self)

    def to_yaml(self) -> str:
        """This scenario as YAML (every field, variants tagged); :meth:`from_yaml` reads it back."""
        from pydrake.common.yaml import yaml_dump_typed

        return yaml_dump_typed(self)


#: The fields that hold pydrake's config structs.
_DRAKE_CONFIGS = ("simulator_config", "plant_config")


def _load(text: str, where: str, defaults: Optional["Scenario"] = None) -> "Scenario":
    from pydrake.common.yaml import yaml_load_typed

    raw = read_mapping(text, where)  # only to find the preset, the file's shape and repeated keys
    try:
        if defaults is None:
            defaults = preset(str(raw.get("preset", "paper")))
        scenario = yaml_load_typed(schema=Scenario, data=text, defaults=defaults)
    except (RuntimeError, AssertionError, TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {yaml_error(exc)}") from None
    try:
        return scenario.validate()
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


@functools.cache
def _packaged(name: str) -> Scenario:
    path = _PRESET_DIR / f"{name}.yaml"
    scenario = _load(path.read_text(), str(path), defaults=Scenario())
    _check(scenario.preset == name, f"{path}: says preset '{scenario.preset}'")
    return scenario


def preset(name: str, **fields) -> Scenario:
    """The packaged preset ``name`` (``presets/NAME.yaml``), a copy with
    :meth:`Scenario.override` ``fields``."""
    _check(name in PRESETS, f"unknown preset '{name}' (expected one of {', '.join(PRESETS)})")
    return _packaged(name).override(**fields)
