"""House rule: the maths packages (control/, learning/, estimation/) are pure
numpy/scipy (scikit-learn for EM) and never import pydrake."""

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


@pytest.mark.parametrize("name", ["control", "learning", "estimation"])
def test_maths_package_does_not_import_pydrake(name):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    out = subprocess.run(
        [sys.executable, "-c", CODE.format(name=name)], capture_output=True, text=True, check=True, env=env
    )
    assert out.stdout.strip() == "False"
