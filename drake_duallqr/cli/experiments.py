"""The experiment commands: sweep, grasp, ablation, beyond, report.

Each checks its options, inputs and output directory before anything runs (an
explicit output directory's parent must exist; a default such as ``results/paper`` is
created with its parents), runs through the one runner, and prints.
"""

from __future__ import annotations

from pathlib import Path

from drake_duallqr._paths import check_output_dir
from drake_duallqr.cli.common import Progress, UserError, conventions, note, print_json, say, table, warning, workers

__all__ = ["cmd_sweep", "cmd_grasp", "cmd_ablation", "cmd_beyond", "cmd_sensitivity", "cmd_attribution", "cmd_report"]


def _model_input(args) -> dict:
    """The model an experiment reads, for the never-overwrite-an-input check."""
    from drake_duallqr.learning.tpgmm import default_model_path

    model = getattr(args, "model", None)
    return {"--model": model} if model else {"the shipped model": default_model_path()}


def _out_dir(args, default, option: str = "--out", inputs=None) -> Path:
    """The output directory, checked: an explicit one's parent must exist (a mistyped
    path is refused, not created); the default (``results/NAME``) gets its parents."""
    out = Path(args.out) if args.out is not None else Path(default)
    return check_output_dir(out, option, {**_model_input(args), **(inputs or {})}, create_parents=out == Path(default))


def cmd_sweep(args) -> int:
    from drake_duallqr.conventions import PAPER
    from drake_duallqr.experiments.sweep import check_sweep, run_sweep
    from drake_duallqr.experiments.sweep_design import conventions_key, sweep_spec

    spec = sweep_spec(
        args.preset,
        controllers=args.controllers,
        rhos=args.rho,
        axes=args.axes,
        amplitudes=args.amplitudes,
        goals=args.goals,
        decay_tau=args.decay,
        random_phase=args.random_phase or None,
        axis2=args.axis2,
        amplitude2=args.amplitude2,
        model=str(args.model) if args.model else None,
        conventions=conventions(args, PAPER),
    )
    key = conventions_key(spec)  # the conventions the runs really use (with the model's training ones)
    out = _out_dir(args, Path("results") / (args.preset + (f"-{key}" if key else "")))
    check_sweep(spec, out)  # refused before the first line is printed
    n = workers(args)
    say(args, f"sweep '{args.preset}': {spec.n_runs} runs -> {out}")
    summary = run_sweep(
        spec,
        out,
        workers=n,
        progress=Progress("sweep", args.quiet),
        scheduler=args.scheduler,
        notify=lambda text: note(args, text.removeprefix("note: ")),
    )
    if summary.get("note"):
        note(args, summary["note"].removeprefix("note: "))
    if args.json:
        print_json(summary)
    say(
        args,
        f"{summary['ran']} runs in {summary['wall_time_s']:.1f} s ({summary['skipped']} already done, {summary['not_ok']} not ok); results in {summary['out']}",
    )
    return 0


def cmd_grasp(args) -> int:
    from drake_duallqr.experiments.grasp import GRASP_RHOS, check_options, run_grasp

    rhos = check_options(args.rho or GRASP_RHOS, args.trials, args.controller, str(args.model or ""))
    out = _out_dir(args, Path("results/grasp"))
    summary = run_grasp(
        out,
        rhos=rhos,
        trials=args.trials,
        seed=args.seed,
        controller=args.controller,
        model=str(args.model or ""),
        workers=workers(args),
        scheduler=args.scheduler,
        progress=Progress("grasp", args.quiet),
        latency_model=args.latency_model,
    )
    if args.json:
        print_json(summary)
    else:
        _print_grasp(summary)
    say(args, f"wrote {summary['trials_file']} and {len(summary['figures'])} figures in {out}")
    return 0


def _print_grasp(summary: dict) -> None:
    """The grasp experiment's table, success rate and failures beside the paper's."""
    from drake_duallqr.experiments.paper_results import GRASP as PAPER

    def num(v, f):
        return "-" if v is None or v != v else format(v, f)

    rows = [
        [
            f"{r['rho']:g}",
            f"{int(r['successes'])}/{int(r['trials'])}",
            f"{r['time_to_grasp_s']:.2f}",
            num(r["time_sd_s"], ".2f"),
            f"{r['accuracy']:.3f}",
            f"{r['translation_m']:.3f}",
            num(r["contacts"], ".1f"),
            num(r["bounces"], ".1f"),
        ]
        for r in summary["per_rho"]
    ]
    print(table(rows, ["rho", "grasped", "time (s)", "sd (s)", "accuracy", "translation (m)", "contacts", "bounces"]))
    fastest = (
        "none grasped"
        if summary["fastest_rho"] is None
        else f"rho = {summary['fastest_rho']:g} ({summary['fastest_time_s']:.2f} s"
    )
    print(
        f"success {summary['successes']}/{summary['attempts']} ({100 * summary['success_rate']:.0f} %; paper {PAPER['successes']}/{PAPER['attempts']}, "
        f"{100 * PAPER['successes'] / PAPER['attempts']:.0f} %); fastest at {fastest}{'' if summary['fastest_rho'] is None else ';'} "
        f"paper {PAPER['fastest_rho']:g}, {PAPER['fastest_time_s']:g} s)"
    )
    for f in summary["failures"]:
        print(
            f"failed: rho {f['rho']:g} trial {f['trial']}: {f['failure']} ({num(f['contacts'], '.0f')} contacts, {num(f['bounces'], '.0f')} bounces)"
        )


def cmd_ablation(args) -> int:
    from drake_duallqr.experiments.ablation import ablation_table, ablation_tasks, run_ablation

    ablation_tasks(args.variants)  # unknown variant names are refused before anything else
    out = _out_dir(args, Path("results/ablation"), "OUT")
    df = run_ablation(
        out,
        variants=args.variants,
        workers=workers(args),
        scheduler=args.scheduler,
        progress=Progress("ablation", args.quiet),
    )
    print(ablation_table(df), end="")
    return 0


def cmd_beyond(args) -> int:
    from drake_duallqr.experiments.beyond import latency_table, predictor_grasp_table, run_beyond

    out = _out_dir(args, Path("results/beyond"), "OUT")
    paper, grasp = run_beyond(
        out, workers=workers(args), scheduler=args.scheduler, progress=Progress("beyond", args.quiet)
    )
    print(latency_table(paper))
    print(predictor_grasp_table(grasp))
    return 0


def cmd_sensitivity(args) -> int:
    from drake_duallqr.experiments.sensitivity import run_sensitivity, sensitivity_table
    from drake_duallqr.experiments.sensitivity_cells import grid

    out = _out_dir(args, Path("results/sensitivity"), "OUT")
    say(args, f"sensitivity: training {len(grid())} models (K and seed as the shipped model's), then DualLQR runs")
    summary, _ = run_sensitivity(
        out, workers=workers(args), scheduler=args.scheduler, progress=Progress("sensitivity", args.quiet)
    )
    print(sensitivity_table(summary), end="")
    return 0


def cmd_attribution(args) -> int:
    from drake_duallqr.experiments.attribution import run_attribution, write_table1
    from drake_duallqr.experiments.attribution_table import attribution_markdown

    out = _out_dir(args, Path("results/attribution"), "OUT", {"--paper": args.paper, "--authors": args.authors})
    if args.em_seeds:
        if args.paper or args.authors:
            raise UserError("--em-seeds writes em_seeds.md, not Table 1: --paper and --authors do not apply")
        from drake_duallqr.experiments.attribution import run_em_seeds
        from drake_duallqr.experiments.attribution_table import em_seed_markdown

        summaries = run_em_seeds(
            out,
            args.em_seeds,
            args.variants,
            workers=workers(args),
            scheduler=args.scheduler,
            progress=Progress("attribution", args.quiet),
            train_progress=Progress("attribution: training", args.quiet),
        )
        print(em_seed_markdown(summaries), end="")
        say(args, f"wrote {out / 'em_seeds.md'} and {out / 'em_seeds.parquet'}")
        return 0
    summary, _ = run_attribution(
        out,
        names=args.variants,
        workers=workers(args),
        scheduler=args.scheduler,
        progress=Progress("attribution", args.quiet),
        train_progress=Progress("attribution: training", args.quiet),
    )
    written = write_table1(out, args.paper, args.authors)
    print(attribution_markdown(summary), end="")
    say(args, f"wrote {out / 'attribution.md'} and " + ", ".join(Path(f).name for f in written["files"]))
    return 0


def cmd_report(args) -> int:
    from drake_duallqr.experiments.report import default_report_dir, write_report

    if args.out is not None:  # an explicit report directory: its parent must exist
        check_output_dir(args.out, "--out", {"RESULTS": args.results})
    out = args.out or default_report_dir(args.results)
    summary = write_report(args.results, out, rotation_metric=args.rotation, partial=args.partial)
    if args.json:
        print_json(summary)
    else:
        print("chosen rho: " + ", ".join(f"{m} {r:g}" for m, r in summary["chosen_rho"].items()))
    if summary.get("caveat"):  # a quick sweep's groups are far smaller than the paper's protocol
        warning(args, summary["caveat"].removeprefix("caveat: "))
    say(args, f"wrote the report to {out}: " + ", ".join(sorted(summary["files"])))
    return 0
