"""The tree's imports by layer (contract, service, tool, benchmark, cli), read from the source:
import statements and importlib calls. tests/unit/test_layers.py checks them;
`python -m tests.import_layers PICTURE.png` draws the layers and the imports between them."""

import ast
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Where a module name comes from a user at run time, by design: outside the tree's layers.
PLUGIN_LOADERS = {"liftnav.service_registry": "LIFTNAV_EXTRA_SERVICES: a service registered from outside the tree"}


def imported_modules(path: Path) -> set[str]:
    """Every module the file imports: import statements, and importlib.import_module calls (a
    string, or an f-string's constant prefix: `f"benchmarks.{name}"` imports from benchmarks)."""
    tree = ast.parse(path.read_text())
    tables = {  # module-level dicts of module names: `import_module(MODULES[name])` imports each value
        node.targets[0].id: [v.value for v in node.value.values if isinstance(v, ast.Constant)]
        for node in tree.body
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name) and isinstance(node.value, ast.Dict)
    }
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) in (
            "import_module", "__import__"
        ) and node.args:  # fmt: skip
            argument = node.args[0]
            if isinstance(argument, ast.Constant) and isinstance(argument.value, str):
                names.add(argument.value)
            elif isinstance(argument, ast.JoinedStr) and isinstance((first := argument.values[0]), ast.Constant):
                names.add(first.value.rstrip("."))
            elif isinstance(argument, ast.Subscript) and getattr(argument.value, "id", None) in tables:
                names |= set(tables[argument.value.id])
            elif module_of(path) in PLUGIN_LOADERS:
                continue
            else:
                names.add("<dynamic>")  # an import no one can read: refused below
    return names


def layer_of(module: str) -> str:
    """contract | tool | service | benchmark | cli | other (third-party, stdlib)."""
    parts = module.split(".")
    if parts[0] == "liftnav":  # the contract every service imports: messages, keys, wire, bus, grids, settings
        return "contract"
    if parts[0] == "liftnav_tools":  # the applications built on it: stack, simulator, datasets, play, record
        return "cli" if parts[1:2] in (["cli"], ["commands"]) else "tool"
    return {"services": "service", "benchmarks": "benchmark", "tests": "test"}.get(parts[0], "other")


def module_of(path: Path) -> str:
    return ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")


# What each layer may import: the contract nothing of ours above it; services the contract; the
# tools the contract and the services; the benchmarks all of those; the CLI, on top, everything.
MAY_IMPORT = {
    "contract": {"contract"},
    "service": {"contract", "service"},  # its own service only: test_services_import_no_other_service
    "tool": {"contract", "service", "tool"},
    "benchmark": {"contract", "service", "tool", "benchmark"},
    "cli": {"contract", "service", "tool", "benchmark", "cli"},
}


def import_graph() -> dict[str, set[str]]:
    """module -> the modules of ours it imports (importlib included)."""
    graph = {}
    for folder in ("liftnav", "liftnav_tools", "services", "benchmarks"):
        for path in (ROOT / folder).rglob("*.py"):
            graph[module_of(path)] = {m for m in imported_modules(path) if layer_of(m) != "other" or m == "<dynamic>"}
    return graph




def layer_imports() -> Counter:
    """(importing package, imported package) -> how many module imports, packages as drawn:
    the contract, each service, the tools, the benchmarks, the CLI."""

    def package(module: str) -> str:
        layer = layer_of(module)
        return f"services.{module.split('.')[1]}" if layer == "service" else layer

    counts = Counter()
    for module, imported in import_graph().items():
        for target in imported - {"<dynamic>"}:
            if package(module) != package(target):
                counts[(package(module), package(target))] += 1
    return counts


def draw(path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    counts = layer_imports()
    services = sorted({p for pair in counts for p in pair if p.startswith("services.")})
    rows = {"cli": 4, "benchmark": 3, "tool": 2, "contract": 0}
    places = {name: (3.5 if name != "tool" else 5.4, y) for name, y in rows.items()}  # tools aside: no overlaps
    places |= {name: (i * 7.0 / max(len(services) - 1, 1), 1) for i, name in enumerate(services)}
    fig, ax = plt.subplots(figsize=(11, 6))
    for (a, b), n in counts.items():
        (xa, ya), (xb, yb) = places[a], places[b]
        colour = "tab:red" if yb > ya else "0.55"  # an import up the layers would be red
        ax.annotate("", (xb, yb + 0.12), (xa, ya - 0.12),
                    arrowprops=dict(arrowstyle="->", color=colour, lw=0.6 + 0.15 * min(n, 20), alpha=0.7))  # fmt: skip
    for name, (x, y) in places.items():
        labels = {"tool": "tools (liftnav_tools: stack, sim, datasets, play, record)", "contract": "contract (liftnav)",
                  "benchmark": "benchmarks", "cli": "liftnav_tools.cli, liftnav_tools.commands"}  # fmt: skip
        label = labels.get(name, name.removeprefix("services."))
        ax.text(x, y, label, ha="center", va="center", fontsize=9, bbox=dict(boxstyle="round", fc="white", ec="0.3"))
    upward = sum(n for (a, b), n in counts.items() if places[b][1] > places[a][1])
    ax.set_title(f"LiftNav imports between packages (arrow width: module imports); {upward} point up")
    ax.set_xlim(-1, 8), ax.set_ylim(-0.6, 4.6), ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    draw(Path(sys.argv[1] if len(sys.argv) > 1 else "out/imports.png"))
