"""The UR5e with its suction cup: one home for the arm's numbers, kinematics and model.

Pure numpy (no pydrake; the drivers and the real-robot path use these):

* :mod:`~drake_duallqr.ur5e.constants`: UR's DH parameters, the joints and links, their
  limits, the base pose ``X_W_BASE`` and the tool frame ``X_TOOL0_TOOL``;
* :mod:`~drake_duallqr.ur5e.kinematics`: the forward kinematics (tool in the world,
  flange in the DH base, UR's TCP pose) and the geometric Jacobian;
* :mod:`~drake_duallqr.ur5e.ik`: the authors' position-level Levenberg-Marquardt IK;
* :mod:`~drake_duallqr.ur5e.servoj`: a model of UR's ``servoJ`` filter on streamed joint
  targets (the simulated robot, the emulator and the grasp scene's arm run it). It is
  the robot's behaviour, not a control law of the project, so it sits here and not in
  ``control/``.

With pydrake:

* :mod:`~drake_duallqr.ur5e.plant`: ``ur5e.urdf`` added to a MultibodyPlant and welded at
  ``X_W_BASE``, the tool frame, the start pose and the goals in the world.

This ``__init__`` imports nothing, so that ``import drake_duallqr.ur5e.kinematics``
brings no pydrake with it (tests/test_pure_maths.py checks).
"""
