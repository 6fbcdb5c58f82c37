"""The report of a sweep: every analysis run on its results, and the files written.

:func:`write_report` is what ``duallqr report`` calls. By default it writes into
``RESULTS/_report`` (:func:`default_report_dir`): the leading ``_`` keeps the results
directory a Parquet dataset (``pandas.read_parquet(RESULTS)`` skips it, as
:func:`~drake_duallqr.experiments.results.part_files` does), and it refuses a report
directory inside the results under a name a Parquet reader would read.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from drake_duallqr._atomic import atomic_path
from drake_duallqr._paths import check_output_dir, quote
from drake_duallqr.experiments.paper_results import CHOSEN_RHO
from drake_duallqr.experiments.report.claims import check_claims
from drake_duallqr.experiments.report.figures import plot_accuracy_distance
from drake_duallqr.experiments.report.formatting import (
    format_claims_markdown,
    format_comparison_markdown,
    format_headline_markdown,
    format_selection_markdown,
    format_table1_latex,
    format_table1_markdown,
)
from drake_duallqr.experiments.report.selection import SELECTION_RULES, at_rho, chosen_rhos, select_rho
from drake_duallqr.experiments.report.table1 import compare_with_paper, headline, small_sample_caveat, table1
from drake_duallqr.experiments.results import is_hidden, load_results, metric_columns, planned_runs, usable_runs
from drake_duallqr.protocol import REQUIRED_ACCURACY

__all__ = ["REPORT_DIR", "REPORT_FILES", "default_report_dir", "write_report"]

#: Name of the default report directory inside a results directory.
REPORT_DIR = "_report"
#: The files :func:`write_report` writes.
REPORT_FILES = (
    "fig_accuracy_distance.png",
    "table1.md",
    "table1.tex",
    "table1_vs_paper.md",
    "headline.md",
    "claims.md",
    "report.md",
    "summary.json",
)


def default_report_dir(results_path) -> Path:
    """Where the report of ``results_path`` goes unless told: ``RESULTS/_report`` for a
    directory, ``_<stem>_report`` beside a single Parquet file."""
    p = Path(results_path)
    if p.is_file():
        return p.with_name(f"_{p.stem}_report")
    return p / REPORT_DIR


def _check_out_dir(results_path, out_dir):
    """Refuse a report directory that would turn the results into a non-dataset."""
    res = Path(results_path)
    if not res.is_dir():
        return
    try:
        rel = Path(out_dir).resolve().relative_to(res.resolve())
    except ValueError:  # outside the results directory
        return
    if not is_hidden(rel):
        raise ValueError(
            f"report directory {out_dir} is inside the results directory {res} under a name Parquet readers read "
            f"(pandas.read_parquet('{res}') would fail on the report's files); choose a name starting with '_' "
            f"(the default is {default_report_dir(res)}) or a directory outside the results"
        )


def _jsonable(obj):
    """NaN -> None and numpy scalars -> Python, recursively (strict JSON)."""
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if obj is pd.NA:
        return None
    return obj


def _records(frame):
    return _jsonable(frame.to_dict(orient="records"))


def _has_rhos(df, rhos):
    """True when every method in ``rhos`` has runs at its rho."""
    return all(len(at_rho(df, m, r)) for m, r in rhos.items())


def _rho_list(rhos):
    return ", ".join(f"{m} {r:g}" for m, r in rhos.items())


def write_report(results_path, out_dir=None, rotation_metric="rotation_rad", partial=False):
    """Analyse a sweep and write the report files.

    Files in ``out_dir`` (:data:`REPORT_FILES`, each written atomically): ``report.md``
    (counts, selection, links), ``fig_accuracy_distance.png``, ``table1.md``,
    ``table1.tex``, ``table1_vs_paper.md``, ``headline.md``, ``claims.md``,
    ``summary.json``. Table 1 uses our selected rhos; where the sweep has the paper's
    rhos (:data:`~drake_duallqr.experiments.paper_results.CHOSEN_RHO`) and they differ
    from ours, the comparison and headline are repeated at the paper's rhos.

    Parameters
    ----------
    results_path : Parquet file or results directory.
    out_dir : output directory (created); default :func:`default_report_dir`. Inside a
        results directory its name must start with ``_`` or ``.``.
    rotation_metric : ``"rotation_rad"`` (paper's formula) or ``"rotation_chord"`` (the
        authors' code, the like-for-like comparison with the paper's rotation column).
    partial : report a sweep that has not finished (its manifest plans more runs than
        there are); without it such results are refused, since every table would
        silently lack runs. The report says how many are missing.

    Returns
    -------
    dict
        The content of ``summary.json``.
    """
    metric_columns(rotation_metric)  # fail early on a bad name
    out = Path(default_report_dir(results_path) if out_dir is None else out_dir)
    _check_out_dir(results_path, out)
    check_output_dir(out, "the report directory", {"RESULTS": results_path}, create_parents=True)
    from drake_duallqr.plots import check_plotting

    check_plotting()  # its figure: MPLBACKEND, before any file is written
    raw = load_results(results_path)
    planned = planned_runs(results_path)
    missing = planned - len(raw) if planned is not None and planned > len(raw) else 0
    if missing and not partial:
        raise ValueError(
            f"results {quote(results_path)} are incomplete: {missing} of {planned} planned runs are missing "
            f"(an interrupted sweep: rerun the same duallqr sweep command to finish it, or report the {len(raw)} "
            "runs there are with --partial)"
        )
    df, counts = usable_runs(raw, rotation_metric)
    if df.empty:
        raise ValueError(f"results {results_path}: none of {counts['total']} runs is usable ({counts})")
    out.mkdir(parents=True, exist_ok=True)

    selections = {rule: select_rho(df, rule=rule) for rule in SELECTION_RULES}
    chosen = chosen_rhos(selections["paper"])
    tab = table1(df, chosen, rotation_metric)
    cmp = compare_with_paper(tab)
    hl = headline(tab)
    claims = check_claims(df, chosen)
    caveat = small_sample_caveat(tab)

    paper_rhos = {m: CHOSEN_RHO[m] for m in chosen}
    at_paper = None
    if paper_rhos != chosen and _has_rhos(df, paper_rhos):
        tab_p = table1(df, paper_rhos, rotation_metric)
        at_paper = {
            "table1": tab_p,
            "comparison": compare_with_paper(tab_p),
            "headline": headline(tab_p),
            "claims": check_claims(df, paper_rhos),
        }

    chord_note = ""
    if rotation_metric == "rotation_rad":
        chord_note = (
            "\nNote: the paper's rotation column was computed by the authors' code as a sum of quaternion "
            "chords (about half the angle for small steps); rotation here is the paper's formula "
            "(`rotation_rad`). Use `rotation_metric='rotation_chord'` for a like-for-like rotation column.\n"
        )
    files = {}

    def write(name, text):
        with atomic_path(out / name) as tmp:
            tmp.write_text(text)
        files[name] = str(out / name)

    files["fig_accuracy_distance.png"] = str(
        plot_accuracy_distance(df, out / "fig_accuracy_distance.png", rotation_metric)
    )
    write("table1.md", format_table1_markdown(tab, f"Table 1 reproduced (rhos: {_rho_list(chosen)})"))
    write("table1.tex", format_table1_latex(tab))
    text = (
        "# Table 1: ours against the paper\n"
        + chord_note
        + "\n"
        + format_comparison_markdown(cmp, f"At our selected rhos ({_rho_list(chosen)})")
    )
    hl_text = "# Headline percentages\n" + chord_note + "\n" + format_headline_markdown(hl, "At our selected rhos")
    if at_paper is not None:
        title = f"At the paper's rhos ({_rho_list(CHOSEN_RHO)})"
        text += "\n" + format_comparison_markdown(at_paper["comparison"], title)
        hl_text += "\n" + format_headline_markdown(at_paper["headline"], title)
    elif paper_rhos == chosen:
        text += "\nOur selected rhos are the paper's.\n"
    else:
        text += "\nThe sweep lacks some of the paper's rhos; no comparison at the paper's rhos.\n"
    write("table1_vs_paper.md", text)
    write("headline.md", hl_text)
    claims_text = format_claims_markdown(claims)
    if at_paper is not None:  # the paper judged its claims at its rhos: so do we, beside ours
        claims_text = (
            format_claims_markdown(claims, f"At our selected rhos ({_rho_list(chosen)})")
            + "\n"
            + format_claims_markdown(
                at_paper["claims"], f"At the paper's rhos ({_rho_list(CHOSEN_RHO)})", heading=False
            )
        )
    write("claims.md", claims_text)

    excluded = ", ".join(f"{k} {v}" for k, v in counts["excluded_by_status"].items()) or "none"
    if planned is not None:
        counts["planned"], counts["missing"] = planned, missing
    report = (
        [
            "# Simulation experiment: report",
            "",
            f"Results: `{results_path}`; rotation column `{rotation_metric}`.",
            "",
            f"Runs: {counts['total']} in all, {counts['usable']} used, {counts['excluded']} excluded "
            f"(by status: {excluded}; non-finite metrics with an accepted status: {counts['excluded_nan_metrics']}). "
            f"Runs with status ik_stuck kept in the statistics: {counts['ik_stuck_used']}. "
            f"Repeated run_id rows dropped: {counts['duplicate_rows_dropped']}. "
            f"Status counts: {', '.join(f'{k} {v}' for k, v in counts['status_counts'].items())}.",
            "",
        ]
        + ([f"**{caveat[:1].upper() + caveat[1:]}.**", ""] if caveat else [])
        + (
            [
                f"**Partial report**: {missing} of the sweep's {planned} planned runs are missing (the sweep did not finish).",
                "",
            ]
            if missing
            else []
        )
        + [
            format_selection_markdown(selections),
            "Files: " + ", ".join(f"[{n}]({n})" for n in files if n != "report.md") + ", [summary.json](summary.json).",
            "",
            "![accuracy and distance against rho](fig_accuracy_distance.png)",
            "",
        ]
    )
    write("report.md", "\n".join(report))

    summary = {
        "results_path": str(results_path),
        "rotation_metric": rotation_metric,
        "counts": counts,
        "required_accuracy": REQUIRED_ACCURACY,
        "chosen_rho": chosen,
        "caveat": caveat,
        "paper_chosen_rho": dict(CHOSEN_RHO),
        "selection": {rule: {m: s.as_dict() for m, s in sel.items()} for rule, sel in selections.items()},
        "table1": _records(tab),
        "comparison": _records(cmp),
        "headline": _records(hl),
        "claims": claims,
        "at_paper_rho": None
        if at_paper is None
        else {k: v if k == "claims" else _records(v) for k, v in at_paper.items()},
        "files": dict(files, **{"summary.json": str(out / "summary.json")}),
    }
    summary = _jsonable(summary)
    with atomic_path(out / "summary.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=1, allow_nan=False))
    return summary
