"""Concurrency (P rows): an input rewritten while a command uses it, two commands writing
one output at once, a reader while a sweep writes."""

import os
import shutil
import subprocess
import sys
import threading

import pandas as pd
import pytest

from drake_duallqr import _atomic
from drake_duallqr.experiments import results as R
from drake_duallqr.experiments.manifest import file_sha256
from drake_duallqr.experiments.sweep import read_results, run_sweep
from drake_duallqr.experiments.sweep_design import SweepSpec
from drake_duallqr.learning.tpgmm import default_model_path

TINY = dict(controllers=("dual",), rhos=(0.0, 1.0), axes=("x",), amplitudes=("high",), goals=("central",))


@pytest.fixture(scope="module")
def other_model(tmp_path_factory):
    """A model that differs from the shipped one (K = 4)."""
    path = tmp_path_factory.mktemp("other") / "k4.npz"
    from drake_duallqr.cli import main

    assert main(["train", "--out", str(path), "-K", "4", "--quiet"]) == 0
    return path


def _rows(out):
    return read_results(out).drop(columns="wall_time_s").sort_values("run_id").reset_index(drop=True)


def test_a_model_rewritten_while_the_sweep_runs_changes_none_of_its_rows(tmp_path, other_model):
    """Before: chunks after the rewrite loaded the new model from the path, while the
    manifest held the old one's hash. Now the bytes hashed are the bytes run."""
    model = tmp_path / "m.npz"
    shutil.copy(default_model_path(), model)
    old_sha = file_sha256(model)
    spec = SweepSpec(**TINY, model=str(model))

    def rewrite(progress):
        if progress.done == 2 and file_sha256(model) == old_sha:  # one chunk done, one to go
            shutil.copy(other_model, model)  # duallqr train --out m.npz, in place

    run_sweep(spec, tmp_path / "s", workers=1, progress=rewrite)
    assert file_sha256(model) != old_sha  # the rewrite did land mid-sweep
    manifest = pd.read_json(tmp_path / "s" / "_sweep.json", typ="series")
    assert manifest["inputs"]["model"]["sha256"] == old_sha
    shutil.copy(default_model_path(), tmp_path / "ref.npz")  # the same bytes, untouched
    run_sweep(SweepSpec(**TINY, model=str(tmp_path / "ref.npz")), tmp_path / "ref", workers=1)
    pd.testing.assert_frame_equal(_rows(tmp_path / "s"), _rows(tmp_path / "ref"), check_exact=True)
    # and the difference is real: the other model gives other rows
    run_sweep(SweepSpec(**TINY, model=str(other_model)), tmp_path / "other", workers=1)
    assert not _rows(tmp_path / "other")[["accuracy", "translation_m"]].equals(
        _rows(tmp_path / "ref")[["accuracy", "translation_m"]]
    )


def test_the_sweep_runs_from_a_private_copy_hidden_from_readers(tmp_path):
    model = tmp_path / "m.npz"
    shutil.copy(default_model_path(), model)
    run_sweep(SweepSpec(**TINY, model=str(model)), tmp_path / "s", workers=1)
    snaps = list((tmp_path / "s" / "_inputs").glob("model-*.npz"))
    assert len(snaps) == 1 and snaps[0].read_bytes() == model.read_bytes()
    assert R.part_files(tmp_path / "s") == sorted((tmp_path / "s").glob("*.parquet"))  # no npz among the data


def test_two_writers_of_one_output_at_once_both_succeed_and_the_file_is_one_of_theirs(tmp_path):
    """Before: both wrote one fixed temporary name, so one failed (its rename found no
    file) and the target held the two writes interleaved."""
    target = tmp_path / "out.txt"
    texts = ["a" * 100_000, "b" * 50_000]
    barrier, errors = threading.Barrier(2), []

    def write(text):
        try:
            with _atomic.atomic_path(target) as tmp:
                with open(tmp, "w") as f:
                    f.write(text[: len(text) // 2])
                    f.flush()
                    barrier.wait(timeout=10)  # both are half-way through their file
                    f.write(text[len(text) // 2 :])
                barrier.wait(timeout=10)
        except Exception as exc:  # noqa: BLE001 - the test reports any failure
            errors.append(exc)

    threads = [threading.Thread(target=write, args=(t,)) for t in texts]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    assert target.read_text() in texts
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]  # no temporary left


def test_two_demos_commands_writing_one_file_at_once(tmp_path):
    out = tmp_path / "d.parquet"
    cmd = [sys.executable, "-m", "drake_duallqr.cli", "demos", "--out", str(out), "--quiet", "--n", "400"]
    procs = [subprocess.Popen([*cmd, "--seed", str(s)], stderr=subprocess.PIPE, text=True) for s in (1, 2)]
    errs = [p.communicate(timeout=300)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errs
    from drake_duallqr.learning.synthetic import generate_demonstrations

    got = pd.read_parquet(out)
    assert any(got.equals(generate_demonstrations(400, seed=s).reset_index(drop=True)) for s in (1, 2))
    assert [p.name for p in tmp_path.iterdir()] == ["d.parquet"]


def test_an_output_is_synced_before_its_rename_and_its_directory_after(tmp_path, monkeypatch):
    """The atomic writer never called fsync: after a power cut the new name could hold
    a zero-byte or truncated file."""
    synced = []
    real = _atomic.os.fsync

    def fsync(fd):
        import os

        synced.append(os.readlink(f"/proc/self/fd/{fd}"))
        real(fd)

    monkeypatch.setattr(_atomic.os, "fsync", fsync)
    _atomic.write_text(tmp_path / "a.txt", "x")
    assert len(synced) == 2
    assert synced[0].startswith(str(tmp_path / ".a.txt.")) and synced[1] == str(tmp_path)


def test_an_output_gets_the_mode_a_plain_write_would_give_it(tmp_path):
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    _atomic.write_text(tmp_path / "atomic.txt", "x")
    assert (tmp_path / "atomic.txt").stat().st_mode == plain.stat().st_mode


def test_a_reader_while_the_sweep_compacts_sees_every_run_once(tmp_path, monkeypatch):
    """A report lists the parts, then the sweep compacts (writes results-*.parquet and
    deletes the parts) before the report has read them all. Before: 'cannot read results
    ...: FileNotFoundError'. Now the reader lists again and reads the compacted file."""
    out = tmp_path / "s"
    out.mkdir()
    rows = [pd.DataFrame({"run_id": [f"r{i}"], "v": [float(i)]}) for i in range(3)]
    parts = [out / f"part-{i}.parquet" for i in range(3)]
    for p, df in zip(parts, rows):
        df.to_parquet(p)
    real = pd.read_parquet
    state = {"compacted": False}

    def read(path, *a, **k):
        if not state["compacted"] and path == parts[1]:  # the sweep compacts between two reads
            pd.concat(rows).to_parquet(out / "results-9.parquet")
            for p in parts:
                p.unlink()
            state["compacted"] = True
        return real(path, *a, **k)

    monkeypatch.setattr(R.pd, "read_parquet", read)
    df = R.read_results(out)
    assert sorted(df["run_id"]) == ["r0", "r1", "r2"]


def test_a_second_sweep_in_a_directory_a_sweep_is_running_in_is_refused(tmp_path, refused):
    """Before: both checked the directory, both wrote their manifest (the last won) and
    both ran every run, or two designs' parts mixed in one directory."""
    from drake_duallqr.experiments.sweep_dir import locked

    out = tmp_path / "s"
    out.mkdir()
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
    with locked(out):  # as a running sweep holds it
        line = refused("sweep", "--rho=0", *one, "--out", out, keep=[out])
    assert line.endswith(
        "another sweep is running in '" + str(out) + "': wait for it to end, or choose another --out "
        "(two sweeps in one directory would run every run twice)"
    ), line
    with locked(out):
        with pytest.raises(ValueError, match="another sweep is running"):
            run_sweep(SweepSpec(**TINY), out, workers=1)
    run_sweep(SweepSpec(**{**TINY, "rhos": (0.0,)}), out, workers=1)  # free again: it runs
    assert len(read_results(out)) == 2


def test_a_running_sweep_holds_the_lock_until_it_ends(tmp_path):
    from drake_duallqr.experiments.sweep_dir import check_unlocked

    out = tmp_path / "s"
    seen = []

    def progress(p):
        try:
            check_unlocked(out)
            seen.append("free")
        except ValueError:
            seen.append("held")

    run_sweep(SweepSpec(**TINY), out, workers=1, progress=progress)
    assert set(seen) == {"held"}
    check_unlocked(out)  # released


def test_a_model_rewritten_while_grasp_runs_changes_none_of_its_trials(tmp_path, other_model):
    """grasp's workers loaded --model by its path when their first trial came: the same
    mixing as the sweep's. They now load a private copy of the bytes read at the start."""
    from drake_duallqr.experiments.grasp import run_grasp_experiment

    model = tmp_path / "m.npz"
    shutil.copy(default_model_path(), model)
    old = model.read_bytes()

    def rewrite(progress):
        if progress.done == 1 and model.read_bytes() == old:
            shutil.copy(other_model, model)

    kw = dict(rhos=(-1.2, 0.0), trials=1, workers=1, keep_runs=())
    df, _ = run_grasp_experiment(tmp_path / "g", model=str(model), progress=rewrite, **kw)
    assert model.read_bytes() != old
    shutil.copy(default_model_path(), tmp_path / "ref.npz")
    ref, _ = run_grasp_experiment(tmp_path / "ref", model=str(tmp_path / "ref.npz"), **kw)
    cols = [c for c in df.columns if "wall" not in c]
    pd.testing.assert_frame_equal(df[cols], ref[cols], check_exact=True)


def test_a_pinned_model_is_a_private_copy_removed_afterwards(tmp_path):
    from drake_duallqr.experiments.inputs import pinned_model

    model = tmp_path / "m.npz"
    shutil.copy(default_model_path(), model)
    with pinned_model(model) as (copy, sha):
        assert copy != str(model) and open(copy, "rb").read() == model.read_bytes() and sha == file_sha256(model)
        model.write_bytes(b"rewritten")
        assert open(copy, "rb").read() != b"rewritten"
    assert not os.path.exists(copy)
    with pinned_model("") as (copy, sha):  # the shipped model: used as it is
        assert (copy, sha) == ("", None)
