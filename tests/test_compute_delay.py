"""A controller's compute delay d reaches the arm d after each control instant, in every
preset (fixed in the authors'-conventions work: with the IK stepping only at the control instants, any d > 0 missed
its own period and every command reached the arm a whole period late)."""

import numpy as np
import pytest

from drake_duallqr.protocol import START_Q
from drake_duallqr.rig import Rig
from drake_duallqr.scenario import Run, Sinusoid, preset


def joint_commands(station, times):
    """The arm's joint command (the IK's output) at each of ``times`` in one run."""
    ctx = station.reset(Run(axis="x", amplitude="high"))
    ik = station.scene.ik
    out = []
    for t in times:
        station.simulator.AdvanceTo(t)
        out.append(ik.get_output_port().Eval(ik.GetMyContextFromRoot(ctx)).copy())
    return np.array(out)


def moves_between(station, t0, t1) -> bool:
    """Whether the joint command changes between ``t0`` and ``t1``."""
    q = joint_commands(station, (t0, t1))
    return bool(np.max(np.abs(q[1] - q[0])) > 1e-9)


EPS = 1e-6


@pytest.mark.parametrize("d", [0.001, 0.05])
def test_paper_preset_the_arm_moves_at_t_k_plus_d(d):
    station, dt = Rig(preset("paper", compute_delay_s=d)), 1.0 / 6.0
    q = joint_commands(station, (d - EPS,))
    np.testing.assert_array_equal(q[0], START_Q)  # nothing before the first command arrives
    assert moves_between(station, d - EPS, d + EPS)  # the command of t = 0 arrives at d, not at 1/6 s
    assert not moves_between(station, d + EPS, dt + d - EPS)  # zero-order hold: one step per command
    assert moves_between(station, dt + d - EPS, dt + d + EPS)  # and the next one at 1/6 + d
    assert np.max(np.abs(joint_commands(Rig(preset("paper")), (EPS,))[0] - START_Q)) > 1e-9  # without a delay: at once


@pytest.mark.parametrize("d", [0.001, 0.005])
def test_grasp_preset_the_arm_servo_gets_each_command_d_later(d):
    """The grasp preset's first-order hold reaches the servo at the end of each ramp,
    one 120 Hz period after the control instant; a delay d (shorter than the 8.3 ms
    period) makes it exactly d later."""
    dt = 1.0 / 120.0
    base, delayed = (
        Rig(preset("grasp", target=Sinusoid())),
        Rig(preset("grasp", target=Sinusoid(), compute_delay_s=d)),
    )
    assert not moves_between(base, 0.0, dt - EPS) and moves_between(base, dt - EPS, dt + EPS)
    assert not moves_between(delayed, 0.0, dt + d - EPS) and moves_between(delayed, dt + d - EPS, dt + d + EPS)
    assert not moves_between(delayed, dt + d + EPS, 2 * dt + d - EPS) and moves_between(
        delayed, 2 * dt + d - EPS, 2 * dt + d + EPS
    )


def test_a_short_and_a_long_delay_are_no_longer_the_same():
    """The artefact this fixed: 1 ms and 50 ms gave InfLQR the same orientation accuracy."""
    run = Run(goal="central", axis="yaw", amplitude="high")
    acc = {
        d: Rig(preset("paper", controller="inf", compute_delay_s=d)).run(run).metrics["accuracy"]
        for d in (0.0, 0.001, 0.05)
    }
    assert acc[0.0] - acc[0.001] < 0.05  # measured 0.859, 0.824, 0.702
    assert acc[0.001] - acc[0.05] > 0.05
