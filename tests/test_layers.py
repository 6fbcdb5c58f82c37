"""The package's imports point downward: no cycles, and the spine's layers stay apart
(scenario below scenes below station; the scenario data, importing from pydrake only
Drake's config structs)."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "drake_duallqr"


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in ROOT.rglob("*.py")}


def _imports(name: str, top_level_only: bool = False) -> set:
    """Modules of this package (and pydrake, as 'pydrake') that ``name`` imports."""
    tree = ast.parse(MODULES[name].read_text())
    nodes = tree.body if top_level_only else ast.walk(tree)
    out = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            # `from a.b import c` imports the module a.b.c when there is one, else a.b.
            targets = [
                f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in MODULES else node.module for a in node.names
            ]
        else:
            continue
        for t in targets:
            if t.split(".")[0] == "pydrake":
                out.add("pydrake")
            elif t in MODULES and t != name:
                out.add(t)
    return out


def test_no_import_cycles_even_through_lazy_imports():
    graph = {m: _imports(m) for m in MODULES}
    state, cycle = {}, []

    def visit(m, path):
        state[m] = "open"
        for n in sorted(graph[m] - {"pydrake"}):
            if state.get(n) == "open":
                cycle.append(path[path.index(n) :] + [n] if n in path else [m, n])
            elif n not in state:
                visit(n, path + [n])
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not cycle, f"import cycles: {cycle}"


#: What the scenario may import from pydrake at import time: Drake's config structs (and
#: the list of integrator names their check needs), nothing that builds a system. Drake's
#: own scenario (examples/hardware_sim) holds SimulatorConfig and MultibodyPlantConfig as
#: typed fields, and pydrake's YAML loader reads a field's type from the class, so the
#: types must be imported with the module; that costs the import of pydrake's systems
#: and multibody modules (docs/architecture.md, "The scenario"), never a System.
SCENARIO_PYDRAKE_NAMES = {
    "pydrake.systems.analysis": {"SimulatorConfig", "GetIntegrationSchemes"},
    "pydrake.multibody.plant": {"MultibodyPlantConfig"},
}


def _pydrake_names(name: str) -> dict:
    """``{pydrake module: names}`` that ``name`` imports at its top level."""
    out = {}
    for node in ast.parse(MODULES[name].read_text()).body:
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "pydrake":
            out.setdefault(node.module, set()).update(a.name for a in node.names)
        elif isinstance(node, ast.Import) and any(a.name.split(".")[0] == "pydrake" for a in node.names):
            out.setdefault("import pydrake", set()).update(a.name for a in node.names)  # a whole module: refused
    return out


def test_the_scenario_is_data_with_drakes_config_structs_only():
    own = {m for m in MODULES if m.startswith("drake_duallqr.scenario.")}  # the package's own modules (variants)
    # limits.py, like protocol.py, is constants only.
    for module in {"drake_duallqr.scenario"} | own:
        assert (
            _imports(module, top_level_only=True)
            <= {
                "drake_duallqr.protocol",
                "drake_duallqr.conventions",
                "drake_duallqr.limits",
                "drake_duallqr._yaml_tag",
                "drake_duallqr._interrupt",
                "pydrake",
            }
            | own
        ), module
        for pydrake_module, names in _pydrake_names(module).items():
            allowed = SCENARIO_PYDRAKE_NAMES.get(pydrake_module, set())
            assert names <= allowed, f"{module} imports {sorted(names - allowed)} from {pydrake_module}"
    assert _imports("drake_duallqr.conventions") == set()  # the switches' values are written there


@pytest.mark.parametrize("module", [m for m in MODULES if m.startswith("drake_duallqr.scenes")])
def test_scenes_sit_below_the_station(module):
    above = {
        m
        for m in _imports(module)
        if m.startswith(
            ("drake_duallqr.rig", "drake_duallqr.experiments", "drake_duallqr.cli", "drake_duallqr.visualization")
        )
    }
    assert not above, f"{module} imports {above}"


def test_the_station_sits_below_the_experiments_and_the_cli():
    assert not {
        m for m in _imports("drake_duallqr.rig") if m.startswith(("drake_duallqr.experiments", "drake_duallqr.cli"))
    }


# The layers of docs/architecture.md, bottom to top. A module may import its own layer
# and the ones below, never above; every top-level module or package must be placed.
LAYERS = (
    (
        "drake_duallqr",
        "data",
        "presets",
        "protocol",
        "conventions",
        "limits",
        "poses",
        "_atomic",
        "_paths",
        "_extras",
        "_quiet",
        "_interrupt",
        "_native_output",
        "_limits_os",
        "_yaml_tag",
    ),
    ("models", "metrics"),
    ("learning", "control", "estimation", "ur5e"),
    ("systems", "cup", "reach", "plots", "scenario", "run_result", "drivers"),
    ("scenes", "visualization", "wiring"),
    ("rig", "hardware_rig"),
    ("experiments", "app"),
    ("cli",),
)
_LAYER = {name: i for i, names in enumerate(LAYERS) for name in names}


def _top(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def test_every_module_has_a_layer():
    missing = sorted({_top(m) for m in MODULES} - set(_LAYER))
    assert not missing, f"place {missing} in LAYERS (and docs/architecture.md)"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_point_downward_only(module):
    upward = sorted(n for n in _imports(module) - {"pydrake"} if _LAYER[_top(n)] > _LAYER[_top(module)])
    assert not upward, f"{module} imports {upward} from a higher layer"
