"""Figures (matplotlib, Agg backend, PNG)."""

from __future__ import annotations

from pathlib import Path

from drake_duallqr._atomic import atomic_path

__all__ = ["approach_plot", "save_figure", "check_plotting"]


def _config_dir_usable() -> bool:
    """Whether matplotlib's default configuration and cache directories (XDG, under HOME)
    can be made and written."""
    import os

    home = os.path.expanduser("~")
    for var, default in (("XDG_CONFIG_HOME", ".config"), ("XDG_CACHE_HOME", ".cache")):
        path = os.path.join(os.environ.get(var) or os.path.join(home, default), "matplotlib")
        try:
            os.makedirs(path, exist_ok=True)
        except OSError:
            return False
        if not os.access(path, os.W_OK | os.X_OK):
            return False
    return True


def _pyplot():
    import os

    if (
        "matplotlib" not in __import__("sys").modules
        and not os.environ.get("MPLCONFIGDIR")
        and not _config_dir_usable()
    ):
        # A read-only HOME: matplotlib would make a temporary directory itself, and print
        # a warning about it on stderr. Give it one quietly (removed at exit).
        import atexit
        import shutil
        import tempfile

        os.environ["MPLCONFIGDIR"] = d = tempfile.mkdtemp(prefix="duallqr-matplotlib-")
        atexit.register(shutil.rmtree, d, True)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def check_plotting() -> None:
    """Load matplotlib, before any work, as a command that will draw a figure needs it:
    ValueError, one line, otherwise. The figures are drawn with Agg whatever MPLBACKEND
    says, but matplotlib refuses to load under an MPLBACKEND it does not know."""
    import os

    try:
        _pyplot()
    except (ValueError, ImportError) as exc:
        reason = (str(exc).splitlines() or [""])[0]
        backend = os.environ.get("MPLBACKEND")
        if backend is not None and "backend" in reason.lower():
            raise ValueError(
                f"cannot draw figures: the environment variable MPLBACKEND={backend!r} is not a matplotlib backend; "
                "unset it or set MPLBACKEND=agg (figures are drawn with agg)"
            ) from None
        raise ValueError(f"cannot draw figures: matplotlib does not load ({type(exc).__name__}: {reason})") from None


def save_figure(fig, path, **savefig_kw) -> Path:
    """``fig.savefig(path)`` atomically (a killed run leaves no half-written image); the
    format follows the path's suffix. Closes the figure."""
    path = Path(path)
    with atomic_path(path, suffix=path.suffix) as tmp:
        fig.savefig(tmp, **savefig_kw)
    _pyplot().close(fig)
    return path


def approach_plot(result, path, title: str | None = None) -> Path:
    """X and Y of the target (red) and the tool (blue) against time, like the paper's
    Fig. apple-approach; the final approach is shaded and a grasp, if any, marked green."""
    from drake_duallqr.metrics import final_approach_mask

    plt = _pyplot()
    t = result.t
    fig, axes = plt.subplots(2, 1, figsize=(6.4, 4.8), sharex=True)
    fa = final_approach_mask(result.x_TE)
    for ax, i, name in zip(axes, (0, 1), ("X", "Y")):
        ax.plot(t, result.x_WT[:, i], color="tab:red", label="target")
        ax.plot(t, result.x_WE[:, i], color="tab:blue", label="end-effector")
        if fa.any():
            ax.axvspan(t[fa][0], t[fa][-1], color="0.9", zorder=0, label="final approach")
        grasp = result.metrics.get("success")
        if grasp:
            ax.axvline(result.metrics["time_to_grasp_s"], color="tab:green", label="grasp")
        ax.set_ylabel(f"{name} (m, world)")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize="small")
    axes[1].set_xlabel("time (s)")
    s = result.scenario
    fig.suptitle(title or f"{s.controller} LQR, rho {s.rho:g}: {result.run.axis} {result.run.amplitude}")
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)
