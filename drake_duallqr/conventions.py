"""Conventions as data: one named switch per place where the authors' code departs from
the paper's equations (docs/protocol.md, "What the authors' code does differently").

Every switch defaults to the paper's value; :data:`PAPER` and :data:`AUTHORS` are the two
named sets. A :class:`~drake_duallqr.scenario.Scenario` holds one record in its
``conventions`` field, so a scenario YAML writes it as a mapping::

    conventions: {frame_transform: mirrored, gmr_covariance: moment_matched}

and the packaged preset ``authors`` is the paper preset with every switch the authors'.

=================  ========================  ============================  ================
switch             paper (default)           authors                       acts on
=================  ========================  ============================  ================
frame_transform    proper: ``R^T (x - p)``   mirrored: ``R (x - p)``       training and run
dual_end_state     target_euler: Euler       moving_frame: exact pose in   run (DualLQR)
                   offsets in the target     M, the start frame riding on
                                             the target
gmr_covariance     paper: eq. gmr-sigma      moment_matched (pbdlib)       run (gains, InfLQR,
                                                                           GMR source)
em_init            kbins                     random: pbdlib's              training
                                             ``em(random_init=True)``, its
                                             100 iterations and 1e-5 tol
n_components       6 (the paper's K here)    5                             training
pairing            matched                   cross: 40 x 40 start x end    training
time_index         paper: one model step     authors: ``int(t/T (N-2))``   run (every
                   per control step                                        controller)
phase              zero                      random: from the run id       run (the target)
ik                 differential: DiffIK,     position: ``solve_ik`` to     run (the arm)
                   UR5e velocity limits      convergence, applied at once
inf_frame          world: frames, product,   start: all of it in the start run (InfLQR)
                   GMR, DARE and u in the    frame S, each frame moved by
                   world                     its exact pose in S, the goal
                                             ``x_SE + dt u`` taken to the
                                             world
=================  ========================  ============================  ================

``frame_transform`` says how a frame's Gaussians are moved (by ``R`` or ``R^T``);
``inf_frame`` says by which poses InfLQR moves them and in which coordinates it
regresses and solves its DARE (the frames' world poses, or their poses in S). The two are
separate departures: the authors' code has both, and either can be switched alone.

The training switches (:data:`TRAINING`) are what a model file records
(:attr:`~drake_duallqr.learning.tpgmm.TPGMM.training_conventions` and its K); a run takes
them from its model (:meth:`Conventions.effective`) and refuses a model trained under
another frame transform (:meth:`Conventions.check_model`). With no model file a run uses
the shipped model its training switches name (:func:`shipped_model_path`).

Pure Python: the value names are written here (tests check them against the kernels that
implement them: ``poses.FRAME_TRANSFORMS``, ``gaussians.GMR_COVARIANCES``,
``tpgmm.EM_INITS``, ``demos.PAIRINGS``, ``timing.TIME_INDEX_RULES``, ``timing.PHASE_RULES``,
``systems.inf_lqr.INF_FRAMES``).
"""

# (No ``from __future__ import annotations``: pydrake's YAML loader reads the field types.)
import dataclasses
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "Conventions",
    "SWITCHES",
    "TRAINING",
    "RUN_TIME",
    "PAPER",
    "AUTHORS",
    "NAMED",
    "named",
    "as_conventions",
    "shipped_model_path",
    "SHIPPED_MODELS",
]

#: Each switch and its values, the paper's first, the authors' second. ``n_components``
#: takes any positive integer; 6 and 5 are the two sets' values.
SWITCHES = {
    "frame_transform": ("proper", "mirrored"),
    "dual_end_state": ("target_euler", "moving_frame"),
    "gmr_covariance": ("paper", "moment_matched"),
    "em_init": ("kbins", "random"),
    "n_components": (6, 5),
    "pairing": ("matched", "cross"),
    "time_index": ("paper", "authors"),
    "phase": ("zero", "random"),
    "ik": ("differential", "position"),
    "inf_frame": ("world", "start"),
}
#: Switches that act when a model is trained (a model file records them).
TRAINING = ("frame_transform", "em_init", "n_components", "pairing")
#: Switches that act when a model is run.
RUN_TIME = ("frame_transform", "dual_end_state", "gmr_covariance", "time_index", "phase", "ik", "inf_frame")
# pbdlib's EM limits, which go with its random start (tpgmm.AUTHORS_FIT_OPTIONS).
_PBDLIB_EM = {"max_iter": 100, "tol": 1e-5}
_DATA = Path(__file__).resolve().parent / "data"


@dataclass(unsafe_hash=True)
class Conventions:
    """One value per switch (module docstring); the defaults are the paper's equations."""

    frame_transform: str = "proper"
    dual_end_state: str = "target_euler"
    gmr_covariance: str = "paper"
    em_init: str = "kbins"
    n_components: int = 6
    pairing: str = "matched"
    time_index: str = "paper"
    phase: str = "zero"
    ik: str = "differential"
    inf_frame: str = "world"

    def validate(self) -> "Conventions":
        """ValueError with one line naming the switch and the value. Returns self."""
        for name, values in SWITCHES.items():
            v = getattr(self, name)
            if name == "n_components":
                if not (isinstance(v, int) and not isinstance(v, bool) and v >= 1):
                    raise ValueError(f"convention n_components must be a positive integer, got {v!r}")
            elif v not in values:
                raise ValueError(f"unknown value {v!r} for convention {name} (expected {' or '.join(values)})")
        return self

    # ------------------------------------------------------------------ naming
    @property
    def label(self) -> str:
        """``"paper"`` or ``"authors"`` for a named set, else ``"custom"``."""
        return next((name for name, c in NAMED.items() if c == self), "custom")

    @property
    def training_label(self) -> str:
        """The named set whose training switches these are (what a model file can say
        about itself), else ``"custom"``."""
        return next((name for name, c in NAMED.items() if c.training() == self.training()), "custom")

    def differences(self, base: "Conventions" = None) -> dict:
        """``{switch: value}`` where this record differs from ``base`` (default the paper's)."""
        base = PAPER if base is None else base
        return {n: getattr(self, n) for n in SWITCHES if getattr(self, n) != getattr(base, n)}

    @property
    def key(self) -> str:
        """A short unique name for run ids: ``""`` for the paper's, ``"authors"``, else the
        nearer named set and the switches that differ from it, e.g.
        ``"authors+em_init=kbins"``, ``"paper+gmr_covariance=moment_matched"``."""
        if self.label != "custom":
            return "" if self.label == "paper" else self.label
        base = min(NAMED, key=lambda name: len(self.differences(NAMED[name])))  # ties: paper
        return base + "+" + ",".join(f"{n}={v}" for n, v in self.differences(NAMED[base]).items())

    def with_assignments(self, assignments) -> "Conventions":
        """A validated copy with ``NAME=VALUE`` strings (or ``(name, value)`` pairs) applied."""
        changes = {}
        for a in assignments:
            name, sep, value = a.partition("=") if isinstance(a, str) else (a[0], "=", a[1])
            name, value = name.strip(), value.strip() if isinstance(value, str) else value
            if not sep or name not in SWITCHES:
                what = f"unknown convention {name!r}" if sep else f"a convention is NAME=VALUE, got {a!r}"
                raise ValueError(f"{what} (expected one of {', '.join(SWITCHES)})")
            if name == "n_components" and isinstance(value, str):
                try:
                    value = int(value)
                except ValueError:
                    raise ValueError(f"convention n_components must be a positive integer, got {value!r}") from None
            changes[name] = value
        return dataclasses.replace(self, **changes).validate()

    # ------------------------------------------------------------------ training
    def training(self) -> dict:
        """The training switches ``{frame_transform, em_init, n_components, pairing}``."""
        return {n: getattr(self, n) for n in TRAINING}

    def fit_options(self) -> dict:
        """Keyword arguments of :func:`~drake_duallqr.learning.tpgmm.fit_tpgmm` that train
        under these conventions (the random start brings pbdlib's EM limits with it)."""
        opts = {
            "n_components": self.n_components,
            "frame_transform": self.frame_transform,
            "init": self.em_init,
            "pairing": self.pairing,
        }
        return {**opts, **(_PBDLIB_EM if self.em_init == "random" else {})}

    @staticmethod
    def model_record(model) -> dict:
        """The training switches a :class:`~drake_duallqr.learning.tpgmm.TPGMM` records."""
        return {**model.training_conventions, "n_components": model.n_components}

    def check_model(self, model, where: str = "the model") -> None:
        """Refuse a model trained under another frame transform (one-line ValueError): its
        Gaussians live in frames the run would map back the other way."""
        if model.frame_transform != self.frame_transform:
            raise ValueError(
                f"{where} was trained with frame_transform={model.frame_transform}, but the run's conventions say "
                f"frame_transform={self.frame_transform} (train it under the run's conventions, or run it with "
                f"--convention frame_transform={model.frame_transform})"
            )

    def effective(self, model) -> "Conventions":
        """What a run of ``model`` under these conventions really uses: the run-time
        switches from here, the training switches from the model's record."""
        self.check_model(model)
        return dataclasses.replace(self, **self.model_record(model))

    @property
    def time_index_rule(self) -> str:
        """The rule name of :func:`drake_duallqr.control.timing.time_index`."""
        return "step" if self.time_index == "paper" else "authors"


#: The paper's equations.
PAPER = Conventions()
#: The authors' code, every switch.
AUTHORS = Conventions(**{name: values[1] for name, values in SWITCHES.items()})
NAMED = {"paper": PAPER, "authors": AUTHORS}
#: Shipped model files (``drake_duallqr/data/``) by the named set that trained them.
SHIPPED_MODELS = {"paper": "model.npz", "authors": "model_authors.npz"}


def named(name: str) -> Conventions:
    """A copy of the named set ``name`` (``paper`` or ``authors``)."""
    if name not in NAMED:
        raise ValueError(f"unknown conventions {name!r} (expected {' or '.join(NAMED)})")
    return dataclasses.replace(NAMED[name])


def as_conventions(value, current: Conventions = None) -> Conventions:
    """A validated record from ``value``: a :class:`Conventions` (copied), a named set's
    name, or switches to change on top of ``current`` (default the paper's): a mapping
    ``{name: value}`` or ``NAME=VALUE`` strings."""
    if isinstance(value, Conventions):
        return dataclasses.replace(value).validate()
    if isinstance(value, str):
        return named(value)
    base = PAPER if current is None else current
    return base.with_assignments(value.items() if isinstance(value, dict) else value)


def shipped_model_path(conventions: Conventions) -> Path:
    """The shipped model trained under ``conventions``' training switches; a ValueError
    naming them when none is shipped (train one and pass it as the model)."""
    for name, c in NAMED.items():
        if c.training() == conventions.training():
            return _DATA / SHIPPED_MODELS[name]
    given = ", ".join(f"{k}={v}" for k, v in conventions.training().items())
    raise ValueError(
        f"no shipped model was trained with {given}: train one (duallqr train --convention ...) and pass it with --model"
    )
