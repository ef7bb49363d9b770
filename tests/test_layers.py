"""The package's layers import one way, and no module imports itself back through others.

Every ``import`` statement of every module counts, those inside functions included.  The order
is the README's map: a module may import its own layer and the layers below it.  The
independent checks (``analysis``) re-assemble what they check from the definitions: they never
import ``design``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from paths import ROOT

PACKAGE = ROOT / "impedance_synth"

#: Bottom to top.  The top-level package (its lazy public API) may import everything.
LAYERS = ("core", "robots", "opspace", "design", "analysis", "plotting", "sim", "methods", "workflows",
          "testing", "cli")

#: (importing layer, imported layer) pairs forbidden although the order allows them.
FORBIDDEN = {("analysis", "design")}


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """Every impedance_synth module named by an import in ``path`` (at any depth of the file)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "impedance_synth"}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}: relative import (the package imports absolutely)"
            if node.module and node.module.split(".")[0] == "impedance_synth":
                found.add(node.module)
                found |= {f"{node.module}.{a.name}" for a in node.names}  # a submodule imported by name
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", None))
              == "import_module" and node.args and isinstance(node.args[0], ast.Constant)):
            found.add(node.args[0].value)
    return found


def _graph() -> dict[str, set[str]]:
    modules = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        targets = set()
        for imp in _imports(path):
            while imp and imp not in modules:  # ``pkg.mod.func`` → ``pkg.mod``
                imp = imp.rpartition(".")[0]
            # a module importing its own package (whose __init__ Python runs first) makes no cycle
            if imp and imp != name and not name.startswith(imp + "."):
                targets.add(imp)
        graph[name] = targets
    return graph


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else None


GRAPH = _graph()


def test_every_subpackage_has_a_layer():
    packages = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert packages <= set(LAYERS), f"packages without a layer: {sorted(packages - set(LAYERS))}"
    top = {m for m in GRAPH if _layer(m) is None} - {"impedance_synth"}
    assert top <= {"impedance_synth.api"}, f"modules outside the layers: {sorted(top)}"


@pytest.mark.parametrize("module", sorted(m for m in GRAPH if _layer(m)))
def test_imports_run_down_the_layers(module):
    mine = _layer(module)
    wrong = []
    for target in sorted(GRAPH[module]):
        theirs = _layer(target)
        if theirs is None:  # the top-level API is above every layer
            wrong.append(target)
        elif LAYERS.index(theirs) > LAYERS.index(mine) or (mine, theirs) in FORBIDDEN:
            wrong.append(target)
    assert not wrong, f"{module} ({mine}) imports {wrong}"


def test_no_import_cycle():
    """Tarjan's strongly connected components of the module graph: each must be one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    assert not cycles, f"import cycles: {cycles}"


def test_the_checker_sees_a_function_level_upward_import(tmp_path):
    """The walk reaches imports inside functions (a check that could not fail would prove nothing)."""
    f = tmp_path / "m.py"
    f.write_text("def f():\n    from impedance_synth.cli.app import app\n    return app\n")
    assert "impedance_synth.cli.app" in _imports(f)
