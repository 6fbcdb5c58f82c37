"""A sweep's manifest, ``_sweep.json``: what the results in a directory were made from.

It holds the sweep's design (every :class:`~drake_duallqr.experiments.sweep_design.SweepSpec`
field, at the top level as before), the number of planned runs, and a SHA-256 of every
input: the model file (the shipped one too) and the scenario preset the runs are built
from (its YAML file and the :class:`~drake_duallqr.scenario.Scenario` defaults). A
resume into the directory must match all of it: a model retrained in place, or a
changed preset, would otherwise mix two kinds of results in one table without a word.
A manifest written before the inputs were recorded (no ``inputs`` key) is accepted when
its design matches, and gets them from then on; :func:`check_resume` says so in a note.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

from drake_duallqr._paths import quote

__all__ = ["MANIFEST", "file_sha256", "scenario_sha256", "sweep_inputs", "make_manifest", "check_resume"]

#: The manifest's name in a results directory ("_": invisible to Parquet readers).
MANIFEST = "_sweep.json"


def file_sha256(path) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def scenario_sha256(preset: str) -> str:
    """Hex SHA-256 of what a preset's scenario is made from: its packaged YAML file and
    the Scenario defaults it fills in (Drake's config structs among them, by their fields)."""
    from drake_duallqr import scenario as S

    h = hashlib.sha256((S._PRESET_DIR / f"{preset}.yaml").read_bytes())
    h.update(json.dumps(dataclasses.asdict(S.Scenario()), sort_keys=True, default=str).encode())
    return h.hexdigest()


def sweep_inputs(spec, model_sha256: str | None = None) -> dict:
    """``{"model": {path, sha256}, "scenario": {preset, sha256}}`` of a validated spec (the
    model: its file, or the shipped model of its conventions). ``model_sha256``: the hash
    of the bytes the caller read (and will run), instead of reading the file again."""
    from drake_duallqr.conventions import shipped_model_path

    model = Path(spec.model) if spec.model else Path(shipped_model_path(spec.conventions))
    return {
        "model": {"path": str(model), "sha256": model_sha256 or file_sha256(model)},
        "scenario": {"preset": spec.preset, "sha256": scenario_sha256(spec.preset)},
    }


def make_manifest(spec, inputs: dict) -> dict:
    """The manifest of a validated spec: its fields, ``n_runs`` and ``inputs``."""
    return {**json.loads(json.dumps(dataclasses.asdict(spec))), "n_runs": spec.n_runs, "inputs": inputs}


#: Design fields that are sets of values: their order only orders the runs, whose ids do
#: not depend on it, so a resume listing them in another order is the same sweep.
SET_FIELDS = ("controllers", "rhos", "axes", "amplitudes", "goals")


def _canonical(name: str, value):
    if name in SET_FIELDS and isinstance(value, list):
        return sorted(set(json.dumps(v, sort_keys=True) for v in value))
    return value


def _short(sha: str) -> str:
    return sha[:12]


def check_resume(out_dir, manifest: dict, legacy: dict | None = None) -> str:
    """Refuse to resume into ``out_dir`` unless its manifest matches ``manifest``.

    ``legacy``: design fields older manifests lack, with the value they meant (for a
    mapping, also its keys an older manifest's mapping lacks). Returns a
    note for the user ("" when there is nothing to say): a manifest from before inputs
    were recorded is accepted when the design matches. Raises ValueError with one line
    saying what differs and how to start fresh."""
    out_dir = Path(out_dir)
    path = out_dir / MANIFEST
    if not path.exists():
        return ""
    fresh = f"to start fresh, choose another --out or delete {quote(out_dir)}"
    try:
        old = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as exc:
        raise ValueError(f"{quote(path)} is not a sweep manifest ({type(exc).__name__}); {fresh}") from None
    if not isinstance(old, dict):
        raise ValueError(f"{quote(path)} is not a sweep manifest; {fresh}")
    # A legacy mapping fills the keys of a recorded mapping too: a manifest written before
    # a convention switch existed ran that switch's then only (the paper's) value.
    old = {
        **(legacy or {}),
        **old,
        **{
            k: {**v, **old[k]}
            for k, v in (legacy or {}).items()
            if isinstance(v, dict) and isinstance(old.get(k), dict)
        },
    }
    pinned = isinstance(old.get("inputs"), dict) and "sha256" in old["inputs"].get("model", {})
    # A model pinned by its bytes is compared by them below, not by how its path was
    # spelled ('m.npz', './m.npz', an absolute path, a copy, "" for the shipped file).
    skip = ("n_runs", "inputs") + (("model",) if pinned else ())
    design = {k: v for k, v in manifest.items() if k not in skip}
    diff = sorted(k for k in design if _canonical(k, old.get(k)) != _canonical(k, design[k]))
    if diff:
        k = diff[0]
        raise ValueError(
            f"{quote(out_dir)} holds a different sweep ({k} {old.get(k)!r} there, {design[k]!r} here; see {quote(path)}); {fresh}"
        )
    if "inputs" not in old:
        return f"note: {quote(out_dir)} was started before sweeps recorded their inputs; the model and scenario are recorded from now on"
    for name, label in (("model", "the model file"), ("scenario", "the scenario preset")):
        then, now = old["inputs"].get(name, {}), manifest["inputs"][name]
        if then.get("sha256") != now["sha256"]:
            where = quote(now.get("path", now.get("preset", "")))
            if name == "model" and Path(str(then.get("path"))).absolute() != Path(now["path"]).absolute():
                raise ValueError(
                    f"{quote(out_dir)} holds a sweep of another model ({quote(then.get('path'))} there, sha256 {_short(str(then.get('sha256')))}; "
                    f"{where} here, sha256 {_short(now['sha256'])}): its results would mix two models; {fresh}"
                )
            raise ValueError(
                f"{label} {where} has changed since the sweep in {quote(out_dir)} started (sha256 {_short(str(then.get('sha256')))} then, "
                f"{_short(now['sha256'])} now): its results would mix two {name}s; {fresh}"
            )
    return ""
