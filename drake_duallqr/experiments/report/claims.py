"""The paper's qualitative claims (a) to (e), checked on our runs at the chosen rhos."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from drake_duallqr.experiments.paper_results import OSCILLATION_GROUPS
from drake_duallqr.experiments.report.selection import ACCURACY_EPS, at_rho, chosen_rhos
from drake_duallqr.protocol import CONTROLLERS, REQUIRED_ACCURACY

__all__ = ["check_claims"]


def _cell_means(df, chosen, column):
    """``{(group, method): mean}`` of one column at each method's chosen rho."""
    out = {}
    for m, rho in chosen_rhos(chosen).items():
        d = at_rho(df, m, rho)
        d = d[np.isfinite(d[column].to_numpy(dtype=float))]
        for g, v in d.groupby("oscillation")[column].mean().items():
            out[(g, m)] = float(v)
    return out


def _claim(claim, holds, evidence):
    return {"claim": claim, "holds": bool(holds), "evidence": evidence}


def check_claims(df, chosen, required=REQUIRED_ACCURACY):
    """Check the paper's qualitative claims on our runs.

    Parameters
    ----------
    df : usable runs.
    chosen : method -> rho (or :func:`~.selection.select_rho`'s result).
    required : required accuracy.

    Returns
    -------
    list of dict
        ``{"claim", "holds", "evidence"}`` for claims (a) to (e) of the report; a claim
        whose data are missing does not hold, and its evidence says what is missing.
    """
    rhos = chosen_rhos(chosen)
    acc = _cell_means(df, rhos, "accuracy")
    tr = _cell_means(df, rhos, "translation_m")
    groups = [g for g in OSCILLATION_GROUPS if any((g, m) in acc for m in rhos)]
    claims = []

    # (a) DualLQR reaches the requirement everywhere.
    name = f"(a) DualLQR reaches {required:g} mean accuracy in every oscillation group at its chosen rho"
    if "dual" not in rhos or len(groups) < len(OSCILLATION_GROUPS):
        claims.append(_claim(name, False, f"needs DualLQR runs in all 7 groups; have {len(groups)} groups"))
    else:
        vals = {g: acc.get((g, "dual"), math.nan) for g in groups}
        low = [f"{g} {v:.3f}" for g, v in vals.items() if not v >= required - ACCURACY_EPS]
        claims.append(
            _claim(
                name,
                not low,
                f"rho {rhos['dual']:g}; lowest {min(vals.values()):.3f} under "
                f"{min(vals, key=vals.get)}" + (f"; below: {', '.join(low)}" if low else ""),
            )
        )

    # (b) DualLQR travels least.
    name = "(b) DualLQR has the lowest mean translation in every oscillation group (each method at its chosen rho)"
    if not set(CONTROLLERS) <= set(rhos):
        claims.append(_claim(name, False, "needs all three methods"))
    else:
        worse = []
        for g in groups:
            others = {m: tr.get((g, m), math.nan) for m in ("inf", "single")}
            d = tr.get((g, "dual"), math.nan)
            if not all(d <= v for v in others.values()):
                worse.append(f"{g}: dual {d:.3f} vs " + ", ".join(f"{m} {v:.3f}" for m, v in others.items()))
        holds = not worse and len(groups) == len(OSCILLATION_GROUPS)
        claims.append(
            _claim(
                name,
                holds,
                "; ".join(worse)
                if worse
                else f"dual lowest in all {len(groups)} groups present"
                + ("" if len(groups) == len(OSCILLATION_GROUPS) else " (needs all 7)"),
            )
        )

    # (c) Single LQR's translation grows most with position oscillation.
    name = "(c) Single LQR's translation grows most from no oscillation to high position oscillation"
    inc = {m: tr.get(("high, position", m), math.nan) - tr.get(("none", m), math.nan) for m in rhos}
    if not set(CONTROLLERS) <= set(rhos) or any(math.isnan(v) for v in inc.values()):
        claims.append(_claim(name, False, "needs none and high-position runs of all three methods"))
    else:
        top = max(inc, key=inc.get)
        claims.append(
            _claim(name, top == "single", "increase (m): " + ", ".join(f"{m} {v:+.3f}" for m, v in inc.items()))
        )

    # (d) InfLQR loses accuracy under orientation oscillation.
    name = (
        f"(d) InfLQR loses accuracy under high orientation oscillation: more than DualLQR does, "
        f"and ends below {required:g}"
    )
    drop = {m: acc.get(("none", m), math.nan) - acc.get(("high, orientation", m), math.nan) for m in ("inf", "dual")}
    inf_ho = acc.get(("high, orientation", "inf"), math.nan)
    if any(math.isnan(v) for v in drop.values()):
        claims.append(_claim(name, False, "needs none and high-orientation runs of InfLQR and DualLQR"))
    else:
        holds = drop["inf"] > drop["dual"] and inf_ho < required
        claims.append(
            _claim(name, holds, f"drop InfLQR {drop['inf']:+.3f} (to {inf_ho:.3f}), DualLQR {drop['dual']:+.3f}")
        )

    # (e) rho trades accuracy for distance, under oscillation.
    name = (
        "(e) under oscillation, translation decreases with rho and accuracy at the highest rho is below "
        "that at the lowest, for every method"
    )
    osc = df[df["oscillation"] != "none"]
    parts, holds = [], bool(len(rhos))
    for m in rhos:
        per = osc[osc["controller"] == m].groupby("rho")[["translation_m", "accuracy"]].mean().sort_index()
        if len(per) < 2:
            parts.append(f"{m}: needs at least 2 rho values")
            holds = False
            continue
        t, a = per["translation_m"], per["accuracy"]
        r = float(stats.spearmanr(per.index, t).statistic) if len(per) > 2 else -1.0 * np.sign(t.iloc[0] - t.iloc[-1])
        ok = t.iloc[-1] < t.iloc[0] and r <= -0.8 and a.iloc[-1] < a.iloc[0]
        holds &= bool(ok)
        parts.append(
            f"{m}: translation {t.iloc[0]:.3f} -> {t.iloc[-1]:.3f} m (Spearman {r:+.2f}), accuracy "
            f"{a.iloc[0]:.3f} -> {a.iloc[-1]:.3f} from rho {per.index[0]:g} to {per.index[-1]:g}"
        )
    claims.append(
        _claim(
            name + " (translation: Spearman <= -0.8 over rho; pooled over oscillating groups)", holds, "; ".join(parts)
        )
    )
    return claims
