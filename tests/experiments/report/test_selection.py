"""The choice of rho per method (report.selection)."""

import pandas as pd
import pytest

from drake_duallqr.experiments.report.selection import at_rho, chosen_rhos, select_rho

RHOS = (-0.6, -0.3, 0.0, 0.3, 0.6)


def mean_table(spec, rhos=RHOS):
    """One run per (method, group, rho) with accuracy spec[method][group](rho)."""
    rows = [
        {"controller": m, "oscillation": g, "rho": r, "accuracy": f(r)}
        for m, groups in spec.items()
        for g, f in groups.items()
        for r in rhos
    ]
    return pd.DataFrame(rows)


def upto(thr, hole=None):
    return lambda r: 0.9 if r <= thr + 1e-9 and r != hole else 0.8


def never(r):
    return 0.5


def test_selection_rule_reproduces_the_papers_statements():
    spec = {
        # reaches under high orientation at -0.6 and 0.0 but not -0.3 (as in the paper)
        "dual": {"high, orientation": upto(0.0, hole=-0.3), "high, position": upto(0.3), "none": upto(0.6)},
        "inf": {
            "high, orientation": never,
            "high, position": upto(0.0),
            "medium, orientation": never,
            "none": upto(0.6),
        },
        "single": {
            "high, orientation": never,
            "high, position": upto(0.3),
            "medium, orientation": upto(-0.3),
            "none": upto(0.6),
        },
    }
    sel = select_rho(mean_table(spec))
    assert {m: (s.rho, s.deciding_group, s.fallback) for m, s in sel.items()} == {
        "dual": (0.0, "high, orientation", False),
        "inf": (0.0, "high, position", False),
        "single": (-0.3, "medium, orientation", False),
    }
    assert sel["dual"].reachable["high, orientation"] == (-0.6, 0.0)
    assert ("high, orientation", "unreachable") in sel["single"].skipped_groups
    assert ("medium, orientation", "unreachable") in sel["inf"].skipped_groups
    literal = select_rho(mean_table(spec), rule="hardest_group")
    assert {m: (s.rho, s.deciding_group) for m, s in literal.items()} == {
        "dual": (0.0, "high, orientation"),
        "inf": (0.0, "high, position"),
        "single": (0.3, "high, position"),
    }
    assert chosen_rhos(sel) == {"dual": 0.0, "inf": 0.0, "single": -0.3}
    d = sel["dual"].as_dict()
    assert d["reachable"]["high, orientation"] == [-0.6, 0.0] and d["rule"] == "paper"


def test_selection_fallback_when_nothing_reaches():
    acc = {-0.6: 0.70, -0.3: 0.75, 0.0: 0.75, 0.3: 0.60, 0.6: 0.50}
    spec = {"inf": {"high, orientation": acc.get, "none": lambda r: 0.8}}
    for rule in ("paper", "hardest_group"):
        s = select_rho(mean_table(spec), rule=rule)["inf"]
        assert s.fallback and s.deciding_group is None
        assert s.rho == 0.0  # highest accuracy under high orientation; tie -> higher rho
        assert "FALLBACK" in s.explanation


def test_selection_conflicting_group_is_skipped_and_harder_wins():
    spec = {
        "dual": {
            "high, orientation": lambda r: 0.9 if r == 0.6 else 0.5,
            "high, position": lambda r: 0.9 if r == -0.6 else 0.5,
            "none": upto(0.6),
        }
    }
    s = select_rho(mean_table(spec))["dual"]
    assert s.rho == 0.6 and s.deciding_group is None and not s.fallback
    assert ("high, position", "conflict") in s.skipped_groups


def test_selection_counts_exactly_088_as_reaching():
    spec = {"dual": {"high, orientation": lambda r: 0.88 if r <= 0.3 else 0.87}}
    assert select_rho(mean_table(spec))["dual"].rho == 0.3


def test_selection_rejects_bad_input():
    with pytest.raises(ValueError, match="rule must be 'paper' or 'hardest_group', got 'best'"):
        select_rho(mean_table({"dual": {"none": upto(0.0)}}), rule="best")
    with pytest.raises(ValueError, match="no runs with a finite accuracy"):
        select_rho(mean_table({"dual": {"none": lambda r: float("nan")}}))


def test_at_rho_tolerates_float_noise_only():
    df = pd.DataFrame({"controller": ["dual", "dual", "inf", "dual"], "rho": [-0.3, -0.3 + 1e-9, -0.3, -0.2]})
    assert list(at_rho(df, "dual", -0.3).index) == [0, 1]
