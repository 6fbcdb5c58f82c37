"""The notebooks in notebooks/: stored without outputs, and each runs top to bottom.

Each notebook is executed by nbclient in a fresh ``python3`` kernel of *this*
interpreter (ipykernel's own kernel spec, so a kernel installed elsewhere on the machine
cannot be picked up instead), from the notebooks/ directory, on the shipped defaults:
``RESULTS`` is removed from the kernel's environment so notebook 3 runs its quick sweep.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import nbformat
import pytest
from jupyter_client.kernelspec import KernelSpecManager
from jupyter_client.manager import KernelManager
from nbclient import NotebookClient

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
EXPECTED = {"01_learning.ipynb", "02_diagram.ipynb", "03_results.ipynb"}
CELL_TIMEOUT_S = 600


def _kernel_manager() -> KernelManager:
    # kernel_dirs=[] leaves only the native kernel: ipykernel on sys.executable.
    return KernelManager(kernel_name="python3", kernel_spec_manager=KernelSpecManager(kernel_dirs=[]))


def _execute(nb):
    env = {k: v for k, v in os.environ.items() if k != "RESULTS"}
    env["MPLBACKEND"] = "agg"  # `%matplotlib inline` takes over inside the notebooks
    client = NotebookClient(
        nb, km=_kernel_manager(), timeout=CELL_TIMEOUT_S, resources={"metadata": {"path": str(NOTEBOOK_DIR)}}
    )
    client.execute(env=env)
    return nb


def _errors(nb):
    return [
        f"cell {i}: {o.ename}: {o.evalue}"
        for i, cell in enumerate(nb.cells)
        if cell.cell_type == "code"
        for o in cell.get("outputs", [])
        if o.output_type == "error"
    ]


def test_all_notebooks_present():
    assert EXPECTED <= {p.name for p in NOTEBOOKS}, (
        f"expected {sorted(EXPECTED)} in {NOTEBOOK_DIR}, found {[p.name for p in NOTEBOOKS]}"
    )


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_is_stored_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    assert nb.metadata.get("kernelspec", {}).get("name") == "python3", (
        f"{path.name}: kernelspec {nb.metadata.get('kernelspec')}"
    )
    dirty = [
        f"cell {i} ({'outputs' if cell.outputs else 'execution_count'})"
        for i, cell in enumerate(nb.cells)
        if cell.cell_type == "code" and (cell.outputs or cell.execution_count is not None)
    ]
    assert not dirty, f"{path.name} has stored outputs in {', '.join(dirty)}; clear them before committing"
    assert "widgets" not in nb.metadata, f"{path.name} stores widget state"


def test_kernel_is_this_interpreter():
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("import sys; print(sys.executable)")])
    _execute(nb)
    out = "".join(o.get("text", "") for o in nb.cells[0].outputs).strip()
    assert Path(out).resolve() == Path(sys.executable).resolve(), f"kernel runs {out}, tests run {sys.executable}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_runs(path):
    nb = _execute(nbformat.read(path, as_version=4))
    assert not _errors(nb)  # execute() raises on the first error; this guards allow_errors cells
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(c.execution_count is not None for c in code), f"{path.name}: not every code cell ran"
    images = sum("image/png" in o.get("data", {}) for c in code for o in c.outputs)
    assert images >= 1, f"{path.name} produced no figure"
