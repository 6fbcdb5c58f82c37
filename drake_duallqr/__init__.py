"""DualLQR: task-parameterised learning from demonstration for oscillating targets.

Notation, written down once for the whole package
-------------------------------------------------
* Monogram frame notation: ``X_AB`` is the pose of frame B measured and expressed in
  frame A, ``p_AB`` its position, ``R_AB`` its rotation. Frames used throughout:
  ``W`` world (the robot's ROS-style ``base_link``: the DH base turned by pi about z),
  ``E`` the end-effector tool frame at the suction-cup mouth, ``S`` the start frame (E at
  t = 0, fixed), ``T`` the target/end frame (the cube in demonstrations, the apple at
  execution; it moves).
* A *pose vector* is ``x = [px, py, pz, roll, pitch, yaw]`` (metres, radians). Angles are
  Tait-Bryan, static x-y-z ("sxyz"): ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``, exactly
  Drake's :class:`pydrake.math.RollPitchYaw`.
* Quaternions, where they appear, are ``[w, x, y, z]`` (Drake's order).
* The task-parameter transform of a frame with pose vector ``x_j`` is the paper's
  ``b_j = [0, p_j, rpy_j]``, ``A_j = blockdiag(1, R_j, I3)``: positions are rotated,
  angles are offset (see :mod:`drake_duallqr.poses` for the angle-wrapping policy).
* The GMM encoding is ``xi = [t, x_S (6), x_T (6)]`` with ``t`` in percent of the task
  (0..100).
"""

__version__ = "0.1.0"
