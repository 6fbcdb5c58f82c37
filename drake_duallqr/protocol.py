"""The paper's protocol, defined once (docs/protocol.md, "Simulation protocol",
"Metrics" and "Apple-grasping experiment").

Everything that names an axis, an amplitude level, a goal, a control cost, an accuracy
limit, the 0.88 threshold, the oscillation frequency or the start joints imports it from
here. Pure Python + numpy: no pydrake, so the maths layers may import it too.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "CONTROLLERS",
    "CONTROLLER_LABELS",
    "POSITION_AXES",
    "ORIENTATION_AXES",
    "OSCILLATION_AXES",
    "AXES",
    "AXIS_INDEX",
    "OSCILLATION_LEVELS",
    "AMPLITUDE_LEVELS",
    "AMPLITUDES",
    "FREQUENCY",
    "CENTRAL_GOAL",
    "GOALS",
    "GOAL_NAMES",
    "RHOS",
    "CONTROL_RATE_HZ",
    "LOG_RATE_HZ",
    "APPROACH_Y_M",
    "LIMITS",
    "REQUIRED_ACCURACY",
    "START_Q",
    "GRASP_RHOS",
    "GRASP_CONTROL_RATE_HZ",
    "GRASP_LATENCY_S",
    "GRASP_PRESSURE_BAR",
    "GRASP_SERVOJ_LOOKAHEAD_S",
    "GRASP_SERVOJ_GAIN",
]

#: The three controllers compared (DualLQR, InfLQR, Single LQR).
CONTROLLERS = ("dual", "inf", "single")
CONTROLLER_LABELS = {"dual": "DualLQR", "inf": "InfLQR", "single": "Single LQR"}

#: Oscillation axes, in the target's own frame.
POSITION_AXES = ("x", "y", "z")
ORIENTATION_AXES = ("roll", "pitch", "yaw")
OSCILLATION_AXES = POSITION_AXES + ORIENTATION_AXES
#: ``"none"`` (no oscillation) and the six axes.
AXES = ("none",) + OSCILLATION_AXES
#: Axis name -> pose-vector index ``[x, y, z, roll, pitch, yaw]``; ``"none"`` -> -1.
AXIS_INDEX = {"none": -1, **{a: i for i, a in enumerate(OSCILLATION_AXES)}}

#: Amplitude levels of an oscillating run, and with ``"none"``.
OSCILLATION_LEVELS = ("low", "medium", "high")
AMPLITUDE_LEVELS = ("none",) + OSCILLATION_LEVELS
#: Level -> (position amplitude in m, orientation amplitude in rad).
AMPLITUDES = {"none": (0.0, 0.0), "low": (0.05, 0.15), "medium": (0.10, 0.30), "high": (0.15, 0.45)}
#: Angular frequency of the oscillation ``a sin(w t)`` (rad/s).
FREQUENCY = 1.0

#: The central goal: the target in the start frame ``[x, y, z, roll, pitch, yaw]``.
CENTRAL_GOAL = np.array([0.2171, 0.2657, -0.2621, 0.0047, 0.0069, 1.4632])
CENTRAL_GOAL.setflags(write=False)
# The ten others change one value of the central goal.
_OFFSETS = {"x": (0, 0.1), "y": (1, 0.2), "z": (2, 0.05), "roll": (3, 0.2), "yaw": (5, 0.2)}


def _goals() -> dict:
    goals = {"central": CENTRAL_GOAL}
    for name, (i, d) in _OFFSETS.items():
        for sign, s in (("+", 1.0), ("-", -1.0)):
            g = CENTRAL_GOAL.copy()
            g[i] += s * d
            g.setflags(write=False)
            goals[name + sign] = g
    return goals


#: The 11 goal poses, by name (read-only arrays).
GOALS = _goals()
GOAL_NAMES = tuple(GOALS)

#: Control cost ``rho`` (``R = 10**rho I``): -3.0 .. 3.0 in steps of 0.3 (21 values).
RHOS = tuple(round(-3.0 + 0.3 * i, 1) for i in range(21))
#: Controller rate in the simulation (one control step per model time step), Hz.
CONTROL_RATE_HZ = 6.0
#: Rate of the pose log the metrics are computed on, Hz.
LOG_RATE_HZ = 30.0

#: The final approach: the last stretch with ``|y| <`` this (m), in the target frame.
APPROACH_Y_M = 0.05
#: Accuracy limits in the target frame (m / rad), inclusive.
LIMITS = {"x": 0.03, "z": 0.10, "roll": 0.07, "pitch": 0.07, "yaw": 0.07}
#: Required final-approach accuracy.
REQUIRED_ACCURACY = 0.88

#: Start joint configuration (rad): shoulder_pan, shoulder_lift, elbow, wrist_1..3.
START_Q = np.array([-0.6324, -1.7991, 1.8902, -3.2281, -2.5102, 0.0066])
START_Q.setflags(write=False)

#: Apple grasping: control costs -3.0 .. 0.0 (11 values, 10 attempts each = 110).
GRASP_RHOS = tuple(round(-3.0 + 0.3 * i, 1) for i in range(11))
#: Controller loop on the real robot (Hz) and the latency target -> arm (s).
GRASP_CONTROL_RATE_HZ = 120.0
GRASP_LATENCY_S = 0.045
#: A grasp: chamber pressure below this (bar).
GRASP_PRESSURE_BAR = 0.9
#: The real robot's joint command: ur_rtde ``servoJ(q, 3.0, 1.5, 1/120, lookahead, gain)``
#: with these (the authors' real-robot executor); the look-ahead is reported to add
#: about 34 ms (docs/protocol.md, "Real robot settings").
GRASP_SERVOJ_LOOKAHEAD_S = 0.03
GRASP_SERVOJ_GAIN = 600.0
