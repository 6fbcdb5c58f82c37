"""The sweep's design: the factorial (:class:`SweepSpec` and its presets), the run ids and
the plan of chunks.

A run id (:func:`run_id`) keys a run in a results directory: a resumed sweep skips every
id already on disk, so its text must never change (:func:`rho_text`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

from drake_duallqr.conventions import PAPER, Conventions
from drake_duallqr.limits import MAX_GRID_VALUES
from drake_duallqr.protocol import CONTROLLERS, GOAL_NAMES, GOALS, OSCILLATION_AXES, OSCILLATION_LEVELS, RHOS

__all__ = [
    "SweepSpec",
    "SWEEP_PRESETS",
    "sweep_spec",
    "rho_text",
    "run_id",
    "conventions_key",
    "plan_runs",
]


@dataclass(frozen=True)
class SweepSpec:
    """A factorial design: controllers x rho x (none + axes x amplitudes) x goals."""

    preset: str = "paper"
    controllers: tuple = CONTROLLERS
    rhos: tuple = RHOS
    axes: tuple = OSCILLATION_AXES
    amplitudes: tuple = OSCILLATION_LEVELS
    goals: tuple = GOAL_NAMES
    include_none: bool = True
    seed: int = 0
    # Beyond the paper's undamped single-axis sinusoid (defaults = the paper):
    decay_tau: float = math.inf  # s; exponential decay of the oscillation
    random_phase: bool = False  # a seeded random phase per run instead of 0
    axis2: str = "none"  # a second oscillation axis added to every run (two-axis motion)
    amplitude2: str = "none"  # its level
    model: str = ""  # model file; "" = the shipped model of the conventions' training switches
    conventions: Conventions = PAPER  # the paper's equations, the authors' code, or a mix

    def validate(self) -> SweepSpec:
        """Check every field (ValueError, one line naming the value) and return the spec
        with repeated list entries merged (first occurrence kept) and ``-0.0`` read as
        ``0.0``: a repeated value would otherwise plan the same runs twice."""
        lists = {name: _merged(getattr(self, name)) for name in ("controllers", "axes", "amplitudes", "goals")}
        try:
            lists["rhos"] = _merged(float(r) + 0.0 for r in self.rhos)
        except (TypeError, ValueError):
            raise ValueError(f"rho values must be numbers, got {list(self.rhos)}") from None
        for name, values in lists.items():
            if len(values) > MAX_GRID_VALUES:
                raise ValueError(
                    f"{len(values)} {name} values; a sweep takes at most {MAX_GRID_VALUES} (limits.MAX_GRID_VALUES)"
                )
        spec = dataclasses.replace(self, **lists) if any(lists[k] != tuple(getattr(self, k)) for k in lists) else self
        spec._check()
        return spec

    def _check(self) -> None:
        bad = [c for c in self.controllers if c not in CONTROLLERS]
        if bad or not self.controllers:
            raise ValueError(f"unknown controllers {bad} (expected some of {', '.join(CONTROLLERS)})")
        bad = [a for a in self.axes if a not in OSCILLATION_AXES]
        if bad:
            raise ValueError(f"unknown axes {bad} (expected some of {', '.join(OSCILLATION_AXES)})")
        bad = [a for a in self.amplitudes if a not in OSCILLATION_LEVELS]
        if bad:
            raise ValueError(f"unknown amplitudes {bad} (expected some of {', '.join(OSCILLATION_LEVELS)})")
        bad = [g for g in self.goals if g not in GOALS]
        if bad or not self.goals:
            raise ValueError(f"unknown goals {bad} (expected some of {', '.join(GOALS)})")
        bad = [r for r in self.rhos if not (math.isfinite(r) and -10 <= r <= 10)]
        if bad or not self.rhos:
            raise ValueError(f"rho values must be finite in [-10, 10], got {list(self.rhos)}")
        if self.axis2 != "none" and (self.axis2 not in OSCILLATION_AXES or self.amplitude2 not in OSCILLATION_LEVELS):
            raise ValueError(
                f"axis2/amplitude2 must be one of {', '.join(OSCILLATION_AXES)} / {', '.join(OSCILLATION_LEVELS)}, got {self.axis2}/{self.amplitude2}"
            )
        if not self.decay_tau > 0:
            raise ValueError(f"decay_tau must be > 0 s (inf for none), got {self.decay_tau}")
        if self.preset not in ("paper",):
            raise ValueError(
                f"the sweep runs the paper preset (got '{self.preset}'); use duallqr grasp for the grasp preset"
            )
        if not isinstance(self.conventions, Conventions):
            raise ValueError(f"conventions must be a Conventions record, got {self.conventions!r}")
        if self.random_phase and self.conventions.validate().phase == "random":
            raise ValueError("random_phase and the random-phase convention both set the phase: choose one")

    def oscillations(self):
        out = [("none", "none")] if self.include_none else []
        return out + [(a, lvl) for a in self.axes for lvl in self.amplitudes]

    @property
    def n_runs(self) -> int:
        return len(self.controllers) * len(self.rhos) * len(self.oscillations()) * len(self.goals)


SWEEP_PRESETS = {
    "paper": SweepSpec(),
    # A representative subset for tests and first-time users: every controller, three
    # control costs, no / high position / high orientation oscillation, two goals.
    "quick": SweepSpec(rhos=(-1.5, 0.0, 1.5), axes=("x", "roll"), amplitudes=("high",), goals=("central", "y+")),
}


def sweep_spec(name: str = "paper", **overrides) -> SweepSpec:
    if name not in SWEEP_PRESETS:
        raise ValueError(f"unknown sweep preset '{name}' (expected {', '.join(SWEEP_PRESETS)})")
    return dataclasses.replace(SWEEP_PRESETS[name], **{k: v for k, v in overrides.items() if v is not None}).validate()


def _merged(values) -> tuple:
    """``values`` with repeats removed, first occurrence kept, in order."""
    return tuple(dict.fromkeys(values))


def rho_text(rho: float) -> str:
    """``rho`` in a run id: ``+0.30`` where two decimals say it exactly (every grid of the
    paper, so older result directories resume), else the shortest text that reads back as
    the same float (``+0.001``, ``+1e-07``). Reading the text back gives ``rho`` in both
    cases, so different values never share an id; ``-0.0`` is ``0.0``."""
    rho = float(rho) + 0.0
    short = f"{rho:+.2f}"
    return short if float(short) == rho else f"{rho:+}"


def run_id(preset: str, controller: str, rho: float, axis: str, level: str, goal: str, conventions: str = "") -> str:
    """``preset|controller|rho|axis|level|goal``, then ``|KEY`` for conventions other than
    the paper's (:attr:`~drake_duallqr.conventions.Conventions.key` of what the runs really
    use), so results of two conventions never share an id. Injective over every accepted
    parameter value: the names come from fixed sets without ``|``, rho as :func:`rho_text`."""
    base = f"{preset}|{controller}|{rho_text(rho)}|{axis}|{level}|{goal}"
    return f"{base}|{conventions}" if conventions else base


@functools.lru_cache(maxsize=16)
def conventions_key(spec: SweepSpec) -> str:
    """The key of the conventions the sweep's runs use: the spec's run-time switches and
    its model's training ones (the model is loaded, and one of another frame transform
    refused, here in the parent)."""
    from drake_duallqr.conventions import shipped_model_path
    from drake_duallqr.learning.tpgmm import load_model

    c = spec.conventions
    path = spec.model or shipped_model_path(c)
    model = load_model(path)
    c.check_model(model, f"model {path}")
    return c.effective(model).key


def plan_runs(spec: SweepSpec):
    """Chunks of runs sharing one Diagram: [((controller, rho), [(axis, level, goal), ...])].

    One chunk per (controller, rho, goal): a worker keeps its Rig for a (controller,
    rho) and reuses it for the next chunk with the same key."""
    chunks = []
    for c in spec.controllers:
        for rho in spec.rhos:
            for g in spec.goals:
                chunks.append(((c, float(rho)), [(a, lvl, g) for a, lvl in spec.oscillations()]))
    return chunks
