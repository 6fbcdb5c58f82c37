"""The authors' control ticks, timed: InfLQR and DualLQR as traj_executor_reactive.py
computes them every 6 Hz tick, and the IK that follows both.

The authors'-conventions work asks what compute delay InfLQR's online maths really costs against DualLQR's
table look-ups. This script replays one closed-loop run per controller (goal central,
target rolling 0.45 rad at 1 rad/s, rho = 0, the shipped model) and times each tick
written operation by operation as the authors' code does it (facts from their public
source; the code here is this project's):

InfLQR   the target pose in S from its quaternion (sxyz), ``inv_for_lintrans`` of the
         initial tool pose and of the target pose (4x4 Euler products, ``numpy.linalg.inv``),
         both 7-D marginals moved (each precision ``inv(Sigma)`` recomputed, as pbdlib's
         lazily inverted GMMs do), their product (``inv`` of the summed precisions), GMR over
         the **whole** time axis with pbdlib's ``condition`` (moment matching), then
         ``Q = inv(Sigma_t)``, ``scipy.linalg.solve_discrete_are``,
         ``L = inv(B'PB + R) B'PA``, ``u = L (mu_t - x_t)``, ``u`` rotated for the log, the
         goal ``x + dt u`` to a 4x4 goal matrix through the tool transform (``inv``).
DualLQR  two tool poses from quaternions, ``u = -K[t] x + Kv[t] v[t+1]`` for both frames,
         ``u_S`` rotated into M, ``get_Q_z``'s two 6x6 ``inv(Sigma_t)``, ``diag(diag())``,
         ``inv(D_S + D_M) (D_S u_S + D_M u_M)``, the same goal matrix.
IK       roboticstoolbox's ``ik_LM`` (30 iterations, 100 searches, tol 1e-6, k 0.1, Chan,
         no joint limits) on the goal, seeded with the last joints; and this project's
         numpy ``ur5e.ik.solve_ik`` (the same algorithm) for comparison.

Not included: TF look-ups, ROS messaging and executors, pickling of the logs.

Every call is timed on its own (``perf_counter_ns``), the two controllers interleaved
so they share the machine's load; the figures are the median and the 95th percentile
per tick, and the paired per-tick difference InfLQR - DualLQR. Everything is timed
twice: with BLAS held to one thread, and with numpy's default thread count (on a
loaded machine the threaded small-matrix LAPACK calls of scipy's DARE wait for cores).
Before timing, the replicas are checked against the library (``gaussians``,
``control``, ``ur5e``) so the right maths is timed.

Run:  python benchmarks/bench_authors_tick.py [--rounds 40] [--json benchmarks/results.json]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
import scipy.linalg

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _authors_code import (  # noqa: E402
    DT,
    RHO,
    TOOL_QUAT,
    condition,
    dual_arrays,
    dual_tick,
    inf_gain,
    inf_product,
    inf_tick,
    quat2mat,
    tf_pose_array,
    time_index,
)
from _bench import add_common_args, load_average, write_json  # noqa: E402

from drake_duallqr.control import infinite_horizon_control  # noqa: E402
from drake_duallqr.control.authors_dual import MovingFrameDualLqr, initial_poses_in_moving_frame, moving_frame_offset  # noqa: E402
from drake_duallqr.learning.gaussians import gmr, lintrans, product_of_gaussians  # noqa: E402
from drake_duallqr.learning.tpgmm import load_model  # noqa: E402
from drake_duallqr.poses import (  # noqa: E402
    compose_pose,
    frame_transform_parameters,
    pose_to_matrix,
    relative_pose,
    rotation_to_quaternion,
)
from drake_duallqr.protocol import AMPLITUDES, CENTRAL_GOAL, START_Q  # noqa: E402
from drake_duallqr.ur5e.constants import UR5E_DH, X_TOOL0_TOOL, X_W_BASE  # noqa: E402
from drake_duallqr.ur5e.ik import solve_ik  # noqa: E402
from drake_duallqr.ur5e.kinematics import tool_pose  # noqa: E402

# ------------------------------------------------------------------ one closed-loop run each


def _tf(x):
    """A 'TF transform' (translation, quaternion w x y z) of a pose vector."""
    return (x[:3].copy(), tuple(rotation_to_quaternion(pose_to_matrix(x)[:3, :3]).tolist()))


def record_runs(model):
    """Inputs of every tick of one InfLQR and one DualLQR run, as the authors' ticks would
    read them from TF. The library drives the arm (the paper's GMR, the model's own frame
    transform; IK applied at once)."""
    x_WS = tool_pose(START_Q)
    x_WT0 = compose_pose(x_WS, CENTRAL_GOAL)
    amp = AMPLITUDES["high"][1]

    def x_WT(t):  # roll oscillation in the target's own frame
        return compose_pose(x_WT0, np.r_[0.0, 0.0, 0.0, amp * math.sin(t), 0.0, 0.0])

    x_TM = moving_frame_offset(x_WS, x_WT0)
    N = model.n_steps
    x_ME0, x_MT0 = initial_poses_in_moving_frame(x_WS, x_WT0, x_WS)
    # The arm is driven under the frame transform the model was trained with; the check
    # (and the timed replicas) use the authors' mirrored transform and moment matching.
    drive_tr = model.frame_transform
    refs = {
        key: (model.moved_frame_trajectory(0, x_ME0, *key), model.moved_frame_trajectory(1, x_MT0, *key))
        for key in ((drive_tr, "paper"), ("mirrored", "moment_matched"))
    }
    drive = MovingFrameDualLqr.fit(*refs[drive_tr, "paper"], x_TM, DT, RHO)
    check = MovingFrameDualLqr.fit(*refs["mirrored", "moment_matched"], x_TM, DT, RHO)
    runs = {"inf": [], "dual": []}
    for name in ("inf", "dual"):
        q, x_WE = np.array(START_Q), x_WS.copy()
        for j in range(N):
            t = (j + 1) * DT  # the timer fires one period after the start
            k = time_index(t, N)
            x_W = x_WT(t)
            x_WM = compose_pose(x_W, x_TM)
            x_SE, x_ST = relative_pose(x_WS, x_WE), relative_pose(x_WS, x_W)
            tf_MS = _tf(relative_pose(x_WM, x_WS))
            if name == "inf":
                A, b = frame_transform_parameters(np.stack([np.zeros(6), x_ST]), drive_tr)
                mu, sigma = gmr(
                    model.priors,
                    *product_of_gaussians(
                        *[np.stack(z) for z in zip(*[lintrans(*model.marginal(i), A[i], b[i]) for i in range(2)])]
                    ),
                    model.time_axis[k],
                )
                goal = compose_pose(x_WS, x_SE + DT * infinite_horizon_control(mu[0], sigma[0], x_SE, DT, RHO))
                inputs = (t, _tf(x_SE), _tf(x_ST), tf_MS, _tf(x_WS))
            else:
                goal = drive.step(k, x_WE, x_WS, x_W).x_WE_goal
                inputs = (t, _tf(relative_pose(x_WM, x_WE)), _tf(x_SE), tf_MS, _tf(x_WM))
            runs[name].append({"k": k, "inputs": inputs, "q_prev": q.copy(), "x_WE": x_WE, "x_WS": x_WS, "x_WT": x_W})
            sol = solve_ik(goal, q)
            q, runs["ik_failures"] = sol.q, runs.get("ik_failures", 0) + (not sol.success)
            x_WE = tool_pose(q)
    return runs, check


def cross_check(model, runs, check, dual_lqr):
    """Largest differences between the replicas and the library, at every tick."""
    worst = {"inf_mu": 0.0, "inf_sigma_rel": 0.0, "inf_u": 0.0, "dual_u": 0.0}
    for rec in runs["inf"]:
        t, tf_SE, tf_ST, tf_MS, tf_WS = rec["inputs"]
        _, u, (mu_t, sig_t) = inf_tick(model, np.zeros(6), model.time_axis, *rec["inputs"], [])
        A, b = frame_transform_parameters(np.stack([np.zeros(6), tf_pose_array(tf_ST)]), "mirrored")
        moved = [lintrans(*model.marginal(i), A[i], b[i]) for i in range(2)]
        mu, sigma = gmr(
            model.priors,
            *product_of_gaussians(np.stack([m for m, _ in moved]), np.stack([c for _, c in moved])),
            model.time_axis[rec["k"]],
            covariance="moment_matched",
        )
        worst["inf_mu"] = max(worst["inf_mu"], float(np.max(np.abs(mu[0] - mu_t))))
        worst["inf_sigma_rel"] = max(
            worst["inf_sigma_rel"], float(np.max(np.abs(sigma[0] - sig_t)) / np.max(np.abs(sig_t)))
        )
        u_lib = infinite_horizon_control(mu[0], sigma[0], tf_pose_array(tf_SE), DT, RHO)
        worst["inf_u"] = max(worst["inf_u"], float(np.max(np.abs(u_lib - u))))
    for rec in runs["dual"]:
        _, u = dual_tick(dual_lqr, *rec["inputs"])
        u_lib = check.step(rec["k"], rec["x_WE"], rec["x_WS"], rec["x_WT"]).u
        worst["dual_u"] = max(worst["dual_u"], float(np.max(np.abs(u_lib - u))))
    return worst


# ------------------------------------------------------------------ timing


def rtb_ik_solver():
    """roboticstoolbox's ik_LM on this project's UR5e (DH, base Rz(pi), tool at the cup
    mouth and their tool_ik_transform), or None if roboticstoolbox is not installed."""
    try:
        import roboticstoolbox as rtb
        from spatialmath import SE3
    except ImportError:
        return None

    tool = np.eye(4)
    tool[:3, :3] = quat2mat(TOOL_QUAT)
    links = [
        rtb.RevoluteDH(d=d, a=a, alpha=al, qlim=[-2 * np.pi, 2 * np.pi])
        for a, d, al in zip(UR5E_DH.a, UR5E_DH.d, UR5E_DH.alpha)
    ]
    ets = rtb.DHRobot(
        links, base=SE3(X_W_BASE, check=False), tool=SE3(X_TOOL0_TOOL @ np.linalg.inv(tool), check=False)
    ).ets()
    return lambda goal, q0: ets.ik_LM(
        goal, q0=q0, ilimit=30, slimit=100, tol=1e-6, k=0.1, joint_limits=False, method="chan"
    )


def _ns(fn, *args):
    t0 = time.perf_counter_ns()
    fn(*args)
    return time.perf_counter_ns() - t0


def summary_us(ns) -> dict:
    v = np.asarray(ns, dtype=float) / 1e3
    return {
        "median_us": float(np.median(v)),
        "p95_us": float(np.percentile(v, 95)),
        "mean_us": float(v.mean()),
        "min_us": float(v.min()),
        "max_us": float(v.max()),
        "n": int(v.size),
    }


def time_ticks(model, runs, dual_lqr, ik_rtb, rounds) -> dict:
    """Per-tick figures (us) of every part, timed call by call, and the load meanwhile."""
    tool = np.eye(4)
    tool[:3, :3] = quat2mat(TOOL_QUAT)
    times = {k: [] for k in ("inf", "dual", "diff", "ik_rtb", "ik_numpy", "inf_product", "inf_gmr", "inf_dare")}
    load_start, cpu0, wall0 = load_average(), time.process_time(), time.perf_counter()
    for _ in range(rounds):
        log = []  # their per-run model log, appended every tick
        for ri, rd in zip(runs["inf"], runs["dual"]):
            a = _ns(inf_tick, model, np.zeros(6), model.time_axis, *ri["inputs"], log)
            b = _ns(dual_tick, dual_lqr, *rd["inputs"])
            times["inf"].append(a)
            times["dual"].append(b)
            times["diff"].append(a - b)
            if ik_rtb is not None:
                times["ik_rtb"].append(_ns(ik_rtb, ri["goal"], ri["q_prev"]))
            times["ik_numpy"].append(_ns(solve_ik, ri["goal"] @ tool, ri["q_prev"]))
    cpu, wall, load_end = time.process_time() - cpu0, time.perf_counter() - wall0, load_average()
    for _ in range(max(1, rounds // 4)):  # where InfLQR's tick goes: its three stages alone
        for ri in runs["inf"]:
            pose_n, x = tf_pose_array(ri["inputs"][2]), tf_pose_array(ri["inputs"][1])
            times["inf_product"].append(_ns(inf_product, model, pose_n))
            mp, sp = inf_product(model, pose_n)
            times["inf_gmr"].append(_ns(condition, model.priors, mp, sp, model.time_axis))
            mu, sigma = condition(model.priors, mp, sp, model.time_axis)
            times["inf_dare"].append(_ns(inf_gain, mu[ri["k"], 1:], sigma[ri["k"], 1:, 1:], x))
    f = {k: summary_us(v) for k, v in times.items() if v}
    f["inf_minus_dual_median_us"] = f["inf"]["median_us"] - f["dual"]["median_us"]
    f["inf_minus_dual_p95_us"] = f["inf"]["p95_us"] - f["dual"]["p95_us"]
    f["load"] = {"load_average_start": load_start, "load_average_end": load_end, "cpu_over_wall": cpu / wall}
    return f


def main(argv=None) -> dict:
    from threadpoolctl import threadpool_info, threadpool_limits

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=40, help="replays of the 96 ticks of each run")
    ap.add_argument("--model", help="model file (default: the shipped model)")
    add_common_args(ap)
    args = ap.parse_args(argv)
    model = load_model(args.model)
    runs, check = record_runs(model)
    dual_lqr = dual_arrays(check.lqr_S, check.lqr_M)
    worst = cross_check(model, runs, check, dual_lqr)
    ik_rtb = rtb_ik_solver()
    tool = np.eye(4)
    tool[:3, :3] = quat2mat(TOOL_QUAT)
    for rec in runs["inf"]:
        rec["goal"] = inf_tick(model, np.zeros(6), model.time_axis, *rec["inputs"], [])[0]
    if ik_rtb is not None:  # both IKs reach the same joints
        worst["ik_q"] = max(
            float(np.max(np.abs(ik_rtb(r["goal"], r["q_prev"]).q - solve_ik(r["goal"] @ tool, r["q_prev"]).q)))
            for r in runs["inf"]
        )
    print("replica vs library (max abs diff): " + ", ".join(f"{k} {v:.2g}" for k, v in worst.items()))
    blas = threadpool_info()
    default_threads = max((i["num_threads"] for i in blas if i["user_api"] == "blas"), default=1)
    figures = {
        "control_period_ms": 1e3 * DT,
        "setup": {
            "model": str(args.model or "shipped model.npz"),
            "components": model.n_components,
            "time_axis": model.n_steps,
            "rounds": args.rounds,
            "run": "goal central, roll oscillation 0.45 rad at 1 rad/s, rho 0",
            "roboticstoolbox": _version("roboticstoolbox-python"),
            "scipy": scipy.__version__,
            "cores": os.cpu_count(),
            "blas_default_threads": default_threads,
            "ik_failures_in_the_recorded_runs": runs.get("ik_failures", 0),
        },
        "replica_vs_library_max_abs": worst,
    }
    with threadpool_limits(limits=1, user_api="blas"):
        figures["blas_1_thread"] = time_ticks(model, runs, dual_lqr, ik_rtb, args.rounds)
    _print("BLAS 1 thread", figures["blas_1_thread"])
    if default_threads > 1:
        figures[f"blas_{default_threads}_threads"] = time_ticks(model, runs, dual_lqr, ik_rtb, args.rounds)
        _print(f"BLAS {default_threads} threads (numpy's default here)", figures[f"blas_{default_threads}_threads"])
    write_json(args.json, "authors_tick", figures)
    return figures


def _version(dist) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return "not installed"


def _print(title, f) -> None:
    rows = [
        ("InfLQR tick", "inf"),
        ("  alone: transforms + product", "inf_product"),
        ("  alone: GMR, whole time axis", "inf_gmr"),
        ("  alone: inv, DARE, gain", "inf_dare"),
    ]
    rows += [
        ("DualLQR tick", "dual"),
        ("InfLQR - DualLQR (paired)", "diff"),
        ("IK: rtb ik_LM", "ik_rtb"),
        ("IK: ur5e.ik.solve_ik", "ik_numpy"),
    ]
    print(f"\n{title}\n{'per tick':34s} {'median us':>10s} {'p95 us':>10s} {'n':>7s}")
    for label, key in rows:
        if key in f:
            print(f"{label:34s} {f[key]['median_us']:10.1f} {f[key]['p95_us']:10.1f} {f[key]['n']:7d}")
    ld = f["load"]
    print(
        f"InfLQR - DualLQR: {f['inf_minus_dual_median_us'] / 1e3:.3f} ms median, {f['inf_minus_dual_p95_us'] / 1e3:.3f} ms p95 of a {1e3 * DT:.1f} ms period"
    )
    print(f"load {ld['load_average_start']} -> {ld['load_average_end']}, cpu/wall {ld['cpu_over_wall']:.2f}")


if __name__ == "__main__":
    main()
