"""The commands that read and write single files: demos, train, show, simulate.

Each validates every input and output before it does any work (outputs through
:mod:`drake_duallqr._paths`: the right suffix, never an input, a directory that exists
and takes a file), then calls the library and prints.
"""

from __future__ import annotations

import sys

from drake_duallqr._paths import check_output_file
from drake_duallqr.cli.common import (
    Counted,
    Progress,
    UserError,
    conventions,
    print_json,
    say,
    switches,
    table,
    warning,
)
from drake_duallqr.cli.run_format import format_run
from drake_duallqr.conventions import PAPER
from drake_duallqr.limits import MAX_EXTRA_FRAMES
from drake_duallqr.protocol import REQUIRED_ACCURACY

__all__ = ["cmd_demos", "cmd_train", "cmd_show", "cmd_simulate"]

TABLE_SUFFIXES = (".csv", ".parquet")
PLOT_SUFFIXES = (".png", ".pdf", ".svg")


# --------------------------------------------------------------------------- demos
def _format_stats(s: dict) -> str:
    lim = s["limits"]
    rows = [
        ["demonstrations", s["n_demos"], ""],
        ["samples", s["n_samples"], f"{s['n_final_approach']} in final approaches (|y| < 0.05 m)"],
        ["fraction within limits", f"{s['fraction_within_limits']:.3f}", f"paper: {REQUIRED_ACCURACY:g}"],
    ]
    for k, v in s["mad"].items():
        unit = "m" if k in "xyz" else "rad"
        rows.append([f"MAD {k}", f"{v:.4f}", f"{unit}; limit {lim[k]:g}" if k in lim else unit])
    for key, label, unit in [
        ("duration_s", "duration", "s"),
        ("straight_distance_m", "start-to-goal distance", "m"),
        ("path_length_m", "path length", "m"),
        ("path_length_rad", "path rotation", "rad"),
    ]:
        v = s[key]
        rows.append([label, f"{v['mean']:.3f}", f"{unit}; sd {v['sd']:.3f}, {v['min']:.3f}..{v['max']:.3f}"])
    return table(rows, ["statistic", "value", "note"])


def cmd_demos(args) -> int:
    from drake_duallqr.learning import demos as D

    if args.from_bag:
        for option, needed in (
            ("--topic TOPIC (a PoseStamped topic, or a TF child frame with --frame)", args.topic),
            ("--out FILE (.csv or .parquet)", args.out),
        ):
            if not needed:  # a usage error, reported as argparse does (status 2)
                print(f"duallqr demos: error: --from-bag needs {option} (see duallqr demos --help)", file=sys.stderr)
                raise SystemExit(2)
    if args.out:
        inputs = {"--demos": args.demos, **{f"--from-bag #{i + 1}": b for i, b in enumerate(args.from_bag or ())}}
        check_output_file(args.out, "--out", TABLE_SUFFIXES, inputs)
    if args.from_bag:
        from drake_duallqr._extras import MissingExtraError
        from drake_duallqr.learning.bags import demonstrations_from_bags

        try:
            df = demonstrations_from_bags(args.from_bag, args.topic, args.frame, rate_hz=args.rate)
        except MissingExtraError as exc:
            raise UserError(str(exc)) from None
        D.write_demonstration_table(df, args.out)
        say(args, f"wrote {df['demo'].nunique()} demonstrations from {len(args.from_bag)} bags to {args.out}")
    elif args.demos:
        df = D.read_demonstration_table(args.demos)
        if args.out:  # the set, validated, in another format or place
            D.write_demonstration_table(df, args.out)
            say(args, f"wrote the {df['demo'].nunique()} demonstrations of {args.demos} to {args.out}")
    elif args.out:
        from drake_duallqr.learning.synthetic import generate_demonstrations

        df = generate_demonstrations(n_demos=args.n, seed=args.seed, rate_hz=args.rate)
        D.write_demonstration_table(df, args.out)
        say(args, f"wrote {args.n} demonstrations (seed {args.seed}) to {args.out}")
    else:
        df = D.read_demonstration_table(D.default_demonstrations_path())
    if args.stats or args.json or not args.out:
        stats = D.demonstration_statistics(df)
        if args.json:  # one JSON document and nothing else on stdout, --stats or not
            print_json(stats)
        else:
            print(_format_stats(stats))
    return 0


# --------------------------------------------------------------------------- train
def cmd_train(args) -> int:
    import numpy as np

    from drake_duallqr.learning.demos import default_demonstrations_path, load_demonstrations
    from drake_duallqr.learning.tpgmm import check_timing, fit_tpgmm, select_components
    from drake_duallqr.poses import relative_pose

    # Everything that can be refused is refused before the demonstrations are read.
    check_output_file(args.out, "--out", (".npz",), {"--demos": args.demos or default_demonstrations_path()})
    check_timing(args.samples, args.rate, "train --samples/--rate")
    if args.select and not 1 <= args.k_min <= args.k_max:
        raise UserError(f"--k-min/--k-max must satisfy 1 <= k-min <= k-max, got {args.k_min}, {args.k_max}")
    if args.select and args.k_max > args.samples // 2:
        raise UserError(
            f"--k-max must be at most {args.samples // 2} for {args.samples} samples per demonstration, got {args.k_max}"
        )
    if len(args.via_frame or ()) > MAX_EXTRA_FRAMES:
        raise UserError(
            f"at most {MAX_EXTRA_FRAMES} --via-frame options (limits.MAX_EXTRA_FRAMES), got {len(args.via_frame)}"
        )
    for pct in args.via_frame or ():
        if not 0.0 < pct < 100.0:
            raise UserError(f"--via-frame must be a percentage of the task in (0, 100), got {pct:g}")
    conv = conventions(args, PAPER)
    if args.components is not None:  # -K is the n_components switch
        conv = conv.with_assignments([("n_components", args.components)])
    demos = load_demonstrations(args.demos, n_samples=args.samples)
    fit = dict(reg_covar=args.reg, seed=args.seed, rate_hz=args.rate, **conv.fit_options())
    via = [int(round(pct / 100.0 * (demos.n_samples - 1))) for pct in args.via_frame or ()]
    if via:
        # A task frame per demonstration at its pose at that moment (beyond the paper).
        fit["extra_frames"] = np.stack([demos.x_W[:, i] for i in via], axis=1)
    if args.select:
        bar = Progress("train --select", args.quiet)
        fit.pop("n_components")
        best, rows = select_components(
            demos,
            range(args.k_min, args.k_max + 1),
            progress=lambda done, total, elapsed: bar(Counted(done, total, elapsed)),
            **fit,
        )
        selection = [{"n_components": k, "bic": bic, "log_likelihood": ll} for k, bic, ll, _ in rows]
        if not args.json:  # with --json the table is in the one JSON document
            print(
                table(
                    [[k, f"{bic:.1f}", f"{ll:.1f}", "*" if k == best else ""] for k, bic, ll, _ in rows],
                    ["K", "BIC", "log-likelihood", "best"],
                )
            )
        _warn_at_an_end(args, best)
        model = next(m for k, _, _, m in rows if k == best)
    else:
        model = fit_tpgmm(demos, **fit)
    model.save(args.out)
    trained = conv.with_assignments([("n_components", model.n_components)])
    extra = [relative_pose(demos.x_W[:, 0], demos.x_W[:, i]).mean(axis=0).round(4).tolist() for i in via]
    result = {
        "conventions": trained.training_label,
        "training_conventions": trained.training(),
        "extra_frames_in_start_frame": extra,
        "out": str(args.out),
        "n_components": model.n_components,
        "n_demos": demos.n_demos,
        "n_steps": model.n_steps,
        "log_likelihood": model.log_likelihood,
        "bic": model.bic(),
        **model.info,
    }
    if args.select:
        result["selection"] = selection
    say(
        args,
        f"wrote {args.out}: K = {model.n_components}, {demos.n_demos} demonstrations x {model.n_steps} steps, "
        f"log-likelihood {model.log_likelihood:.1f}, BIC {model.bic():.1f}, EM {'converged' if model.info.get('converged') else 'did not converge'} in {model.info.get('n_iter')} iterations; "
        f"trained under the {trained.training_label} conventions ({switches(trained.training())})",
    )
    for pose in extra:
        say(
            args,
            f"  extra frame (mean over demonstrations, in the start frame): simulate with --extra-frame={','.join(f'{v:g}' for v in pose)}",
        )
    if args.json:
        print_json(result)
    return 0


def _warn_at_an_end(args, best: int) -> None:
    """The one warning of ``train --select`` whose K is at an end of the range searched: the
    BIC may still fall beyond it (1 is no end: there is no smaller K)."""
    if args.k_min == args.k_max:  # one K: nothing was chosen
        return
    if best == args.k_max:
        warning(
            args,
            f"--select chose K = {best}, the largest K searched ({args.k_min}..{args.k_max}): a larger K may "
            "have a lower BIC; raise --k-max",
        )
    elif best == args.k_min and best > 1:
        warning(
            args,
            f"--select chose K = {best}, the smallest K searched ({args.k_min}..{args.k_max}): a smaller K may "
            "have a lower BIC; lower --k-min",
        )


# --------------------------------------------------------------------------- show
def cmd_show(args) -> int:
    import numpy as np

    from drake_duallqr.conventions import Conventions
    from drake_duallqr.learning.tpgmm import default_model_path, load_model

    path = args.model or default_model_path()
    m = load_model(path)
    record = PAPER.with_assignments(Conventions.model_record(m).items())
    summary = {
        "conventions": record.training_label,
        "training_conventions": record.training(),
        "n_components": m.n_components,
        "n_frames": m.n_frames,
        "n_steps": m.n_steps,
        "rate_hz": m.rate_hz,
        "duration_s": m.n_steps / m.rate_hz,
        "log_likelihood": m.log_likelihood,
        "bic": m.bic() if m.n_data else None,
        "priors": [round(float(p), 4) for p in m.priors],
        "component_times": [round(float(t), 1) for t in m.means[:, 0]],
    }
    sd = {}
    for j, name in enumerate(["start", "end"][: m.n_frames] + [f"frame{j}" for j in range(2, m.n_frames)]):
        _, s = m.frame_trajectory(j, np.array([0.0, 100.0]))
        sd[name] = {
            "t0": np.sqrt(np.diagonal(s[0])).round(4).tolist(),
            "t100": np.sqrt(np.diagonal(s[1])).round(4).tolist(),
        }
    summary["gmr_sd"] = sd
    if args.json:
        print_json(summary)
        return 0
    print(
        f"model {path}: K = {m.n_components} components, {m.n_frames} frames, {m.n_steps} steps at {m.rate_hz:g} Hz ({summary['duration_s']:.1f} s)"
    )
    print(
        f"log-likelihood {m.log_likelihood:.1f}" + (f", BIC {summary['bic']:.1f}" if summary["bic"] is not None else "")
    )
    print(f"trained under the {record.training_label} conventions ({switches(record.training())})")
    print("priors          " + " ".join(f"{p:.3f}" for p in m.priors))
    print("component times " + " ".join(f"{t:5.1f}" for t in m.means[:, 0]))
    print("GMR sd [x y z roll pitch yaw] at t = 0 and t = 100 %:")
    for name, v in sd.items():
        print(f"  {name:6s} t=0   " + " ".join(f"{x:.4f}" for x in v["t0"]))
        print(f"  {name:6s} t=100 " + " ".join(f"{x:.4f}" for x in v["t100"]))
    return 0


# --------------------------------------------------------------------------- simulate
def _simulate_outputs(args, scenario) -> None:
    """Every output of simulate checked before anything runs or Meshcat starts."""
    inputs = {"--model": args.model, "--config": args.config, "model (of the scenario)": scenario.model}
    if not args.no_replay:
        check_output_file(args.record, "--record", (".html",), inputs)
    if args.out:
        check_output_file(args.out, "--out", (".parquet",), inputs)
    if args.plot:
        check_output_file(args.plot, "--plot", PLOT_SUFFIXES, inputs)
        from drake_duallqr.plots import check_plotting

        check_plotting()  # MPLBACKEND: before the run, not after the replay and samples are written


def simulate_scenario(args):
    """simulate's scenario, in the one override language (docs/cli.md): the preset, or
    --config written over its own preset, then --scenario-text, then each scenario flag
    (:data:`~drake_duallqr.cli.scenario_flags.SCENARIO_FLAGS`, in the table's order)."""
    from drake_duallqr.cli.scenario_flags import apply_flags
    from drake_duallqr.scenario import Scenario, preset

    bad = [f for f in args.extra_frame or () if isinstance(f, str)]
    if bad:
        raise UserError(f"--extra-frame takes six numbers x,y,z,roll,pitch,yaw, got {bad[0]!r}")
    scenario = Scenario.from_yaml(args.config) if args.config else preset(args.preset)
    if args.scenario_text:
        scenario = scenario.with_yaml(args.scenario_text, "--scenario-text")
    return apply_flags(args, scenario)


def cmd_simulate(args) -> int:
    from drake_duallqr._atomic import write_parquet
    from drake_duallqr._interrupt import deferred
    from drake_duallqr.conventions import shipped_model_path
    from drake_duallqr.learning.tpgmm import load_model
    from drake_duallqr.run_result import explain_status
    from drake_duallqr.scenario import Pendulum, Run

    with deferred():  # Ctrl-C is raised after pydrake's import, not inside it
        from drake_duallqr.rig import Rig, check_reachable, check_rig

    scenario = simulate_scenario(args)
    run = Run(
        goal=args.goal,
        axis=args.axis,
        amplitude=args.amplitude,
        frequency=args.frequency,
        phase=args.phase,
        decay_tau=args.decay if args.decay else float("inf"),
        axis2=args.axis2,
        amplitude2=args.amplitude2,
        release_angle=args.release_angle,
        release_phase=args.release_phase,
    )
    # Inputs, outputs, the model and the goal's reach before Meshcat starts or any file
    # is written: a refused run leaves everything as it was.
    _simulate_outputs(args, scenario)
    model_path = scenario.model or shipped_model_path(scenario.conventions)
    model = load_model(model_path)
    scenario.conventions.check_model(model, f"model {model_path}")  # refuses another frame transform
    check_rig(scenario, model)
    check_reachable(scenario, run)
    want_replay = not args.no_replay
    meshcat = None
    if args.meshcat or want_replay:
        from drake_duallqr.visualization import make_meshcat

        meshcat = make_meshcat()
        if args.meshcat:
            say(args, f"meshcat: {meshcat.web_url()}")
    station = Rig(scenario, model=model, meshcat=meshcat)
    if station.visualizer is not None:
        station.visualizer.StartRecording()
    result = station.run(run, realtime_rate=1.0 if args.meshcat else None)  # None: the scenario's
    summary = {**result.summary(), "duration_s": station.duration}
    if isinstance(scenario.target, Pendulum):  # the pendulum is the oscillation: no axis, no amplitude
        summary["release_angle"] = float(run.release_angle)
    if result.status != "ok":
        summary["explanation"] = explain_status(result)
    if station.visualizer is not None:
        station.visualizer.StopRecording()
        station.visualizer.PublishRecording()
    if want_replay:
        from drake_duallqr.visualization import show_run, write_replay

        show_run(meshcat, result)  # its tool path; the arm, this run's paths and a pendulum's pivot fill the view
        write_replay(meshcat, args.record)
        summary["replay"] = str(args.record)
    if args.out:
        write_parquet(args.out, result.samples())
        summary["samples"] = str(args.out)
    if args.plot:
        from drake_duallqr.plots import approach_plot

        approach_plot(result, args.plot)
        summary["plot"] = str(args.plot)
    if args.json:
        print_json(summary)
    else:
        print(format_run(summary))
    for key in ("replay", "samples", "plot"):
        if key in summary:
            say(args, f"wrote {summary[key]}")
    return 0 if result.status == "ok" else 3
