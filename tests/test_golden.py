"""A fixed sample of runs gives, bit for bit, the results stored in tests/golden/golden.json:
the paper's, the authors' and the grasp presets (every controller, an ``ik_stuck`` run
among them), and every command ``execute --robot sim`` sends on a simulated clock.

This is what a refactoring keeps. The rows were stored by tests/golden/make_golden.py;
rewrite them only when results are meant to change, and say so in the commit. With other
versions of drake, numpy, scipy or scikit-learn than the stored ones the last bits may
move: the floats are then compared at 1e-9 relative and the log digests not at all.
"""

import json
import math
import sys
from importlib.metadata import version
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent / "golden"))
import make_golden  # noqa: E402

STORED = json.loads(make_golden.OUT.read_text())
SAME_VERSIONS = all(version(p) == v for p, v in STORED["versions"].items())


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return a == b if SAME_VERSIONS else math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    return a == b


@pytest.fixture(scope="module")
def rows():
    return make_golden.sample_rows()


def test_the_sample_covers_every_set_and_an_ik_stuck_run():
    sets = {(r["set"], r["controller"]) for r in STORED["rows"]}
    assert {(s, c) for s in ("paper", "authors") for c in ("dual", "inf", "single")} <= sets
    assert ("grasp", "dual") in sets
    assert any(r["status"] == "ik_stuck" and r["set"] == "authors" for r in STORED["rows"])


def test_every_run_gives_the_stored_row(rows):
    assert len(rows) == len(STORED["rows"])
    for got, want in zip(rows, STORED["rows"]):
        label = f"{want['set']} {want['controller']} {want['axis']} {want['level']} {want['goal']}"
        assert got.keys() == want.keys(), label
        for k, v in want.items():
            if k == "log_sha256" and not SAME_VERSIONS:
                continue
            assert _same(got[k], v), f"{label}: {k} = {got[k]!r}, stored {v!r}"


def test_execute_on_the_simulated_robot_sends_the_stored_commands():
    got, want = make_golden.execute_digest(), STORED["execute"]
    if not SAME_VERSIONS:
        got.pop("commands_sha256"), want.pop("commands_sha256")
    assert got == want
