"""open_robot: the simulated robot, the missing extra, bad hosts, a refused connection."""

import sys

import pytest

from drake_duallqr._extras import MissingExtraError
from drake_duallqr.drivers.connection import open_robot
from drake_duallqr.drivers.rtde_sim import SimulatedUr5e
from drake_duallqr.drivers.rtde_sim_interfaces import SimRTDEControlInterface
from drake_duallqr.protocol import START_Q


def test_sim_gives_the_three_simulated_interfaces_of_one_robot():
    robot = SimulatedUr5e()
    control, receive, io, _ = open_robot("sim", 120.0, robot=robot)
    assert isinstance(control, SimRTDEControlInterface)
    io.setStandardDigitalOut(0, True)
    assert receive.getDigitalOutState(0) and robot.suction_on()
    assert receive.getActualQ() == list(START_Q)


@pytest.mark.parametrize("host", ["", "  ", None])
def test_bad_host(host):
    with pytest.raises(ValueError, match="robot host"):
        open_robot(host)


def test_real_robot_without_the_extra_names_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "rtde_control", None)
    with pytest.raises(MissingExtraError, match=r"rtde_control.*pip install 'drake_duallqr\[robot\]'"):
        open_robot("192.0.2.1")


def test_refused_connection_is_one_line():
    pytest.importorskip("rtde_receive", reason="the robot extra (ur-rtde)")
    with pytest.raises(ConnectionError, match=r"^cannot connect to the robot at 127.0.0.9: [^\n]*$"):
        open_robot("127.0.0.9")  # loopback, nothing listens there
