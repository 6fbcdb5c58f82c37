"""The sweep under other conventions: ids and manifests keep two conventions apart."""

import dataclasses
import json

import numpy as np
import pytest

from drake_duallqr.conventions import AUTHORS, PAPER
from drake_duallqr.experiments.sweep import read_results, run_sweep
from drake_duallqr.experiments.sweep_design import SweepSpec, conventions_key, run_id, sweep_spec


def tiny(**kw):
    return SweepSpec(
        **{
            **dict(
                controllers=("inf",),
                rhos=(0.0,),
                axes=("roll",),
                amplitudes=("high",),
                goals=("central",),
                include_none=False,
            ),
            **kw,
        }
    ).validate()


def test_run_ids_carry_the_conventions_the_runs_really_use():
    assert (
        run_id("paper", "dual", 0.0, "x", "high", "central")
        == run_id("paper", "dual", 0.0, "x", "high", "central", conventions_key(tiny()))
        == "paper|dual|+0.00|x|high|central"
    )
    assert conventions_key(tiny(conventions=AUTHORS)) == "authors"
    assert conventions_key(tiny(conventions=PAPER.with_assignments(["ik=position"]))) == "paper+ik=position"
    assert run_id("paper", "dual", 0.0, "x", "high", "central", "authors") == "paper|dual|+0.00|x|high|central|authors"


def test_an_authors_sweep_and_a_paper_sweep_never_share_a_directory(tmp_path):
    authors = tiny(conventions=AUTHORS)
    run_sweep(authors, tmp_path, workers=1)
    df = read_results(tmp_path)
    assert df["run_id"].tolist() == ["paper|inf|+0.00|roll|high|central|authors"] and df["status"].tolist() == ["ok"]
    assert json.loads((tmp_path / "_sweep.json").read_text())["conventions"] == dataclasses.asdict(AUTHORS)
    with pytest.raises(ValueError, match="different sweep"):
        run_sweep(tiny(), tmp_path, workers=1)
    # The same run under the paper's conventions is another result.
    paper = tmp_path / "paper"
    run_sweep(tiny(), paper, workers=1)
    assert not np.isclose(read_results(paper)["accuracy"].iloc[0], df["accuracy"].iloc[0])


def test_a_manifest_from_before_the_conventions_is_the_papers(tmp_path):
    spec = tiny()
    old = dataclasses.asdict(spec)
    del old["conventions"]
    (tmp_path / "_sweep.json").write_text(json.dumps(old))
    assert run_sweep(spec, tmp_path, workers=1)["ran"] == 1
    with pytest.raises(ValueError, match="different sweep"):
        run_sweep(tiny(conventions=AUTHORS), tmp_path, workers=1)


def test_a_manifest_from_before_a_switch_existed_ran_its_papers_value(tmp_path):
    """A manifest whose conventions lack a later switch (inf_frame) ran that switch's
    paper value: a paper sweep resumes, and an authors sweep of then (InfLQR in the world)
    is not the authors' set of now."""
    for conventions, resumes in ((PAPER, True), (AUTHORS, False)):
        spec, out = tiny(conventions=conventions), tmp_path / conventions.label
        old = json.loads(json.dumps(dataclasses.asdict(spec)))
        del old["conventions"]["inf_frame"]
        out.mkdir()
        (out / "_sweep.json").write_text(json.dumps(old))
        if resumes:
            assert run_sweep(spec, out, workers=1)["ran"] == 1
        else:
            with pytest.raises(ValueError, match="different sweep.*inf_frame': 'world'"):
                run_sweep(spec, out, workers=1)


def test_bad_convention_settings_are_one_line_errors(tmp_path):
    with pytest.raises(ValueError, match="random_phase and the random-phase convention both set the phase"):
        sweep_spec("quick", random_phase=True, conventions=AUTHORS)
    model = tmp_path / "m.npz"
    from drake_duallqr.conventions import shipped_model_path

    model.write_bytes(shipped_model_path(PAPER).read_bytes())
    with pytest.raises(
        ValueError,
        match=f"model {model} was trained with frame_transform=proper, but the run's conventions say frame_transform=mirrored",
    ):
        run_sweep(tiny(conventions=AUTHORS, model=str(model)), tmp_path / "out", workers=1)
    assert not (tmp_path / "out").exists()
