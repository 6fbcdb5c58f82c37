"""One run's result: its 30 Hz log, metrics and status (what a Rig returns).

Pure data over numpy (pandas only for :meth:`RunResult.samples`); every experiment builds
its rows with :meth:`RunResult.to_row`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from drake_duallqr.scenario import Run, Scenario
from drake_duallqr.ur5e import constants as U

__all__ = ["RunResult", "explain_status", "settled_samples", "STUCK_POSITION_M"]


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
    q: np.ndarray | None = None  # the arm's joints at the 30 Hz samples (n, 6), if logged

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


#: IK tracking error above which a run is reported as stuck (the arm did not follow), m.
STUCK_POSITION_M = 0.02
#: A joint this close to a limit, or this close to a singular configuration, is named
#: as the likely reason an arm fell behind its command (rad; rad/s as a fraction).
NEAR_LIMIT_RAD = 0.05
NEAR_SINGULAR = 0.1
NEAR_SPEED_LIMIT = 0.95


def settled_samples(t, control_rate_hz: float, log_rate_hz: float) -> np.ndarray:
    """The samples in the second half of each control period, where the IK has had time
    to converge on the command (every sample when commands stream faster than the log):
    where "did the arm follow?" is asked."""
    t = np.asarray(t, dtype=float)
    if control_rate_hz >= log_rate_hz:
        return np.ones(t.shape, dtype=bool)
    return np.mod(t * control_rate_hz + 1e-6, 1.0) >= 0.5 - 1e-6


def explain_status(result: RunResult) -> str:
    """One line saying why a run did not end ``ok``, from its log: for ``ik_stuck`` when
    and by how much the tool fell behind its command and what the arm was doing then (a
    joint at its position or speed limit, the wrist or the elbow near a singular
    configuration), and what to try; '' for ``ok``."""
    status = result.status
    if status == "ok":
        return ""
    if status == "nan":
        return "nan: the tool pose or the command became NaN (a diverging controller or a bad model); the log is kept"
    if status == "target_nan":
        held = int(result.metrics.get("held_steps", 0))
        return (
            f"target_nan: the target pose was not finite at {held} control steps; the arm held its last command there"
        )
    if status != "ik_stuck":
        return status
    s = result.scenario
    settled = settled_samples(result.t, s.control_rate_hz, s.log_rate_hz)
    err = np.where(settled, np.linalg.norm(result.x_WE_desired[:, :3] - result.x_WE[:, :3], axis=1), 0.0)
    behind = np.flatnonzero(err > STUCK_POSITION_M)
    i = int(behind[0]) if behind.size else int(np.nanargmax(err))
    worst = result.metrics.get("ik_error_max_m", float(np.nanmax(err)))
    line = (
        f"ik_stuck: the tool first fell more than {100 * STUCK_POSITION_M:.0f} cm behind its command at "
        f"t = {result.t[i]:.2f} s (at most {100 * worst:.1f} cm)"
    )
    why = _joint_reason(result.t, result.q, i) if result.q is not None else ""
    return (
        line
        + (f", {why}" if why else "")
        + "; try a larger rho (a gentler controller), another goal or a smaller amplitude"
    )


def _joint_reason(t, q, i) -> str:
    qi = q[i]
    names = [n.replace("_joint", "").replace("_", " ") for n in U.UR5E_JOINT_NAMES]
    near = [names[j] for j in range(6) if U.UR5E_POSITION_LIMIT - abs(qi[j]) < NEAR_LIMIT_RAD]
    if near:
        return f"{_listed(near)} at {'its' if len(near) == 1 else 'their'} position limit{'s' * (len(near) > 1)}"
    if 0 < i < len(t) - 1:
        speed = np.abs(q[i + 1] - q[i - 1]) / (t[i + 1] - t[i - 1])
        fast = [names[j] for j in range(6) if speed[j] >= NEAR_SPEED_LIMIT * U.UR5E_VELOCITY_LIMIT]
        if fast:
            limit = f"{'its' if len(fast) == 1 else 'their'} speed limit{'s' * (len(fast) > 1)}"
            return f"{_listed(fast)} at {limit} ({U.UR5E_VELOCITY_LIMIT:.2f} rad/s)"
    if abs(np.sin(qi[4])) < NEAR_SINGULAR:
        return f"the wrist near a singular configuration: wrist 2 at {qi[4]:.2f} rad"
    if abs(np.sin(qi[2])) < NEAR_SINGULAR:
        return f"the elbow nearly straight: elbow at {qi[2]:.2f} rad"
    return "no joint at a limit or near a singular configuration"


def _listed(names) -> str:
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
