"""Every size a user can set has an upper bound (drake_duallqr/limits.py), checked before
any work starts: one line, nothing written (B-rows)."""

import re

import numpy as np
import pytest

from drake_duallqr import limits
from drake_duallqr.learning.tpgmm import default_model_path, load_model

SWEEP_ONE = ["--controllers", "dual", "--axes", "x", "--amplitudes", "high", "--goals", "central", "--quiet"]


@pytest.fixture(scope="module")
def arrays():
    with np.load(default_model_path(), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _npz(path, arrays, compressed=False, **changes):
    (np.savez_compressed if compressed else np.savez)(path, **{**arrays, **changes})
    return path


# (id, argv, exit status, message regex); {tmp} is the test's directory.
CASES = [
    (
        "rho_grid_1e-9",
        ["sweep", "--rho=-10:10:1e-9"],
        2,
        r"argument --rho: expected a step of at least 1e-06 \(grid values are kept to 1e-6\), got '-10:10:1e-9'",
    ),
    (
        "rho_grid_20001",
        ["sweep", "--rho=-10:10:0.001"],
        2,
        r"argument --rho: expected at most 1000 values, '-10:10:0\.001' gives 20,001",
    ),
    (
        "rho_list_1001",
        ["sweep", "--rho=" + ",".join(str(i / 1000) for i in range(1001))],
        2,
        r"argument --rho: expected at most 1000 numbers, got 1001",
    ),
    (
        "grasp_rho_grid",
        ["grasp", "--rho=-10:10:0.01", "--out", "{tmp}/g"],
        2,
        r"argument --rho: expected at most 1000 values",
    ),
    (
        "grasp_trials",
        ["grasp", "--trials", "100000", "--rho=0", "--out", "{tmp}/g"],
        1,
        r"trials must be an integer in 1\.\.1000 \(limits\.MAX_TRIALS\), got 100000",
    ),
    (
        "train_rate",
        ["train", "--rate", "0.001", "--out", "{tmp}/m.npz"],
        1,
        r"train --samples/--rate: rate_hz must be in \[0\.1, 1000\] Hz \(limits\), got 0\.001",
    ),
    (
        "train_duration",
        ["train", "--rate", "0.15", "--out", "{tmp}/m.npz"],
        1,
        r"96 steps at 0\.15 Hz last 640 s; a task may last at most 600 s .*: a rate of at least 0\.16 Hz",
    ),
    (
        "train_samples",
        ["train", "--samples", "100000", "--out", "{tmp}/m.npz"],
        1,
        r"100000 time steps; at most 10000 \(limits\.MAX_MODEL_STEPS\)",
    ),
    (
        "train_k_max",
        ["train", "--select", "--k-max", "1000", "--out", "{tmp}/m.npz"],
        1,
        r"--k-max must be at most 48 for 96 samples per demonstration, got 1000",
    ),
    (
        "train_via_frames",
        ["train", *["--via-frame=50"] * 9, "--out", "{tmp}/m.npz"],
        1,
        r"at most 8 --via-frame options \(limits\.MAX_EXTRA_FRAMES\), got 9",
    ),
    (
        "demos_n",
        ["demos", "--n", "100000", "--out", "{tmp}/d.csv"],
        1,
        r"n_demos must be at most 10000 \(limits\.MAX_DEMOS\), got 100000",
    ),
    (
        "demos_samples",
        ["demos", "--n", "1000", "--rate", "10000", "--out", "{tmp}/d.csv"],
        1,
        r"1000 demonstrations at 10000 Hz are up to 1\.75e\+08 samples; at most 1e\+07 are generated",
    ),
    (
        "demos_rate",
        ["demos", "--rate", "1e6", "--out", "{tmp}/d.csv"],
        2,
        r"argument --rate: expected at most 10000 Hz \(limits\), got 1e6",
    ),
    (
        "train_reg",
        ["train", "--reg", "1e300", "--out", "{tmp}/m.npz"],
        2,
        r"argument --reg: expected at most 0\.01 \(limits: \(0\.1 m\)\^2 on every variance\), got 1e300",
    ),
    (
        "simulate_extra_frames",
        ["simulate", "--no-replay", *["--extra-frame=0,0,0,0,0,0"] * 9],
        1,
        r"at most 8 extra frames \(limits\.MAX_EXTRA_FRAMES\), got 9",
    ),
]


@pytest.mark.parametrize("argv, status, message", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_a_size_beyond_its_bound_is_refused_before_work(tmp_path, cli_main, files, monkeypatch, argv, status, message):
    monkeypatch.chdir(tmp_path)
    before = files.snapshot(tmp_path)
    r = cli_main(*[a.replace("{tmp}", str(tmp_path)) for a in argv])
    line = r.one_line_error()
    assert r.rc == status, (r.rc, line)
    assert re.search(message, line), line
    assert files.snapshot(tmp_path) == before


def test_workers_beyond_the_cores_are_clamped_with_a_note(tmp_path, cli_main, monkeypatch):
    from drake_duallqr.experiments import runner

    seen = []
    real = runner.execute
    monkeypatch.setattr(
        runner,
        "execute",
        lambda fn, tasks, workers=None, scheduler=None: (seen.append(workers), real(fn, tasks, workers, scheduler))[1],
    )
    r = cli_main("sweep", "--rho=0", *SWEEP_ONE[:-1], "--workers", "10000", "--out", tmp_path / "s")
    assert r.rc == 0, r.err
    cores = runner.usable_cores()
    assert (
        f"duallqr sweep: note: --workers 10000 is more than the {cores} usable cores; using {cores}"
        in r.err.splitlines()
    )
    assert seen == [cores]


@pytest.mark.parametrize(
    "yaml_text, message",
    [
        ("log_rate_hz: 1.0e7\n", r"log_rate_hz must be at most 1000 Hz \(limits\), got 1e\+07"),
        ("control_rate_hz: 1.0e6\n", r"control_rate_hz must be at most 1000 Hz \(limits\), got 1e\+06"),
        ("latency: {delay_s: 0.045, period_s: 1.0e-9}\n", r"latency\.period_s must be at least 0\.0001 s .*got 1e-09"),
        ("arm: !KinematicArm {ik_rate_hz: 1.0e7}\n", r"arm\.ik_rate_hz must be at most 2000 Hz \(limits\), got 1e\+07"),
        (
            "preset: grasp\nplant_config: {time_step: 1.0e-9}\n",
            r"plant_config\.time_step must be at least 1e-05 s \(a discrete plant; limits\), got 1e-09",
        ),
    ],
    ids=["log_rate", "control_rate", "latency_period", "ik_rate", "plant_time_step"],
)
def test_a_scenario_size_beyond_its_bound_is_refused(tmp_path, cli_main, yaml_text, message):
    """Before: log_rate_hz 1e7 and period_s 1e-9 ran for ever (the simulation's steps)."""
    cfg = tmp_path / "s.yaml"
    cfg.write_text(yaml_text)
    line = cli_main("simulate", "--config", cfg, "--no-replay").one_line_error()
    assert re.search(message, line) and "s.yaml" in line, line


def test_the_flat_latency_period_is_bounded_too():
    from drake_duallqr.scenario import preset

    with pytest.raises(ValueError, match=r"latency\.period_s must be at least 0\.0001 s"):
        preset("paper").with_yaml("{latency: {delay_s: 0.045, period_s: 1.0e-9}}")


def test_a_model_with_a_two_million_step_time_axis_is_refused(tmp_path, cli_main, arrays):
    p = _npz(
        tmp_path / "long.npz",
        arrays,
        compressed=True,
        time_axis=np.linspace(0.0, 100.0, 2_000_000),
        rate_hz=np.array(6.0),
    )
    line = cli_main("show", p).one_line_error()
    assert re.search(r"model file .*long\.npz: 2000000 time steps; at most 10000 \(limits\.MAX_MODEL_STEPS\)", line), (
        line
    )


def test_a_model_array_too_large_to_decompress_is_refused_by_its_declared_size(tmp_path, cli_main, arrays, monkeypatch):
    big = np.zeros(((limits.MAX_MODEL_ARRAY_BYTES // 8) + 1,))  # 64 MiB + 8 bytes; a few hundred kB compressed
    p = _npz(tmp_path / "big.npz", arrays, compressed=True, time_axis=big)
    assert p.stat().st_size < 1 << 20
    read = []
    real = np.lib.npyio.NpzFile.__getitem__
    monkeypatch.setattr(np.lib.npyio.NpzFile, "__getitem__", lambda self, k: (read.append(k), real(self, k))[1])
    line = cli_main("show", p).one_line_error()
    assert re.search(
        r"model file .*big\.npz: array 'time_axis' is 67,10\d,\d{3} bytes decompressed; at most 67,108,864 are read",
        line,
    ), line
    assert read == []  # refused from the zip directory, nothing decompressed


def test_a_run_of_too_many_control_steps_is_refused_before_building(tmp_path, cli_main, arrays):
    """A model of 10,000 steps at 20 Hz (500 s) under a 1000 Hz controller: 500,000 steps of
    precomputed gains."""
    p = _npz(tmp_path / "long.npz", arrays, time_axis=np.linspace(0.0, 100.0, 10_000), rate_hz=np.array(20.0))
    cfg = tmp_path / "s.yaml"
    cfg.write_text(f"control_rate_hz: 1000.0\nmodel: {p}\narm: !KinematicArm {{ik_rate_hz: 1000.0}}\n")
    line = cli_main("simulate", "--config", cfg, "--no-replay").one_line_error()
    assert re.search(r"500 s at 1000 Hz is 500000 control steps; at most 100000 \(limits\.MAX_CONTROL_STEPS\)", line), (
        line
    )


def test_the_bounds_leave_the_protocol_room():
    """Every bound is far above what the paper needs (and the shipped model passes)."""
    from drake_duallqr.protocol import CONTROL_RATE_HZ, GRASP_CONTROL_RATE_HZ, LOG_RATE_HZ, RHOS

    m = load_model()
    assert m.n_steps * 100 <= limits.MAX_MODEL_STEPS and m.n_steps / m.rate_hz * 30 <= limits.MAX_TASK_DURATION_S
    assert len(RHOS) * 40 <= limits.MAX_GRID_VALUES and 10 * 100 <= limits.MAX_TRIALS
    assert GRASP_CONTROL_RATE_HZ * 8 <= limits.MAX_CONTROL_RATE_HZ and LOG_RATE_HZ * 30 <= limits.MAX_LOG_RATE_HZ
    assert (
        m.n_steps / m.rate_hz * GRASP_CONTROL_RATE_HZ * 50 <= limits.MAX_CONTROL_STEPS
        and CONTROL_RATE_HZ >= limits.MIN_MODEL_RATE_HZ * 60
    )
