"""The package reads top down: no module imports, even lazily inside a function, one that imports it back."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "dherbench"


def _module(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """module -> the package's modules it imports anywhere in its body (``from . import x`` names x)."""
    modules = {_module(p): p for p in PACKAGE.rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = ".".join(package[:len(package) - node.level + 1] + ([node.module] if node.module else []))
                targets = [f"{base}.{a.name}" for a in node.names] if node.module is None else [base]
                deps |= {t for t in targets if t in modules and t != name}
            elif isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                deps |= {n for n in names if n in modules and n != name}
        graph[name] = deps
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(module):
        state[module] = 1
        path.append(module)
        for dep in sorted(graph.get(module, ())):
            if state.get(dep) == 1:
                return path[path.index(dep):] + [dep]
            if dep not in state and (cycle := visit(dep)):
                return cycle
        path.pop()
        state[module] = 2
        return None

    for module in sorted(graph):
        if module not in state and (cycle := visit(module)):
            return cycle
    return None


def test_the_package_has_no_import_circle():
    graph = import_graph()
    assert "dherbench.analysis.report" in graph["dherbench.analysis"]  # the graph sees the package's imports
    assert "dherbench.analysis.sweep_figure" in graph["dherbench.analysis.drawing"]
    assert find_cycle(graph) is None, " -> ".join(find_cycle(graph))


def test_the_figures_registry_reads_no_runs_and_draws_nothing():
    """figures (the registry) -> figure_data (the runs) -> plotting -> curve_plots, final_plots, sweep_figure ->
    drawing: the registry is plain data, under every module that assembles or draws a figure."""
    graph = import_graph()
    assert not {m for m in graph["dherbench.analysis.figures"] if m.startswith("dherbench.analysis.")}
    assert "dherbench.analysis.figures" in graph["dherbench.analysis.figure_data"]


def test_the_cycle_finder_finds_a_circle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None
