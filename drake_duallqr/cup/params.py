"""The suction cups' parameters and the chamber's step (pure numpy, no pydrake).

Two cups share the chamber model (a first-order pressure step towards the vacuum while
sealed and towards ambient while open; a grasp when the pressure first drops below
:data:`~drake_duallqr.protocol.GRASP_PRESSURE_BAR`):

* :class:`SuctionCupParams`, the rigid cup of
  :class:`~drake_duallqr.cup.suction_cup.SuctionCup`: a geometric seal test on the
  mouth and a holding spring once grasped;
* :class:`BellowsCupParams`, the compliant bellows cup of
  :class:`~drake_duallqr.cup.bellows_cup.BellowsCup` and
  :func:`~drake_duallqr.cup.bellows.add_bellows`: a lip body on a bending and
  compressing bellows, which seals when its ring sits on the apple.

Bellows parameters and their source
-----------------------------------
Model: Schmalz SPB1 30 (bellows suction cup, 1.5 folds, Elastodur ED-65), from the
datasheet "Bellows Suction Cups SPB1 (1.5 Folds)" (Schmalz article family, figures as
quoted by the project's research notes): suction force 20.7 N at -0.6 bar, pull-off
force 30.6 N, lateral force 15.5 N, internal volume 8.0 cm^3, stroke 13 mm, minimum
convex workpiece radius 25 mm (the apple's 40 mm is within it), inner diameter d2 =
20.0 mm, outer lip diameter Ds = 31.4 mm. The paper's own end effector (custom, a soft
silicone bellows cup) is not published; SPB1 30 is the catalogue cup of its size.

* datasheet: ``suction_area = 20.7 N / 0.6e5 Pa = 3.45e-4 m^2`` (d_eff = 21.0 mm, the
  inner diameter); ``stroke = 13 mm``; ``seal_radius`` = the mean of d2/2 and Ds/2
  (12.85 mm, the effective diameter convention of Drake's suction-gripper example).
* derived from the datasheet: ``axial_stiffness = 20.7 N / 13 mm = 1592 N/m`` (Schmalz's
  "lifting effect": at the rated vacuum the bellows contracts its full stroke; an upper
  bound, no vendor publishes a stiffness); ``bend_stiffness = k_a D_m^2 / 8 = 0.131 N
  m/rad`` (the EJMA angular rate of a bellows, mean diameter D_m = (d2 + Ds) / 2 =
  25.7 mm); ``bend_damping = axial_damping D_m^2 / 8``.
* assumed (each has a sensitivity check in docs/reproduction.md): ``bellows_length``
  25 mm, ``lip_mass`` 4 g (SPB1 20 weighs 2.2 g), ``axial_damping`` 2 N s/m (damping
  ratio 0.06 for the apple on the bellows: an elastomer loss factor ~0.1),
  ``max_bend`` 0.35 rad, ``lip_friction`` 0.6 (Schmalz's dry value 0.5-0.6), the chamber: ``vacuum_bar`` 0.4 (the
  datasheet's rated -0.6 bar), ``seal_time_constant`` 0.1 s (Schmalz's evacuation rule
  ``t = 1.3 V ln(p_a / p_e) / Q`` for V = 8.0 cm^3 cup + 12.6 cm^3 of hose, 1 m x 4 mm,
  and an assumed 16 l/min ejector: 0.1 s, i.e. 18 ms from 1.0 to 0.9 bar),
  ``leak_time_constant`` 0.02 s.
* identified from the paper: ``lip_tolerance`` 6 mm, how far a point of the lip ring
  may stand off the apple and the cup still close (the flexible lip and the suction flow
  close the gap, as the rigid cup's 5 mm ``max_gap`` did). With the ring's nearest point
  on the apple, its farthest point is 5.8 mm off at 1 cm of lateral misalignment and
  10.9 mm at 2 cm: 6 mm puts the limit at 1.03 cm, the paper's "tolerance for
  misalignment of around 1 cm". A lip that tilts or an apple that the lip pushes back
  towards the axis (the ring centres an apple less than ``seal_radius`` off) seals from
  farther out; one beyond the ring is pushed away. ``lip_reach`` 2 mm (assumed): the
  nearest point of the ring must be this close (the flow through a narrower gap pulls
  the lip on), so an aligned cup seals just before it touches.
* the chamber's volume changes with the bellows: ``chamber_volume`` = the datasheet's
  8.0 cm^3 + the hose's 12.6 cm^3, and the bellows' effective area is ``suction_area``.
  While sealed, ``dp = -p A dx / V`` for a compression ``dx``: a bellows pressed fast
  pushes the air out faster than the ejector draws it (6 bar/s of evacuation at ambient
  against 5.0 bar/s for a compression at 0.3 m/s) and does not seal until it
  springs back, which is how a fast contact can rebound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from drake_duallqr.models import APPLE_RADIUS
from drake_duallqr.protocol import GRASP_PRESSURE_BAR

__all__ = [
    "CUP_MOUTH_RADIUS",
    "PASCAL_PER_BAR",
    "SPB1_30",
    "HOSE_VOLUME_M3",
    "SuctionCupParams",
    "BellowsCupParams",
    "pressure_decays",
]

PASCAL_PER_BAR = 1e5
#: The rigid cup's mouth radius (m), as in ``ur5e.urdf``.
CUP_MOUTH_RADIUS = 0.0175
#: Schmalz SPB1 30 datasheet figures (SI units): suction force at -0.6 bar (N), pull-off
#: force (N), lateral force (N), volume (m^3), stroke (m), min. convex radius (m), d2, Ds (m).
SPB1_30 = {
    "suction_force_n": 20.7,
    "pull_off_force_n": 30.6,
    "lateral_force_n": 15.5,
    "volume_m3": 8.0e-6,
    "stroke_m": 0.013,
    "min_convex_radius_m": 0.025,
    "d2_m": 0.0200,
    "ds_m": 0.0314,
    "rated_vacuum_pa": 0.6e5,
}
_D_MEAN = 0.5 * (SPB1_30["d2_m"] + SPB1_30["ds_m"])
_K_AXIAL = SPB1_30["suction_force_n"] / SPB1_30["stroke_m"]
_C_AXIAL = 2.0
#: The assumed vacuum hose: 1 m of 4 mm bore (m^3).
HOSE_VOLUME_M3 = math.pi * 0.002**2 * 1.0


def _require(params, positive=(), non_negative=()) -> None:
    cls = type(params).__name__
    for name in positive:
        value = getattr(params, name)
        if not (np.isfinite(value) and value > 0.0):
            raise ValueError(f"{cls}.{name} must be finite and > 0, got {value}")
    for name in non_negative:
        value = getattr(params, name)
        if not (np.isfinite(value) and value >= 0.0):
            raise ValueError(f"{cls}.{name} must be finite and >= 0, got {value}")
    if not params.vacuum_bar < params.grasp_threshold_bar < params.ambient_bar:
        raise ValueError(
            f"{cls}: need vacuum_bar < grasp_threshold_bar < ambient_bar, got "
            f"{params.vacuum_bar} < {params.grasp_threshold_bar} < {params.ambient_bar}"
        )


@dataclass(frozen=True)
class SuctionCupParams:
    """Physical parameters of the rigid :class:`~drake_duallqr.cup.suction_cup.SuctionCup`
    (units in the names or below; the model is described in that module)."""

    apple_radius: float = APPLE_RADIUS  # m
    mouth_radius: float = CUP_MOUTH_RADIUS  # m
    max_lateral: float = 0.01  # m, distance of the apple centre from the cup axis
    max_gap: float = 0.005  # m, | |mouth - centre| - radius |
    max_tilt: float = float(np.radians(25.0))  # rad, cup axis vs mouth -> centre
    ambient_bar: float = 1.0
    vacuum_bar: float = 0.3
    seal_time_constant: float = 0.1  # s
    leak_time_constant: float = 0.02  # s
    grasp_threshold_bar: float = GRASP_PRESSURE_BAR
    suction_efficiency: float = 0.1  # fraction of (ambient - p) * area acting on the apple
    hold_stiffness: float = 2000.0  # N/m
    hold_damping: float = 40.0  # N s/m
    hold_rotational_stiffness: float = 5.0  # N m/rad
    hold_rotational_damping: float = 0.1  # N m s/rad
    hold_at_grasp_pose: bool = True
    react_on_tool: bool = True

    def __post_init__(self):
        _require(
            self,
            (
                "apple_radius",
                "mouth_radius",
                "max_lateral",
                "max_gap",
                "max_tilt",
                "ambient_bar",
                "seal_time_constant",
                "leak_time_constant",
            ),
            (
                "vacuum_bar",
                "suction_efficiency",
                "hold_stiffness",
                "hold_damping",
                "hold_rotational_stiffness",
                "hold_rotational_damping",
            ),
        )
        if self.max_tilt >= np.pi:
            raise ValueError(f"max_tilt must be < pi rad, got {self.max_tilt}")


@dataclass(frozen=True)
class BellowsCupParams:
    """Parameters of the bellows cup (SI units; sources in the module docstring)."""

    apple_radius: float = APPLE_RADIUS
    seal_radius: float = 0.25 * (SPB1_30["d2_m"] + SPB1_30["ds_m"])  # 12.85 mm
    lip_sphere_radius: float = 0.0015
    lip_outer_radius: float = 0.5 * SPB1_30["ds_m"]
    suction_area: float = SPB1_30["suction_force_n"] / SPB1_30["rated_vacuum_pa"]
    stroke: float = SPB1_30["stroke_m"]
    extension: float = 0.002
    bellows_length: float = 0.025
    lip_mass: float = 0.004
    axial_stiffness: float = _K_AXIAL
    axial_damping: float = _C_AXIAL
    bend_stiffness: float = _K_AXIAL * _D_MEAN**2 / 8.0
    bend_damping: float = _C_AXIAL * _D_MEAN**2 / 8.0
    max_bend: float = 0.35
    lip_friction: float = 0.6
    lip_tolerance: float = 0.006
    lip_reach: float = 0.002
    chamber_volume: float = SPB1_30["volume_m3"] + HOSE_VOLUME_M3
    ambient_bar: float = 1.0
    vacuum_bar: float = 1.0 - SPB1_30["rated_vacuum_pa"] / PASCAL_PER_BAR
    seal_time_constant: float = 0.1
    leak_time_constant: float = 0.02
    grasp_threshold_bar: float = GRASP_PRESSURE_BAR
    contact_debounce_s: float = 0.02

    def __post_init__(self):
        _require(
            self,
            (
                "apple_radius",
                "seal_radius",
                "lip_sphere_radius",
                "lip_outer_radius",
                "suction_area",
                "stroke",
                "bellows_length",
                "lip_mass",
                "axial_stiffness",
                "bend_stiffness",
                "max_bend",
                "lip_tolerance",
                "lip_reach",
                "chamber_volume",
                "ambient_bar",
                "seal_time_constant",
                "leak_time_constant",
                "contact_debounce_s",
            ),
            ("extension", "axial_damping", "bend_damping", "lip_friction", "vacuum_bar"),
        )
        if self.seal_radius + self.lip_sphere_radius > self.lip_outer_radius + 1e-12:
            raise ValueError(
                f"BellowsCupParams: the lip ring (seal_radius + lip_sphere_radius = {self.seal_radius + self.lip_sphere_radius:g} m) "
                f"must fit inside lip_outer_radius = {self.lip_outer_radius:g} m"
            )
        if self.seal_radius >= self.apple_radius:
            raise ValueError(
                f"BellowsCupParams.seal_radius must be < apple_radius, got {self.seal_radius} >= {self.apple_radius}"
            )
        if self.max_bend >= 0.5 * np.pi:
            raise ValueError(f"BellowsCupParams.max_bend must be < pi/2 rad, got {self.max_bend}")

    @classmethod
    def field_names(cls) -> list:
        return [f.name for f in fields(cls)]


def pressure_decays(period_s: float, params) -> tuple:
    """``(sealed, leaking)`` per-step factors of the exact first-order chamber step
    ``p <- p_goal + (p - p_goal) exp(-period_s / tau)``."""
    return math.exp(-period_s / params.seal_time_constant), math.exp(-period_s / params.leak_time_constant)
