"""Task-parameterised GMM: EM, per-frame models, model files.

The joint model is one GMM over ``xi = [t, x_1, ..., x_J]`` (1 + 6 J dimensions, t in
percent 0..100). Frame j's model is the marginal over ``[t, x_j]``; DualLQR regresses
it on time in the frame itself, InfLQR first moves every frame's marginal to the world
with that frame's current ``(A_j, b_j)`` and multiplies them (:mod:`.gaussians`).

EM is scikit-learn's ``GaussianMixture`` started from our own parameters (weights,
means and precisions passed in, so sklearn's own k-means start is never used); the
fitted covariances are symmetrised and regularised once more.

Training conventions (options of :func:`fit_tpgmm`, recorded in the model file)
-------------------------------------------------------------------------------
* ``frame_transform``: ``"proper"`` (the paper) or ``"mirrored"`` (the authors' code),
  see :func:`drake_duallqr.poses.encode_in_frame`.
* ``init``: ``"kbins"`` (the paper's k-bins start) or ``"random"``: pbdlib's
  ``em(random_init=True)``, which the authors called after ``init_hmm_kbins`` and which
  replaces that start by K means drawn from a Gaussian fitted to all the data, every
  covariance the data's covariance, equal weights (both starts: :mod:`.em_init`).
* ``pairing``: ``"matched"`` or ``"cross"`` (every start frame with every end frame,
  :meth:`~drake_duallqr.learning.demos.Demonstrations.encoding`).
* ``n_components``: the authors used 5. :data:`AUTHORS_FIT_OPTIONS` collects their values.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drake_duallqr._atomic import atomic_path
from drake_duallqr.learning.demos import PAIRINGS
from drake_duallqr.learning.em_init import DEFAULT_REG, kbins_init, random_init
from drake_duallqr.learning.gaussians import gmm_log_likelihood, gmr, lintrans, regularize, spd_inverse
from drake_duallqr.learning.model_checks import check_arrays, check_scalars, check_timing
from drake_duallqr.limits import MAX_MODEL_ARRAY_BYTES
from drake_duallqr.poses import FRAME_TRANSFORMS, frame_transform_parameters

__all__ = [
    "FORMAT_VERSION",
    "FRAME_DIM",
    "EM_INITS",
    "AUTHORS_FIT_OPTIONS",
    "TPGMM",
    "fit_tpgmm",
]
__all__ += ["select_components", "load_model", "check_timing", "default_model_path"]

FORMAT_VERSION = 1
FRAME_DIM = 6
DEFAULT_RATE_HZ = 6.0  # one model time step per control step in the paper's simulation
#: EM starts: the paper's k-bins, or pbdlib's random start (see the module docstring).
EM_INITS = ("kbins", "random")
#: :func:`fit_tpgmm` options that train as the authors' code did: 5 components, the
#: mirrored transform, pbdlib's random EM start, start x end pairing, and pbdlib's EM
#: limits (100 iterations, stop when the mean log-likelihood gains < 1e-5). pbdlib's
#: ``em(reg=1e-8)`` squares a float regularisation (its ``reg`` setter), so it added
#: only 1e-16 to the diagonal; the default 1e-8 is kept here.
AUTHORS_FIT_OPTIONS = {
    "n_components": 5,
    "frame_transform": "mirrored",
    "init": "random",
    "pairing": "cross",
    "max_iter": 100,
    "tol": 1e-5,
}
# Training conventions recorded in a model file: name -> (allowed values, value of a file without it).
_CONVENTIONS = {
    "frame_transform": (FRAME_TRANSFORMS, "proper"),
    "em_init": (EM_INITS, "kbins"),
    "pairing": (PAIRINGS, "matched"),
}


@dataclass(frozen=True)
class TPGMM:
    """A fitted task-parameterised GMM.

    Attributes
    ----------
    priors : (K,)
    means : (K, 1 + 6 J)
    covariances : (K, 1 + 6 J, 1 + 6 J)
    time_axis : (N,) task time of each model step, percent.
    rate_hz : model steps per second at execution (N / rate_hz is the task duration).
    frame_transform, em_init, pairing : the training conventions (module docstring); a
        model must be run with the frame transform it was trained with.
    """

    priors: np.ndarray
    means: np.ndarray
    covariances: np.ndarray
    time_axis: np.ndarray
    rate_hz: float = DEFAULT_RATE_HZ
    reg_covar: float = DEFAULT_REG
    log_likelihood: float = float("nan")
    n_data: int = 0
    seed: int = 0
    info: dict = field(default_factory=dict, compare=False)
    frame_transform: str = "proper"
    em_init: str = "kbins"
    pairing: str = "matched"

    def __post_init__(self):
        K = self.priors.shape[0]
        D = self.means.shape[1] if self.means.ndim == 2 else -1
        if self.means.shape != (K, D) or self.covariances.shape != (K, D, D):
            raise ValueError(
                f"inconsistent model shapes: priors {self.priors.shape}, means {self.means.shape}, "
                f"covariances {self.covariances.shape}"
            )
        if (D - 1) % FRAME_DIM or D < 1 + FRAME_DIM:
            raise ValueError(f"model dimension {D} is not 1 + 6 J")
        for name, (allowed, _) in _CONVENTIONS.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {', '.join(allowed)}, got {getattr(self, name)!r}")

    @property
    def training_conventions(self) -> dict:
        """``{"frame_transform", "em_init", "pairing"}`` this model was trained with."""
        return {name: getattr(self, name) for name in _CONVENTIONS}

    @property
    def n_components(self) -> int:
        return self.priors.shape[0]

    @property
    def n_frames(self) -> int:
        return (self.means.shape[1] - 1) // FRAME_DIM

    @property
    def n_steps(self) -> int:
        return self.time_axis.shape[0]

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz

    def frame_indices(self, j: int) -> np.ndarray:
        """Indices of ``[t, x_j]`` in the joint encoding."""
        if not 0 <= j < self.n_frames:
            raise ValueError(f"frame {j} out of range (model has {self.n_frames} frames)")
        return np.r_[0, 1 + FRAME_DIM * j + np.arange(FRAME_DIM)]

    def marginal(self, j: int):
        """Frame j's GMM over ``[t, x_j]``: means (K, 7), covariances (K, 7, 7)."""
        idx = self.frame_indices(j)
        return self.means[:, idx], self.covariances[:, idx[:, None], idx[None, :]]

    def frame_trajectory(self, j: int, t=None, covariance: str = "paper"):
        """GMR of frame j on time, in the frame itself: mu (T, 6), sigma (T, 6, 6).

        ``covariance``: ``"paper"`` or ``"moment_matched"`` (:func:`.gaussians.gmr`)."""
        m, c = self.marginal(j)
        return gmr(self.priors, m, c, self.time_axis if t is None else t, covariance=covariance)

    def moved_frame_trajectory(self, j: int, x_frame, transform: str = "proper", covariance: str = "paper", t=None):
        """Frame j's marginal moved by the ``(A, b)`` of pose ``x_frame`` (6,) under the
        frame-transform convention ``transform``, then GMR on time: mu (T, 6),
        sigma (T, 6, 6), in the coordinates ``x_frame`` is given in. DualLQR in the
        authors' moving frame uses it with the tool and target poses in M at t = 0."""
        A, b = frame_transform_parameters(x_frame, transform)
        m, c = lintrans(*self.marginal(j), A, b)
        return gmr(self.priors, m, c, self.time_axis if t is None else t, covariance=covariance)

    def save(self, path) -> Path:
        """Write an ``.npz`` (no pickle) atomically."""
        path = Path(path)
        with atomic_path(path, suffix=".npz") as tmp:
            np.savez(
                tmp,
                format_version=np.array(FORMAT_VERSION),
                priors=self.priors,
                means=self.means,
                covariances=self.covariances,
                time_axis=self.time_axis,
                n_frames=np.array(self.n_frames),
                frame_dim=np.array(FRAME_DIM),
                rate_hz=np.array(self.rate_hz),
                reg_covar=np.array(self.reg_covar),
                log_likelihood=np.array(self.log_likelihood),
                n_data=np.array(self.n_data),
                seed=np.array(self.seed),
                **{name: np.array(value) for name, value in self.training_conventions.items()},
            )
        return path

    def bic(self) -> float:
        """Bayesian information criterion of the fitted model on its training data."""
        K, D = self.means.shape
        n_params = (K - 1) + K * D + K * D * (D + 1) // 2
        return -2.0 * self.log_likelihood + n_params * np.log(self.n_data)


def default_model_path() -> Path:
    """The shipped model trained on the shipped demonstrations."""
    return Path(__file__).resolve().parent.parent / "data" / "model.npz"


_REQUIRED = ("format_version", "priors", "means", "covariances", "time_axis", "n_frames", "frame_dim", "rate_hz")
_NUMERIC = _REQUIRED + ("reg_covar", "log_likelihood", "n_data", "seed")
# Every array this version reads (the conventions are text); others are never decompressed.
_KNOWN = _NUMERIC + tuple(_CONVENTIONS)


def load_model(path=None, content: bytes | None = None) -> TPGMM:
    """Load and validate a model file; ValueError with one clear reason otherwise.

    ``content``: the file's bytes, read once by the caller (who hashed them), parsed
    instead of reading ``path`` again; ``path`` then only names the model in messages."""
    import io

    path = Path(path) if path is not None else default_model_path()
    if content is None and path.is_dir():
        raise IsADirectoryError(f"model file is a directory: {path}")
    if content is None and not path.is_file():
        raise FileNotFoundError(f"model file not found: {path}")
    try:
        with np.load(path if content is None else io.BytesIO(content), allow_pickle=False) as z:
            # Only the arrays this version reads are decompressed, each after its size
            # in the zip directory is checked: a crafted file cannot fill the memory.
            sizes = {i.filename.removesuffix(".npy"): i.file_size for i in z.zip.infolist()}
            big = [k for k in _KNOWN if sizes.get(k, 0) > MAX_MODEL_ARRAY_BYTES]
            data = {} if big else {k: z[k] for k in _KNOWN if k in z.files}
    except Exception as exc:
        raise ValueError(f"cannot read model file {path}: not a valid .npz ({type(exc).__name__})") from None
    if big:
        raise ValueError(
            f"model file {path}: array '{big[0]}' is {sizes[big[0]]:,} bytes decompressed; "
            f"at most {MAX_MODEL_ARRAY_BYTES:,} are read (limits.MAX_MODEL_ARRAY_BYTES)"
        )
    missing = [k for k in _REQUIRED if k not in data]
    if missing:
        raise ValueError(f"model file {path} lacks arrays: {', '.join(missing)}")
    for k, v in data.items():
        if k not in _NUMERIC:
            continue  # arrays this version does not know are ignored
        if not (np.issubdtype(v.dtype, np.integer) or np.issubdtype(v.dtype, np.floating)):
            raise ValueError(f"model file {path}: '{k}' holds {v.dtype} values, expected numbers")
    for k in ("format_version", "n_frames", "frame_dim", "rate_hz", "reg_covar", "log_likelihood", "n_data", "seed"):
        if k in data and data[k].ndim != 0:
            raise ValueError(f"model file {path}: '{k}' must be a single number, got an array of shape {data[k].shape}")
    version = float(data["format_version"])
    if version != FORMAT_VERSION:
        raise ValueError(
            f"model file {path} has format version {version:g}; this program reads version {FORMAT_VERSION}"
        )
    if int(data["frame_dim"]) != FRAME_DIM:
        raise ValueError(f"model file {path} has frame_dim {int(data['frame_dim'])}, expected {FRAME_DIM}")
    where = f"model file {path}"
    check_arrays(data, where)
    check_scalars(data, where)
    conventions = {}
    for name, (allowed, absent) in _CONVENTIONS.items():
        v = data.get(name)
        if v is None:
            conventions[name] = absent  # files written before the conventions existed
            continue
        if v.ndim != 0 or v.dtype.kind != "U" or str(v) not in allowed:
            raise ValueError(f"model file {path}: '{name}' must be one of {', '.join(allowed)}, got {v.tolist()!r}")
        conventions[name] = str(v)
    try:
        model = TPGMM(
            priors=data["priors"].astype(float),
            means=data["means"].astype(float),
            covariances=data["covariances"].astype(float),
            time_axis=data["time_axis"].astype(float),
            rate_hz=float(data["rate_hz"]),
            reg_covar=float(data.get("reg_covar", DEFAULT_REG)),
            log_likelihood=float(data.get("log_likelihood", np.nan)),
            n_data=int(data.get("n_data", 0)),
            seed=int(data.get("seed", 0)),
            **conventions,
        )
    except ValueError as exc:
        raise ValueError(f"model file {path}: {exc}") from None
    if model.n_frames != int(data["n_frames"]):
        raise ValueError(
            f"model file {path}: n_frames {int(data['n_frames'])} does not match means of width {model.means.shape[1]}"
        )
    return model


def fit_tpgmm(
    demos,
    n_components: int = 6,
    reg_covar: float = DEFAULT_REG,
    seed: int = 0,
    max_iter: int = 200,
    tol: float = 1e-6,
    rate_hz: float = DEFAULT_RATE_HZ,
    extra_frames=None,
    frame_transform: str = "proper",
    init: str = "kbins",
    pairing: str = "matched",
) -> TPGMM:
    """Fit the joint TP-GMM of :class:`~drake_duallqr.learning.demos.Demonstrations` by EM.

    ``extra_frames`` (M, J - 2, 6): world poses of further task frames per demonstration
    (any number), encoded after the start and end frames. ``frame_transform``, ``init``
    and ``pairing`` are the training conventions of the module docstring (defaults: the
    paper's); ``seed`` seeds sklearn and the random start, so a seed gives one model."""
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.mixture import GaussianMixture

    if init not in EM_INITS:
        raise ValueError(f"EM init must be one of {', '.join(EM_INITS)}, got {init!r}")
    from drake_duallqr.learning.demos import check_training_size, check_variation

    check_timing(demos.n_samples, rate_hz, "train")
    check_training_size(demos.n_demos, demos.n_samples, pairing)
    check_variation(demos)
    X = demos.encoding(extra_frames, frame_transform, pairing)
    if init == "kbins":
        w, m, c = kbins_init(X, X.shape[0] // demos.n_samples, n_components, reg_covar)
    else:
        w, m, c = random_init(X, n_components, reg_covar, np.random.default_rng(seed))
    gm = GaussianMixture(
        n_components=n_components,
        covariance_type="full",
        reg_covar=reg_covar,
        max_iter=max_iter,
        tol=tol,
        weights_init=w,
        means_init=m,
        precisions_init=spd_inverse(c),
        random_state=seed,
    )
    with warnings.catch_warnings():
        # Non-convergence is reported in info["converged"], not as a warning.
        warnings.simplefilter("ignore", ConvergenceWarning)
        gm.fit(X)
    covs = regularize(gm.covariances_, reg_covar)
    priors = gm.weights_ / gm.weights_.sum()
    ll = gmm_log_likelihood(X, priors, gm.means_, covs)
    return TPGMM(
        priors=priors,
        means=gm.means_.copy(),
        covariances=covs,
        time_axis=demos.time.copy(),
        rate_hz=rate_hz,
        reg_covar=reg_covar,
        log_likelihood=ll,
        n_data=X.shape[0],
        seed=seed,
        info={"converged": bool(gm.converged_), "n_iter": int(gm.n_iter_)},
        frame_transform=frame_transform,
        em_init=init,
        pairing=pairing,
    )


def select_components(demos, k_range=range(2, 11), progress=None, **fit_kwargs):
    """Fit each K and return (best K by BIC, [(K, BIC, log-likelihood, model)]).

    ``progress(done, total, elapsed_s)`` is called after each fit."""
    import time

    rows = []
    ks = list(k_range)
    t0 = time.perf_counter()
    for k in ks:
        model = fit_tpgmm(demos, n_components=k, **fit_kwargs)
        rows.append((k, model.bic(), model.log_likelihood, model))
        if progress:
            progress(len(rows), len(ks), time.perf_counter() - t0)
    best = min(rows, key=lambda r: r[1])[0]
    return best, rows
