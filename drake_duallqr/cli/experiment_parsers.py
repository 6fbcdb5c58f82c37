"""The parsers of the experiment commands: sweep, grasp, ablation, beyond, sensitivity,
attribution and report (:mod:`.experiments`)."""

from __future__ import annotations

from pathlib import Path

from drake_duallqr.cli.experiments import (
    cmd_ablation,
    cmd_attribution,
    cmd_beyond,
    cmd_grasp,
    cmd_report,
    cmd_sensitivity,
    cmd_sweep,
)
from drake_duallqr.cli.help import add_command
from drake_duallqr.cli.options import (
    _add_convention_args,
    _add_executor_args,
    _csv_list,
    _em_seeds_arg,
    _positive_float,
    _positive_int,
    _rho_range,
    _seed,
)

__all__ = ["add_experiment_parsers"]


def add_experiment_parsers(sub, common) -> None:
    """sweep, grasp, ablation, beyond, sensitivity, attribution and report on ``sub`` (the
    subparsers of :func:`.parser.build_parser`), each with the options of ``common`` (--verbose, --quiet)."""
    w = add_command(
        sub,
        "sweep",
        common,
        help="run the paper's simulation factorial (resumable Parquet dataset)",
        description="Run the paper's simulation factorial: every controller at every control cost rho "
        "against every oscillation (axis and amplitude) and goal, one simulate per combination, on worker "
        "processes or a Dask cluster. The runs go to a Parquet dataset in --out as they finish; an "
        "interrupted sweep resumes where it stopped when run again with the same options. duallqr report "
        "turns the dataset into Table 1 and the figures.",
        examples="""
            # a subset for a first look (results/quick), then its report
            duallqr sweep --preset quick && duallqr report results/quick
            # DualLQR against InfLQR at three control costs, into a directory of your own
            duallqr sweep --preset quick --controllers dual,inf --rho -1,0,1 --out results/mine
            # the paper's 13,167 runs (hours; resumable), on 8 worker processes
            duallqr sweep --workers 8
        """,
    )
    w.add_argument(
        "--preset",
        choices=["paper", "quick"],
        default="paper",
        help="paper: the full 13,167-run factorial; quick: a subset for a first look (default paper)",
    )
    w.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="results directory (default results/PRESET); a new one, or one this sweep started (resumed only with the same options and inputs)",
    )
    _add_executor_args(w)
    w.add_argument("--controllers", type=_csv_list("controllers"), help="subset, e.g. dual,inf")
    w.add_argument("--rho", type=_rho_range, help="rho values: start:stop:step or a comma list")
    w.add_argument("--axes", type=_csv_list("axes"), help="oscillation axes, e.g. x,roll")
    w.add_argument("--amplitudes", type=_csv_list("levels"), help="amplitude levels, e.g. low,high")
    w.add_argument("--goals", type=_csv_list("goals"), help="goal names, e.g. central,x+")
    w.add_argument(
        "--model", type=Path, metavar="FILE", help="model file (default the shipped model of the conventions)"
    )
    _add_convention_args(
        w, "run every run as the paper's equations or as the authors' code (run ids and --out default say which)"
    )
    w.add_argument(
        "--decay",
        type=_positive_float,
        default=None,
        help="damped oscillation: decay time constant, s (default none, as the paper)",
    )
    w.add_argument("--random-phase", action="store_true", help="a seeded random oscillation phase per run (default 0)")
    w.add_argument(
        "--axis2",
        choices=["x", "y", "z", "roll", "pitch", "yaw"],
        default=None,
        help="add a second oscillation axis to every run",
    )
    w.add_argument("--amplitude2", choices=["low", "medium", "high"], default=None, help="level of the second axis")
    w.add_argument(
        "--json", action="store_true", help="print the sweep's summary (runs, time, not ok) as one JSON document"
    )
    w.set_defaults(func=cmd_sweep)

    g = add_command(
        sub,
        "grasp",
        common,
        help="the apple-grasping experiment (grasp preset): trials per control cost",
        description="The paper's apple-grasping experiment in simulation: trials per control cost rho in the "
        "grasp preset (a dynamic arm behind UR's servoJ filter, the motion-capture delay, the bellows "
        "suction cup), each against the pendulum apple released at a seeded angle and phase. Prints the "
        "successes, times to grasp, contacts and bounces per rho beside the paper's; writes the trials "
        "(Parquet), summary.json and the figures to --out.",
        examples="""
            # two trials at two control costs (a minute)
            duallqr grasp --rho=-1.2,0 --trials 2 --out results/grasp-try
            # the paper's 110 attempts (rho -3.0 .. 0.0, ten trials each)
            duallqr grasp
        """,
    )
    g.add_argument("--rho", type=_rho_range, help="control costs (default -3.0:0.0:0.3, the paper's range)")
    g.add_argument("--trials", type=_positive_int, default=10, help="trials per control cost (default 10)")
    g.add_argument("--seed", type=_seed, default=0, help="random seed of the release angles and phases (default 0)")
    g.add_argument(
        "--controller",
        choices=["dual", "inf", "single"],
        default="dual",
        help="DualLQR, InfLQR or Single LQR (default dual, as the paper)",
    )
    g.add_argument("--model", type=Path, metavar="FILE", help="model file (default the shipped model)")
    g.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        default=Path("results/grasp"),
        help="output directory (default results/grasp)",
    )
    g.add_argument(
        "--latency-model",
        choices=["chain", "lumped"],
        default="chain",
        help="chain: motion capture (2 frames at 240 Hz) + UR's servoJ filter, the preset (default); lumped: one 45 ms delay + the 30 ms first-order servo",
    )
    _add_executor_args(g)
    g.add_argument("--json", action="store_true", help="print the experiment's summary as one JSON document")
    g.set_defaults(func=cmd_grasp)

    from drake_duallqr.experiments.ablation import VARIANTS  # names only: no pydrake
    from drake_duallqr.experiments.results import ROTATION_METRICS

    a = add_command(
        sub,
        "ablation",
        common,
        help="latency, compute delay and arm dynamics switched on and off: DualLQR vs InfLQR (docs/reproduction.md)",
        description="Switch the measurement latency, the controllers' compute delay and the arm's dynamics "
        "on and off, one variant at a time, and compare DualLQR with InfLQR under each: what makes the "
        "paper's gap between them. Prints the table (Markdown) and writes ablation.parquet and ablation.md "
        "to OUT.",
        examples="""
            # one variant (42 runs)
            duallqr ablation --variant 'kinematic 6 Hz (paper preset)'
            # every variant, into a directory of your own
            duallqr ablation results/my-ablation
        """,
    )
    a.add_argument(
        "out",
        type=Path,
        nargs="?",
        metavar="OUT",
        default=Path("results/ablation"),
        help="output directory for ablation.parquet and ablation.md (default results/ablation)",
    )
    a.add_argument(
        "--variant",
        dest="variants",
        action="append",
        metavar="NAME",
        help="run only this variant (repeatable; quote the name): " + "; ".join(VARIANTS),
    )
    _add_executor_args(a)
    a.set_defaults(func=cmd_ablation)

    b = add_command(
        sub,
        "beyond",
        common,
        help="latency compensation measured: the target predictor at 0, 45 and 100 ms, paper and grasp presets (docs/beyond.md)",
        description="Beyond the paper: how much the target predictor (--predict of simulate) recovers of "
        "what measurement latency costs, at 0, 45 and 100 ms, in the paper preset (accuracy) and the grasp "
        "preset (time to grasp). Prints both tables and writes latency_paper.parquet and "
        "latency_grasp.parquet to OUT (docs/beyond.md).",
        examples="""
            # the measurement (108 runs), on two worker processes
            duallqr beyond --workers 2
        """,
    )
    b.add_argument(
        "out",
        type=Path,
        nargs="?",
        metavar="OUT",
        default=Path("results/beyond"),
        help="output directory for latency_paper.parquet and latency_grasp.parquet (default results/beyond)",
    )
    _add_executor_args(b)
    b.set_defaults(func=cmd_beyond)

    v = add_command(
        sub,
        "sensitivity",
        common,
        help="claim (a) against the demonstrations' dwell, start spread and goal pitch spread: a sensitivity, not a tuning (docs/reproduction.md)",
        description="How the paper's claim (a), DualLQR more accurate than InfLQR, depends on the synthetic "
        "demonstrations: models retrained on sets with another dwell at the goal, start spread and goal "
        "pitch spread, each run with DualLQR. A sensitivity of the claim, not a tuning of the set. Prints "
        "the table and writes models/, cells.parquet, runs.parquet and sensitivity.md to OUT "
        "(docs/reproduction.md).",
        examples="""
            # the whole grid (trains a model per cell, then runs each)
            duallqr sensitivity --workers 2
        """,
    )
    v.add_argument(
        "out",
        type=Path,
        nargs="?",
        metavar="OUT",
        default=Path("results/sensitivity"),
        help="output directory for models/, cells.parquet, runs.parquet and sensitivity.md (default results/sensitivity)",
    )
    _add_executor_args(v)
    v.set_defaults(func=cmd_sensitivity)

    at = add_command(
        sub,
        "attribution",
        common,
        help="each convention switch alone on top of paper and removed from authors (627 runs per variant at the paper's rhos), and Table 1 under both conventions (docs/reproduction.md)",
        description="Where the differences between the paper's equations and the authors' code come from: "
        "each convention switch (duallqr train --help lists them) set alone on top of the paper's "
        "conventions, and removed alone from the authors', 627 runs per variant at the paper's control "
        "costs; then Table 1 under both conventions. Resumable. Prints the attribution (Markdown) and "
        "writes it, with its Parquet and the tables, to OUT (docs/reproduction.md).",
        examples="""
            # the two ends only: the paper's conventions and the authors'
            duallqr attribution --variant paper --variant authors
            # the spread of each gap over three EM seeds, for the authors' variant
            duallqr attribution results/attribution-seeds --em-seeds 0:2 --variant authors
        """,
    )
    at.add_argument(
        "out",
        type=Path,
        nargs="?",
        metavar="OUT",
        default=Path("results/attribution"),
        help="output directory for models/, runs/, attribution.parquet, summary.parquet, attribution.md and table1_conventions.* (default results/attribution; resumable)",
    )
    at.add_argument(
        "--variant",
        dest="variants",
        action="append",
        metavar="NAME",
        help="run only this variant (repeatable; quote the name): 'paper', 'authors', 'paper + SWITCH=VALUE', 'authors - SWITCH (=VALUE)', "
        "'BASE + InfLQR compute delay ... (measured)' (attribution.md lists them)",
    )
    at.add_argument(
        "--paper",
        type=Path,
        metavar="RESULTS",
        help="paper-conventions sweep results for Table 1 (default: the attribution's own 'paper' runs)",
    )
    at.add_argument(
        "--authors",
        type=Path,
        metavar="RESULTS",
        help="authors-conventions sweep results for Table 1 (default: the attribution's own 'authors' runs)",
    )
    at.add_argument(
        "--em-seeds",
        type=_em_seeds_arg,
        metavar="LIST",
        help="repeat the variants with every model retrained at each EM seed (e.g. 0:4 or 0,3,7), one directory OUT/em-seed-N per seed, "
        "and write OUT/em_seeds.md: the spread of each gap over the seeds (instead of Table 1)",
    )
    _add_executor_args(at)
    at.set_defaults(func=cmd_attribution)

    r = add_command(
        sub,
        "report",
        common,
        help="Table 1, figures and the paper's numbers side by side, from a sweep's Parquet",
        description="Read a sweep's results (its directory or one Parquet file) and write the report: "
        "Fig. res-lqr, the selection of rho, Table 1 in Markdown and LaTeX beside the paper's, "
        "the headline percentages, the claims and summary.json. By default it goes to "
        "RESULTS/_report: Parquet readers skip names starting with '_' or '.', so "
        "pandas.read_parquet(RESULTS) still reads the runs afterwards; a report directory "
        "inside RESULTS under any other name is refused.",
        examples="""
            # the report of a finished sweep, in results/paper/_report
            duallqr report results/paper
            # a sweep still running or stopped part way, the summary as one JSON document
            duallqr report results/quick --partial --json
        """,
    )
    r.add_argument("results", type=Path, metavar="RESULTS", help="sweep results directory or Parquet file")
    r.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help="report directory (default RESULTS/_report, which Parquet readers of RESULTS skip; "
        "_NAME_report beside a single file)",
    )
    r.add_argument(
        "--rotation",
        "--rotation-metric",
        dest="rotation",
        choices=ROTATION_METRICS,
        default="rotation_rad",
        help="rotation distance: the paper's formula (default) or the authors' chord",
    )
    r.add_argument(
        "--partial",
        action="store_true",
        help="report a sweep that has not finished (refused otherwise: its tables would lack runs)",
    )
    r.add_argument(
        "--json",
        action="store_true",
        help="print the report's summary (chosen rho, claims, files) as one JSON document",
    )
    r.set_defaults(func=cmd_report)
