"""The attribution ablation (experiments/attribution.py, attribution_variants.py, attribution_table.py)."""

import dataclasses
import math
import shutil

import numpy as np
import pandas as pd
import pytest

from drake_duallqr.conventions import AUTHORS, PAPER, SWITCHES, shipped_model_path
from drake_duallqr.experiments import attribution
from drake_duallqr.experiments.ablation import MEASURED_COMPUTE_DELAY_S
from drake_duallqr.experiments.attribution import RUN_COLUMNS, attribution_tasks, model_path, run_attribution
from drake_duallqr.experiments.attribution_table import METRICS, attribution_markdown, published_gaps, summarise
from drake_duallqr.experiments.attribution_variants import OSCILLATIONS, variants
from drake_duallqr.experiments.paper_results import CHOSEN_RHO
from drake_duallqr.experiments.results import load_results
from drake_duallqr.protocol import CONTROLLERS, GOAL_NAMES


def test_every_switch_is_ablated_both_ways_and_nothing_else_changes():
    vs = variants()
    by_name = {v.name: v for v in vs}
    assert by_name["paper"].conventions == PAPER and by_name["authors"].conventions == AUTHORS
    for s, (paper_value, authors_value) in SWITCHES.items():
        on = next(v for v in vs if v.base == "paper" and v.switch == s)
        off = next(v for v in vs if v.base == "authors" and v.switch == s)
        assert on.conventions.differences(PAPER) == {s: authors_value}
        assert off.conventions.differences(AUTHORS) == {s: paper_value}
    timing = [v for v in vs if v.inf_overrides]
    assert [v.base for v in timing] == ["paper", "authors", "paper"] and all(v.controllers == ("inf",) for v in timing)
    assert [dict(v.inf_overrides) for v in timing] == [{"compute_delay_s": MEASURED_COMPUTE_DELAY_S}] * 2 + [
        {"compute_delay_s": 0.05}
    ]
    assert [v.conventions for v in timing] == [PAPER, AUTHORS, PAPER]
    assert len(vs) == 2 + 2 * len(SWITCHES) + 3
    assert len({v.name for v in vs}) == len({v.slug for v in vs}) == len(vs)


def test_models_the_named_sets_ship_and_the_others_are_cached_by_their_training_switches(tmp_path):
    assert model_path(PAPER, tmp_path) == shipped_model_path(PAPER)
    assert model_path(AUTHORS, tmp_path) == shipped_model_path(AUTHORS)
    # A run-time switch keeps the shipped model; a training switch needs its own.
    assert model_path(dataclasses.replace(PAPER, gmr_covariance="moment_matched"), tmp_path) == shipped_model_path(
        PAPER
    )
    p = model_path(dataclasses.replace(AUTHORS, em_init="kbins"), tmp_path)
    assert p.parent == tmp_path and p.name == "frame_transform=mirrored,em_init=kbins,n_components=5,pairing=cross.npz"
    # Two variants with the same training switches share one file.
    assert model_path(dataclasses.replace(PAPER, pairing="cross", ik="position"), tmp_path) == model_path(
        dataclasses.replace(PAPER, pairing="cross"), tmp_path
    )


def test_tasks_are_table_1s_design_at_the_chosen_rhos(tmp_path):
    vs = [v for v in variants() if v.name in ("paper", "authors - ik (=differential)") or v.inf_overrides][:3]
    models = {v.name: model_path(v.conventions, tmp_path) for v in vs}
    tasks = attribution_tasks(vs, models)
    assert [(v.name, c) for v, c, _ in tasks] == [(vs[0].name, c) for c in CONTROLLERS] + [
        (vs[1].name, c) for c in CONTROLLERS
    ] + [(vs[2].name, "inf")]
    for v, c, t in tasks:
        assert len(t.runs) == len(OSCILLATIONS) * len(GOAL_NAMES) == 209 and t.check_reachable
        s = t.scenario()
        assert s.rho == CHOSEN_RHO[c] and s.controller == c and s.conventions == v.conventions
        assert s.compute_delay_s == (MEASURED_COMPUTE_DELAY_S if v.inf_overrides else 0.0)
        keys = [k for k, _ in t.runs]
        assert len({k["run_id"] for k in keys}) == 209 and all(k["run_id"].startswith(v.slug + "|") for k in keys)
    assert sum(len(t.runs) for _, _, t in tasks[:3]) == 627


def _runs(variant, base, switch, acc, status="ok"):
    """Synthetic runs: ``acc[controller][axis]`` the accuracy of every run on that axis."""
    rows = []
    for c in CONTROLLERS:
        for a, lvl in OSCILLATIONS:
            for g in ("central", "x+"):
                rows.append(
                    {
                        "variant": variant,
                        "base": base,
                        "switch": switch,
                        "controller": c,
                        "rho": CHOSEN_RHO[c],
                        "axis": a,
                        "amplitude_level": lvl,
                        "goal": g,
                        "status": status(c, a, g) if callable(status) else status,
                        "accuracy": acc[c](a, lvl),
                    }
                )
    return pd.DataFrame(rows)


def test_summary_gaps_pitch_and_ik_stuck_against_closed_form():
    vs = {v.name: v for v in variants()}
    paper = _runs(
        "paper",
        "paper",
        "",
        {"dual": lambda a, lvl: 1.0, "inf": lambda a, lvl: 0.5 if a == "pitch" else 0.9, "single": lambda a, lvl: 0.7},
    )
    # The switch: InfLQR's pitch 0.5 -> 0.8 at high amplitude only; one goal of DualLQR's
    # roll runs stuck, the other unreachable (excluded), and one goal of Single LQR's x runs NaN (excluded).
    name = "paper + ik=position"
    on = _runs(
        name,
        "paper",
        "ik",
        {
            "dual": lambda a, lvl: 1.0,
            "inf": lambda a, lvl: (0.8 if lvl == "high" else 0.5) if a == "pitch" else 0.9,
            "single": lambda a, lvl: 0.7,
        },
        status=lambda c, a, g: ("ik_stuck" if g == "x+" else "error") if (c, a) == ("dual", "roll") else "ok",
    )
    on.loc[(on["controller"] == "single") & (on["axis"] == "x") & (on["goal"] == "x+"), "accuracy"] = math.nan
    s = summarise(pd.concat([paper, on]), [vs["paper"], vs[name]]).set_index("variant")
    p, o = s.loc["paper"], s.loc[name]
    assert (
        p["gap_position"] == pytest.approx(0.1)
        and p["gap_pitch"] == pytest.approx(0.5)
        and p["gap_roll"] == pytest.approx(0.1)
    )
    assert p["gap_orientation"] == pytest.approx((0.1 + 0.5 + 0.1) / 3) and p["gap_orientation_high"] == pytest.approx(
        0.7 / 3
    )
    assert p["dual_pitch"] == 1.0 and p["ik_stuck_dual"] == 0.0 and p["n_runs"] == 3 * 19 * 2 == p["n_usable"]
    assert o["gap_pitch"] == pytest.approx(1.0 - (0.5 + 0.5 + 0.8) / 3) and o["d_gap_pitch"] == pytest.approx(-0.1)
    assert o["d_gap_orientation_high"] == pytest.approx(-0.1) and o["d_gap_position"] == pytest.approx(0.0)
    assert o["ik_stuck_dual"] == pytest.approx(3 / (19 * 2 - 3)) and o["ik_stuck_inf"] == 0.0
    assert o["n_usable"] == 3 * 19 * 2 - 3 - 3  # roll x 3 levels unreachable, x x 3 levels NaN
    assert all(math.isnan(p[f"d_{m}"]) is False and p[f"d_{m}"] == 0.0 for m in METRICS)


def test_an_inf_only_variant_borrows_the_other_controllers_from_its_base():
    vs = {v.name: v for v in variants()}
    timing = next(v for v in vs.values() if v.inf_overrides and v.base == "paper")
    paper = _runs("paper", "paper", "", {c: (lambda a, lvl: 1.0) for c in CONTROLLERS})
    inf = _runs(timing.name, "paper", timing.switch, {c: (lambda a, lvl: 0.6) for c in CONTROLLERS})
    inf = inf[inf["controller"] == "inf"]
    s = summarise(pd.concat([paper, inf]), [vs["paper"], timing]).set_index("variant").loc[timing.name]
    assert (
        s["gap_position"] == pytest.approx(0.4)
        and s["d_gap_orientation"] == pytest.approx(0.4)
        and s["n_runs"] == 3 * 19 * 2
    )


def test_published_gaps_from_table_1():
    g = published_gaps()
    assert g["gap_orientation_high"] == pytest.approx(0.88 - 0.55)
    assert g["gap_position"] == pytest.approx(((0.98 - 0.90) + (0.95 - 0.91) + (0.96 - 0.91)) / 3)
    assert g["gap_orientation"] == pytest.approx(((0.95 - 0.83) + (0.92 - 0.72) + (0.88 - 0.55)) / 3)
    assert all(math.isnan(g[f"gap_{a}"]) for a in ("roll", "pitch", "yaw"))


def test_markdown_has_a_row_per_variant_with_changes_against_the_base():
    vs = {v.name: v for v in variants()}
    paper = _runs("paper", "paper", "", {c: (lambda a, lvl: 1.0) for c in CONTROLLERS})
    on = _runs(
        "paper + phase=random",
        "paper",
        "phase",
        {"dual": lambda a, lvl: 1.0, "inf": lambda a, lvl: 0.75, "single": lambda a, lvl: 1.0},
    )
    md = attribution_markdown(summarise(pd.concat([paper, on]), [vs["paper"], vs["paper + phase=random"]]))
    lines = md.splitlines()
    assert lines[0].count("|") == 12 and lines[2].startswith(
        "| published (Table 1) | +0.057 | +0.217 | -- | -- | -- | +0.330 |"
    )
    assert lines[3].startswith("| **paper** | +0.000 | +0.000 |")
    assert (
        lines[4].startswith("| paper + phase=random | +0.250 (+0.250) | +0.250 (+0.250) |")
        and "0.0 % (+0.0)" in lines[4]
    )
    assert "Runs per variant: 114;" in md


def test_run_attribution_end_to_end_resumes_and_uses_cached_models(tmp_path, monkeypatch):
    """Two goals, no oscillation and high pitch: the paper, a run-time switch, a training
    switch (its model pre-placed in the cache: nothing is trained), the timing variant."""
    names = [
        "paper",
        "paper + time_index=authors",
        "paper + em_init=random",
        next(v.name for v in variants() if v.inf_overrides),
    ]
    cached = model_path(dataclasses.replace(PAPER, em_init="random"), tmp_path / "models")
    cached.parent.mkdir(parents=True)
    shutil.copy(shipped_model_path(PAPER), cached)  # a stand-in: the cache is trusted
    monkeypatch.setattr(attribution, "train_model", lambda job: pytest.fail("a cached model was retrained"))
    design = {"goals": ("central", "yaw-"), "oscillations": (("none", "none"), ("pitch", "high"))}
    summary, runs = run_attribution(tmp_path, names, workers=1, **design)
    assert list(runs.columns) == RUN_COLUMNS and len(runs) == 3 * 3 * 4 + 4
    assert set(runs["status"]) <= {"ok", "ik_stuck"} and list(summary["variant"]) == names
    # The stand-in model and the shipped one are the same, so em_init's row equals the paper's.
    a = runs[runs["variant"] == "paper"].set_index(["controller", "axis", "goal"])["accuracy"]
    b = runs[runs["variant"] == "paper + em_init=random"].set_index(["controller", "axis", "goal"])["accuracy"]
    pd.testing.assert_series_equal(a, b)
    # The timing variant runs InfLQR only; the time-index switch moves the arm differently.
    assert set(runs.loc[runs["variant"] == names[3], "controller"]) == {"inf"}
    t = runs.set_index(["variant", "controller", "axis", "goal"])["translation_m"]
    assert not np.array_equal(t.loc[names[1]].to_numpy(), t.loc["paper"].to_numpy())
    assert (tmp_path / "attribution.md").read_text().count("\n| ") >= 5
    assert load_results(tmp_path / "attribution.parquet")["run_id"].is_unique
    # Resuming reruns nothing.
    monkeypatch.setattr(
        attribution, "run_tasks", lambda tasks, **kw: [] if not tasks else pytest.fail(f"reran {len(tasks)} tasks")
    )
    again, runs2 = run_attribution(tmp_path, names, workers=1, **design)
    pd.testing.assert_frame_equal(
        runs.sort_values("run_id").reset_index(drop=True), runs2.sort_values("run_id").reset_index(drop=True)
    )


def test_unknown_variant_is_one_clear_error(tmp_path):
    with pytest.raises(ValueError, match="unknown attribution variants \\['nope'\\]"):
        run_attribution(tmp_path, ["nope"])
    (tmp_path / "f").write_text("")
    with pytest.raises(ValueError, match="is a file"):
        run_attribution(tmp_path / "f", ["paper"])


def test_cli_errors_are_one_line(tmp_path, capfd):
    from drake_duallqr.cli import main

    f = tmp_path / "f"
    f.write_text("")
    assert main(["attribution", str(f), "--quiet"]) == 1
    # The CLI checks every command's output directory the same way before any work
    # (tests/reliability/test_outputs.py), with the path quoted.
    assert capfd.readouterr().err == f"duallqr attribution: error: OUT '{f}' exists and is not a directory\n"
    assert main(["attribution", str(tmp_path / "out"), "--variant", "nope", "--quiet"]) == 1
    err = capfd.readouterr().err
    assert (
        err.startswith(
            "duallqr attribution: error: unknown attribution variants ['nope'] (expected some of: paper; authors; "
        )
        and err.count("\n") == 1
    )


def test_cli_runs_the_attribution_and_writes_table_1_from_its_own_runs(tmp_path, capfd, monkeypatch):
    """The command wires run_attribution and write_table1 (the runs replaced by
    synthetic ones: the end-to-end run is tested above)."""
    from drake_duallqr.cli import main

    vs = {v.name: v for v in variants()}
    runs = pd.concat([_runs(n, n, "", {c: (lambda a, lvl: 0.9) for c in CONTROLLERS}) for n in ("paper", "authors")])
    runs["run_id"] = [f"{i}" for i in range(len(runs))]
    runs["accuracy"] = 0.9 - 0.01 * (np.arange(len(runs)) % 3)
    for c in ("translation_m", "rotation_rad", "rotation_chord"):
        runs[c] = 0.5 + 0.01 * np.arange(len(runs)) % 7
    seen = {}

    def fake(out_dir, names=None, **kw):
        (out_dir / "runs").mkdir(parents=True)
        for n in ("paper", "authors"):
            runs[runs["variant"] == n].reindex(columns=RUN_COLUMNS).to_parquet(out_dir / "runs" / f"{n}.parquet")
        seen["names"] = names
        return summarise(runs, [vs["paper"], vs["authors"]]), runs

    monkeypatch.setattr(attribution, "run_attribution", fake)
    assert main(["attribution", str(tmp_path / "out"), "--variant", "paper", "--variant", "authors", "--quiet"]) == 0
    out = capfd.readouterr().out
    assert seen["names"] == ["paper", "authors"] and out.splitlines()[3].startswith("| **paper** | +0.000 |")
    md = (tmp_path / "out" / "table1_conventions.md").read_text()
    assert "variant paper" in md and "variant authors" in md and md.count("| none | DualLQR |") == 3
    assert (tmp_path / "out" / "table1_conventions.tex").exists()


# ----------------------------------------------------------------------------- EM seeds
def test_a_non_zero_em_seed_retrains_every_model_under_its_own_name(tmp_path):
    # Seed 0 is the shipped models' seed; any other seed gives every variant, the named
    # sets too, a model of its own, one file per (training switches, seed).
    assert model_path(AUTHORS, tmp_path, em_seed=0) == shipped_model_path(AUTHORS)
    p1, p2 = model_path(AUTHORS, tmp_path, em_seed=1), model_path(AUTHORS, tmp_path, em_seed=2)
    assert p1.name == "frame_transform=mirrored,em_init=random,n_components=5,pairing=cross,em_seed=1.npz"
    assert p1.parent == tmp_path and p1 != p2 and model_path(PAPER, tmp_path, em_seed=1).parent == tmp_path
    assert (
        model_path(dataclasses.replace(AUTHORS, ik="differential"), tmp_path, em_seed=1) == p1
    )  # a run-time switch shares it


def test_train_model_passes_the_em_seed_to_the_fit(tmp_path, monkeypatch):
    from drake_duallqr.learning import tpgmm

    seen = {}

    class Saved:
        def save(self, path):
            seen["path"] = path

    monkeypatch.setattr(tpgmm, "fit_tpgmm", lambda demos, seed, **kw: seen.update(seed=seed, **kw) or Saved())
    assert attribution.train_model((AUTHORS, tmp_path / "m.npz", 7)) == str(tmp_path / "m.npz")
    assert seen["seed"] == 7 and seen["path"] == tmp_path / "m.npz" and seen["init"] == "random"


def test_a_directory_keeps_one_em_seed(tmp_path, monkeypatch):
    monkeypatch.setattr(attribution, "execute", lambda *a, **k: pytest.fail("work started before the seed check"))
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "_attribution.json").write_text('{"em_seed": 1}\n')
    with pytest.raises(ValueError, match=r"holds the attribution at EM seed 1, not 2: give another directory"):
        run_attribution(tmp_path / "a", ["paper"], em_seed=2)
    # Runs written before the record existed are seed 0's.
    (tmp_path / "b" / "runs").mkdir(parents=True)
    pd.DataFrame({"x": [1]}).to_parquet(tmp_path / "b" / "runs" / "paper__dual.parquet")
    with pytest.raises(ValueError, match="EM seed 0, not 3"):
        run_attribution(tmp_path / "b", ["paper"], em_seed=3)
    for bad in (-1, 2**32, 1.5, True):
        with pytest.raises(ValueError, match="EM seed must be an integer"):
            run_attribution(tmp_path / "c", ["paper"], em_seed=bad)


def test_the_em_seed_table_against_closed_form(tmp_path, monkeypatch):
    from drake_duallqr.experiments.attribution_table import em_seed_markdown

    vs = {v.name: v for v in variants()}
    calls = []

    def fake(out_dir, names=None, em_seed=0, **kw):
        calls.append((out_dir.name, em_seed, names))
        g = {0: 0.1, 1: 0.3, 2: 0.2}[em_seed]  # InfLQR's deficit on every axis, per seed
        runs = pd.concat(
            [
                _runs(
                    n, n, "", {"dual": lambda a, lvl: 1.0, "inf": lambda a, lvl: 1.0 - g, "single": lambda a, lvl: 0.8}
                )
                for n in ("paper", "authors")
            ]
        )
        return summarise(runs, [vs["paper"], vs["authors"]]), runs

    monkeypatch.setattr(attribution, "run_attribution", fake)
    out = attribution.run_em_seeds(tmp_path / "s", [0, 1, 2, 1], ["paper", "authors"], workers=1)
    assert calls == [
        ("em-seed-0", 0, ["paper", "authors"]),
        ("em-seed-1", 1, ["paper", "authors"]),
        ("em-seed-2", 2, ["paper", "authors"]),
    ]
    assert list(out["em_seed"]) == [0, 0, 1, 1, 2, 2] and (tmp_path / "s" / "em_seeds.parquet").exists()
    md = (tmp_path / "s" / "em_seeds.md").read_text()
    assert md == em_seed_markdown(out)
    assert "| paper | 1 | +0.300 | +0.300 |" in md
    # mean 0.2, sd 0.1 over the three seeds; range [0.1, 0.3]
    assert "| **authors, over 3 seeds** | mean ± sd [min, max] | +0.200 ± 0.100 [+0.100, +0.300] |" in md
    with pytest.raises(ValueError, match="no EM seeds"):
        attribution.run_em_seeds(tmp_path / "t", [])


def test_cli_em_seeds_option(tmp_path, capfd, monkeypatch):
    from drake_duallqr.cli import main

    seen = {}
    monkeypatch.setattr(
        attribution,
        "run_em_seeds",
        lambda out, seeds, names, **kw: (
            seen.update(out=out, seeds=seeds, names=names)
            or pd.DataFrame([{"variant": "authors", "em_seed": s, **{m: 0.1 * s for m in METRICS}} for s in seeds])
        ),
    )
    assert main(["attribution", str(tmp_path / "o"), "--em-seeds", "0:2", "--variant", "authors", "--quiet"]) == 0
    assert seen == {"out": tmp_path / "o", "seeds": [0, 1, 2], "names": ["authors"]}
    assert "| **authors, over 3 seeds** |" in capfd.readouterr().out
    for bad in ("3:1", "a", "-1,2", "0:200", "0:4294967295"):
        with pytest.raises(SystemExit) as exc:
            main(["attribution", str(tmp_path / "o"), "--em-seeds", bad, "--quiet"])
        assert exc.value.code == 2 and "argument --em-seeds: expected" in capfd.readouterr().err
    assert main(["attribution", str(tmp_path / "o"), "--em-seeds", "0,1", "--paper", str(tmp_path), "--quiet"]) == 1
    assert (
        capfd.readouterr().err
        == "duallqr attribution: error: --em-seeds writes em_seeds.md, not Table 1: --paper and --authors do not apply\n"
    )
