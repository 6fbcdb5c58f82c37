"""A sweep's results: the one loader, shared by the sweep (resume, compaction) and the report.

A results directory is a Parquet *dataset*: its data are the ``*.parquet`` files under
it whose path below the directory has no part starting with ``.`` or ``_``. Those are
the names pyarrow's dataset discovery skips, so ``pandas.read_parquet(results_dir)``
and :func:`read_results` read the same files; the sweep keeps its temporary parts
(``.part-*.tmp``) and its manifest (``_sweep.json``) under such names, and the report
writes into ``_report/`` (:mod:`drake_duallqr.experiments.report.write_report`).

The sweep writes one part per chunk and, when it completes, one compacted file
(``results-*.parquet``) before it deletes the parts, so for a moment a run can be on disk
twice: every reader keeps the first row of a ``run_id``.

Two levels:

* :func:`read_results` - the rows as stored, one per ``run_id`` (the sweep resumes and
  compacts from it; it accepts a directory without parts).
* :func:`load_results` - for analysis: the required columns checked, known controllers,
  axes and levels, ``rho`` rounded, metrics as float, and the oscillation group added
  (:func:`add_oscillation`); :func:`usable_runs` then sets aside the runs statistics must
  not use.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from drake_duallqr.protocol import AMPLITUDE_LEVELS, AXES, CONTROLLERS, POSITION_AXES

__all__ = [
    "REQUIRED_COLUMNS",
    "EXCLUDED_STATUSES",
    "ROTATION_METRICS",
    "is_hidden",
    "part_files",
    "read_results",
    "run_ids",
    "planned_runs",
    "load_results",
    "add_oscillation",
    "metric_columns",
    "usable_runs",
]

#: Columns the analysis reads; a results table without any of them is rejected.
REQUIRED_COLUMNS = (
    "run_id",
    "controller",
    "rho",
    "axis",
    "amplitude_level",
    "goal",
    "accuracy",
    "translation_m",
    "rotation_rad",
    "rotation_chord",
    "status",
)
#: Run statuses left out of every statistic (and counted).
EXCLUDED_STATUSES = ("error", "nan")
#: The two rotation distances: the paper's angle formula, the authors' quaternion chord.
ROTATION_METRICS = ("rotation_rad", "rotation_chord")

# Prefixes of names a Parquet dataset reader skips (pyarrow's ignore_prefixes default).
_HIDDEN = (".", "_")


def is_hidden(relative_path) -> bool:
    """True when a path inside a results directory is not data for a Parquet reader.

    Parameters
    ----------
    relative_path : path relative to the results directory.
    """
    return any(part.startswith(_HIDDEN) for part in Path(relative_path).parts)


def part_files(path) -> list:
    """The Parquet files of a results directory, sorted: parts and the compacted file.

    Parameters
    ----------
    path : results directory.

    Returns
    -------
    list of pathlib.Path
        Every ``*.parquet`` file below ``path`` (any depth, as a dataset reader sees
        them) that :func:`is_hidden` does not skip.
    """
    p = Path(path)
    return sorted(f for f in p.rglob("*.parquet") if f.is_file() and not is_hidden(f.relative_to(p)))


def _read_all(path):
    """``(rows, files)``: every file of ``path`` read and concatenated, repeats kept.

    Rows are a DataFrame with no columns when there is no file; empty files are left out
    of the concatenation (their column types would pollute it) unless all are empty.
    """
    p = Path(path)
    if p.is_file():
        files = [p]
    elif p.is_dir():
        files = part_files(p)
    else:
        raise FileNotFoundError(f"results not found: {p} (expected a Parquet file or a directory of part files)")
    # Files are read one by one: a part whose all-None column was stored as null type
    # would make a whole-directory read fail on the schema merge.
    frames = []
    for attempt in range(_RELIST):
        try:
            frames = [_read_part(f) for f in files]
            break
        except ValueError as exc:
            if p.is_dir() and (p / "_sweep.json").is_file():  # a sweep's part, damaged (a power cut)
                raise ValueError(
                    f"{exc} (a damaged part: rerun the sweep's command, which sets it aside and runs its runs again)"
                ) from None
            raise
        except FileNotFoundError:
            # A running sweep compacted its parts into one file (written before the parts
            # are deleted) while this reader went through them: list again.
            if not p.is_dir() or attempt == _RELIST - 1:
                raise
            files = part_files(p)
    if not frames:
        return pd.DataFrame(), files
    full = [f for f in frames if len(f)]
    if not full:
        return frames[0], files
    return (pd.concat(full, ignore_index=True) if len(full) > 1 else full[0]), files


_RELIST = 5  # listings of a directory a reader tries while a sweep compacts it


def _read_part(f):
    try:
        return pd.read_parquet(f)
    except FileNotFoundError:
        raise
    except Exception as e:  # pyarrow raises several types; the user needs one message
        raise ValueError(f"cannot read results {f} as Parquet: {type(e).__name__}: {e}") from None


def _drop_repeats(df):
    """``(df, n)``: the first row of each ``run_id``, and how many rows were dropped."""
    n = int(df["run_id"].duplicated().sum())
    return df.drop_duplicates("run_id", keep="first").reset_index(drop=True), n


def read_results(path) -> pd.DataFrame:
    """The stored rows of a sweep, one per ``run_id``, unchecked.

    Parameters
    ----------
    path : a Parquet file or a results directory (:func:`part_files`).

    Returns
    -------
    pandas.DataFrame
        The rows in file order, the first of each ``run_id`` kept; a DataFrame without
        columns when a directory holds no part yet.

    Raises
    ------
    FileNotFoundError
        When ``path`` does not exist.
    ValueError
        When a file is not readable as Parquet, or rows have no ``run_id`` column.
    """
    df, _ = _read_all(path)
    if df.empty and not len(df.columns):
        return df
    if "run_id" not in df.columns:
        raise ValueError(f"results {path} have no run_id column; found {list(df.columns)}")
    return _drop_repeats(df)[0]


def run_ids(path) -> set:
    """The ``run_id`` of every run stored under ``path``; empty when there is none yet."""
    if not Path(path).exists():
        return set()
    df = read_results(path)
    return set(df["run_id"]) if "run_id" in df.columns else set()


def planned_runs(path):
    """How many runs the sweep that wrote the results directory ``path`` planned (its
    manifest's ``n_runs``); None for a single file, a directory without a manifest, or a
    manifest from before it recorded the count."""
    manifest = Path(path) / "_sweep.json"
    if not manifest.is_file():
        return None
    try:
        n = json.loads(manifest.read_text()).get("n_runs")
    except (ValueError, UnicodeDecodeError, AttributeError):
        return None
    return int(n) if isinstance(n, int) else None


def add_oscillation(df):
    """Add the paper's oscillation-group column.

    Parameters
    ----------
    df : pandas.DataFrame with columns ``axis`` and ``amplitude_level``.

    Returns
    -------
    pandas.DataFrame
        A copy with a string column ``oscillation``: ``"none"``, or ``"<level>, position"``
        for axes x, y, z and ``"<level>, orientation"`` for roll, pitch, yaw (one of
        :data:`~drake_duallqr.experiments.paper_results.OSCILLATION_GROUPS`).

    Raises
    ------
    ValueError
        On an axis or level outside the protocol's.
    """
    axis = df["axis"].astype(str).to_numpy()
    level = df["amplitude_level"].astype(str).to_numpy()
    bad_axis = sorted(set(axis) - set(AXES))
    bad_level = sorted(set(level) - set(AMPLITUDE_LEVELS))
    if bad_axis or bad_level:
        raise ValueError(
            f"unknown oscillation: axis values {bad_axis} (expected {', '.join(AXES)}), "
            f"amplitude_level values {bad_level} (expected {', '.join(AMPLITUDE_LEVELS)})"
        )
    kind = np.where(np.isin(axis, POSITION_AXES), "position", "orientation")
    # A target that does not move is "none" whichever of the two columns says so.
    still = (axis == "none") | (level == "none")
    out = df.copy()
    out["oscillation"] = np.where(still, "none", np.char.add(np.char.add(level.astype(str), ", "), kind))
    return out


def load_results(path):
    """Read a sweep's results for analysis, and check them.

    Parameters
    ----------
    path : a Parquet file or a results directory (:func:`part_files`).

    Returns
    -------
    pandas.DataFrame
        Every run once (excluded runs included, see :func:`usable_runs`; a repeated
        ``run_id`` keeps its first row, the number dropped is in
        ``attrs["duplicate_rows_dropped"]``), ``rho`` rounded to 1e-6 so grid values
        compare equal, metric columns as float, plus ``oscillation``.

    Raises
    ------
    FileNotFoundError
        When the path does not exist.
    ValueError
        When it is not readable as Parquet, has no rows, lacks one of
        :data:`REQUIRED_COLUMNS`, or holds an unknown controller, axis or level.
    """
    p = Path(path)
    df, files = _read_all(p)
    if not files:
        raise ValueError(f"results {p}: no Parquet part files in the directory")
    if df.empty:
        raise ValueError(f"results {p} have no rows")
    missing = [c for c in REQUIRED_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(
            f"results {p} lack columns {missing}; expected at least {list(REQUIRED_COLUMNS)}, found {list(df.columns)}"
        )
    unknown = sorted(set(df["controller"].astype(str)) - set(CONTROLLERS))
    if unknown:
        raise ValueError(f"results {p}: unknown controller values {unknown} (expected {', '.join(CONTROLLERS)})")
    df, n_dup = _drop_repeats(df)
    df["controller"] = df["controller"].astype(str)
    df["status"] = df["status"].astype(str)
    df["rho"] = pd.to_numeric(df["rho"], errors="coerce").astype(float).round(6)
    if df["rho"].isna().any():
        raise ValueError(f"results {p}: {int(df['rho'].isna().sum())} rows have no numeric rho")
    for c in ("accuracy", "translation_m", "rotation_rad", "rotation_chord"):
        df[c] = pd.to_numeric(df[c], errors="coerce").astype(float)
    df = add_oscillation(df)
    df.attrs["duplicate_rows_dropped"] = n_dup
    return df


def metric_columns(rotation_metric="rotation_rad"):
    """Table-1 metric name -> results column.

    Parameters
    ----------
    rotation_metric : ``"rotation_rad"`` (paper's formula) or ``"rotation_chord"`` (what
        the authors' analysis code summed; the one to compare with Table 1).
    """
    if rotation_metric not in ROTATION_METRICS:
        raise ValueError(f"rotation_metric must be one of {ROTATION_METRICS}, got {rotation_metric!r}")
    return {"accuracy": "accuracy", "translation": "translation_m", "rotation": rotation_metric}


def usable_runs(df, rotation_metric="rotation_rad"):
    """Split off the runs that statistics must not use, and count them.

    Parameters
    ----------
    df : results as from :func:`load_results`.
    rotation_metric : the rotation column whose finiteness is required.

    Returns
    -------
    usable : pandas.DataFrame, the rows with an accepted status and finite metrics.
    counts : dict with ``total``, ``usable``, ``excluded``, ``excluded_by_status``
        (status -> rows), ``excluded_nan_metrics`` (rows with an accepted status but a
        non-finite metric), ``status_counts`` (all rows), ``ik_stuck_used`` and
        ``duplicate_rows_dropped`` (by :func:`load_results`).
    """
    cols = list(metric_columns(rotation_metric).values())
    finite = np.isfinite(df[cols].to_numpy(dtype=float)).all(axis=1)
    bad_status = df["status"].isin(EXCLUDED_STATUSES).to_numpy()
    keep = finite & ~bad_status
    usable = df[keep].copy()
    counts = {
        "total": int(len(df)),
        "usable": int(keep.sum()),
        "excluded": int((~keep).sum()),
        "excluded_by_status": {str(k): int(v) for k, v in df.loc[bad_status, "status"].value_counts().items()},
        "excluded_nan_metrics": int((~finite & ~bad_status).sum()),
        "status_counts": {str(k): int(v) for k, v in df["status"].value_counts().items()},
        "ik_stuck_used": int((usable["status"] == "ik_stuck").sum()),
        "duplicate_rows_dropped": int(df.attrs.get("duplicate_rows_dropped", 0)),
    }
    return usable, counts
