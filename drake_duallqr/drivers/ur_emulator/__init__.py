"""A UR5e e-Series controller emulator that the *unmodified* ur_rtde 1.6.5 client
libraries (``rtde_control``, ``rtde_receive``, ``rtde_io``, ``dashboard_client``) connect to
and drive over loopback: the dashboard, script and RTDE servers of a controller, the
control script ur_rtde uploads emulated at 500 Hz on the RTDE registers, and the arm a
wall-clock :class:`~drake_duallqr.drivers.rtde_sim.SimulatedUr5e` (servoJ look-ahead
filter, speed limits, vacuum on analog input 0). Faults are injected on request.

API
---
``UrControllerEmulator(host="127.0.0.1", q0=START_Q, apple=None, max_seconds=60.0, start=True)``
    Runs the servers in a child process (ur_rtde's constructors block in C++ holding the
    GIL); a context manager. ``host`` must be a loopback address (127.0.0.0/8, ::1;
    anything else raises ValueError); UR's ports are fixed, so concurrent emulators need
    distinct addresses (127.0.0.2, 127.0.0.3, ...; SO_REUSEADDR). ``apple``: None or
    ``(x_WT_rest (6,), release_angle_rad, epoch)``: the apple's pose at wall time ``w`` is
    ``PendulumApple(x_WT_rest, release_angle).pose_at(w - epoch)`` (the NatNet emulator
    given the same triple streams the same pendulum). The child ends by itself after
    ``max_seconds``.

    * ``.host``; ``.start()``; ``.running``;
    * ``.inject(fault, at=None)``: now, or ``at`` s after the emulator started;
    * ``.state() -> dict``: ``t``, ``q``, ``qd``, ``target_q``, ``arm_mode``,
      ``program_running``, ``runtime_state``, ``robot_mode``, ``safety_mode``,
      ``register_offset``, ``commands`` (RTDE packages received, by command id),
      ``executed`` (commands the script acted on, by id; real-time ones once per 2 ms
      period at most, as on the controller), ``unsupported``, ``last_motion`` (wall time),
      ``digital_out``, ``analog_input0``, ``sealed``, ``uploads``, ``events`` (log),
      ``recipes`` (the RTDE recipes each session set up), ``ticks``, ``wall_time``
      (``time.time()`` of this state) and ``apple_x_WT`` (the apple's true pose then);
      ``.inspect()`` is the same;
    * ``.stop(timeout=5.0)``: asks the child to stop, terminates it (that child only)
      if it has not ended ``timeout`` s later; idempotent.

``serve_forever(host, q0=None, apple=None, max_seconds=3600.0, faults=(), log=print)``
    The same in the foreground until Ctrl-C or ``max_seconds`` (for ``duallqr emulate``);
    ``faults``: ``(fault, at)`` pairs; returns the final state.

Faults: ``script_silent`` (the script stops answering: the handshake register is left
at 0 and never set again, the arm keeps servoing to its last target and comes to rest
there), ``program_stop`` (stopped from the pendant: runtime_state STOPPED, the arm
halts at 10 rad/s^2), ``rtde_drop[:SECONDS]`` (every RTDE session closed, new RTDE
connections refused for SECONDS, default until ``clear``), ``protective_stop`` (safety
mode 3, program paused, the arm halts at 40 rad/s^2), ``emergency_stop`` (safety mode 7
ROBOT_EMERGENCY_STOP, safety status bits 6, 7 and 10, robot mode POWER_OFF (assumed:
stop category 1 removes arm power), program
stopped, halt at 40 rad/s^2), ``dashboard_refuse`` (dashboard connections closed and new
ones closed at once, before the greeting), ``servoj_delay:SECONDS`` (the script applies
each servoJ target SECONDS late), ``urcap_request[:PORT]`` (play the External Control
URCap against ur_rtde's ScriptSender, default port 50002), ``clear`` (ends the standing
faults and releases the e-stop button; then ``power on`` and ``brake release`` on the
dashboard bring robot mode back to RUNNING).

Facts (from ur_rtde's source and the 1.6.5 wheel)
-------------------------------------------------
Ports: 29999 dashboard (greeting ``Connected: Universal Robots Dashboard Server``, one
line per command, see :mod:`.dashboard`), 30001/30002/30003 script servers (ur_rtde's
ScriptClient sends ``def rtde_control(): ... end`` to 30003; all three accept a program
here and stream nothing), 30004 RTDE (protocol v2; every client opens its own session;
one register file here). URCap mode (``FLAG_USE_EXT_UR_CAP``, upload flag off): ur_rtde's
ScriptSender listens on ``ur_cap_port`` (50002) on *every* interface (INADDR_ANY, its
choice) and answers ``request_program\\n`` with the script *body* (no ``def`` wrapper).

RTDEControlInterface's constructor: dashboard ``PolyscopeVersion`` (searched for
``\\d+.\\d+.\\d+.\\d+``; here 5.11.1.108318), ``get serial number`` (for PolyScope > 5.5),
``is in remote control`` (checked unless the host is ``localhost``/``127.0.0.1``, the
URCap flag is set, or 1.6.5's FLAG_DISABLE_REMOTE_CONTROL_CHECK); RTDE version
negotiation and controller version (5.11 here: e-Series, 500 Hz); output recipe
``timestamp, robot_status_bits, safety_status_bits, runtime_state,
output_int_register_0..2, output_double_register_0..5`` (+24 with
FLAG_UPPER_RANGE_REGISTERS); 23 input recipes (below); start; the clear command; if the
program is not running, the script upload, then up to 5 s for runtime_state PLAYING.

Register protocol (the uploaded script, :mod:`.script`): command id in
``input_int_register_0``, arguments in ``input_double_register_0..`` and
``input_int_register_1..``; the script answers in ``output_int_register_0``: 1 ready, 2
done (all +24 with FLAG_UPPER_RANGE_REGISTERS). ur_rtde waits for "ready" busy-looping
(a core at 100 %) for UR_GET_READY_TIMEOUT = 3 s, counted in whole seconds, so a silent
script makes a call return False after 4.0 s (measured); for non-real-time commands it
then waits for "done" up to 300 s (1 ms sleeps; in the 1.6.0 source it returns False
early if the program stops or a protective / emergency stop shows), then sends the
clear (id 0). Real-time
commands (servoJ, speedJ, getStepTime, ...) return at once: getStepTime's first answer
is the register's previous value. Ids (``RTDE::RobotCommand::Type``): 9 speedJ (recipe
13: qd 0..5, acceleration 6, time 7), 11 servoJ (recipe 2: q 0..5, speed 6,
acceleration 7, time 8, look-ahead 9, gain 10), 15 speedStop and 16 servoStop (recipe 8:
deceleration 0), 26 getStepTime (answer output double 0), 31 protective stop, 33 stopL
and 34 stopJ (recipe 19: deceleration 0, async int 1), 35 setWatchdog (recipe 8: min
frequency), 47 isSteady (recipe 4; answer output int 1), 99 kickWatchdog (sent as 0),
255 STOP_SCRIPT (the script ends; ur_rtde then waits for the program to stop). The
IO interface uses ``input_int_register_23`` (47 upper) as its own id register and the
standard/tool/configurable digital output, speed slider and analog output inputs.

1.6.0 vs 1.6.5: 1.6.5's control output recipe starts with ``timestamp``; 1.6.5 sets up
23 input recipes where the 1.6.0-based source sets up 21 (1.5.8: 20): 21 = (int 0, doubles 0..5, int 1)
and 22 = (int 0, doubles 0..17) are new, and ``external_force_torque`` moved from 21 to
23 (still dropped with FLAG_NO_EXT_FT); recipes 2, 4, 8, 13 and 19 are unchanged. 1.6.5's
script adds 66..71 (torque/Jacobian) to the real-time ids. The Python binding of 1.6.5
has no ``isProtectiveStopped``/``isEmergencyStopped`` on the control interface (the
receive interface has them) and ``DashboardClient.unlockProtectiveStop`` returns None.
Recipes are decoded here by name, so both layouts work.

Sources: SDU Robotics' ur_rtde: ``src/rtde_control_interface.cpp``, ``src/rtde.cpp``,
``src/dashboard_client.cpp``, ``src/script_client.cpp``, ``src/rtde_io_interface.cpp``,
``src/urcl/script_sender.cpp``, ``scripts/rtde_control.script`` as of 1.5.8 (mirror
medra-ai/ur_rtde) and 1.6.0 (a fork based on it, gu002913/ur_rtde-fork-custom, whose
heartbeat additions are not upstream); 1.6.5 from the installed wheel: the script text
in ``librtde.so.1.6.5`` and the recipes recorded on the wire by this emulator.

Not emulated: moves (movej/movel/paths), force mode, kinematics queries, jogging and the
other ids are answered "done" without motion and counted in ``unsupported``; the 5 s
wait before a protective stop can be unlocked; RTDE's ``IN_USE`` refusal of registers
another client writes; the primary/secondary/real-time state streams of 30001-30003.
stopL/servoStop decelerate the joints (not the tool) at the given rate, and stopJ/stopL
also end servoing and speeding. The pendulum is integrated 10 s ahead at start and then
10 s at a time when first needed (a pause of some 20-90 ms of the 500 Hz loop, only
while the suction is on or ``state()`` asks for the apple).

Timing on this 2-core machine under a load of ~4-5 (other engineers' tests): child
start ~1-2.5 s (imports), RTDEControlInterface() ~0.1 s, a 125 Hz servoJ call ~0.1 ms
(p99 0.3-0.8 ms), isSteady ~3-12 ms, 500 Hz loop at 499.5 periods/s, the script acting on
~94 % of 125 Hz servoJ packages (the rest coalesce within a 2 ms period, as on a real
controller); a silent script makes servoJ/stopJ give up after 4.00 s.
"""

from drake_duallqr.drivers.ur_emulator.controller import FAULTS, Controller
from drake_duallqr.drivers.ur_emulator.emulator import (
    UrControllerEmulator,
    serve_forever,
)

__all__ = ["FAULTS", "Controller", "UrControllerEmulator", "serve_forever"]
