"""Every port of every LeafSystem of the package has Drake's getter, e.g.
``MultibodyPlant.get_state_output_port()``: ``get_<name>_input_port()`` /
``get_<name>_output_port()``, returning that very port.

Where the caller names the port, the getter is named by its general form: a family of
ports, one per frame or index, has one getter taking the index (``u_<j>``:
``get_u_input_port(j)``; ``x_W<frame j>``: ``get_x_WF_input_port(j)``, ``mu_W_<frame j>``:
``get_mu_W_F_output_port(j)``), and a single port named by a frame (FrameLqrController's
``x_W<frame_name>``, FramePose's ``output_name``) has the getter of that form without an
index (``get_x_WF_input_port()``, ``get_x_WF_output_port()``: their default names).

The systems are the ones the Diagrams really hold: the paper preset for each controller
and the authors' conventions (the moving-frame DualLQR, the position IK), with the
latency, the predictor, the logged reference and a compute delay (the offset-grid IK),
the grasp preset with each cup, and the hardware station on the simulated robot. Their
port methods are these getters only (no second name such as ``u_input(j)``).
"""

import importlib
import inspect
import pkgutil
import re

import pytest
from pydrake.systems.framework import InputPort, LeafSystem, OutputPort

import drake_duallqr.cup
import drake_duallqr.systems
from drake_duallqr.rig import Rig
from drake_duallqr.scenario import CupParameters, Latency, Pendulum, Predictor, preset

KINDS = {
    "input": (InputPort, "num_input_ports", "get_input_port"),
    "output": (OutputPort, "num_output_ports", "get_output_port"),
}


def _paper(**overrides):
    return lambda: Rig(preset("paper", **overrides))


def _grasp(**overrides):
    return lambda: Rig(preset("grasp", **overrides))


def _hardware(conventions="paper"):
    def build():
        from drake_duallqr.drivers.clocks import SimulatedClock
        from drake_duallqr.drivers.rtde_sim import SimulatedUr5e
        from drake_duallqr.drivers.rtde_sim_interfaces import simulated_interfaces
        from drake_duallqr.hardware_rig import (
            HardwareRig,
            attach_simulated_apple,
            hardware_scenario,
            make_apple_source,
        )
        from drake_duallqr.protocol import START_Q
        from drake_duallqr.ur5e.kinematics import tool_pose

        clock = SimulatedClock()
        robot = SimulatedUr5e(clock=clock)
        source = make_apple_source("sim", clock, tool_pose(START_Q))
        attach_simulated_apple(robot, source)
        scenario = hardware_scenario(rho=-1.2, conventions=conventions)
        return HardwareRig(scenario, simulated_interfaces(robot), source, clock=clock)

    return build


STATIONS = {
    "paper-dual": _paper(controller="dual"),
    "paper-inf": _paper(controller="inf"),
    "paper-single": _paper(controller="single"),
    "paper-authors-dual": _paper(controller="dual", conventions="authors"),
    "paper-authors-inf": _paper(controller="inf", conventions="authors"),
    "paper-dual-latency-reference-delay": _paper(
        controller="dual",
        latency=Latency(0.1, 1 / 60),
        predictor=Predictor(),
        log_reference=True,
        compute_delay_s=0.05,
    ),
    "grasp-bellows": _grasp(),
    "grasp-rigid": _grasp(target=Pendulum(cup=CupParameters())),
    "hardware": _hardware(),
    "hardware-authors": _hardware("authors"),
}


def _ours(system) -> bool:
    return type(system).__module__.startswith("drake_duallqr.")


@pytest.fixture(scope="module")
def leaf_systems():
    """``{station: [leaf systems of the package]}``, plus the scene visualiser's
    ScenePositions (wired only with a Meshcat)."""
    from pydrake.multibody.plant import MultibodyPlant

    from drake_duallqr import models as M
    from drake_duallqr.systems.scene_positions import ScenePositions
    from drake_duallqr.ur5e.plant import add_ur5e

    out = {name: [s for s in build().systems() if _ours(s)] for name, build in STATIONS.items()}
    plant = MultibodyPlant(0.0)
    add_ur5e(plant)
    apple = M.add_free_apple(plant)
    plant.Finalize()
    out["visualizer"] = [ScenePositions(M.target_frame(plant, apple).GetFixedPoseInBodyFrame().inverse())]
    return out


def _general_names(name: str):
    """The getters' names (without ``get_`` and ``_<kind>_port``) a port named by its
    caller can have, longest stem first: an index suffix dropped (``u_0`` -> ``u``), a
    frame's name written F (``x_WS`` -> ``x_WF``, ``mu_W_T`` -> ``mu_W_F``)."""
    for k in range(len(name) - 1, 0, -1):
        stem, suffix = name[:k], name[k:]
        yield stem.rstrip("_") if suffix.isdigit() else stem + "F"


def _getter_port(system, port, kind):
    """``(getter's name, the port it gives)`` for ``port``, or ``(None, None)``."""
    exact = f"get_{port.get_name()}_{kind}_port"
    if hasattr(system, exact):
        return exact, getattr(system, exact)()
    for general in _general_names(port.get_name()):
        name = f"get_{general}_{kind}_port"
        getter = getattr(system, name, None)
        if getter is None:
            continue
        if not inspect.signature(getter).parameters:  # a single port named by a frame
            return name, getter()
        count = getattr(system, KINDS[kind][1])()
        for j in range(count):  # a family: the index that gives it
            try:
                candidate = getter(j)
            except IndexError:
                break
            if candidate.get_index() == port.get_index():
                return f"{name}({j})", candidate
        return name, None
    return None, None


def _check(system):
    """The ports of ``system`` without their getter, or whose getter gives another port."""
    wrong = []
    for kind, (port_type, count, get) in KINDS.items():
        for i in range(getattr(system, count)()):
            port = getattr(system, get)(i)
            name, got = _getter_port(system, port, kind)
            if name is None:
                wrong.append(f"{kind} {port.get_name()!r}: no get_{port.get_name()}_{kind}_port")
            elif not (
                isinstance(got, port_type)
                and got.get_index() == port.get_index()
                and got.get_system() is system
                and got.get_name() == port.get_name()
            ):
                wrong.append(f"{kind} {port.get_name()!r}: {name} gives another port")
    return wrong


@pytest.mark.parametrize("station", [*STATIONS, "visualizer"])
def test_every_port_has_its_getter(leaf_systems, station):
    systems = leaf_systems[station]
    assert systems
    wrong = {f"{type(s).__name__} {s.get_name()!r}": w for s in systems if (w := _check(s))}
    assert not wrong, wrong


def test_the_diagrams_hold_every_leaf_system_of_the_package(leaf_systems):
    """So that the test above sees each class (a new system needs a Diagram here)."""
    for package in (drake_duallqr.systems, drake_duallqr.cup):  # the cups' systems live with the cups
        for info in pkgutil.iter_modules(package.__path__):
            importlib.import_module(f"{package.__name__}.{info.name}")

    def subclasses(cls):
        for sub in cls.__subclasses__():
            yield sub
            yield from subclasses(sub)

    ours = {c for c in subclasses(LeafSystem) if c.__module__.startswith("drake_duallqr.")}
    seen = {type(s) for systems in leaf_systems.values() for s in systems}
    assert ours <= seen, sorted(c.__name__ for c in ours - seen)


GETTER = re.compile(r"get_\w+_(input|output)_port")


@pytest.mark.parametrize("station", [*STATIONS, "visualizer"])
def test_port_methods_are_getters_that_give_one_of_the_systems_ports(leaf_systems, station):
    """No other names for ports (such as ``get_input_port_measured`` or ``u_input(j)``),
    and no getter left over from a port that is gone."""
    wrong = []
    for system in leaf_systems[station]:
        own = {n for c in type(system).__mro__ if c.__module__.startswith("drake_duallqr.") for n in vars(c)}
        for name in sorted(n for n in own if not n.startswith("_")):
            if "port" not in name and not name.endswith(("_input", "_output")):
                continue
            match = GETTER.fullmatch(name)
            if match is None:
                wrong.append(f"{type(system).__name__}.{name}: not get_<name>_input_port / _output_port")
                continue
            getter = getattr(system, name)
            port = getter(0) if inspect.signature(getter).parameters else getter()
            if not (isinstance(port, KINDS[match.group(1)][0]) and port.get_system() is system):
                wrong.append(f"{type(system).__name__}.{name}: gives no {match.group(1)} port of the system")
    assert not wrong, wrong
