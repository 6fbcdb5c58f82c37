"""The attribution's summary: per variant, what it does to the paper's ranking.

Definitions (usable runs only: status not ``error``/``nan``, finite accuracy;
``ik_stuck`` runs stay in, as in Table 1). Accuracies are means over runs, pooling goals
and the oscillation levels named:

* ``gap_position`` / ``gap_orientation``: DualLQR's mean accuracy minus InfLQR's over the
  position axes x, y, z / the orientation axes roll, pitch, yaw, all three levels;
  ``gap_roll``, ``gap_pitch``, ``gap_yaw`` per axis; ``gap_orientation_high`` at high
  amplitude only (the paper's headline comparison, 0.88 against 0.55);
* ``dual_pitch``: DualLQR's accuracy under pitch oscillation, all levels;
* ``ik_stuck_C``: the fraction of controller C's usable runs flagged ``ik_stuck``;
* ``d_X``: the variant's ``X`` minus its base's (``paper`` for ``paper + S``,
  ``authors`` for ``authors - S``).

The published row takes the same gaps from the paper's Table 1 (group means, equal
weights per level; per-axis values were not published).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from drake_duallqr.protocol import CONTROLLERS, ORIENTATION_AXES, OSCILLATION_LEVELS, POSITION_AXES

__all__ = ["GAPS", "METRICS", "summarise", "published_gaps", "attribution_markdown", "em_seed_markdown"]

#: name -> (axes, levels) of each Dual - Inf gap.
GAPS = {
    "gap_position": (POSITION_AXES, OSCILLATION_LEVELS),
    "gap_orientation": (ORIENTATION_AXES, OSCILLATION_LEVELS),
    **{f"gap_{a}": ((a,), OSCILLATION_LEVELS) for a in ORIENTATION_AXES},
    "gap_orientation_high": (ORIENTATION_AXES, ("high",)),
}
#: Every summary metric, in the table's order.
METRICS = list(GAPS) + ["dual_pitch"] + [f"ik_stuck_{c}" for c in CONTROLLERS]


def _usable(df: pd.DataFrame) -> pd.DataFrame:
    from drake_duallqr.experiments.results import EXCLUDED_STATUSES

    acc = pd.to_numeric(df["accuracy"], errors="coerce")
    return df[~df["status"].isin(EXCLUDED_STATUSES) & np.isfinite(acc)]


def _mean_accuracy(df: pd.DataFrame, controller: str, axes, levels) -> float:
    sel = df[(df["controller"] == controller) & df["axis"].isin(list(axes)) & df["amplitude_level"].isin(list(levels))]
    return float(sel["accuracy"].mean()) if len(sel) else math.nan


def _metrics(runs: pd.DataFrame) -> dict:
    u = _usable(runs)
    out = {
        name: _mean_accuracy(u, "dual", axes, lv) - _mean_accuracy(u, "inf", axes, lv)
        for name, (axes, lv) in GAPS.items()
    }
    out["dual_pitch"] = _mean_accuracy(u, "dual", ("pitch",), OSCILLATION_LEVELS)
    for c in CONTROLLERS:
        uc = u[u["controller"] == c]
        out[f"ik_stuck_{c}"] = float((uc["status"] == "ik_stuck").mean()) if len(uc) else math.nan
    out["n_runs"], out["n_usable"] = int(len(runs)), int(len(u))
    return out


def summarise(runs: pd.DataFrame, variant_list) -> pd.DataFrame:
    """One row per variant (:class:`~drake_duallqr.experiments.attribution_variants.Variant`, in
    order): ``variant, base, switch``, :data:`METRICS`, ``n_runs, n_usable`` and ``d_X``
    for every metric. A variant that ran only some controllers borrows the others'
    runs from its base."""
    rows = []
    for v in variant_list:
        own = runs[runs["variant"] == v.name]
        borrowed = runs[(runs["variant"] == v.base) & ~runs["controller"].isin(list(v.controllers))]
        rows.append({"variant": v.name, "base": v.base, "switch": v.switch, **_metrics(pd.concat([own, borrowed]))})
    out = pd.DataFrame(rows)
    base = out.set_index("variant")
    for m in METRICS:
        out[f"d_{m}"] = [
            r[m] - base.loc[r["base"], m] if r["base"] in base.index else math.nan for _, r in out.iterrows()
        ]
    return out


def published_gaps() -> dict:
    """The gaps of :data:`GAPS` that the paper's Table 1 gives (per-axis ones: NaN)."""
    from drake_duallqr.experiments.paper_results import paper_table1

    t = paper_table1()
    acc = t[t["metric"] == "accuracy"].set_index(["oscillation", "controller"])["mean"]

    def gap(kind, levels):
        return float(np.mean([acc[(f"{lv}, {kind}", "dual")] - acc[(f"{lv}, {kind}", "inf")] for lv in levels]))

    out = {name: math.nan for name in GAPS}
    out["gap_position"] = gap("position", OSCILLATION_LEVELS)
    out["gap_orientation"] = gap("orientation", OSCILLATION_LEVELS)
    out["gap_orientation_high"] = gap("orientation", ("high",))
    return out


def _cell(v: float, d: float = math.nan, pct: bool = False, signed: bool = True) -> str:
    if v != v:
        return "--"
    text = f"{100 * v:.1f} %" if pct else (f"{v:+.3f}" if signed else f"{v:.3f}")
    if d == d:
        text += f" ({100 * d:+.1f})" if pct else f" ({d:+.3f})"
    return text


def attribution_markdown(summary: pd.DataFrame) -> str:
    """Markdown: the two named sets, then each switch on top of ``paper`` and removed from
    ``authors``, each value with its change against the base in brackets."""
    head = [
        "variant",
        "Dual - Inf, position",
        "Dual - Inf, orientation",
        "roll",
        "pitch",
        "yaw",
        "orientation, high",
        "DualLQR pitch accuracy",
        "ik_stuck DualLQR",
        "InfLQR",
        "Single LQR",
    ]
    lines = ["| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 1)]
    pub = published_gaps()
    lines.append("| published (Table 1) | " + " | ".join(_cell(pub[g]) for g in GAPS) + " | -- | -- | -- | -- |")
    for _, r in summary.iterrows():
        named = r["switch"] == ""
        cells = [_cell(r[m], math.nan if named else r[f"d_{m}"]) for m in GAPS]
        cells.append(_cell(r["dual_pitch"], math.nan if named else r["d_dual_pitch"], signed=False))
        cells += [_cell(r[f"ik_stuck_{c}"], math.nan if named else r[f"d_ik_stuck_{c}"], pct=True) for c in CONTROLLERS]
        name = f"**{r['variant']}**" if named else r["variant"]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    n = summary["n_runs"]
    lines += [
        "",
        "Accuracy gaps: DualLQR minus InfLQR, mean over the usable runs of the axes named, all three levels unless "
        "'high'; in brackets the change against the variant's base (paper for 'paper + ...', authors for 'authors - ...'; "
        "ik_stuck in percentage points).",
        f"Runs per variant: {int(n.min())}"
        + ("" if n.min() == n.max() else f"..{int(n.max())}")
        + f"; usable {int(summary['n_usable'].min())}..{int(summary['n_usable'].max())}.",
    ]
    return "\n".join(lines) + "\n"


def em_seed_markdown(summaries: pd.DataFrame) -> str:
    """Markdown: each variant's gaps per EM seed (``summaries``: :func:`summarise` rows
    with a column ``em_seed``), then its mean, sd and range over the seeds."""
    head = [
        "variant",
        "EM seed",
        "Dual - Inf, position",
        "Dual - Inf, orientation",
        "roll",
        "pitch",
        "yaw",
        "orientation, high",
        "DualLQR pitch accuracy",
        "ik_stuck Single LQR",
    ]
    cols = list(GAPS) + ["dual_pitch", "ik_stuck_single"]
    lines = ["| " + " | ".join(head) + " |", "|---|---:|" + "---:|" * (len(head) - 2)]

    def fmt(m, v):
        return _cell(v, pct=m.startswith("ik_stuck"), signed=m != "dual_pitch")

    def spread(m, v):  # ik_stuck rates: mean and range only
        sd = "" if m.startswith("ik_stuck") else f" ± {v.std(ddof=1):.3f}"
        return f"{fmt(m, v.mean())}{sd} [{fmt(m, v.min())}, {fmt(m, v.max())}]"

    for name, g in summaries.groupby("variant", sort=False):
        for _, r in g.sort_values("em_seed").iterrows():
            lines.append(f"| {name} | {int(r['em_seed'])} | " + " | ".join(fmt(m, r[m]) for m in cols) + " |")
        if len(g) > 1:
            lines.append(
                f"| **{name}, over {len(g)} seeds** | mean ± sd [min, max] | "
                + " | ".join(spread(m, g[m]) for m in cols)
                + " |"
            )
    lines += [
        "",
        "Accuracy gaps: DualLQR minus InfLQR, as in attribution.md; every model retrained at the EM seed "
        "(seed 0 is the shipped models'); the demonstrations and every run setting the same.",
    ]
    return "\n".join(lines) + "\n"
