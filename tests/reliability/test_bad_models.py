"""Bad model files: ``duallqr show`` / ``simulate --model`` give one clear line (M-rows)."""

import re

import numpy as np
import pytest

from drake_duallqr.learning.tpgmm import default_model_path, load_model


@pytest.fixture(scope="module")
def arrays():
    with np.load(default_model_path(), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _npz(tmp_path, arrays, **changes):
    data = dict(arrays)
    data.update({k: v for k, v in changes.items() if v is not None})
    for k in [k for k, v in changes.items() if v is None]:
        data.pop(k)
    p = tmp_path / "bad.npz"
    np.savez(p, **data)
    return p


def _bytes(tmp_path, b):
    p = tmp_path / "bad.npz"
    p.write_bytes(b)
    return p


def _indefinite(c):
    c = c.copy()
    c[2] -= 2.0 * np.linalg.eigvalsh(c[2]).min() * np.eye(c.shape[-1])
    return c


def _shipped_bytes():
    return default_model_path().read_bytes()


def _flip(b):
    b = bytearray(b)
    i = len(b) // 3
    b[i : i + 64] = b"\xff" * 64
    return bytes(b)


# (id, make(tmp_path, arrays) -> path, expected message regex)
CASES = [
    (
        "not_a_zip",
        lambda tp, a: _bytes(tp, b"definitely not a zip"),
        r"cannot read model file .*bad\.npz: not a valid \.npz \(ValueError\)",
    ),
    ("empty", lambda tp, a: _bytes(tp, b""), r"not a valid \.npz \(EOFError\)"),
    (
        "truncated",
        lambda tp, a: _bytes(tp, _shipped_bytes()[: len(_shipped_bytes()) // 2]),
        r"not a valid \.npz \(BadZipFile\)",
    ),
    ("corrupt_bytes", lambda tp, a: _bytes(tp, _flip(_shipped_bytes())), r"not a valid \.npz \(BadZipFile\)"),
    (
        "pickled_objects",
        lambda tp, a: _npz(tp, a, priors=np.array([object()] * 6, dtype=object)),
        r"not a valid \.npz \(ValueError\)",
    ),
    (
        "format_version_99",
        lambda tp, a: _npz(tp, a, format_version=np.array(99)),
        r"has format version 99; this program reads version 1",
    ),
    (
        "format_version_1_5",
        lambda tp, a: _npz(tp, a, format_version=np.array(1.5)),
        r"has format version 1\.5; this program reads version 1",
    ),
    (
        "format_version_array",
        lambda tp, a: _npz(tp, a, format_version=np.array([1, 1])),
        r"'format_version' must be a single number, got an array of shape \(2,\)",
    ),
    (
        "format_version_text",
        lambda tp, a: _npz(tp, a, format_version=np.array("one")),
        r"'format_version' holds <U3 values, expected numbers",
    ),
    ("missing_priors", lambda tp, a: _npz(tp, a, priors=None), r"lacks arrays: priors"),
    (
        "not_positive_definite",
        lambda tp, a: _npz(tp, a, covariances=_indefinite(a["covariances"])),
        r"covariance 2 is not positive definite \(smallest eigenvalue -",
    ),
    (
        "zero_covariance",
        lambda tp, a: _npz(tp, a, covariances=np.concatenate([a["covariances"][:5], np.zeros((1, 13, 13))])),
        r"covariance 5 is not positive definite \(smallest eigenvalue 0\)",
    ),
    (
        "asymmetric_covariance",
        lambda tp, a: _npz(tp, a, covariances=a["covariances"] + 1e-3 * np.triu(np.ones((13, 13)), 1)),
        r"covariance is not symmetric \(max asymmetry 0\.001\)",
    ),
    (
        "covariance_shape",
        lambda tp, a: _npz(tp, a, covariances=a["covariances"][:, :12, :13]),
        r"inconsistent model shapes: priors \(6,\), means \(6, 13\), covariances \(6, 12, 13\)",
    ),
    (
        "covariance_text",
        lambda tp, a: _npz(tp, a, covariances=np.array(["a"])),
        r"'covariances' holds <U1 values, expected numbers",
    ),
    (
        "nan_mean",
        lambda tp, a: _npz(tp, a, means=np.where(np.arange(13) == 3, np.nan, a["means"])),
        r"'means' has NaN/inf entries",
    ),
    (
        "priors_sum",
        lambda tp, a: _npz(tp, a, priors=a["priors"] * 2),
        r"priors must be positive and sum to 1 \(sum 2\)",
    ),
    ("rate_zero", lambda tp, a: _npz(tp, a, rate_hz=np.array(0.0)), r"rate_hz must be > 0"),
    (
        "one_step_time_axis",
        lambda tp, a: _npz(tp, a, time_axis=np.array([0.0])),
        r"time_axis must be increasing with at least 2 steps",
    ),
    ("frame_count", lambda tp, a: _npz(tp, a, n_frames=np.array(3)), r"n_frames 3 does not match means of width 13"),
    ("missing_file", lambda tp, a: tp / "nowhere.npz", r"model file not found: .*nowhere\.npz"),
    ("directory", lambda tp, a: (tp / "m.npz").mkdir() or tp / "m.npz", r"model file is a directory: .*m\.npz"),
]


@pytest.mark.parametrize("make, message", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_model_file_gives_one_line(tmp_path, arrays, cli_main, make, message):
    path = make(tmp_path, arrays)
    line = cli_main("show", path).one_line_error()
    assert line.startswith("duallqr show: error: ")
    assert re.search(message, line), line


def test_simulate_refuses_a_bad_model_before_running(tmp_path, arrays, cli_main):
    path = _npz(tmp_path, arrays, covariances=_indefinite(arrays["covariances"]))
    replay = tmp_path / "replay.html"
    replay.write_text("previous replay")
    line = cli_main("simulate", "--model", path, "--record", replay).one_line_error()
    assert re.search(r"duallqr simulate: error: model file .*bad\.npz: covariance 2 is not positive definite", line), (
        line
    )
    assert replay.read_text() == "previous replay"


def test_a_nearly_singular_model_still_simulates(tmp_path, arrays):
    """Covariances positive definite but with a 1e-12 eigenvalue: loads and runs with
    finite outputs (the LQR's Cholesky copes), no error."""
    from drake_duallqr.rig import Rig
    from drake_duallqr.scenario import Run, preset

    c = arrays["covariances"].copy()
    w, V = np.linalg.eigh(c)
    w[:, :2] = 1e-12  # two directions per component almost without variance
    c = np.einsum("kij,kj,klj->kil", V, w, V)
    c = 0.5 * (c + np.swapaxes(c, 1, 2))
    path = _npz(tmp_path, arrays, covariances=c)
    model = load_model(path)
    r = Rig(preset("paper", controller="dual"), model=model).run(Run(axis="none", amplitude="none"))
    assert r.status in ("ok", "ik_stuck")
    assert np.all(np.isfinite(r.x_WE)) and np.all(np.isfinite(r.u_W))


def test_library_raises_value_error_not_other_types(tmp_path, arrays):
    for name, make, message in CASES:
        sub = tmp_path / name
        sub.mkdir()
        with pytest.raises((ValueError, FileNotFoundError, IsADirectoryError), match=message):
            load_model(make(sub, arrays))
