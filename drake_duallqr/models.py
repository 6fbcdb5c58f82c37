"""Model files and loaders: the apple pendulum and the free apple, and the model package
the UR5e's ``ur5e.urdf`` comes from too (the arm is :mod:`drake_duallqr.ur5e.plant`).

The model files live in the project's ``models/`` directory, installed as the data package
``drake_duallqr_models`` (see ``pyproject.toml``). Files refer to each other with
``package://drake_duallqr_models/...`` URIs; :func:`register_models_package` puts the
package into a parser's package map so those resolve locally (no network, no
``drake_models``).

Frames (see :mod:`drake_duallqr` for the notation)
--------------------------------------------------
* ``target`` (frame ``T``, on the apple body of ``apple_pendulum.sdf``): the apple's
  surface point facing the robot; at zero pendulum angle it has Z up and Y pointing
  towards the robot; the pendulum joint ``apple_pivot`` turns about ``+Y_T``.
"""

from __future__ import annotations

import importlib.resources
import os
from pathlib import Path

import numpy as np

__all__ = [
    "MODELS_PACKAGE",
    "APPLE_RADIUS",
    "APPLE_MASS",
    "APPLE_ROD_LENGTH",
    "APPLE_PIVOT_DAMPING",
    "P_BASE_TARGET",
    "model_path",
    "register_models_package",
    "parser_for",
    "add_apple_pendulum",
    "add_free_apple",
    "target_frame",
]

MODELS_PACKAGE = "drake_duallqr_models"


APPLE_RADIUS = 0.04  # m
APPLE_MASS = 0.2  # kg
APPLE_ROD_LENGTH = 0.1 / np.sin(0.3)  # m, pivot -> apple centre (0.3384)
APPLE_PIVOT_DAMPING = 0.003838  # N m s/rad (amplitude time constant ~12 s)
#: Position of the target frame in the pendulum's root body at zero angle (same rotation).
P_BASE_TARGET = np.array([0.0, APPLE_RADIUS, -APPLE_ROD_LENGTH])
P_BASE_TARGET.setflags(write=False)


# --------------------------------------------------------------------------- files


def _models_dir() -> Path:
    """The directory of the ``drake_duallqr_models`` data package.

    A source checkout (or an editable install) has it as ``models/`` next to this
    package: that copy is used first, so the code and its models always come from the
    same tree, also when another checkout is the one installed in editable mode (its
    ``drake_duallqr_models`` would otherwise shadow this tree's models). Installed from
    a wheel, there is no sibling ``models/`` and the package is found through
    importlib.resources.
    """
    sibling = Path(__file__).resolve().parent.parent / "models"
    if (sibling / "package.xml").is_file() and f"<name>{MODELS_PACKAGE}</name>" in (
        sibling / "package.xml"
    ).read_text():
        return sibling
    try:
        root = importlib.resources.files(MODELS_PACKAGE)
    except ModuleNotFoundError:
        root = None
    if root is not None:
        # Regular (non-zipped) wheel and editable installs give a real directory; Drake
        # needs real files (URDF/SDF include each other), so zipped installs are not
        # supported.
        if isinstance(root, Path) or hasattr(root, "__fspath__"):
            return Path(os.fspath(root))
        raise FileNotFoundError(
            f"the {MODELS_PACKAGE} package is not on the file system ({root!r}); install drake_duallqr unzipped"
        )
    raise FileNotFoundError(
        f"cannot locate the {MODELS_PACKAGE!r} data package: it is not importable and "
        f"{sibling} has no package.xml (install drake_duallqr, e.g. `pip install -e .`)"
    )


def model_path(name: str) -> str:
    """Absolute path of the model file ``name`` (e.g. ``"ur5e.urdf"``).

    Raises FileNotFoundError with the searched directory if the file does not exist.
    """
    directory = _models_dir()
    path = directory / name
    if not path.is_file():
        available = sorted(p.name for p in directory.iterdir() if p.is_file())
        raise FileNotFoundError(
            f"model file {name!r} not found in the {MODELS_PACKAGE} package ({directory}); available: {available}"
        )
    return str(path)


def register_models_package(parser) -> None:
    """Add ``drake_duallqr_models`` to ``parser``'s package map (idempotent)."""
    package_map = parser.package_map()
    if not package_map.Contains(MODELS_PACKAGE):
        package_map.AddPackageXml(model_path("package.xml"))


# ------------------------------------------------------------------------ loaders


def parser_for(plant, parser=None):
    """``parser`` (default: a new Parser of ``plant``) with :data:`MODELS_PACKAGE` in its
    package map."""
    from pydrake.multibody.parsing import Parser

    if parser is None:
        parser = Parser(plant)
    register_models_package(parser)
    return parser


def add_apple_pendulum(plant, X_WT_rest, parser=None):
    """Add the apple pendulum, welded so that ``target`` is at ``X_WT_rest`` at zero angle.

    ``X_WT_rest`` is a RigidTransform (or a pose vector (6,)). Returns the
    ModelInstanceIndex (model name ``apple_pendulum``). The plant is not finalised.
    """
    from pydrake.math import RigidTransform

    from drake_duallqr.poses import to_rigid_transform

    if not isinstance(X_WT_rest, RigidTransform):
        X_WT_rest = to_rigid_transform(X_WT_rest)
    parser = parser_for(plant, parser)
    (instance,) = parser.AddModels(url=f"package://{MODELS_PACKAGE}/apple_pendulum.sdf")
    X_target_base = RigidTransform(-P_BASE_TARGET)
    plant.WeldFrames(
        plant.world_frame(),
        plant.GetFrameByName("apple_pivot_base", instance),
        X_WT_rest @ X_target_base,
    )
    return instance


def target_frame(plant, model_instance=None):
    """The apple's ``target`` frame in ``plant``."""
    if model_instance is None:
        return plant.GetFrameByName("target")
    return plant.GetFrameByName("target", model_instance)


def add_free_apple(plant, parser=None):
    """Add the free (floating) apple of ``apple.sdf`` to ``plant``; nothing is welded.

    The body ``apple`` has its origin at the apple centre; its frame ``target`` is the
    surface point 0.04 m along the body's +Y, with the body's orientation (as on the
    pendulum). For the kinematic ``paper`` preset, set the body pose to
    ``X_WT * X_TA``, ``p_TA = (0, -APPLE_RADIUS, 0)``. Returns the ModelInstanceIndex
    (model name ``apple``). The plant is not finalised.
    """
    parser = parser_for(plant, parser)
    (instance,) = parser.AddModels(url=f"package://{MODELS_PACKAGE}/apple.sdf")
    return instance
