"""The command line's option value types and the options several commands share.

Value types refuse malformed or unbounded values at parse time (exit status 2), e.g. a
rho grid is counted, and bounded by :data:`~drake_duallqr.limits.MAX_GRID_VALUES`,
before any value is made. The names are private to :mod:`drake_duallqr.cli`: its parser
modules use them.
"""

from __future__ import annotations

import argparse
import math

from drake_duallqr.conventions import NAMED, PAPER, SWITCHES
from drake_duallqr.limits import MAX_GRID_VALUES, MAX_REG_COVAR, MAX_SEED, MIN_RHO_STEP


def _em_seeds_arg(s):
    """``A:B`` (inclusive) or ``A,B,...``: 1 to 100 EM seeds, each a :func:`_seed`."""
    if ":" in s:
        a, _, b = s.partition(":")
        a, b = _seed(a), _seed(b)
        if not 0 <= b - a < 100:  # refused before a range is expanded
            raise argparse.ArgumentTypeError(f"expected 1 to 100 seeds A:B, got {s!r}")
        return list(range(a, b + 1))
    seeds = [_seed(x) for x in s.split(",")]
    if len(seeds) > 100:
        raise argparse.ArgumentTypeError(f"expected 1 to 100 seeds, got {len(seeds)}")
    return list(dict.fromkeys(seeds))


def _goal_arg(s):
    if "," in s:
        try:
            v = [float(x) for x in s.split(",")]
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"a goal is a name or six numbers x,y,z,roll,pitch,yaw, got {s!r}"
            ) from None
        if len(v) != 6:
            raise argparse.ArgumentTypeError(f"a goal needs six numbers x,y,z,roll,pitch,yaw, got {len(v)}")
        return v
    return s


def _six_numbers(what: str):
    """Six comma-separated finite numbers ``what`` (e.g. ``x,y,z,roll,pitch,yaw``) -> a list."""

    def parse(s):
        try:
            v = [float(x) for x in s.split(",")]
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected six numbers {what}, got {s!r}") from None
        if len(v) != 6 or not all(math.isfinite(x) for x in v):
            raise argparse.ArgumentTypeError(f"expected six finite numbers {what}, got {s!r}")
        return v

    return parse


def _amplitude_arg(s):
    if s in ("none", "low", "medium", "high"):
        return s
    try:
        return float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"amplitude must be none, low, medium, high or a number, got {s!r}") from None


def _csv_list(kind, cast=str):
    def parse(s):
        try:
            values = tuple(cast(v) for v in s.split(",") if v.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a comma-separated list of {kind}, got {s!r}") from None
        if len(values) > MAX_GRID_VALUES:
            raise argparse.ArgumentTypeError(f"expected at most {MAX_GRID_VALUES} {kind}, got {len(values)}")
        return values

    return parse


def _rho_range(s):
    """'-3:3:0.3' (start:stop:step, stop included, nothing beyond it) or a comma list.

    The number of values is known, and bounded, before any is made; grid values are
    kept to 1e-6, so the step must be at least that."""
    if ":" in s:
        try:
            a, b, step = (float(v) for v in s.split(":"))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected start:stop:step, got {s!r}") from None
        if not all(math.isfinite(v) for v in (a, b, step)):
            raise argparse.ArgumentTypeError(f"expected finite numbers start:stop:step, got {s!r}")
        if step <= 0 or b < a:
            raise argparse.ArgumentTypeError(f"expected start <= stop and step > 0, got {s!r}")
        if step < MIN_RHO_STEP:
            raise argparse.ArgumentTypeError(
                f"expected a step of at least {MIN_RHO_STEP:g} (grid values are kept to 1e-6), got {s!r}"
            )
        n = math.floor((b - a) / step + 1e-9) + 1
        if n > MAX_GRID_VALUES:
            raise argparse.ArgumentTypeError(f"expected at most {MAX_GRID_VALUES} values, {s!r} gives {n:,}")
        return tuple(round(a + i * step, 6) for i in range(n))
    return _csv_list("numbers", float)(s)


def _integer(s) -> int:
    try:
        return int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {s!r}") from None


def _positive_int(s):
    v = _integer(s)
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {v}")
    return v


def _finite_float(s):
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {s!r}") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {s}")
    return v


def _nonnegative_float(s):
    v = _finite_float(s)
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {s}")
    return v


def _bounded_float(low: float, high: float, unit: str):
    """A finite number in (low, high] (low exclusive when 0: a duration) or [low, high]."""

    def parse(s):
        v = _finite_float(s)
        if not (low < v <= high if low == 0.0 else low <= v <= high):
            raise argparse.ArgumentTypeError(
                f"expected a number in {'(' if low == 0.0 else '['}{low:g}, {high:g}] {unit}, got {s}"
            )
        return v

    return parse


def _positive_float(s):
    try:
        v = _finite_float(s)
    except argparse.ArgumentTypeError:
        v = float("nan")
    if not v > 0:
        raise argparse.ArgumentTypeError(f"expected a positive finite number, got {s}")
    return v


def _rate(top):
    """A positive finite rate in Hz, at most ``top``."""

    def parse(s):
        v = _positive_float(s)
        if v > top:
            raise argparse.ArgumentTypeError(f"expected at most {top:g} Hz (limits), got {s}")
        return v

    return parse


def _at_most(top, unit, parse=None):
    """A number of ``parse`` (default positive), at most ``top`` (a safety bound of limits)."""

    def bounded(s):
        v = (parse or _positive_float)(s)
        if v > top:
            raise argparse.ArgumentTypeError(f"expected at most {top:g} {unit} (limits), got {s}")
        return v

    return bounded


def _seed(s):
    """A random seed: an integer in 0 .. 2**32 - 1 (what numpy and scikit-learn take)."""
    v = _integer(s)
    if not 0 <= v <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"expected an integer in 0..{MAX_SEED}, got {v}")
    return v


def _reg(s):
    """A covariance regularisation: positive, at most MAX_REG_COVAR."""
    v = _positive_float(s)
    if v > MAX_REG_COVAR:
        raise argparse.ArgumentTypeError(
            f"expected at most {MAX_REG_COVAR:g} (limits: (0.1 m)^2 on every variance), got {s}"
        )
    return v


def _add_cell_args(p) -> None:
    """--start-q and --base-pose: your own cell (``Scenario.start_q``, ``Scenario.base_pose``)."""
    p.add_argument(
        "--start-q",
        type=_six_numbers("Q1,...,Q6 (rad)"),
        metavar="Q1,Q2,Q3,Q4,Q5,Q6",
        help="start joint angles, rad, within the joint limits (default the paper's); the start frame is the tool there",
    )
    p.add_argument(
        "--base-pose",
        type=_six_numbers("x,y,z,roll,pitch,yaw (m, rad)"),
        metavar="X,Y,Z,R,P,Y",
        help="the UR5e's base_link in the world, x,y,z,roll,pitch,yaw in m and rad (default 0,0,0,0,0,0)",
    )


def _cell_overrides(args) -> dict:
    """The Scenario overrides of :func:`_add_cell_args`' options that were given."""
    return {name: getattr(args, name) for name in ("start_q", "base_pose") if getattr(args, name) is not None}


def _convention_arg(s):
    try:
        PAPER.with_assignments([s])
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return s


def _add_convention_args(p, what: str) -> None:
    """--conventions and --convention (drake_duallqr.conventions)."""
    p.add_argument(
        "--conventions",
        choices=list(NAMED),
        default=None,
        help=f"{what}: the paper's equations or the authors' code, every switch (default: the preset's, paper)",
    )
    p.add_argument(
        "--convention",
        type=_convention_arg,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="set one switch, after --conventions (repeatable): "
        + "; ".join(f"{n} {'|'.join(map(str, v))}" for n, v in SWITCHES.items()),
    )


def _add_executor_args(p) -> None:
    """--workers and --scheduler: where an experiment's runs go (experiments/runner.py)."""
    p.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        metavar="N",
        help="local worker processes (default and at most: the usable cores)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on a Dask cluster: tcp://HOST:PORT, or 'local' for a local cluster",
    )
