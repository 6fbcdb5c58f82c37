"""The suction cups: the rigid cup of ``ur5e.urdf`` and the Schmalz SPB1 30 bellows cup.

Pure numpy (no pydrake):

* :mod:`~drake_duallqr.cup.params`: both cups' parameters (with the datasheet figures
  and where each number comes from) and the chamber's per-step pressure factors;
* :mod:`~drake_duallqr.cup.geometry`: the seal tests' geometry, the rigid mouth and the
  bellows' lip ring against the apple sphere.

With pydrake:

* :mod:`~drake_duallqr.cup.suction_cup`: ``SuctionCup``, the rigid cup's LeafSystem
  (seal, chamber, grasp latch, holding wrench) and ``add_suction_cup``;
* :mod:`~drake_duallqr.cup.bellows`: ``add_bellows``, the bellows as multibody elements
  (lip body, bending and compressing joints, springs, contact geometry);
* :mod:`~drake_duallqr.cup.bellows_cup`: ``BellowsCup``, the bellows cup's LeafSystem
  (seal, chamber, suction force, contact book).

Why the cup's LeafSystems live here and not in ``systems/``: Drake groups a device's
code by the device, its constants, its systems and the functions that add it to a plant
side by side (``drake/manipulation/schunk_wsg``, ``drake/manipulation/kuka_iiwa``), and
the cup's parts change together: a field of ``BellowsCupParams`` is read by
``add_bellows``, by ``BellowsCup`` and by the seal geometry. Nothing below the systems'
layer uses the cup, so the whole package sits on that layer (tests/test_layers.py) and
the scenes and experiments import it from one place. ``systems/`` keeps the LeafSystems
that are not a device's own (controllers, pose command, IK, poses, apple sources,
latency); the UR5e's systems stay there too, because ``ur5e/`` sits below ``drivers/``
(which need its numpy kinematics) and those systems need the drivers.

This ``__init__`` imports nothing, so ``cup.params`` and ``cup.geometry`` bring no
pydrake with them (tests/test_pure_maths.py checks).
"""
