"""The paper's simulated target: an apple pose oscillating in its own frame.

``X_WT(t) = X_WT_default * X_disturbance(t)``, the disturbance applied in the target's
OWN frame (right-multiplied). The disturbance is a pose vector ``d(t)`` (see
:mod:`drake_duallqr` for the pose-vector convention) with at most two non-zero entries::

    s_i(t) = exp(-t / tau) * sin(w t + phase_i)
    d[axis_1] += a_1 s_1(t),   d[axis_2] += a_2 s_2(t)
    X_disturbance(t) = pose_to_matrix(d(t))

Axis indices are pose-vector indices: 0 x, 1 y, 2 z (translation, metres), 3 roll,
4 pitch, 5 yaw (rotation, radians); -1 is "none". A translation disturbance moves the
target along its own x/y/z axis; a rotation disturbance turns it about its own axis
through its own origin. With a position axis and an orientation axis together,
``X_disturbance = [R_axis(a_2 s_2), p_axis(a_1 s_1)]`` (translate, then rotate about the
displaced origin), exactly ``pose_to_matrix`` of the combined pose vector. Two
orientation axes combine through the sxyz roll-pitch-yaw of ``d``.

All settings live in ONE numeric parameter of the Context (layout
:data:`PARAMETER_NAMES`), so a sweep builds the diagram once and rewrites the parameter
per run with :meth:`OscillatingApple.set_oscillation`.

The system is evaluated at every log sample (512 times per paper-preset run), so its
output is computed by :func:`oscillating_pose_at`, the same formula on Python floats for
one time (a few microseconds instead of numpy's ~90 for 4x4 matrices of one pose).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex, ValueProducer

from drake_duallqr.poses import matrix_to_pose, pose_to_matrix, rows_to_rpy, rpy_to_rows
from drake_duallqr.protocol import AXIS_INDEX, FREQUENCY

__all__ = [
    "PARAMETER_NAMES",
    "axis_index",
    "oscillation_parameters",
    "oscillating_pose",
    "oscillating_pose_from_parameters",
    "oscillating_pose_at",
    "OscillatingApple",
]


#: Layout of the numeric parameter vector (14 entries).
PARAMETER_NAMES = (
    "x_default_px",
    "x_default_py",
    "x_default_pz",
    "x_default_roll",
    "x_default_pitch",
    "x_default_yaw",
    "axis_1",  # pose-vector index 0..5, -1 none
    "amplitude_1",  # m or rad, >= 0
    "phase_1",  # rad
    "axis_2",
    "amplitude_2",
    "phase_2",
    "frequency",  # w, rad/s
    "decay_rate",  # 1 / tau, 1/s; 0 = no decay (tau = inf)
)
_I_X = slice(0, 6)
_I_AXIS1, _I_AMP1, _I_PHASE1 = 6, 7, 8
_I_AXIS2, _I_AMP2, _I_PHASE2 = 9, 10, 11
_I_W, _I_RATE = 12, 13
_N_PARAMS = len(PARAMETER_NAMES)


def axis_index(axis) -> int:
    """Pose-vector index of an axis name (``none|x|y|z|roll|pitch|yaw``, or None -> -1)."""
    if axis is None:
        return -1
    if not isinstance(axis, str) or axis.lower() not in AXIS_INDEX:
        raise ValueError(f"axis must be one of {sorted(AXIS_INDEX)} or None, got {axis!r}")
    return AXIS_INDEX[axis.lower()]


def _finite(name, value, minimum=None, allow_inf=False):
    value = float(value)
    if np.isnan(value) or (np.isinf(value) and not allow_inf):
        raise ValueError(f"{name} must be finite, got {value}")
    if minimum is not None and not value >= minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return value


def oscillation_parameters(
    x_WT_default,
    axis="none",
    amplitude=0.0,
    frequency=FREQUENCY,
    phase=0.0,
    decay_tau=np.inf,
    axis2=None,
    amplitude2=0.0,
    phase2=None,
) -> np.ndarray:
    """Validated parameter vector (14,) in the layout of :data:`PARAMETER_NAMES`.

    Parameters
    ----------
    x_WT_default : (6,) pose vector of the undisturbed target in the world.
    axis, axis2 : axis names (``none|x|y|z|roll|pitch|yaw``; None = none); must differ
        unless one is none.
    amplitude, amplitude2 : >= 0, metres (x/y/z) or radians (roll/pitch/yaw). A sign
        flip is a phase of pi.
    frequency : w >= 0 (rad/s).
    phase : rad, of the first disturbance; ``phase2`` defaults to ``phase``.
    decay_tau : amplitude time constant tau > 0 (s); ``inf`` = no decay.

    Raises ValueError on a bad axis name, a negative or non-finite value, or a wrong
    shape. A "none" axis stores amplitude 0.
    """
    x = np.asarray(x_WT_default, dtype=float)
    if x.shape != (6,):
        raise ValueError(f"x_WT_default must have shape (6,), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"x_WT_default must be finite, got {x}")
    i1, i2 = axis_index(axis), axis_index(axis2)
    a1 = _finite("amplitude", amplitude, minimum=0.0)
    a2 = _finite("amplitude2", amplitude2, minimum=0.0)
    w = _finite("frequency", frequency, minimum=0.0)
    ph1 = _finite("phase", phase)
    ph2 = ph1 if phase2 is None else _finite("phase2", phase2)
    tau = _finite("decay_tau", decay_tau, allow_inf=True)
    if not tau > 0.0:
        raise ValueError(f"decay_tau must be > 0 (inf for no decay), got {tau}")
    if i1 >= 0 and i1 == i2:
        raise ValueError(f"axis and axis2 must differ, both are {axis!r}")
    p = np.zeros(_N_PARAMS)
    p[_I_X] = x
    p[_I_AXIS1], p[_I_AMP1], p[_I_PHASE1] = i1, (a1 if i1 >= 0 else 0.0), ph1
    p[_I_AXIS2], p[_I_AMP2], p[_I_PHASE2] = i2, (a2 if i2 >= 0 else 0.0), ph2
    p[_I_W] = w
    p[_I_RATE] = 0.0 if np.isinf(tau) else 1.0 / tau
    return p


def oscillating_pose_from_parameters(t, params) -> np.ndarray:
    """Target pose vectors ``x_WT(t)`` of shape ``t.shape + (6,)`` from a parameter vector.

    ``t`` is a scalar or array of times (s); ``params`` the (14,) vector of
    :func:`oscillation_parameters`. Angles are reported in Drake's ranges.
    """
    t = np.asarray(t, dtype=float)
    p = np.asarray(params, dtype=float)
    envelope = np.exp(-p[_I_RATE] * t)
    d = np.zeros(t.shape + (6,))
    for ia, iamp, iph in ((_I_AXIS1, _I_AMP1, _I_PHASE1), (_I_AXIS2, _I_AMP2, _I_PHASE2)):
        k = int(round(p[ia]))
        if k >= 0:
            d[..., k] += p[iamp] * envelope * np.sin(p[_I_W] * t + p[iph])
    return matrix_to_pose(pose_to_matrix(p[_I_X]) @ pose_to_matrix(d))


def _parsed(params) -> tuple:
    """The parameter vector as the floats :func:`_pose_at` uses, the default rotation as rows."""
    x, y, z, roll, pitch, yaw, k1, a1, ph1, k2, a2, ph2, w, rate = (float(v) for v in params)
    return (x, y, z), rpy_to_rows(roll, pitch, yaw), int(round(k1)), a1, ph1, int(round(k2)), a2, ph2, w, rate


def _pose_at(t: float, parsed) -> tuple:
    (x, y, z), R, k1, a1, ph1, k2, a2, ph2, w, rate = parsed
    envelope = math.exp(-rate * t)
    d = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    if k1 >= 0:
        d[k1] += a1 * envelope * math.sin(w * t + ph1)
    if k2 >= 0:
        d[k2] += a2 * envelope * math.sin(w * t + ph2)
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    dx, dy, dz = d[0], d[1], d[2]
    p = (r00 * dx + r01 * dy + r02 * dz + x, r10 * dx + r11 * dy + r12 * dz + y, r20 * dx + r21 * dy + r22 * dz + z)
    if k1 >= 3 or k2 >= 3:
        (s00, s01, s02), (s10, s11, s12), (s20, s21, s22) = rpy_to_rows(d[3], d[4], d[5])
        R = (
            (r00 * s00 + r01 * s10 + r02 * s20, r00 * s01 + r01 * s11 + r02 * s21, r00 * s02 + r01 * s12 + r02 * s22),
            (r10 * s00 + r11 * s10 + r12 * s20, r10 * s01 + r11 * s11 + r12 * s21, r10 * s02 + r11 * s12 + r12 * s22),
            (r20 * s00 + r21 * s10 + r22 * s20, r20 * s01 + r21 * s11 + r22 * s21, r20 * s02 + r21 * s12 + r22 * s22),
        )
    return p + rows_to_rpy(R)


def oscillating_pose_at(t: float, params) -> tuple:
    """:func:`oscillating_pose_from_parameters` for one time ``t`` (float): 6 floats.

    ``params`` is the (14,) parameter vector (any sequence of floats). The same formula
    as the vectorised function, on Python floats: ``x_WT = X_WT_default * X_d`` with
    ``X_d = pose_to_matrix(d)``; a disturbance without rotation leaves the default
    rotation untouched (exactly, as the 4x4 product with an identity block does).
    """
    return _pose_at(float(t), _parsed(params))


def oscillating_pose(t, x_WT_default, *args, **oscillation) -> np.ndarray:
    """``x_WT(t) = x_WT_default * disturbance(t)``, vectorised over ``t`` -> ``t.shape + (6,)``.

    Arguments as in :func:`oscillation_parameters`.
    """
    return oscillating_pose_from_parameters(t, oscillation_parameters(x_WT_default, *args, **oscillation))


class OscillatingApple(LeafSystem):
    """Source of the oscillating target pose (no inputs, no state).

    Output ports
    ------------
    x_WT : BasicVector(6), pose vector of the target T in the world at the Context's time.

    Parameters
    ----------
    One numeric parameter (14,), layout :data:`PARAMETER_NAMES`; the constructor's
    arguments (as in :func:`oscillation_parameters`) set its default value. Change it per
    run with :meth:`set_oscillation`.
    """

    def __init__(self, x_WT_default=(0.0,) * 6, *args, **oscillation):
        super().__init__()
        default = oscillation_parameters(x_WT_default, *args, **oscillation)
        self._parameter_index = self.DeclareNumericParameter(BasicVector(default))
        parameter_ticket = self.numeric_parameter_ticket(NumericParameterIndex(self._parameter_index))
        # The parameters parsed once per change (per run), not at every evaluation.
        self._parsed = self.DeclareCacheEntry(
            description="parsed oscillation",
            value_producer=ValueProducer(allocate=AbstractValue.Make(_parsed(default)).Clone, calc=self._calc_parsed),
            prerequisites_of_calc={parameter_ticket},
        )
        self._x_WT_port = self.DeclareVectorOutputPort(
            "x_WT",
            6,
            self._calc_x_WT,
            prerequisites_of_calc={self.time_ticket(), parameter_ticket},
        )

    # ------------------------------------------------------------------ ports

    def get_x_WT_output_port(self):
        return self._x_WT_port

    # ------------------------------------------------------------- parameters

    def set_oscillation(self, context, x_WT_default, *args, **oscillation) -> None:
        """Validate and write all oscillation settings into ``context`` (this system's).

        Arguments as in :func:`oscillation_parameters`; raises ValueError on bad values
        and leaves the Context unchanged then.
        """
        params = oscillation_parameters(x_WT_default, *args, **oscillation)
        context.get_mutable_numeric_parameter(self._parameter_index).SetFromVector(params)

    def get_parameters(self, context) -> np.ndarray:
        """A copy of the (14,) parameter vector in ``context``."""
        return context.get_numeric_parameter(self._parameter_index).CopyToVector()

    # ------------------------------------------------------------------- calc

    def _calc_parsed(self, context, value):
        value.set_value(_parsed(context.get_numeric_parameter(self._parameter_index).get_value().tolist()))

    def _calc_x_WT(self, context, output):
        output.get_mutable_value()[:] = _pose_at(context.get_time(), self._parsed.Eval(context))
