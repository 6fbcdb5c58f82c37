"""Resume with other options (Q rows): the same sets of values in another order are the
same sweep; another set is still refused."""

import dataclasses
import json

import pandas as pd
import pytest

from drake_duallqr.experiments.manifest import check_resume, make_manifest
from drake_duallqr.experiments.sweep import SweepSpec, read_results

BASE = SweepSpec(controllers=("dual", "inf"), rhos=(0.0, 1.0), axes=("x", "y"), amplitudes=("low", "high"), goals=("central", "x+"))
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


@pytest.mark.parametrize("field, other", [("controllers", ("dual", "single")), ("rhos", (0.0, 2.0)), ("goals", ("central",))])
def test_another_set_is_still_a_different_sweep(tmp_path, field, other):
    out = _started(tmp_path, BASE)
    with pytest.raises(ValueError, match=f"holds a different sweep \\({field} "):
        check_resume(out, make_manifest(dataclasses.replace(BASE, **{field: other}).validate(), INPUTS))


def test_a_resume_listing_the_rhos_in_another_order_goes_on(tmp_path, cli_main):
    one = ["--controllers", "dual", "--axes", "x", "--amplitudes", "high", "--goals", "central", "--workers", "1", "--quiet"]
    out = tmp_path / "s"
    assert cli_main("sweep", "--rho=0,1", *one, "--out", out).rc == 0
    rows = read_results(out)
    r = cli_main("sweep", "--rho=1,0", *one, "--out", out, "--json")
    assert r.rc == 0, r.err
    summary = json.loads(r.out.splitlines()[-1])
    assert (summary["ran"], summary["skipped"]) == (0, 4)
    pd.testing.assert_frame_equal(read_results(out), rows)
