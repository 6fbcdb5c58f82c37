"""The scenes' UR5e helpers: the arm's IK added to a builder (each returns what it adds),
and the dynamic arm's servo PD gains. The arm itself (its model, its reflected rotor
inertia, the numpy kinematics) is :mod:`drake_duallqr.ur5e`."""

import numpy as np
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsIntegrator,
    DifferentialInverseKinematicsParameters,
)

from drake_duallqr.protocol import START_Q
from drake_duallqr.scenario import ServoArm
from drake_duallqr.systems.diff_ik import DifferentialIk
from drake_duallqr.systems.position_ik import PositionIk

__all__ = ["add_ur5e_diff_ik", "add_ur5e_ik", "IK_MODES", "arm_pd_gains"]

#: The IK conventions (drake_duallqr.conventions, switch ``ik``).
IK_MODES = ("differential", "position")


def add_ur5e_diff_ik(builder, plant, frame, rate_hz: float, name: str = "diff_ik", offset_s: float = 0.0):
    """Add differential IK of ``frame`` on the finalised arm-only ``plant`` at ``rate_hz``
    (stepping at ``offset_s + m / rate_hz``), with the UR5e's position and velocity limits
    and START_Q as the nominal posture: Drake's DifferentialInverseKinematicsIntegrator
    when the grid starts at 0 (its C++ update saves ~70 us a step), else
    :class:`~drake_duallqr.systems.diff_ik.DifferentialIk`, the same step on the offset
    grid (bit for bit: tests/systems/test_diff_ik.py).

    Input ``X_AE_desired`` (RigidTransform); output the joint positions (6)."""
    params = DifferentialInverseKinematicsParameters(plant.num_positions(), plant.num_velocities())
    params.set_nominal_joint_position(START_Q)
    params.set_joint_position_limits((plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()))
    vmax = plant.GetVelocityUpperLimits()
    params.set_joint_velocity_limits((-vmax, vmax))
    if offset_s == 0.0:
        return builder.AddNamedSystem(
            name, DifferentialInverseKinematicsIntegrator(plant, frame, 1.0 / rate_hz, params)
        )
    return builder.AddNamedSystem(name, DifferentialIk(plant, frame, 1.0 / rate_hz, params, offset_s))


def add_ur5e_ik(builder, plant, frame, rate_hz: float, ik: str = "differential", offset_s: float = 0.0):
    """The arm's IK by the ``ik`` convention: :func:`add_ur5e_diff_ik`, or a
    :class:`~drake_duallqr.systems.position_ik.PositionIk` (the authors' solve to
    convergence, applied at once) at the same rate and offset. Both have the input
    ``X_AE_desired``, the output joint positions, ``SetPositions(context, q)`` and the
    optional input ``robot_state`` (positions then velocities): connected, its positions
    at initialization are where the IK starts."""
    if ik == "differential":
        return add_ur5e_diff_ik(builder, plant, frame, rate_hz, offset_s=offset_s)
    if ik == "position":
        return builder.AddNamedSystem("position_ik", PositionIk(1.0 / rate_hz, offset_s))
    raise ValueError(f"unknown IK convention {ik!r} (expected {' or '.join(IK_MODES)})")


def arm_pd_gains(ik_plant, lag_s: float = ServoArm.lag_s):
    """Per-joint PD gains ``(Kp (6,), Kd (6,))`` of the arm servo.

    Critically damped on the mass-matrix diagonal ``I_i = M_ii(START_Q)`` (reflected rotor
    inertia included) with ``wn = 2 / lag_s``: ``Kp = I wn^2`` (N m/rad),
    ``Kd = 2 I wn`` (N m s/rad), so ``Kd / Kp = lag_s``. ``ik_plant`` is the finalised
    arm-only plant with the reflected rotor inertia (``ur5e.plant.arm_plant(reflected_inertia=True)``).
    """
    if not (np.isfinite(lag_s) and lag_s > 0.0):
        raise ValueError(f"lag_s must be finite and > 0, got {lag_s}")
    context = ik_plant.CreateDefaultContext()
    ik_plant.SetPositions(context, START_Q)
    inertia = np.diag(ik_plant.CalcMassMatrix(context))
    wn = 2.0 / lag_s
    return inertia * wn**2, 2.0 * inertia * wn
