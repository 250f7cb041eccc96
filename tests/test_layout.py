"""The package layout: the engine below, the paper layer's subpackages above it, no import circle."""

import ast
from pathlib import Path

from conftest import REPO

PACKAGE = REPO / "orchestrator"  # the fuzzyslip package


def module_name(path: Path) -> str:
    parts = ["fuzzyslip", *path.relative_to(PACKAGE).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict:
    """fuzzyslip module -> the fuzzyslip modules it imports, at module level or inside a function."""
    files = {module_name(path): path for path in PACKAGE.rglob("*.py")}
    graph = {}
    for name, path in files.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        targets = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets |= {alias.name for alias in node.names if alias.name.startswith("fuzzyslip.")}
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    source = ".".join(base + ([node.module] if node.module else []))
                elif (node.module or "").startswith("fuzzyslip"):
                    source = node.module
                else:
                    continue
                for alias in node.names:  # "from . import run" imports the module run
                    targets.add(f"{source}.{alias.name}" if f"{source}.{alias.name}" in files else source)
        graph[name] = {t for t in targets if t in files and t != name}
    return graph


def cycle_in(graph: dict) -> list | None:
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for target in sorted(graph[node]):
            if state.get(target) == "open":
                return stack[stack.index(target) :] + [target]
            if target not in state and (found := visit(target)):
                return found
        state[node] = "done"
        stack.pop()
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_import_graph_has_no_circle():
    graph = import_graph()
    assert len(graph) > 30 and graph["fuzzyslip.cli.parser"] >= {"fuzzyslip.cli.run", "fuzzyslip.cli.studies"}
    assert cycle_in(graph) is None, " -> ".join(cycle_in(graph))


def test_a_circle_is_found():  # the check itself: a graph with a circle is caught
    assert cycle_in({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]


def test_the_paper_layer_is_grouped_and_the_layers_import_downwards():
    graph = import_graph()
    top = {name for name in graph if name.count(".") == 1}
    assert top == {
        "fuzzyslip.cosim",
        "fuzzyslip.models",
        "fuzzyslip.paper",
        "fuzzyslip.studies",
        "fuzzyslip.api",
        "fuzzyslip.cli",
        "fuzzyslip.bench",
        "fuzzyslip.version",
        "fuzzyslip.__main__",
    }, top
    # each layer imports only itself and the layers below it, never the package's top (which
    # re-exports the public API of fuzzyslip.api)
    order = ["version", "cosim", "models", "paper", "studies", "api", "bench", "cli"]
    for name, targets in graph.items():
        if name == "fuzzyslip" or name == "fuzzyslip.__main__":
            continue
        layer = name.split(".")[1]
        for target in targets:
            assert target != "fuzzyslip", f"{name} imports the public API (fuzzyslip/__init__.py)"
            assert target.split(".")[1] in order[: order.index(layer) + 1], f"{name} imports {target}"
