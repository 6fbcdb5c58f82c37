"""Resume with other options (Q rows): the same sets of values in another order are the
same sweep; another set is still refused."""

import dataclasses
import json
import re

import pandas as pd
import pytest

from drake_duallqr.experiments.manifest import check_resume, make_manifest
from drake_duallqr.experiments.sweep import read_results
from drake_duallqr.experiments.sweep_design import SweepSpec

BASE = SweepSpec(
    controllers=("dual", "inf"), rhos=(0.0, 1.0), axes=("x", "y"), amplitudes=("low", "high"), goals=("central", "x+")
)
INPUTS = {"model": {"path": "m.npz", "sha256": "a" * 64}, "scenario": {"preset": "paper", "sha256": "b" * 64}}


def _started(tmp_path, spec):
    (tmp_path / "_sweep.json").write_text(json.dumps(make_manifest(spec.validate(), INPUTS)))
    return tmp_path


@pytest.mark.parametrize("field", ["controllers", "rhos", "axes", "amplitudes", "goals"])
def test_the_same_values_in_another_order_are_the_same_sweep(tmp_path, field):
    """Before: '... holds a different sweep (controllers ['dual', 'inf'] there, ['inf', 'dual'] here ...)'."""
    out = _started(tmp_path, BASE)
    reordered = dataclasses.replace(BASE, **{field: tuple(reversed(getattr(BASE, field)))}).validate()
    assert check_resume(out, make_manifest(reordered, INPUTS)) == ""


@pytest.mark.parametrize(
    "field, other", [("controllers", ("dual", "single")), ("rhos", (0.0, 2.0)), ("goals", ("central",))]
)
def test_another_set_is_still_a_different_sweep(tmp_path, field, other):
    out = _started(tmp_path, BASE)
    with pytest.raises(ValueError, match=f"holds a different sweep \\({field} "):
        check_resume(out, make_manifest(dataclasses.replace(BASE, **{field: other}).validate(), INPUTS))


def test_a_resume_listing_the_rhos_in_another_order_goes_on(tmp_path, cli_main):
    one = [
        "--controllers",
        "dual",
        "--axes",
        "x",
        "--amplitudes",
        "high",
        "--goals",
        "central",
        "--workers",
        "1",
        "--quiet",
    ]
    out = tmp_path / "s"
    assert cli_main("sweep", "--rho=0,1", *one, "--out", out).rc == 0
    rows = read_results(out)
    r = cli_main("sweep", "--rho=1,0", *one, "--out", out, "--json")
    assert r.rc == 0, r.err
    summary = json.loads(r.out.splitlines()[-1])
    assert (summary["ran"], summary["skipped"]) == (0, 4)
    pd.testing.assert_frame_equal(read_results(out), rows)


def test_the_same_model_under_another_spelling_is_the_same_sweep(tmp_path, cli_main, monkeypatch):
    """Before: '... holds a different sweep (model 'm.npz' there, '/.../m.npz' here ...)'
    for one file. The model is pinned by its bytes, so its path's spelling does not matter."""
    import shutil

    from drake_duallqr.learning.tpgmm import default_model_path

    monkeypatch.chdir(tmp_path)
    shutil.copy(default_model_path(), tmp_path / "m.npz")
    one = [
        "--rho=0",
        "--controllers",
        "dual",
        "--axes",
        "x",
        "--amplitudes",
        "high",
        "--goals",
        "central",
        "--workers",
        "1",
        "--quiet",
    ]
    assert cli_main("sweep", *one, "--out", "s", "--model", "m.npz").rc == 0
    for spelling in ("./m.npz", tmp_path / "m.npz"):
        r = cli_main("sweep", *one, "--out", "s", "--model", spelling, "--json")
        assert r.rc == 0, r.err
        assert json.loads(r.out.splitlines()[-1])["skipped"] == 2


def test_another_model_file_is_named_as_another_model(tmp_path, cli_main, refused, monkeypatch):
    import shutil

    from drake_duallqr.learning.tpgmm import default_model_path

    monkeypatch.chdir(tmp_path)
    shutil.copy(default_model_path(), tmp_path / "m.npz")
    one = [
        "--rho=0",
        "--controllers",
        "dual",
        "--axes",
        "x",
        "--amplitudes",
        "high",
        "--goals",
        "central",
        "--workers",
        "1",
        "--quiet",
    ]
    assert cli_main("sweep", *one, "--out", "s", "--model", "m.npz").rc == 0
    assert cli_main("train", "--out", "k3.npz", "-K", "3", "--quiet").rc == 0
    line = refused("sweep", *one, "--out", "s", "--model", "k3.npz", keep=[tmp_path / "s"])
    assert re.search(
        r"'s' holds a sweep of another model \('m\.npz' there, sha256 \w{12}; 'k3\.npz' here, sha256 \w{12}\): "
        r"its results would mix two models; to start fresh",
        line,
    ), line
