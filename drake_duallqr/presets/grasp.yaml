# The apple-grasping experiment (docs/protocol.md, "Apple-grasping experiment"),
# simulated: a dynamic UR5e whose joints follow UR's servoJ filter
# (look-ahead 0.03 s, gain 600: 34 ms) through a stiff joint PD, the bellows suction cup
# (Schmalz SPB1 30), the apple on a damped pendulum with a universal pivot released from
# an extreme, and the latency of the real chain: the motion capture's two frames at
# 240 Hz (8.3 ms, 10.4 ms on average with the frame hold) before the controller, the
# servoJ filter's 34 ms after it, ~45 ms in all as the paper reports. The lumped
# alternative of earlier versions: `servoj: null` (the 30 ms first-order servo) and
# `latency: {delay_s: 0.045}` (`duallqr grasp --latency-model lumped`).
# Fields left out take the defaults of drake_duallqr.scenario (ServoArm, ServoJ,
# Pendulum, BellowsCupParameters, and plant_config: Drake's MultibodyPlantConfig at
# 1/1200 s, point contact, lagged), whose protocol numbers come from protocol.py; the one
# number written here is protocol.GRASP_CONTROL_RATE_HZ (tests/test_scenario.py checks it).
preset: grasp
control_rate_hz: 120.0
arm: !ServoArm {servoj: {}}
target: !Pendulum {}
latency: {delay_s: 0.008333333333333333, period_s: 0.004166666666666667}
predictor: null
