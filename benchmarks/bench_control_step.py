"""Real-time cost of one control step: DualLQR, Single LQR and InfLQR in one run.

The paper's central argument is that DualLQR does all its heavy maths (two finite-
horizon Riccati passes over the GMR trajectories) before the run, so a control step
only indexes gains and multiplies, while InfLQR must move the TP-GMM into the world,
multiply the frames' Gaussians, regress on time and solve a DARE at every step. This
script measures that step at four levels, all three controllers in one process so the
ratios hold on any machine:

``maths``       the per-step kernels the systems call (``control.task_frame.TaskFrameLqr``,
                ``control.combination.combine_commands``; ``learning.product_gmr.ProductGmr``
                and ``control.dare.PoseInfiniteHorizonLqr``): plain numpy/Python on
                precomputed arrays, no Drake.
``library``     the same step written with the reference functions beside each kernel
                (``frame_control``, ``precision_weighted_combination``; ``product_gmr``,
                which is ``task_parameters``, ``lintrans``, ``product_of_gaussians`` and
                ``gmr``, and ``infinite_horizon_control``), which validate their arguments.
``system``      the controller as Drake systems (FrameLqrController x2 + combiner, one
                FrameLqrController, InfLqrController) in a small Diagram whose inputs are
                FixValue'd; each call writes a new measurement and time and Evals u_W.
``closed loop`` one paper-preset run (Rig.run, 16 s simulated, 96 control steps)
                divided by its control steps: the controller plus differential IK, forward
                kinematics, the target and 30 Hz logging.

The inputs are the states of a recorded paper-preset run (target oscillating 0.15 m
along x, goal central, rho = 0), one per control step, so no cache can answer a call.

The ``predictor`` (``TargetPredictor``, the grasp preset's latency compensation: 120 Hz,
45 ms, 48 + 1 Kalman filters x 6 coordinates) is timed per update at three levels:
``maths`` (``estimation.kalman.OscillatorBank.update`` + ``predict``), ``library`` (its
one-filter-at-a-time reference, ``reference_update``; fewer calls, it is slow) and
``system`` (the periodic update event through Drake, the new state written back, the
prediction Eval'd). Its inputs are a recorded swing (5.4 rad/s, x and pitch) after 4 s
of filtering, each call starting from the recorded state of its step.

Run:  python benchmarks/bench_control_step.py [--json benchmarks/results.json]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _bench import add_common_args, machine, quiet_drake, time_per_call, write_json  # noqa: E402

CONTROLLERS = ("dual", "single", "inf")
LABELS = {"dual": "DualLQR", "single": "Single LQR", "inf": "InfLQR"}


def recorded_states(station, run):
    """(t_k, x_WE, x_WS, x_WT) at the control instants of one run: (N,), (N, 6) x3."""
    res = station.run(run)
    rate = station.scenario.control_rate_hz
    t_k = np.arange(station.n_control) / rate
    idx = np.searchsorted(res.t, t_k - 1e-9)
    idx = np.minimum(idx, len(res.t) - 1)
    x_WS = np.broadcast_to(station.x_WS, (len(t_k), 6))
    return t_k, res.x_WE[idx], np.ascontiguousarray(x_WS), res.x_WT_measured[idx]


def controller_systems(station):
    """The controller systems of a Rig, by name."""
    d = station.diagram
    names = [s.get_name() for s in d.GetSystems()]
    return {n: d.GetSubsystemByName(n) for n in names if n in ("lqr_S", "lqr_T", "combiner", "inf_lqr")}


def controller_diagram(station, controller):
    """A Diagram of fresh copies of ``station``'s controller systems, inputs exported.

    Returns (diagram, {input name: port}, u_W output port)."""
    from pydrake.systems.framework import DiagramBuilder

    from drake_duallqr.systems.combiner import PrecisionWeightedCombiner
    from drake_duallqr.systems.frame_lqr import FrameLqrController
    from drake_duallqr.systems.inf_lqr import InfLqrController
    from drake_duallqr.wiring import frame_lqr_gains

    s = station.scenario
    b = DiagramBuilder()
    if controller == "inf":
        c = b.AddSystem(InfLqrController(station.model, s.control_rate_hz, station.n_control, s.rho))
        b.ExportInput(c.get_x_WE_input_port(), "x_WE")
        b.ExportInput(c.get_x_WF_input_port(0), "x_WS")
        b.ExportInput(c.get_x_WF_input_port(1), "x_WT")
        b.ExportOutput(c.get_u_W_output_port(), "u_W")
    else:
        frames = [(1, "T")] if controller == "single" else [(0, "S"), (1, "T")]
        lqrs = [
            b.AddSystem(
                FrameLqrController(frame_lqr_gains(station.model, j, station.n_control, s), s.control_rate_hz, name)
            )
            for j, name in frames
        ]
        i_we = b.ExportInput(lqrs[0].get_x_WE_input_port(), "x_WE")
        for c in lqrs[1:]:
            b.ConnectInput(i_we, c.get_x_WE_input_port())
        for c, (_, name) in zip(lqrs, frames):
            b.ExportInput(c.get_x_WF_input_port(), f"x_W{name}")
        if controller == "single":
            b.ExportOutput(lqrs[0].get_u_W_output_port(), "u_W")
        else:
            comb = b.AddSystem(PrecisionWeightedCombiner(2))
            for j, c in enumerate(lqrs):
                b.Connect(c.get_u_W_output_port(), comb.get_u_input_port(j))
                b.Connect(c.get_d_W_output_port(), comb.get_d_input_port(j))
            b.ExportOutput(comb.get_u_W_output_port(), "u_W")
    d = b.Build()
    inputs = {d.get_input_port(i).get_name(): d.get_input_port(i) for i in range(d.num_input_ports())}
    return d, inputs, d.GetOutputPort("u_W")


def maths_step(station, controller):
    """fn(k, x_WE, x_WS, x_WT) -> u_W with the kernels the systems call."""
    from drake_duallqr.control.combination import combine_commands

    sys_ = controller_systems(station)
    if controller == "inf":
        inf = sys_["inf_lqr"]
        gmr, lqr, time_axis = inf.product_gmr, inf.lqr, inf.time_axis
        frames = np.empty((2, 6))

        def step(k, x_WE, x_WS, x_WT):
            frames[0], frames[1] = x_WS, x_WT
            mu, sigma = gmr.regress(time_axis[k], frames)
            return lqr.control(mu, sigma, x_WE)

        return step
    T = sys_["lqr_T"].kernel
    if controller == "single":
        u_T, d_T = np.empty(6), np.empty(6)

        def step(k, x_WE, x_WS, x_WT):
            T.command(k, x_WE, x_WT, u_T)
            T.precision(k, x_WT, d_T)
            return u_T

        return step
    S = sys_["lqr_S"].kernel
    u, d = np.empty((2, 6)), np.empty((2, 6))

    def step(k, x_WE, x_WS, x_WT):
        S.command(k, x_WE, x_WS, u[0])
        S.precision(k, x_WS, d[0])
        T.command(k, x_WE, x_WT, u[1])
        T.precision(k, x_WT, d[1])
        return combine_commands(u.tolist(), d.tolist())

    return step


def library_step(station, controller):
    """fn(k, x_WE, x_WS, x_WT) -> u_W written with the public library functions."""
    from drake_duallqr.control.combination import precision_weighted_combination
    from drake_duallqr.control.dare import infinite_horizon_control
    from drake_duallqr.control.task_frame import frame_control as frame
    from drake_duallqr.learning.product_gmr import product_gmr
    from drake_duallqr.wiring import frame_lqr_gains

    s = station.scenario
    if controller == "inf":
        model = station.model
        marg = [model.marginal(j) for j in range(model.n_frames)]
        means, covs = np.stack([m for m, _ in marg]), np.stack([c for _, c in marg])
        time_axis = np.linspace(0.0, 100.0, station.n_control)
        dt = 1.0 / s.control_rate_hz

        def step(k, x_WE, x_WS, x_WT):
            mu, sigma = product_gmr(model.priors, means, covs, np.stack([x_WS, x_WT]), time_axis[k])
            return infinite_horizon_control(mu, sigma, x_WE, dt, s.rho, wrap_angles=True)

        return step
    frames = [(1, "T")] if controller == "single" else [(0, "S"), (1, "T")]
    lqrs = [frame_lqr_gains(station.model, j, station.n_control, s) for j, _ in frames]

    if controller == "single":
        return lambda k, x_WE, x_WS, x_WT: frame(lqrs[0], k, x_WE, x_WT)[0]

    def step(k, x_WE, x_WS, x_WT):
        (u0, d0), (u1, d1) = frame(lqrs[0], k, x_WE, x_WS), frame(lqrs[1], k, x_WE, x_WT)
        return precision_weighted_combination(np.stack([u0, u1]), np.stack([d0, d1]))

    return step


def system_step(station, controller):
    """fn(k, x_WE, x_WS, x_WT) -> u_W through the Drake systems with FixValue'd inputs."""
    d, inputs, u_port = controller_diagram(station, controller)
    ctx = d.CreateDefaultContext()
    fixed = {name: port.FixValue(ctx, np.zeros(6)) for name, port in inputs.items()}
    rate = station.scenario.control_rate_hz
    names = {"x_WE": 0, "x_WS": 1, "x_WT": 2}

    def step(k, x_WE, x_WS, x_WT):
        x = (x_WE, x_WS, x_WT)
        ctx.SetTime(k / rate)
        for name, f in fixed.items():
            # GetMutableData marks the value changed: dependents (every output) recompute.
            f.GetMutableData().get_mutable_value().SetFromVector(x[names[name]])
        return u_port.Eval(ctx)

    return step


PREDICTOR_RATE_HZ, PREDICTOR_LATENCY_S = 120.0, 0.045


def recorded_predictor(n_warm=480, n=240):
    """A grasp-preset TargetPredictor and its recorded inputs on a pendulum-like swing.

    Returns (predictor, t (n,), y (n, 6), z (n, state_size)): step ``i`` updates state
    ``z[i]`` with measurement ``y[i]`` at time ``t[i]``; the first ``n_warm`` steps (4 s)
    are filtered and dropped so the bank is locked onto the swing."""
    from drake_duallqr.systems.oscillating_apple import oscillating_pose
    from drake_duallqr.systems.target_predictor import TargetPredictor

    dt = 1.0 / PREDICTOR_RATE_HZ
    predictor = TargetPredictor(PREDICTOR_LATENCY_S, dt, frequency_bounds=(0.3, min(30.0, 1.2 / dt)))
    t = np.arange(n_warm + n) * dt
    x_default = np.array([0.55, -0.05, 0.42, 0.0, 0.0, 1.46])
    y = oscillating_pose(
        t - PREDICTOR_LATENCY_S, x_default, "x", 0.1, 5.4, 0.3, decay_tau=12.0, axis2="pitch", amplitude2=0.3
    )
    ctx = predictor.CreateDefaultContext()
    predictor.initialize(ctx, y[0])
    fixed = predictor.get_x_WT_measured_input_port().FixValue(ctx, y[0])
    z = []
    for k in range(n_warm + n):
        ctx.SetTime(t[k])
        fixed.GetMutableData().get_mutable_value().SetFromVector(y[k])
        z.append(ctx.get_discrete_state_vector().CopyToVector())
        ctx.SetDiscreteState(predictor.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector().get_value())
    return predictor, t[n_warm:], y[n_warm:], np.array(z[n_warm:])


def predictor_system_step(predictor, t, y, z):
    """fn(i) -> x_WT_predicted: step ``i`` through Drake (update event, state written back, Eval)."""
    ctx = predictor.CreateDefaultContext()
    fixed = predictor.get_x_WT_measured_input_port().FixValue(ctx, y[0])
    port = predictor.get_x_WT_predicted_output_port()

    def step(i):
        ctx.SetTime(t[i])
        ctx.SetDiscreteState(z[i])
        fixed.GetMutableData().get_mutable_value().SetFromVector(y[i])
        ctx.SetDiscreteState(predictor.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector().get_value())
        return port.Eval(ctx)

    return step


def predictor_steps(predictor, t, y, z):
    """{level: fn(i) -> x_WT_predicted} for the predictor's maths, library and system levels."""
    from drake_duallqr.estimation.kalman_reference import reference_update

    bank, h = predictor.bank, predictor.horizon_s
    out = np.empty(bank.state_size)

    def maths(i):
        bank.update(z[i], y[i], t[i], out)
        return bank.predict(out, y[i], t[i], h)

    def library(i):
        return bank.predict(reference_update(bank, z[i], y[i], t[i]), y[i], t[i], h)

    return {"maths": maths, "library": library, "system": predictor_system_step(predictor, t, y, z)}


def time_predictor(repeat) -> dict:
    """us per predictor update at each level, after checking the levels agree."""
    predictor, t, y, z = recorded_predictor()
    n = len(t)
    fns = predictor_steps(predictor, t, y, z)
    ref = np.array([fns["system"](i) for i in range(n)])
    figures = {}
    for name, fn in fns.items():
        calls = n // 8 if name == "library" else 4 * n  # the reference takes milliseconds
        got = np.array([np.array(fn(i)) for i in range(min(n, calls))])
        err = float(np.max(np.abs(got - ref[: len(got)])))
        if err > 1e-9:
            raise SystemExit(f"predictor {name}: differs from the system step by {err:.3g}")
        r = time_per_call(lambda i, fn=fn: fn(i % n), calls, repeat)
        figures[name] = {"us_min": r["min"] * 1e6, "us_median": r["median"] * 1e6, "filters": predictor.bank.n_filters}
    return figures


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=7, help="timing repeats per figure (min and median reported)")
    ap.add_argument("--closed-loop-runs", type=int, default=5, help="paper-preset runs timed per controller")
    add_common_args(ap)
    args = ap.parse_args(argv)
    quiet_drake()
    from drake_duallqr.rig import Rig
    from drake_duallqr.scenario import Run, preset

    run = Run(goal="central", axis="x", amplitude="high")
    stations = {c: Rig(preset("paper", controller=c, rho=0.0)) for c in CONTROLLERS}
    t_k, x_WE, x_WS, x_WT = recorded_states(stations["dual"], run)
    n = len(t_k)
    figures = {c: {} for c in CONTROLLERS}
    for c in CONTROLLERS:
        st = stations[c]
        fns = {"maths": maths_step(st, c), "library": library_step(st, c), "system": system_step(st, c)}
        # The levels must agree before their times mean anything.
        ref = np.array([fns["library"](k, x_WE[k], x_WS[k], x_WT[k]) for k in range(n)])
        for name, fn in fns.items():
            got = np.array([np.array(fn(k, x_WE[k], x_WS[k], x_WT[k])) for k in range(n)])
            err = float(np.max(np.abs(got - ref)))
            if err > 1e-9:
                raise SystemExit(f"{c} {name}: differs from the library step by {err:.3g}")
            r = time_per_call(lambda i, fn=fn: fn(i % n, x_WE[i % n], x_WS[i % n], x_WT[i % n]), 4 * n, args.repeat)
            figures[c][name] = {"us_min": r["min"] * 1e6, "us_median": r["median"] * 1e6}
        st.run(run)  # warm
        r = time_per_call(lambda i, st=st: st.run(run), args.closed_loop_runs, max(3, args.repeat // 2), warmup=0)
        figures[c]["closed_loop"] = {
            "us_min": r["min"] / st.n_control * 1e6,
            "us_median": r["median"] / st.n_control * 1e6,
            "run_ms_min": r["min"] * 1e3,
            "run_ms_median": r["median"] * 1e3,
            "control_steps": st.n_control,
        }
    levels = [lv for lv in ("maths", "library", "system", "closed_loop") if lv in figures["dual"]]
    print(f"control step, us per step (min / median of {args.repeat} repeats); load {machine()['load_average']}")
    print(f"{'level':<12}" + "".join(f"{LABELS[c]:>22}" for c in CONTROLLERS) + f"{'Inf/Dual':>10}")
    for lv in levels:
        cells = "".join(f"{figures[c][lv]['us_min']:>11.1f} /{figures[c][lv]['us_median']:>8.1f}" for c in CONTROLLERS)
        print(f"{lv:<12}{cells}{figures['inf'][lv]['us_min'] / figures['dual'][lv]['us_min']:>9.1f}x")
    figures["ratio_inf_over_dual"] = {lv: figures["inf"][lv]["us_min"] / figures["dual"][lv]["us_min"] for lv in levels}
    figures["predictor"] = pred = time_predictor(args.repeat)
    print(
        f"predictor (TargetPredictor, {PREDICTOR_RATE_HZ:g} Hz, {pred['maths']['filters']} filters x 6), us per update (min / median): "
        + ", ".join(
            f"{lv} {pred[lv]['us_min']:.1f} / {pred[lv]['us_median']:.1f}" for lv in ("maths", "library", "system")
        )
    )
    write_json(args.json, "control_step", figures)
    return figures


if __name__ == "__main__":
    main()
