"""The tree's layers, bottom to top: the contract (liftnav/), the services, the tools
(liftnav_tools/: stack, simulator, dataset readers, recording), the benchmarks, the CLI
(liftnav_tools.cli and liftnav_tools.commands).
No import points up, importlib's included; services never import each other; a service's
settings import no Zenoh (what reads settings need not join the bus)."""

import subprocess
import sys

import pytest

from liftnav.service_registry import BUILT_IN
from tests.import_layers import MAY_IMPORT, ROOT, import_graph, imported_modules, layer_of, module_of


def test_no_import_points_up_the_layers():
    graph = import_graph()
    upward = {
        module: sorted(m for m in imported if m == "<dynamic>" or layer_of(m) not in MAY_IMPORT[layer_of(module)])
        for module, imported in graph.items()
    }
    assert {module: bad for module, bad in upward.items() if bad} == {}
    assert "benchmarks.planner" in graph["liftnav_tools.commands.bench"]  # a benchmark imported in a function is read


def test_services_import_no_other_service():
    graph = import_graph()
    crossing = {
        module: sorted(m for m in imported if layer_of(m) == "service" and m.split(".")[1] != module.split(".")[1])
        for module, imported in graph.items()
        if layer_of(module) == "service"
    }
    assert {module: bad for module, bad in crossing.items() if bad} == {}


ABOVE_THE_CONTRACT = ("service", "tool", "benchmark", "cli")


def test_the_contract_imports_no_service_and_no_tool():
    offenders = {
        str(path.relative_to(ROOT)): sorted(m for m in imported_modules(path) if layer_of(m) in ABOVE_THE_CONTRACT)
        for path in (ROOT / "liftnav").rglob("*.py")
    }
    assert all(layer_of(module_of(path)) == "contract" for path in (ROOT / "liftnav").rglob("*.py"))
    assert {path: modules for path, modules in offenders.items() if modules} == {}


@pytest.mark.parametrize("spec", BUILT_IN, ids=lambda s: s.name)
def test_settings_import_no_zenoh(spec):
    module = spec.settings.partition(":")[0]
    probe = f"import sys, {module}; print('zenoh' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT, check=True)
    assert result.stdout.strip() == "False", f"{module} imports zenoh"
