"""The package layout: no import cycles, the core does not import `experiments`, modules
stay small, and the scenario and figure registries are complete and explicit.

The import graph is read from the source (ast), not by importing: an edge
``a -> b`` for every ``import b`` / ``from b import x`` in module a (``b.x`` when
that is a module), plus ``a -> p`` for each package p above b that a is not in
(importing ``pidexp.config.schema`` runs ``pidexp/config/__init__.py`` first).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "pidexp"
MAX_LINES = 400


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imported(node: ast.AST, importer: str) -> list[str]:
    """Modules an import statement names (relative imports resolved against importer)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if not isinstance(node, ast.ImportFrom):
        return []
    base = node.module or ""
    if node.level:
        package = importer.split(".")
        if MODULES.get(importer, Path()).name != "__init__.py":
            package = package[:-1]
        package = package[: len(package) - node.level + 1]
        base = ".".join(package + ([base] if base else []))
    names = [f"{base}.{a.name}" for a in node.names]
    return [n for n in names if n in MODULES] or [base]


def module_level(tree: ast.Module):
    """Statements run at import: the module body and the bodies of its top-level
    if / try / with blocks, not function or class bodies."""
    todo = list(tree.body)
    while todo:
        node = todo.pop()
        yield node
        if isinstance(node, (ast.If, ast.Try, ast.With)):
            for field in ("body", "orelse", "finalbody", "handlers"):
                todo += getattr(node, field, [])
        if isinstance(node, ast.ExceptHandler):
            todo += node.body


def graph(everywhere: bool) -> dict[str, set[str]]:
    """pidexp's import graph; `everywhere`: imports in function bodies count too."""
    edges: dict[str, set[str]] = {}
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        nodes = ast.walk(tree) if everywhere else module_level(tree)
        targets = set()
        for node in nodes:
            for target in imported(node, name):
                parts = target.split(".")
                for i in range(2, len(parts) + 1):
                    above = ".".join(parts[:i])
                    if above in MODULES and not (name + ".").startswith(above + "."):
                        targets.add(above)
        edges[name] = targets - {name}
    return edges


def find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph as [a, b, ..., a], or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(edges):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_the_cycle_finder_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_the_graph_sees_imports_of_packages_and_their_modules():
    edges = graph(everywhere=False)
    assert "pidexp.config.schema" in edges["pidexp.config"]
    assert "pidexp.figures" in edges["pidexp.orchestration.experiment"]
    assert "pidexp.control.config" in edges["pidexp.config.schema"]
    assert "pidexp.config" not in edges["pidexp.config.schema"]  # its own package


def test_no_import_cycles_among_pidexp_modules():
    cycle = find_cycle(graph(everywhere=False))
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_no_function_level_import_closes_a_cycle():
    """Lazy imports are for start-up time (the CLI, optional back ends), never to dodge
    a cycle: counting them too, the graph still has none."""
    cycle = find_cycle(graph(everywhere=True))
    assert cycle is None, "import cycle through a function body: " + " -> ".join(cycle)


def test_pidexp_does_not_import_experiments():
    """Scenarios register into pidexp.scenarios; only get_scenario loads the built-in
    package, by name (importlib), on first use."""
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            for target in imported(node, name):
                assert target.split(".")[0] != "experiments", f"{name} imports {target}"


def test_modules_stay_under_the_size_limit():
    """Every Python file of the project (the package, the experiments, the tests) stays
    within MAX_LINES: a longer one holds two concepts, split by what each is about."""
    files = [*MODULES.values(), *(ROOT / "experiments").rglob("*.py"),
             *(ROOT / "tests").rglob("*.py")]
    assert len(files) > len(MODULES)
    big = {
        str(p.relative_to(ROOT)): n
        for p in files
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES
    }
    assert not big, f"files over {MAX_LINES} lines: {big}"


def shipped_configs() -> list[dict]:
    paths = sorted((ROOT / "configs").rglob("*.yaml"))
    assert paths
    return [yaml.safe_load(p.read_text(encoding="utf-8")) or {} for p in paths]


def test_every_shipped_scenario_and_figure_is_registered():
    from pidexp.figures import FIGURES
    from pidexp.scenarios import SCENARIOS, get_scenario

    for data in shipped_configs():
        get_scenario(data.get("scenario", "stand"))
        if data.get("figure") is not None:
            assert data["figure"] in FIGURES, data["figure"]
    assert set(SCENARIOS) == {"stand", "walk"}
    assert {"fig04", "fig05", "fig09", "fig11b", "timeseries"} <= set(FIGURES)


def test_an_unknown_scenario_names_the_registered_ones():
    from pidexp.errors import ExperimentError
    from pidexp.scenarios import get_scenario

    expected = r"scenario: 'hop': must be one of \['stand', 'walk'\]"
    with pytest.raises(ExperimentError, match=expected):
        get_scenario("hop")


def test_a_name_registers_once():
    from pidexp.figures import FIGURES, figure
    from pidexp.scenarios import get_scenario, register_scenario

    with pytest.raises(ValueError, match="registered twice"):
        register_scenario("stand")(type("Other", (), {}))
    register_scenario("stand")(get_scenario("stand"))  # the same class again is fine
    with pytest.raises(ValueError, match="registered twice"):
        figure("fig04")(lambda frames, titles, cfg: None)
    assert figure("fig04")(FIGURES["fig04"]) is FIGURES["fig04"]  # the same function again


def test_the_walk_declares_its_metrics():
    from pidexp.gait.metrics import walking_metrics
    from pidexp.gait.strikes import block_strike_metrics
    from pidexp.scenarios import scenario_metrics

    assert scenario_metrics("walk") == (walking_metrics, block_strike_metrics)
    assert scenario_metrics("stand") == ()
