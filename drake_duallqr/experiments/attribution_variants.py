"""The attribution's variants: the sets of conventions it runs, and what each is.

The switches of :mod:`drake_duallqr.conventions` (one per place where
the authors' code departs from the paper's equations) are ablated one at a time, both
ways:

* ``paper + S``: the paper's conventions with switch ``S`` set to the authors' value;
* ``authors - S``: the authors' conventions with switch ``S`` set back to the paper's;

beside the two named sets themselves and the InfLQR compute delay, measured and as once
assumed (:data:`TIMING`; InfLQR only, DualLQR and Single LQR are taken from the base).
Every variant runs the design of Table 1 (:data:`OSCILLATIONS`; the runs:
:mod:`~drake_duallqr.experiments.attribution`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from drake_duallqr.protocol import CONTROLLERS, OSCILLATION_AXES, OSCILLATION_LEVELS

__all__ = ["Variant", "OSCILLATIONS", "TIMING", "ASSUMED_COMPUTE_DELAY_S", "variants", "variant_names"]

#: Every (axis, level) of Table 1: none, then the six axes at the three levels.
OSCILLATIONS = (("none", "none"),) + tuple((a, lvl) for a in OSCILLATION_AXES for lvl in OSCILLATION_LEVELS)
#: Timing variants (InfLQR only): the measured tick difference
#: (``ablation.MEASURED_COMPUTE_DELAY_S``) on each named set, and the 50 ms once assumed.
TIMING = ("InfLQR compute delay (measured)", "InfLQR compute delay (assumed before)")
#: The compute delay docs/reproduction.md once assumed (s); it now reaches the arm on time.
ASSUMED_COMPUTE_DELAY_S = 0.05


@dataclass(frozen=True)
class Variant:
    """One set of conventions to run, and what it is in the ablation.

    base : ``"paper"`` or ``"authors"``, the named set it departs from.
    switch : the switch changed (``""`` for a named set itself, or a timing variant's name).
    inf_overrides : scenario overrides for InfLQR only (the compute delay); a variant with
        some runs InfLQR alone and borrows the other controllers from its base.
    """

    name: str
    slug: str  # a file name for its results
    base: str
    switch: str
    conventions: object  # a drake_duallqr.conventions.Conventions
    inf_overrides: tuple = ()

    @property
    def controllers(self) -> tuple:
        return ("inf",) if self.inf_overrides else CONTROLLERS


def variants(timing: bool = True) -> list:
    """``paper``, ``authors``, then ``paper + S`` and ``authors - S`` for every switch
    ``S`` in the order of :data:`~drake_duallqr.conventions.SWITCHES`, then (``timing``)
    the measured InfLQR compute delay on each named set and the 50 ms once assumed on
    ``paper``."""
    from drake_duallqr.conventions import AUTHORS, PAPER, SWITCHES

    out = [Variant("paper", "paper", "paper", "", PAPER), Variant("authors", "authors", "authors", "", AUTHORS)]
    for s, (paper_value, authors_value) in SWITCHES.items():
        out.append(
            Variant(
                f"paper + {s}={authors_value}",
                f"paper+{s}",
                "paper",
                s,
                dataclasses.replace(PAPER, **{s: authors_value}),
            )
        )
        out.append(
            Variant(
                f"authors - {s} (={paper_value})",
                f"authors-{s}",
                "authors",
                s,
                dataclasses.replace(AUTHORS, **{s: paper_value}),
            )
        )
    if timing:
        from drake_duallqr.experiments.ablation import MEASURED_COMPUTE_DELAY_S

        for base, c in (("paper", PAPER), ("authors", AUTHORS)):
            name = f"{base} + InfLQR compute delay {1e3 * MEASURED_COMPUTE_DELAY_S:.2f} ms (measured)"
            out.append(
                Variant(
                    name, f"{base}+compute_delay", base, TIMING[0], c, (("compute_delay_s", MEASURED_COMPUTE_DELAY_S),)
                )
            )
        # The figure the old conclusion assumed, now reaching the arm at t_k + 50 ms.
        out.append(
            Variant(
                f"paper + InfLQR compute delay {1e3 * ASSUMED_COMPUTE_DELAY_S:.0f} ms (assumed before)",
                "paper+compute_delay_50ms",
                "paper",
                TIMING[1],
                PAPER,
                (("compute_delay_s", ASSUMED_COMPUTE_DELAY_S),),
            )
        )
    return out


def variant_names(timing: bool = True) -> list:
    return [v.name for v in variants(timing)]
