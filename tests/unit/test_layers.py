"""The tree's layers: liftnav/ is shared code and imports no service; a service's settings
import no Zenoh (what reads settings need not join the bus)."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from liftnav.service_registry import BUILT_IN

ROOT = Path(__file__).resolve().parents[2]


def imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def test_no_module_of_liftnav_imports_a_service():
    offenders = {
        str(path.relative_to(ROOT)): sorted(m for m in imported_modules(path) if m.split(".")[0] == "services")
        for path in (ROOT / "liftnav").rglob("*.py")
    }
    assert {path: modules for path, modules in offenders.items() if modules} == {}


@pytest.mark.parametrize("spec", BUILT_IN, ids=lambda s: s.name)
def test_settings_import_no_zenoh(spec):
    module = spec.settings.partition(":")[0]
    probe = f"import sys, {module}; print('zenoh' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT, check=True)
    assert result.stdout.strip() == "False", f"{module} imports zenoh"
