"""Open the three ur_rtde interfaces of a robot: a real one by host name, or ``sim``."""

from __future__ import annotations

from drake_duallqr._extras import require
from drake_duallqr.drivers.rtde_sim import SimulatedUr5e
from drake_duallqr.drivers.rtde_sim_interfaces import RobotInterfaces, simulated_interfaces

__all__ = ["RECEIVE_VARIABLES", "open_robot"]

#: The RTDE outputs the driver reads (a short recipe: fewer bytes per 500 Hz package).
RECEIVE_VARIABLES = (
    "timestamp",
    "actual_q",
    "actual_qd",
    "target_q",
    "robot_mode",
    "safety_mode",
    "safety_status_bits",
    "runtime_state",
    "robot_status_bits",
    "standard_analog_input0",
    "actual_digital_output_bits",
)


def open_robot(host: str, frequency: float = 120.0, robot: SimulatedUr5e | None = None) -> RobotInterfaces:
    """``RobotInterfaces(control, receive, io, dashboard)`` for ``host``.

    ``host == "sim"``: the simulated UR5e (``robot``, default a new one at START_Q).
    Otherwise ur_rtde's real interfaces (the ``robot`` extra), which connect at once: the
    control interface uploads ur_rtde's control script (the robot must be in remote
    control mode, or run the External Control URCap), the receive interface subscribes to
    :data:`RECEIVE_VARIABLES` at ``frequency`` Hz, and a dashboard client (port 29999)
    is kept for a stop's last resort.
    """
    if not isinstance(host, str) or not host.strip():
        raise ValueError(f"robot host must be a host name, an IP address or 'sim', got {host!r}")
    if host == "sim":
        return simulated_interfaces(robot, frequency)
    purpose = f"the robot at {host}"
    rtde_control = require("rtde_control", "robot", purpose)
    rtde_receive = require("rtde_receive", "robot", purpose)
    rtde_io = require("rtde_io", "robot", purpose)
    dashboard_client = require("dashboard_client", "robot", purpose)
    try:
        receive = rtde_receive.RTDEReceiveInterface(host, frequency, list(RECEIVE_VARIABLES))
        control = rtde_control.RTDEControlInterface(host, frequency)
        io = rtde_io.RTDEIOInterface(host)
    except RuntimeError as exc:  # ur_rtde's connection errors are RuntimeErrors with a long text
        first = (str(exc).strip().splitlines() or [""])[0]
        raise ConnectionError(f"cannot connect to the robot at {host}: {first}") from None
    return RobotInterfaces(control, receive, io, _dashboard(dashboard_client, host))


def _dashboard(module, host: str):
    """A connected ``DashboardClient`` (the last resort of a stop), or None when the
    dashboard server does not answer: the run can go on, its stops have one step fewer."""
    try:
        client = module.DashboardClient(host)
        client.connect()
    except RuntimeError:
        return None
    return client
