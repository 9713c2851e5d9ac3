"""The import structure of the three packages: no cycles, layers respected, public names only.

Every ``import`` statement of every module is read from its source (with :mod:`ast`),
including those inside functions, which hide a cycle from Python but not from a reader: a
module that needs another only at call time still depends on it.

* **No cycle** between modules: the graph of "module A imports module B" has no strongly
  connected component of more than one module (Tarjan's algorithm below).
* **Layers**: ``synth`` imports nothing of ``sim_validate`` or ``proofs_check``, and
  ``sim_validate`` nothing of ``proofs_check`` (data flow one way: synth ← sim_validate ←
  proofs_check).
* **Public names** across packages: a package imports no private module (a path part that
  starts with ``_``, other than ``__init__``) and no private name of another package.

An edge ``from package import name`` goes to the submodule ``package.name`` when there is
one, else to the package itself (its ``__init__``); the import of a package's ``__init__``
implied by importing one of its submodules is not an edge (it is not written in the source).
"""

import ast

import pytest
from project_modules import PACKAGES, ROOT, module_paths

MODULES = module_paths()
#: The packages, lowest layer first: each may import only the ones before it.
LAYERS = PACKAGES


def _is_package(name):
    return MODULES[name].name == "__init__.py"


def _imports(name):
    """``[(imported module, imported name or None, line)]`` for every import in ``name``."""
    tree = ast.parse(MODULES[name].read_text(encoding="utf-8"), filename=str(MODULES[name]))
    here = name if _is_package(name) else name.rpartition(".")[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, None, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")
                base = base[:len(base) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            found += [(module, alias.name, node.lineno) for alias in node.names]
    return found


def _edges():
    """``{module: {imported project module: (line, text)}}``."""
    edges = {name: {} for name in MODULES}
    for name in MODULES:
        for module, imported, line in _imports(name):
            target = None
            if imported is not None and f"{module}.{imported}" in MODULES:
                target = f"{module}.{imported}"
            elif module in MODULES:
                target = module
            else:   # ``import a.b.c``: the longest project module it names
                parts = module.split(".")
                while parts and ".".join(parts) not in MODULES:
                    parts.pop()
                target = ".".join(parts) or None
            if target is not None and target != name:
                text = f"from {module} import {imported}" if imported else f"import {module}"
                edges[name].setdefault(target, (line, text))
    return edges


EDGES = _edges()


def _strongly_connected(edges):
    """Tarjan's strongly connected components of the graph ``edges``."""
    index, low, stack, on_stack, components = {}, {}, [], set(), []

    def visit(node):
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for successor in edges[node]:
            if successor not in index:
                visit(successor)
                low[node] = min(low[node], low[successor])
            elif successor in on_stack:
                low[node] = min(low[node], index[successor])
        if low[node] == index[node]:
            component = set()
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.add(member)
                if member == node:
                    break
            components.append(component)

    for node in sorted(edges):
        if node not in index:
            visit(node)
    return components


def _cycle(component, edges):
    """One cycle through ``component``, as ``a -> b -> ... -> a`` with the import lines."""
    start = min(component)
    path, seen = [start], {start}
    while True:
        successors = sorted(s for s in edges[path[-1]] if s in component)
        back = [s for s in successors if s == start]
        if back and len(path) > 1:
            break
        nxt = next((s for s in successors if s not in seen), None)
        if nxt is None:
            nxt = successors[0]
            path.append(nxt)
            break
        path.append(nxt)
        seen.add(nxt)
    if path[-1] != start:
        path.append(start) if start in edges[path[-1]] else None
    steps = [f"{a} (line {edges[a][b][0]}: {edges[a][b][1]})"
             for a, b in zip(path, path[1:]) if b in edges[a]]
    return " -> ".join(steps + [path[-1]])


def test_the_parser_sees_imports_inside_functions():
    # sim_validate.cli imports its subcommands' modules inside functions; the graph must
    # hold those edges too (a parser reading only the top level would miss them)
    source = MODULES["sim_validate.cli"].read_text(encoding="utf-8")
    inner = [n for n in ast.walk(ast.parse(source)) if isinstance(n, ast.FunctionDef)
             for m in ast.walk(n) if isinstance(m, ast.ImportFrom)]
    assert inner, "sim_validate.cli has no import inside a function any more"
    assert "synth.campaign" in EDGES["sim_validate.cli"]


def test_tarjan_finds_a_planted_cycle():
    # the detector must be able to fail: a -> b -> c -> a, with d hanging off it
    planted = {"a": {"b": (1, "")}, "b": {"c": (1, "")}, "c": {"a": (1, "")}, "d": {"a": (1, "")}}
    components = [c for c in _strongly_connected(planted) if len(c) > 1]
    assert components == [{"a", "b", "c"}]


def test_no_import_cycles_between_modules():
    cycles = [_cycle(c, EDGES) for c in _strongly_connected(EDGES) if len(c) > 1]
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


@pytest.mark.parametrize("package", LAYERS)
def test_each_package_imports_only_the_layers_below_and_only_public_names(package):
    below = LAYERS[:LAYERS.index(package)]
    wrong = []
    for name in (m for m in MODULES if m.split(".")[0] == package):
        for module, imported, line in _imports(name):
            top = (module or "").split(".")[0]
            if top not in LAYERS or top == package:
                continue
            where = f"{MODULES[name].relative_to(ROOT)}:{line}"
            if top not in below:
                wrong.append(f"{where}: {package} imports {module} (a layer above it)")
            private = [p for p in module.split(".") if p.startswith("_")]
            name_private = (imported or "").startswith("_") and not (
                (imported or "").startswith("__") and imported.endswith("__"))  # __version__
            if private or name_private:
                wrong.append(f"{where}: private name {module}"
                             + (f".{imported}" if imported else ""))
    assert not wrong, "\n".join(wrong)
