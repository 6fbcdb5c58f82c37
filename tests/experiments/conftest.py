"""Synthetic sweep results with known answers, shared by the results and report tests.

``synthetic_results()`` builds a small table in the sweep's schema: 7 oscillation groups
x 3 methods x 5 rhos x goals, with mean accuracy 0.95 up to a per-(method, group)
threshold rho and 0.80 above it (0.70 where a group is never reached). Its known
selections: rule 'paper' dual 0.0 (high orientation decides), inf 0.0 (high position),
single -0.3 (medium orientation); rule 'hardest_group' single 0.3 (high position).
"""

import numpy as np
import pandas as pd
import pytest

from drake_duallqr.protocol import CONTROLLERS

RHOS = (-0.6, -0.3, 0.0, 0.3, 0.6)
GROUP_AXES = {"position": ("x", "y", "z"), "orientation": ("roll", "pitch", "yaw")}
# Accuracy thresholds: mean accuracy 0.95 for rho <= threshold, 0.80 above; None = never
# reaches (0.70); groups not named have threshold 0.6 (every rho reaches).
THRESHOLDS = {
    "dual": {"high, orientation": 0.0},
    "inf": {"high, position": 0.0, "low, orientation": None, "medium, orientation": None, "high, orientation": None},
    "single": {"high, orientation": None, "high, position": 0.3, "medium, orientation": -0.3},
}
TRANSLATION_BASE = {"dual": 0.60, "inf": 0.64, "single": 0.75}
LEVEL_INDEX = {"none": 0, "low": 1, "medium": 2, "high": 3}


def exact_sample(mean, sd, n, seed=0):
    """n values with exactly the given sample mean and sd (ddof=1)."""
    z = np.random.default_rng(seed).standard_normal(n)
    z = (z - z.mean()) / z.std(ddof=1)
    return mean + sd * z


def group_runs():
    """(oscillation group, axis, amplitude_level) of the full design, 19 combinations."""
    out = [("none", "none", "none")]
    for level in ("low", "medium", "high"):
        for kind, axes in GROUP_AXES.items():
            out += [(f"{level}, {kind}", a, level) for a in axes]
    return out


def synthetic_accuracy(method, group, rho):
    thr = THRESHOLDS[method].get(group, 0.6)
    if thr is None:
        return 0.70
    return 0.95 if rho <= thr + 1e-9 else 0.80


def synthetic_results(goals=("central", "x+"), seed=1):
    """A small results table in the sweep's schema (7 groups x 3 methods x 5 rho x goals)."""
    rng = np.random.default_rng(seed)
    rows = []
    for method in CONTROLLERS:
        for rho in RHOS:
            for group, axis, level in group_runs():
                for gi, goal in enumerate(goals):
                    lvl = LEVEL_INDEX[level]
                    grow = (0.25 if method == "single" else 0.12) * lvl if "position" in group else 0.02 * lvl
                    sign = 1 if gi % 2 == 0 else -1  # symmetric noise keeps the accuracy means exact
                    rows.append(
                        {
                            "run_id": f"{method}-{rho:g}-{axis}-{level}-{goal}",
                            "controller": method,
                            "rho": rho,
                            "axis": axis,
                            "amplitude_level": level,
                            "amplitude": 0.05 * lvl,
                            "goal": goal,
                            "preset": "paper",
                            "seed": 0,
                            "accuracy": synthetic_accuracy(method, group, rho) + sign * 0.01,
                            "n_final": 20,
                            "translation_m": TRANSLATION_BASE[method] + grow - 0.05 * rho + rng.normal(0, 0.01),
                            "rotation_rad": 3.4 + 0.5 * lvl - 0.1 * rho + rng.normal(0, 0.02),
                            "translation_chord_m": np.nan,
                            "rotation_chord": 1.7 + 0.25 * lvl - 0.05 * rho + rng.normal(0, 0.01),
                            "success": None,
                            "time_to_grasp_s": 20.0,
                            "ik_error_max_m": 0.0,
                            "status": "ok",
                            "wall_time_s": 1.0,
                        }
                    )
    df = pd.DataFrame(rows)
    df["translation_chord_m"] = df["translation_m"]
    return df


@pytest.fixture
def synthetic():
    """:func:`synthetic_results` (call it: ``synthetic(goals=..., seed=...)``)."""
    return synthetic_results


@pytest.fixture
def sample():
    """:func:`exact_sample` (call it: ``sample(mean, sd, n, seed)``)."""
    return exact_sample


@pytest.fixture
def results_dir(tmp_path):
    """The synthetic results written as a sweep directory: two parts and a manifest."""
    df = synthetic_results()
    d = tmp_path / "results"
    d.mkdir()
    df.iloc[:300].to_parquet(d / "part-0.parquet", index=False)
    df.iloc[300:].to_parquet(d / "part-1.parquet", index=False)
    (d / "_sweep.json").write_text("{}")
    return d
