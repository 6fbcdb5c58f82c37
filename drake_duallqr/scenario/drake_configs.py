"""The scenario's Drake config structs, as in Drake's ``examples/hardware_sim``:
``simulator_config`` (pydrake's SimulatorConfig, applied with ``ApplySimulatorConfig``
where the station makes its Simulator) and ``plant_config`` (MultibodyPlantConfig, the
dynamic arm's plant through ``AddMultibodyPlant``); their defaults and their checks.

Drake checks these values only when it applies them, and some it does not refuse but
aborts the process on (a negative ``time_step`` or ``stiction_tolerance``) or hangs on
(a negative ``accuracy``); so every field is checked here first, one ValueError line
each. The names Drake accepts are listed here (tests/test_scenario.py checks Drake takes
each one and refuses another). Data structs only: nothing here builds a system.
"""

import math

from drake_duallqr._interrupt import deferred

# pydrake's first import initialises it; a Ctrl-C inside that aborts with pydrake's own
# 40-line message, so the signal is held until the import is done (then it interrupts).
with deferred():
    from pydrake.multibody.plant import MultibodyPlantConfig
    from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from drake_duallqr.limits import MIN_PLANT_TIME_STEP_S
from drake_duallqr.protocol import GRASP_CONTROL_RATE_HZ
from drake_duallqr.scenario.variants import _check, _positive

__all__ = [
    "CONTACT_MODELS",
    "DISCRETE_CONTACT_APPROXIMATIONS",
    "CONTACT_SURFACE_REPRESENTATIONS",
    "default_plant_config",
    "check_simulator_config",
    "check_plant_config",
    "plant_steps_per_control",
    "same_config",
]

#: MultibodyPlantConfig's string fields: the values Drake 1.51 accepts.
CONTACT_MODELS = ("point", "hydroelastic", "hydroelastic_with_fallback")
DISCRETE_CONTACT_APPROXIMATIONS = ("lagged", "sap", "similar", "tamsi", "")  # "": Drake's default
CONTACT_SURFACE_REPRESENTATIONS = ("polygon", "triangle")


def default_plant_config() -> MultibodyPlantConfig:
    """The dynamic arm's plant (:mod:`drake_duallqr.scenes.grasp`'s decisions): discrete
    at ten steps per grasp control period (1/1200 s), point contact, SAP's ``lagged``
    approximation; Drake's defaults otherwise."""
    return MultibodyPlantConfig(
        time_step=1.0 / (10 * GRASP_CONTROL_RATE_HZ), contact_model="point", discrete_contact_approximation="lagged"
    )


def _one_of(name: str, value: str, known) -> None:
    names = ", ".join(k or "''" for k in known)
    _check(value in known, f"unknown {name} '{value}' (expected one of {names})")


def _non_negative(name: str, value: float, note: str = "") -> None:
    _check(math.isfinite(value) and value >= 0.0, f"{name} must be >= 0{note}, got {value}")


def check_simulator_config(c) -> None:
    """Refuse, in one line, a SimulatorConfig the stations cannot run."""
    _check(isinstance(c, SimulatorConfig), f"simulator_config must be a SimulatorConfig, got {c!r}")
    _one_of("simulator_config.integration_scheme", c.integration_scheme, GetIntegrationSchemes())
    _positive("simulator_config.max_step_size", c.max_step_size)
    _positive("simulator_config.accuracy", c.accuracy)
    _non_negative("simulator_config.target_realtime_rate", c.target_realtime_rate, " (0: as fast as possible)")
    _check(
        c.start_time == 0.0, f"simulator_config.start_time must be 0 (every run starts at t = 0), got {c.start_time}"
    )


def check_plant_config(c) -> None:
    """Refuse, in one line, a MultibodyPlantConfig Drake would refuse, abort on, or that
    is not a discrete plant (the dynamic arm's loop is all discrete)."""
    _check(isinstance(c, MultibodyPlantConfig), f"plant_config must be a MultibodyPlantConfig, got {c!r}")
    _check(
        math.isfinite(c.time_step) and c.time_step >= MIN_PLANT_TIME_STEP_S,
        f"plant_config.time_step must be at least {MIN_PLANT_TIME_STEP_S:g} s (a discrete plant; limits), got {c.time_step:g}",
    )
    _one_of("plant_config.contact_model", c.contact_model, CONTACT_MODELS)
    _one_of(
        "plant_config.discrete_contact_approximation", c.discrete_contact_approximation, DISCRETE_CONTACT_APPROXIMATIONS
    )
    _one_of(
        "plant_config.contact_surface_representation", c.contact_surface_representation, CONTACT_SURFACE_REPRESENTATIONS
    )
    _positive("plant_config.penetration_allowance", c.penetration_allowance)
    _positive("plant_config.stiction_tolerance", c.stiction_tolerance)
    _non_negative("plant_config.sap_near_rigid_threshold", c.sap_near_rigid_threshold)


def plant_steps_per_control(time_step: float, control_rate_hz: float) -> int:
    """The plant steps in one control period: the dynamic arm needs every control instant
    to be a plant step, so ``1 / (control_rate_hz * time_step)`` must be a whole number;
    else a one-line ValueError."""
    ratio = 1.0 / (control_rate_hz * time_step)
    n = round(ratio)
    _check(
        n >= 1 and abs(ratio - n) <= 1e-9 * n,
        f"plant_config.time_step must divide the control period 1/{control_rate_hz:g} s into a whole number "
        f"of plant steps, got {time_step:g} s ({ratio:.6g} steps)",
    )
    return n


def same_config(a, b) -> bool:
    """Equal values, field by field: pydrake's config structs compare by identity."""
    fields = getattr(type(a), "__fields__", None)
    if fields is None or type(a) is not type(b):
        return a == b
    return all(getattr(a, f.name) == getattr(b, f.name) for f in fields)
