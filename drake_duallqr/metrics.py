"""Run metrics of the DualLQR paper: final-approach accuracy, path distance, time to grasp.

Plain numpy (scipy only through :func:`drake_duallqr.poses.rotation_to_quaternion`); no
pydrake, so analysis scripts and notebooks can use it on logged data.

Definitions (paper, section "Set-up of simulation experiment"; docs/protocol.md, "Metrics")
------------------------------------------------------------------------------------
* ``x_TE``: end-effector pose in the target frame, the *exact* relative pose
  (:func:`drake_duallqr.poses.relative_pose`), sampled over time, shape ``(n, 6)``.
* Final approach: the last contiguous stretch of samples with ``|y| < APPROACH_Y_M``.
  The paper says "once the end-effector is closer than 5 cm along the Y-axis, the
  remaining section is the final approach"; taking the *last* stretch keeps an early
  dip below 5 cm (e.g. a swinging target passing close) from counting, and ends the
  stretch if the arm backs off after the grasp.
* A pose is accurate when every limit in :data:`LIMITS` holds (inclusive); accuracy =
  accurate poses / poses in the final approach; required :data:`REQUIRED_ACCURACY`.
* Distance (eq. distance): ``sum_t |p_t - p_{t+1}|`` (m) and
  ``sum_t 2 arccos(|q_t . q_{t+1}|)`` (rad). The authors' analysis code summed the
  quaternion chord ``min(|q_t - q_{t+1}|, |q_t + q_{t+1}|)`` instead; both are reported,
  the chord one for comparing with Table 1.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_duallqr.poses import rotation_to_quaternion, rpy_to_matrix, wrap_angle
from drake_duallqr.protocol import APPROACH_Y_M, AXIS_INDEX, LIMITS, REQUIRED_ACCURACY

__all__ = [
    "APPROACH_Y_M",
    "LIMITS",
    "REQUIRED_ACCURACY",
    "final_approach_mask",
    "accurate_mask",
    "final_approach_accuracy",
    "path_distance",
    "time_to_grasp",
    "RunMetrics",
    "compute_metrics",
]

# The protocol's limits (APPROACH_Y_M, LIMITS, REQUIRED_ACCURACY) live in protocol.py.
_AXIS = AXIS_INDEX


def _check_poses(x, name):
    """``x`` as a float ``(n, 6)`` array of finite values, else ValueError."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or x.shape[1] != 6:
        raise ValueError(f"{name} must have shape (n, 6), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} has {np.count_nonzero(~np.isfinite(x))} non-finite values")
    return x


def final_approach_mask(x_TE):
    """Samples in the final approach: the last contiguous stretch with ``|y| < 0.05``.

    Parameters
    ----------
    x_TE : (n, 6) end-effector pose in the target frame over time.

    Returns
    -------
    mask : (n,) bool; all False if ``|y|`` never drops below :data:`APPROACH_Y_M`.
        The boundary is strict: ``|y| == 0.05`` is outside.
    """
    x_TE = _check_poses(x_TE, "x_TE")
    inside = np.abs(x_TE[:, 1]) < APPROACH_Y_M
    mask = np.zeros_like(inside)
    idx = np.flatnonzero(inside)
    if idx.size == 0:
        return mask
    end = idx[-1]
    # Walk back from the last inside sample to the first sample of its stretch.
    outside_before = np.flatnonzero(~inside[:end])
    start = outside_before[-1] + 1 if outside_before.size else 0
    mask[start : end + 1] = True
    return mask


def accurate_mask(x_TE):
    """Samples within all accuracy limits (:data:`LIMITS`, inclusive).

    Angles are wrapped to (-pi, pi] first, so a time-unwrapped log (yaw near 2 pi for an
    aligned pose) is judged like the wrapped one.

    Parameters
    ----------
    x_TE : (n, 6) end-effector pose in the target frame over time.

    Returns
    -------
    mask : (n,) bool, True where ``|x| <= 0.03``, ``|z| <= 0.10`` and
        ``|roll|, |pitch|, |yaw| <= 0.07``. ``y`` is not limited.
    """
    x_TE = _check_poses(x_TE, "x_TE").copy()
    x_TE[:, 3:] = wrap_angle(x_TE[:, 3:])
    mask = np.ones(x_TE.shape[0], dtype=bool)
    for name, limit in LIMITS.items():
        mask &= np.abs(x_TE[:, _AXIS[name]]) <= limit
    return mask


def final_approach_accuracy(x_TE):
    """Fraction of final-approach poses that are accurate.

    Parameters
    ----------
    x_TE : (n, 6) end-effector pose in the target frame over time.

    Returns
    -------
    accuracy : float in [0, 1]. 0.0 when there is no final approach: the arm never came
        within 5 cm, so the requirement was not met (rather than NaN, which would drop
        the run from averages and flatter the method).
    n_final : int, number of poses in the final approach (0 when there is none).
    """
    x_TE = _check_poses(x_TE, "x_TE")
    final = final_approach_mask(x_TE)
    n_final = int(np.count_nonzero(final))
    if n_final == 0:
        return 0.0, 0
    n_accurate = int(np.count_nonzero(accurate_mask(x_TE) & final))
    return n_accurate / n_final, n_final


def path_distance(x_WE, variant="angle"):
    """Distance travelled by the end-effector (eq. distance), translation and rotation.

    Parameters
    ----------
    x_WE : (n, 6) end-effector pose in the world over time (any frame that does not
        move works: the sums are frame independent).
    variant : ``"angle"`` for the paper's ``2 arccos(|q_t . q_{t+1}|)`` per step
        (radians of rotation), or ``"chord"`` for the authors' analysis code,
        ``min(|q_t - q_{t+1}|, |q_t + q_{t+1}|)`` (= ``2 sin(theta/4)`` for a step of
        angle ``theta``, so smaller than the angle). Both ignore the sign of q.

    Returns
    -------
    translation_m : float, ``sum_t |p_t - p_{t+1}|``.
    rotation : float, the sum of the rotation part (rad for ``"angle"``).
    """
    x_WE = _check_poses(x_WE, "x_WE")
    if variant not in ("angle", "chord"):
        raise ValueError(f"variant must be 'angle' or 'chord', got {variant!r}")
    if x_WE.shape[0] < 2:
        return 0.0, 0.0
    translation = float(np.sum(np.linalg.norm(np.diff(x_WE[:, :3], axis=0), axis=1)))
    q = rotation_to_quaternion(rpy_to_matrix(x_WE[:, 3:6]))  # (n, 4)
    q0, q1 = q[:-1], q[1:]
    if variant == "angle":
        # Rounding can push |dot| a hair above 1; arccos would give NaN there.
        dot = np.clip(np.abs(np.sum(q0 * q1, axis=1)), 0.0, 1.0)
        steps = 2.0 * np.arccos(dot)
    else:
        steps = np.minimum(np.linalg.norm(q0 - q1, axis=1), np.linalg.norm(q0 + q1, axis=1))
    return translation, float(np.sum(steps))


def _check_times(t):
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"t must have shape (n,) with n >= 1, got {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError(f"t has {np.count_nonzero(~np.isfinite(t))} non-finite values")
    if np.any(np.diff(t) < 0):
        raise ValueError("t must be non-decreasing")
    return t


def time_to_grasp(t, grasped):
    """Time until the grasp, or the trajectory duration if there was none.

    As in the paper: if the grasp (pressure drop) happened, its time is used; otherwise
    the time to execute the trajectory. Times are measured from ``t[0]``, so a log whose
    clock does not start at zero still gives a duration.

    Parameters
    ----------
    t : (n,) sample times, s, non-decreasing.
    grasped : (n,) bool, True where the gripper holds the object.

    Returns
    -------
    float, ``t[k] - t[0]`` for the first k with ``grasped[k]``, else ``t[-1] - t[0]``.
    """
    t = _check_times(t)
    grasped = np.asarray(grasped)
    if grasped.shape != t.shape:
        raise ValueError(f"grasped must have shape {t.shape} like t, got {grasped.shape}")
    if grasped.dtype.kind == "f" and not np.all(np.isfinite(grasped)):
        raise ValueError("grasped has non-finite values")
    grasped = grasped.astype(bool)
    k = int(np.argmax(grasped)) if grasped.any() else t.size - 1
    return float(t[k] - t[0])


@dataclasses.dataclass(frozen=True)
class RunMetrics:
    """Metrics of one run.

    Attributes
    ----------
    accuracy : final-approach accuracy (0.0 if there was no final approach).
    n_final : number of poses in the final approach.
    translation_m : path length of the end-effector, m.
    rotation_rad : rotation travelled, paper's formula, rad.
    translation_chord_m : translation as computed by the authors' code (same value as
        ``translation_m``; kept so the chord pair reads as one Table-1 column set).
    rotation_chord : rotation as the authors' code summed it (quaternion chord).
    success : True/False when a gripper model gave ``grasped``; None when the run had no
        gripper (accuracy against :data:`REQUIRED_ACCURACY` is a separate question).
    time_to_grasp_s : time of the first grasped sample, else the run duration (also the
        duration when there is no gripper).
    """

    accuracy: float
    n_final: int
    translation_m: float
    rotation_rad: float
    translation_chord_m: float
    rotation_chord: float
    success: bool | None
    time_to_grasp_s: float

    def as_dict(self):
        """The fields as a plain dict (one row of a results table)."""
        return dataclasses.asdict(self)


def compute_metrics(t, x_WE, x_TE, grasped=None):
    """All metrics of one run.

    Parameters
    ----------
    t : (n,) sample times, s.
    x_WE : (n, 6) end-effector pose in the world.
    x_TE : (n, 6) end-effector pose in the (moving) target frame, exact relative pose.
    grasped : optional (n,) bool from a gripper model; None when there is none.

    Returns
    -------
    RunMetrics
    """
    t = _check_times(t)
    x_WE = _check_poses(x_WE, "x_WE")
    x_TE = _check_poses(x_TE, "x_TE")
    if not (x_WE.shape[0] == x_TE.shape[0] == t.size):
        raise ValueError(f"lengths differ: t {t.size}, x_WE {x_WE.shape[0]}, x_TE {x_TE.shape[0]}")
    accuracy, n_final = final_approach_accuracy(x_TE)
    translation, rotation = path_distance(x_WE, "angle")
    _, rotation_chord = path_distance(x_WE, "chord")
    if grasped is None:
        success, ttg = None, float(t[-1] - t[0])
    else:
        ttg = time_to_grasp(t, grasped)
        success = bool(np.asarray(grasped, dtype=bool).any())
    return RunMetrics(
        accuracy=float(accuracy),
        n_final=n_final,
        translation_m=translation,
        rotation_rad=rotation,
        translation_chord_m=translation,
        rotation_chord=rotation_chord,
        success=success,
        time_to_grasp_s=ttg,
    )
