"""The sensitivity's cells: the shipped demonstrations' generator with three statistics
changed, and what a cell's model does with pitch at the end of the task.

Each *cell* is the shipped set's generator (same seed, so the same random draws) with:

* ``dwell``: each demonstration's last sample repeated until it fills that fraction of
  the (lengthened) task (:func:`with_dwell`). The authors DTW-aligned their
  demonstrations and kept every 20th row, so a pause before the suction closed becomes
  repeated end samples.
* ``start_scale``: :data:`~drake_duallqr.learning.synthetic.START_SPREAD` (the start pose's
  half-ranges in the world) times this factor.
* ``goal_pitch``: the goal's pitch half-range in the start frame (shipped +-0.02 rad,
  "minimal variation along the pitch axis").

The training and the runs: :mod:`~drake_duallqr.experiments.sensitivity`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "DWELLS",
    "START_SCALES",
    "GOAL_PITCH_SPREADS",
    "LATE_FROM",
    "Cell",
    "SEED_CHECK",
    "grid",
    "with_dwell",
    "pitch_at_end",
]

DWELLS = (0.0, 0.05, 0.10, 0.15)
START_SCALES = (0.5, 1.0, 2.0)
GOAL_PITCH_SPREADS = (0.02, 0.05, 0.10, 0.20)
PITCH = 4  # index of pitch in a pose vector
#: Start of "late in the task" (percent): the demonstrations' final approach begins at
#: about 70-80 % (the pre-grasp submovement ends at 68-80 %).
LATE_FROM = 70.0


@dataclass(frozen=True)
class Cell:
    """One set of demonstration statistics (module docstring); the defaults are the shipped set's."""

    dwell: float = 0.0
    start_scale: float = 1.0
    goal_pitch: float = 0.02
    seed: int = 0  # the generator's seed

    @property
    def name(self) -> str:
        return f"dwell{100 * self.dwell:02.0f}_start{self.start_scale:g}_pitch{self.goal_pitch:g}" + (
            f"_seed{self.seed}" if self.seed else ""
        )

    def demonstrations(self, n_demos: int = 40) -> pd.DataFrame:
        """The generator's table for this cell (the shipped set at the defaults)."""
        from drake_duallqr.learning.synthetic import GOAL_SPREAD, START_SPREAD, generate_demonstrations

        if not (self.start_scale >= 0 and self.goal_pitch >= 0):
            raise ValueError(f"start_scale and goal_pitch must be >= 0, got {self.start_scale}, {self.goal_pitch}")
        goal = GOAL_SPREAD.copy()
        goal[PITCH] = self.goal_pitch
        return with_dwell(
            generate_demonstrations(n_demos, self.seed, start_spread=START_SPREAD * self.start_scale, goal_spread=goal),
            self.dwell,
        )


#: The shipped cell and, along each way the seed-0 grid found to make claim (a) hold, the
#: first cell that does; rerun with two more generator seeds (the statistic ranges
#: 0.816-0.914 over seeds 0-9 for the shipped settings: docs/demonstrations.md).
SEED_CHECK = ((Cell(), Cell(0.0, 1.0, 0.2), Cell(0.05, 1.0, 0.1), Cell(0.10, 1.0, 0.05), Cell(0.10, 2.0, 0.02)), (1, 2))


def grid(dwells=DWELLS, start_scales=START_SCALES, goal_pitches=GOAL_PITCH_SPREADS, seed_check=SEED_CHECK) -> list:
    """The full factorial of :class:`Cell` s (seed 0, dwell slowest), then the cells of
    ``seed_check`` (``(cells, seeds)``) again with each of those generator seeds."""
    cells = [Cell(float(d), float(s), float(p)) for d in dwells for s in start_scales for p in goal_pitches]
    check, seeds = seed_check
    return cells + [Cell(c.dwell, c.start_scale, c.goal_pitch, int(k)) for k in seeds for c in check]


def with_dwell(df: pd.DataFrame, fraction: float) -> pd.DataFrame:
    """Each demonstration with its last sample repeated, at its median sample interval,
    until the repeats fill ``fraction`` of its lengthened duration: after time
    normalisation the last ``fraction`` of the task sits at the grasp pose.
    ``fraction`` 0 returns ``df`` itself."""
    import numpy as np
    import pandas as pd

    if not 0.0 <= fraction < 1.0:
        raise ValueError(f"dwell must be a fraction of the task in [0, 1), got {fraction!r}")
    if fraction == 0.0:
        return df
    parts = []
    for _, g in df.groupby("demo", sort=False):
        t = g["t"].to_numpy()
        dt = float(np.median(np.diff(t)))
        n = int(round(fraction / (1.0 - fraction) * (t[-1] - t[0]) / dt))
        tail = g.iloc[[-1] * n].assign(t=t[-1] + dt * np.arange(1, n + 1))
        parts += [g, tail]
    return pd.concat(parts, ignore_index=True)


def pitch_at_end(model, late_from: float = LATE_FROM) -> dict:
    """Pitch at the model's last step (t = 100 %) in the start frame (0) and the end
    frame (1): GMR standard deviations, and the start frame's share of DualLQR's pitch
    weight ``D = diag(inverse(Sigma))`` (the angle block is not rotated between frames,
    so the share is the same in the world); also that share averaged over the model
    steps from ``late_from`` percent on, where the final approach lies."""
    import numpy as np

    t = model.time_axis[model.time_axis >= late_from]
    sigma = [model.frame_trajectory(j, t=t)[1] for j in (0, 1)]
    d = [np.linalg.inv(s)[:, PITCH, PITCH] for s in sigma]
    share = d[0] / (d[0] + d[1])
    return {
        "pitch_sd_start": float(np.sqrt(sigma[0][-1, PITCH, PITCH])),
        "pitch_sd_end": float(np.sqrt(sigma[1][-1, PITCH, PITCH])),
        "start_pitch_weight": float(share[-1]),
        "start_pitch_weight_late": float(share.mean()),
    }
