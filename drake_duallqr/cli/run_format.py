"""How a run is printed: ``simulate``'s block of lines, and the accuracy line it shares
with ``execute``."""

from drake_duallqr.protocol import REQUIRED_ACCURACY

__all__ = ["format_run", "accuracy_line"]


def accuracy_line(summary: dict) -> str:
    acc = summary["accuracy"]
    verdict = "meets" if acc >= REQUIRED_ACCURACY else "below"
    return f"  final-approach accuracy {acc:.3f} ({verdict} the required {REQUIRED_ACCURACY:g}; {summary['n_final']} samples)"


def format_run(summary: dict) -> str:
    """``simulate``'s lines for one run's summary (RunResult.summary plus the command's keys)."""
    lines = [
        f"{summary['controller']} LQR, rho {summary['rho']:g}, {summary['preset']} preset"
        + ("" if summary["conventions"] == "paper" else f", {summary['conventions']} conventions")
        + f", goal {summary['goal']}, "
        + (
            f"apple pendulum released at {summary['release_angle']:.2f} rad"
            if "release_angle" in summary
            else f"oscillation {summary['axis']} {summary['amplitude']}"
        )
        + (f" + {summary['axis2']} {summary['amplitude2']}" if summary.get("axis2", "none") != "none" else "")
        + (
            f", decaying (tau {summary['decay_tau']:g} s)"
            if summary.get("decay_tau", float("inf")) != float("inf")
            else ""
        ),
        accuracy_line(summary),
        f"  distance travelled      {summary['translation_m']:.3f} m, {summary['rotation_rad']:.3f} rad "
        f"(chord variant {summary['rotation_chord']:.3f})",
    ]
    if summary.get("success") is not None:
        contacts = (
            f"; {_count(summary['contacts'], 'contact')} before, {_count(summary['bounces'], 'bounce')}"
            if summary.get("contacts") is not None
            else ""
        )
        lines.append(
            f"  grasp                   {'success' if summary['success'] else 'failed'}, time {summary['time_to_grasp_s']:.2f} s{contacts}"
        )
    lines.append(
        f"  status                  {summary['status']}; simulated {summary['duration_s']:.1f} s in {summary['wall_time_s']:.2f} s wall"
    )
    if summary.get("explanation"):
        lines.append(f"  why                     {summary['explanation'].split(': ', 1)[-1]}")
    return "\n".join(lines)


def _count(n, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"
