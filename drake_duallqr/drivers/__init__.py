"""Hardware: a UR5e over ur_rtde (or a simulated one behind the same API), apple poses
(OptiTrack over NatNet, a replayed log, a simulated pendulum) and the safety checks the
real-robot loop runs every tick. Nothing here needs a robot; the optional extras
``robot`` (ur-rtde, natnet) and ``ros`` (rosbags) are imported lazily where used.

Modules: :mod:`.kinematics` (tool pose from joints, numpy), :mod:`.clocks` (simulated and
wall-clock time), :mod:`.rtde_sim` (the simulated UR5e), :mod:`.rtde_sim_interfaces` (its
ur_rtde-shaped interfaces), :mod:`.rtde_server` (a loopback RTDE server for the real
``RTDEReceiveInterface``), :mod:`.ur_emulator` (a UR controller emulator the real ur_rtde
control/receive/IO/dashboard clients drive), :mod:`.apple_sources` (the pendulum, a
replayed log, ``--apple``), :mod:`.natnet_apple` (NatNet and its calibration),
:mod:`.natnet_server` (a loopback Motive for the real ``natnet`` client),
:mod:`.natnet_faults` (its faults) and :mod:`.natnet_packets` (its byte layout),
:mod:`.emulated_cell` (both emulators on one address), :mod:`.safety`, :mod:`.stopping` (a
stop, and the readings that confirm it).
"""

from drake_duallqr._extras import MissingExtraError, require

__all__ = ["MissingExtraError", "require"]
