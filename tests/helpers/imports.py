"""pnpy's own import graph, read from the source (an AST walk, nothing is imported).

Every `import` / `from ... import` of a pnpy module becomes an `Edge` that says where the
statement runs: at module level (when the importing module is first imported), inside a
function (when it is called), or under `if TYPE_CHECKING:` (never). `from P import x` points
at the module `P.x` when there is one, else at `P`; when `P` is a package that holds the
importing module, it also points at `P` itself, since it reads the package's namespace
(`from pnpy.formats.yamlplan import actions` inside `pnpy/formats/yamlplan/compiler.py` reaches
the package `__init__` while that may still be importing the compiler).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from tests.helpers import ROOT

PACKAGE = ROOT / "pnpy"

MODULE, FUNCTION, TYPE_CHECKING = "module", "function", "type-checking"


@dataclass(frozen=True)
class Edge:
    source: str
    target: str
    where: str
    """MODULE, FUNCTION or TYPE_CHECKING."""
    line: int

    def __str__(self) -> str:
        path = module_files()[self.source][0].relative_to(ROOT)
        return f"{path}:{self.line}: {self.source} imports {self.target} ({self.where} level)"


@cache
def module_files() -> dict[str, tuple[Path, bool]]:
    """Dotted module name -> (its file, whether it is a package's __init__)."""
    out: dict[str, tuple[Path, bool]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        out[".".join(parts)] = (path, is_package)
    return out


def _targets(module: str, is_package: bool, node: ast.Import | ast.ImportFrom) -> list[str]:
    modules = module_files()
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    base = node.module or ""
    if node.level:
        package = module.split(".") if is_package else module.split(".")[:-1]
        package = package[: len(package) - node.level + 1]
        base = ".".join(package + ([node.module] if node.module else []))
    out = []
    for alias in node.names:
        sub = f"{base}.{alias.name}"
        if sub in modules:
            out.append(sub)
            if module.startswith(base + ".") and base in modules:
                out.append(base)  # reads its own (maybe half-initialised) package
        else:
            out.append(base)
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


@cache
def edges() -> tuple[Edge, ...]:
    """Every import of a pnpy module by a pnpy module."""
    found: list[Edge] = []
    for module, (path, is_package) in module_files().items():
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))

        def walk(body: list[ast.stmt], where: str, module: str = module, is_package: bool = is_package) -> None:
            for node in body:
                if isinstance(node, (ast.Import, ast.ImportFrom)):
                    for target in _targets(module, is_package, node):
                        if (target == "pnpy" or target.startswith("pnpy.")) and target != module:
                            found.append(Edge(module, target, where, node.lineno))
                elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    walk(node.body, FUNCTION)
                elif isinstance(node, ast.If) and _is_type_checking(node.test):
                    walk(node.body, TYPE_CHECKING if where == MODULE else where)
                    walk(node.orelse, where)
                else:  # class bodies, try/with/if/for blocks run where their statement runs
                    for field in ("body", "orelse", "finalbody", "handlers"):
                        walk(getattr(node, field, None) or [], where)

        walk(tree.body, MODULE)
    return tuple(dict.fromkeys(found))  # one statement importing several names: one edge


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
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
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)
