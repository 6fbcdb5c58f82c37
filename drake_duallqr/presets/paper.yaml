# The paper's simulation protocol (docs/protocol.md, "Simulation protocol"):
# a kinematic UR5e whose joints follow each command at once, DualLQR at 6 Hz, the target
# oscillating as a sinusoid in its own frame, no latency. Every field left out takes the
# default of drake_duallqr.scenario.Scenario, whose numbers come from protocol.py
# (controller rate 6 Hz, log 30 Hz, IK one step per command, zero-order hold).
# `Rig(preset("paper")).scenario.to_yaml()` prints every field.
preset: paper
arm: !KinematicArm {}
target: !Sinusoid {}
latency: null
predictor: null
