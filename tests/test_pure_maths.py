"""House rule: the maths packages (control/, learning/, estimation/) are pure
numpy/scipy (scikit-learn for EM) and never import pydrake; nor do the UR5e's numbers,
kinematics, IK and servoJ model (ur5e/, all but plant.py), which the drivers use, and
the cups' parameters and geometry (cup/params.py, cup/geometry.py)."""

import os
import subprocess
import sys

import pytest

# Import every module of the package, then report whether pydrake came with them.
CODE = """
import importlib, pkgutil, sys
pkg = importlib.import_module("drake_duallqr.{name}")
for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
    importlib.import_module(m.name)
print("pydrake" in sys.modules)
"""
#: Modules of packages that also hold a pydrake module, imported alone.
PURE_MODULES = (
    "drake_duallqr.ur5e.constants",
    "drake_duallqr.ur5e.kinematics",
    "drake_duallqr.ur5e.ik",
    "drake_duallqr.ur5e.servoj",
    "drake_duallqr.cup.params",
    "drake_duallqr.cup.geometry",
)


def _imports_pydrake(code: str) -> bool:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    return out.stdout.strip() == "True"


@pytest.mark.parametrize("name", ["control", "learning", "estimation"])
def test_maths_package_does_not_import_pydrake(name):
    assert not _imports_pydrake(CODE.format(name=name))


def test_the_pure_modules_of_mixed_packages_do_not_import_pydrake():
    code = (
        f"import importlib, sys\nfor m in {PURE_MODULES!r}: importlib.import_module(m)\nprint('pydrake' in sys.modules)"
    )
    assert not _imports_pydrake(code)
