"""Demonstrations, task parameterisation, TP-GMM and GMR (pure numpy/scipy/sklearn)."""

from drake_duallqr.learning.demos import (
    Demonstrations,
    demonstration_statistics,
    load_demonstrations,
    read_demonstration_table,
)
from drake_duallqr.learning.gaussians import gmr, lintrans, product_of_gaussians
from drake_duallqr.learning.synthetic import generate_demonstrations
from drake_duallqr.learning.tpgmm import TPGMM, fit_tpgmm, load_model, select_components

__all__ = [
    "Demonstrations",
    "demonstration_statistics",
    "generate_demonstrations",
    "load_demonstrations",
    "read_demonstration_table",
    "gmr",
    "lintrans",
    "product_of_gaussians",
    "TPGMM",
    "fit_tpgmm",
    "load_model",
    "select_components",
]
