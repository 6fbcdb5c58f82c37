"""One run's result: its 30 Hz log, metrics and status (what a Station returns).

Pure data over numpy (pandas only for :meth:`RunResult.samples`); every experiment builds
its rows with :meth:`RunResult.to_row`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from drake_duallqr.scenario import Run, Scenario

__all__ = ["RunResult"]


@dataclass
class RunResult:
    """One run: its samples (30 Hz log), metrics and status."""

    scenario: Scenario
    run: Run
    t: np.ndarray
    x_WE: np.ndarray
    x_WT: np.ndarray
    x_WT_measured: np.ndarray
    x_WE_desired: np.ndarray
    u_W: np.ndarray
    x_TE: np.ndarray
    metrics: dict
    status: str
    wall_time_s: float
    pressure: np.ndarray | None = None
    grasped: np.ndarray | None = None
    reference: dict = field(default_factory=dict)  # GMR means in the world per frame, if logged
    conventions: str = "paper"  # label of the conventions the run really used (its model's training ones)
    phase: float | None = None  # the oscillation's phase at t = 0 (None: the run's own)

    def summary(self) -> dict:
        s = self.scenario
        r = self.run
        return {
            "controller": s.controller,
            "rho": s.rho,
            "preset": s.preset,
            "axis": r.axis,
            "amplitude": r.amplitude if isinstance(r.amplitude, str) else float(r.amplitude),
            "goal": r.goal if isinstance(r.goal, str) else ",".join(f"{v:g}" for v in r.goal),
            "axis2": r.axis2,
            "amplitude2": r.amplitude2 if isinstance(r.amplitude2, str) else float(r.amplitude2),
            "phase": r.phase if self.phase is None else self.phase,
            "decay_tau": r.decay_tau,
            "conventions": self.conventions,
            **self.metrics,
            "status": self.status,
            "wall_time_s": self.wall_time_s,
        }

    def to_row(self, **keys) -> dict:
        """One flat results row: ``keys`` (what identifies the run in its experiment,
        e.g. ``run_id``, ``rho``, ``trial``), then every metric, ``status``, an empty
        ``message`` and ``wall_time_s``. Every experiment builds its rows here; the
        sweep's ``RESULT_COLUMNS`` are a selection of these columns."""
        own = {**self.metrics, "status": self.status, "message": "", "wall_time_s": self.wall_time_s}
        clash = sorted(set(keys) & set(own))
        if clash:
            raise ValueError(f"row keys {clash} would overwrite the run's own columns")
        return {**keys, **own}

    def samples(self):
        """The log as a tidy pandas DataFrame (one row per 30 Hz sample)."""
        import pandas as pd

        cols = {"t": self.t}
        for name, arr in (
            ("ee", self.x_WE),
            ("target", self.x_WT),
            ("target_measured", self.x_WT_measured),
            ("ee_desired", self.x_WE_desired),
            ("ee_in_target", self.x_TE),
            ("u", self.u_W),
        ):
            for i, c in enumerate(("x", "y", "z", "roll", "pitch", "yaw")):
                cols[f"{name}_{c}"] = arr[:, i]
        if self.pressure is not None:
            cols["pressure_bar"] = self.pressure
            cols["grasped"] = self.grasped
        return pd.DataFrame(cols)
