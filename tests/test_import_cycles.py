"""No import cycles between pnpy's modules, read from the source by an AST walk.

Only imports that run when a module is first imported count: those at module level (class
bodies and try/if blocks included). Exempt, and the only exemptions:

- imports inside a function: they run when it is called, once every module is initialised;
  pnpy uses them to load optional extras (rclpy, torch, OpenCV, matplotlib, gymnasium) and heavy
  readers only when needed, and so does `pnpy.cli` for its command modules;
- imports under `if TYPE_CHECKING:`, which never run.
"""

from __future__ import annotations

from collections import defaultdict

from tests.helpers.imports import MODULE, cycles, edges, module_files


def module_level_graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = defaultdict(set)
    for edge in edges():
        if edge.where == MODULE:
            graph[edge.source].add(edge.target)
    return graph


def test_no_module_level_import_cycle() -> None:
    graph = module_level_graph()
    found = cycles(graph)
    lines = []
    for component in found:
        members = set(component)
        lines.append(" <-> ".join(component))
        lines.extend(f"    {e}" for e in edges() if e.where == MODULE and e.source in members and e.target in members)
    assert not found, "import cycles:\n" + "\n".join(lines)


def test_the_graph_sees_every_module_and_the_cycle_check_finds_cycles() -> None:
    modules = module_files()
    assert {"pnpy", "pnpy.core.executor", "pnpy.formats.yamlplan.compiler", "pnpy.cli"} <= set(modules)
    targets = {(e.source, e.target) for e in edges() if e.where == MODULE}
    assert ("pnpy.formats.yamlplan.document", "pnpy.formats.yamlplan.compiler") in targets
    # the checker itself, on a made-up graph: a -> b -> c -> a and d -> d are found, e -> a is not
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "e": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_a_module_reading_its_own_package_namespace_is_an_edge_to_the_package() -> None:
    """`from pnpy.x import y` inside pnpy/x/z.py reaches pnpy/x/__init__.py: the cycle the YAML
    compiler had (yamlplan/__init__ -> document -> compiler -> yamlplan) would be found."""
    import ast

    from tests.helpers.imports import _targets

    node = ast.parse("from pnpy.formats.yamlplan import actions").body[0]
    assert _targets("pnpy.formats.yamlplan.compiler", False, node) == [
        "pnpy.formats.yamlplan.actions",
        "pnpy.formats.yamlplan",
    ]
    node = ast.parse("from pnpy.formats.yamlplan import actions").body[0]
    assert _targets("pnpy.cli.plans", False, node) == ["pnpy.formats.yamlplan.actions"]
