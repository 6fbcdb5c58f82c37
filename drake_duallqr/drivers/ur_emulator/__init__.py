"""A UR e-Series controller emulator for the unmodified ur_rtde 1.6.5 client libraries."""

from drake_duallqr.drivers.ur_emulator.controller import FAULTS, Controller
from drake_duallqr.drivers.ur_emulator.emulator import UrControllerEmulator, serve_forever

__all__ = ["UrControllerEmulator", "serve_forever", "Controller", "FAULTS"]
