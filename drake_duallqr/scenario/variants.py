"""The scenario's variant types: the arm, the target (and its cup), the latency and the
predictor, as typed dataclasses (see :mod:`drake_duallqr.scenario`, which re-exports
them). Pure data: nothing here imports pydrake; protocol numbers come from
:mod:`drake_duallqr.protocol`.
"""

# (No ``from __future__ import annotations``: pydrake's YAML loader reads the field types.)
import dataclasses
import math
from dataclasses import dataclass, field

from drake_duallqr.protocol import (
    CONTROL_RATE_HZ,
    GRASP_CONTROL_RATE_HZ,
    GRASP_LATENCY_S,
    GRASP_SERVOJ_GAIN,
    GRASP_SERVOJ_LOOKAHEAD_S,
)

__all__ = [
    "HOLDS",
    "SERVOS",
    "PIVOTS",
    "KinematicArm",
    "ServoJ",
    "ServoArm",
    "Sinusoid",
    "CupParameters",
    "BellowsCupParameters",
    "Pendulum",
    "Latency",
    "Predictor",
    "VARIANT_NAMES",
]

HOLDS = ("zero_order", "first_order")
SERVOS = ("explicit", "implicit")
#: The apple pendulum's pivot: a hinge (swings along X_T only) or a universal joint.
PIVOTS = ("universal", "hinge")


def _check(ok: bool, message: str) -> None:
    if not ok:
        raise ValueError(message)


def _positive(name: str, value: float) -> None:
    _check(math.isfinite(value) and value > 0, f"{name} must be a finite number > 0, got {value}")


# ------------------------------------------------------------------------------ arm
@dataclass
class KinematicArm:
    """The paper's mock hardware: the joints follow differential IK exactly.

    ``ik_rate_hz``: differential-IK rate; the paper preset takes one IK step per command,
    so with the zero-order ``hold`` the arm is at each commanded pose right after the
    control instant, as the authors' mock hardware applied joint commands at once.
    ``hold``: how a command reaches the arm, ``zero_order`` (at once) or ``first_order``
    (interpolated over the control period); see :class:`~drake_duallqr.systems.pose_command.PoseCommand`.
    """

    ik_rate_hz: float = CONTROL_RATE_HZ
    hold: str = "zero_order"


@dataclass
class ServoJ:
    """UR's ``servoJ`` filter on the joint targets (:mod:`drake_duallqr.ur5e.servoj`):
    ``lookahead_s`` and ``gain`` as passed to ``servoJ`` (the authors': 0.03 s, 600, a
    34 ms delay), in front of a stiff joint PD that tracks the filter's positions and
    velocities with a critically damped bandwidth ``2 / tracking_lag_s``."""

    lookahead_s: float = GRASP_SERVOJ_LOOKAHEAD_S
    gain: float = GRASP_SERVOJ_GAIN
    tracking_lag_s: float = 0.008


@dataclass
class ServoArm:
    """A dynamic UR5e (discrete MultibodyPlant) whose joint PD servo follows differential IK.

    ``lag_s``: the servo's ramp lag ``Kd / Kp`` without ``servoj`` (ur_robot_driver's
    default ``servoj_lookahead_time``); ``servo``: ``explicit`` (stateless PD into the
    actuation input) or ``implicit`` (the plant's actuator PD, solved by SAP);
    the plant itself (its time step, contact) is the scenario's ``plant_config``;
    ``servoj``: the UR controller's servoJ filter between the IK and a stiff PD, or null
    for the first-order servo of ``lag_s``. See :mod:`drake_duallqr.scenes.grasp`.
    """

    ik_rate_hz: float = GRASP_CONTROL_RATE_HZ
    hold: str = "first_order"
    lag_s: float = 0.03
    servo: str = "explicit"
    servoj: ServoJ | None = None


# --------------------------------------------------------------------------- target
@dataclass
class Sinusoid:
    """The paper's target: ``a sin(w t)`` along one axis of its own frame.

    Its parameters (axis, amplitude, frequency, phase, decay) vary per :class:`Run`."""


def _overrides(params) -> dict:
    return {k: v for k, v in dataclasses.asdict(params).items() if v is not None}


@dataclass
class CupParameters:
    """The rigid cup: overrides of :class:`~drake_duallqr.cup.params.SuctionCupParams`; a
    field left ``None`` keeps that class's default (units and meaning documented there)."""

    apple_radius: float | None = None
    mouth_radius: float | None = None
    max_lateral: float | None = None
    max_gap: float | None = None
    max_tilt: float | None = None
    ambient_bar: float | None = None
    vacuum_bar: float | None = None
    seal_time_constant: float | None = None
    leak_time_constant: float | None = None
    grasp_threshold_bar: float | None = None
    suction_efficiency: float | None = None
    hold_stiffness: float | None = None
    hold_damping: float | None = None
    hold_rotational_stiffness: float | None = None
    hold_rotational_damping: float | None = None
    hold_at_grasp_pose: bool | None = None
    react_on_tool: bool | None = None

    def overrides(self) -> dict:
        """The fields that are set, as keyword arguments of ``SuctionCupParams``."""
        return _overrides(self)


@dataclass
class BellowsCupParameters:
    """The compliant bellows cup: overrides of
    :class:`~drake_duallqr.cup.params.BellowsCupParams` (the Schmalz SPB1 30 and the
    assumptions listed there); ``None`` keeps the default."""

    apple_radius: float | None = None
    seal_radius: float | None = None
    lip_sphere_radius: float | None = None
    lip_outer_radius: float | None = None
    suction_area: float | None = None
    stroke: float | None = None
    extension: float | None = None
    bellows_length: float | None = None
    lip_mass: float | None = None
    axial_stiffness: float | None = None
    axial_damping: float | None = None
    bend_stiffness: float | None = None
    bend_damping: float | None = None
    max_bend: float | None = None
    lip_friction: float | None = None
    lip_tolerance: float | None = None
    lip_reach: float | None = None
    chamber_volume: float | None = None
    ambient_bar: float | None = None
    vacuum_bar: float | None = None
    seal_time_constant: float | None = None
    leak_time_constant: float | None = None
    grasp_threshold_bar: float | None = None
    contact_debounce_s: float | None = None

    def overrides(self) -> dict:
        """The fields that are set, as keyword arguments of ``BellowsCupParams``."""
        return _overrides(self)


@dataclass
class Pendulum:
    """The grasp experiment's target: an apple on a damped pendulum, grasped by the suction
    cup (needs a :class:`ServoArm`). Each :class:`Run` sets the release angle and phase;
    ``release_angle_range_rad`` is the span (low, high) of the magnitudes a seeded grasp
    experiment draws them from. ``pivot``: ``universal`` (the cup can push the apple
    away from the robot, along Y_T, as well as along its swing) or ``hinge`` (X_T only).
    ``cup``: the bellows cup (default) or the rigid one (``!CupParameters``).
    ``target_depth_m``: the frame the controllers track lies this far inside the apple
    from the surface point facing the robot (0: on the surface; 0.04: at the centre),
    where a motion-capture body's origin may sit; the goal puts that frame at the cup's
    mouth, so a deeper frame makes the arm press into the apple."""

    release_angle_range_rad: list[float] = field(default_factory=lambda: [0.25, 0.35])
    pivot: str = "universal"
    target_depth_m: float = 0.0
    cup: BellowsCupParameters | CupParameters = field(default_factory=BellowsCupParameters)


# ------------------------------------------------------------------------- latency
@dataclass
class Latency:
    """A pure delay of the measured target pose, sampled every ``period_s``; ``delay_s``
    must be a whole number of periods. The default is the experiment's whole latency
    (motion capture + arm, 45 ms) in one block; the grasp preset delays by the motion
    capture alone (two frames at 240 Hz) and lets the servoJ filter add the arm's part."""

    delay_s: float = GRASP_LATENCY_S
    period_s: float = 1.0 / 1200.0


@dataclass
class Predictor:
    """Latency compensation (beyond the paper): a
    :class:`~drake_duallqr.systems.target_predictor.TargetPredictor` after the delay
    predicts the target ``delay_s + extra_periods`` control periods ahead, searching
    oscillation frequencies in ``[min_frequency, min(max_frequency, 1.2 / dt)]`` rad/s."""

    extra_periods: float = 0.0
    min_frequency: float = 0.3
    max_frequency: float = 30.0


#: The variants of ``arm`` and ``target`` by name: the tags a field's error names
#: (``yaml_checks.yaml_error``), and the tag :meth:`~drake_duallqr.scenario.Scenario.override`
#: names when it refuses a variant given by name (``arm="servo"``: ``{arm: !ServoArm {}}``).
VARIANT_NAMES = {
    "arm": {"kinematic": KinematicArm, "servo": ServoArm},
    "target": {"sinusoid": Sinusoid, "pendulum": Pendulum},
}


#: The flat names of nested fields that ``override`` once took, and the YAML for each.
_FLAT = {
    "latency_s": "{latency: {delay_s: SECONDS}} (or latency: null)",
    "latency_period_s": "{latency: {period_s: SECONDS}}",
    "predict_latency": "{predictor: {}} (or predictor: null)",
    "servoj": "{arm: !ServoArm {servoj: {}}} (or servoj: null)",
    "pivot": "{target: !Pendulum {pivot: hinge}}",
    "cup": "{target: !Pendulum {cup: !CupParameters {}}} (or !BellowsCupParameters)",
    "target_depth_m": "{target: !Pendulum {target_depth_m: METRES}}",
}


def _six_finite(values) -> bool:
    """Six finite real numbers (a list or tuple; not a bool)."""
    return (
        isinstance(values, (list, tuple))
        and len(values) == 6
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values)
    )
