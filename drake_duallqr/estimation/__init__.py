"""State estimation (pure numpy, no pydrake): the target predictor's oscillator model and
its bank of Kalman filters over a frequency grid. See
:mod:`drake_duallqr.estimation.kalman`."""

from drake_duallqr.estimation.kalman import OscillatorBank
from drake_duallqr.estimation.kalman_reference import reference_update
from drake_duallqr.estimation.oscillator import (
    kalman_predict,
    kalman_update,
    oscillator_flow,
    oscillator_flow_scalar,
    process_noise,
    transition,
)

__all__ = [
    "OscillatorBank",
    "reference_update",
    "oscillator_flow",
    "oscillator_flow_scalar",
    "process_noise",
    "transition",
    "kalman_predict",
    "kalman_update",
]
