"""One fact, one place: each shared definition below is made in exactly one module of pnpy.

An AST scan of every module (nothing is imported): a module-level assignment, function or
class of one of these names counts as a definition; importing the name (a re-export) does
not. A copy that comes back fails here and names both files.
"""

from __future__ import annotations

import ast
from collections import defaultdict

from tests.helpers import ROOT
from tests.helpers.imports import module_files

HOMES: dict[str, str] = {
    # engagement levels
    "LOW": "pnpy.core.levels",
    "MEDIUM": "pnpy.core.levels",
    "HIGH": "pnpy.core.levels",
    "LEVELS": "pnpy.core.levels",
    "LEVEL_BINS": "pnpy.core.levels",
    "level_of": "pnpy.core.levels",
    # validation helpers
    "closest": "pnpy.core.checks",
    "did_you_mean": "pnpy.core.checks",
    "no_unknown": "pnpy.runtime.actions.bindings",
    "ATOM_PATTERN": "pnpy.core.guards",
    # the located-YAML reader
    "load_located": "pnpy.core.located_yaml",
    "compose_located": "pnpy.core.located_yaml",
    "parse_yaml": "pnpy.core.located_yaml",
    "check_tree": "pnpy.core.located_yaml",
    "fail": "pnpy.core.located_yaml",
    "node_location": "pnpy.core.located_yaml",
}
"""Name -> the one module that defines it."""

COPIES: dict[str, str] = {
    "_did_you_mean": "pnpy.core.checks.did_you_mean / closest",
    "_no_unknown": "pnpy.runtime.actions.bindings.no_unknown",
    "_level_of": "pnpy.core.levels.level_of",
}
"""Private names the copies had: none may be defined again (what to import instead)."""

LITERALS: dict[str, str] = {
    '[A-Za-z][-@A-Za-z0-9._#{,}<>"+^/_]*': "pnpy.core.guards",
}
"""String constants that must appear in one module only (a copied regular expression)."""


def _defined_names(tree: ast.Module) -> set[str]:
    names: set[str] = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for target in targets:
                for sub in ast.walk(target):
                    if isinstance(sub, ast.Name):
                        names.add(sub.id)
    return names


def _scan() -> tuple[dict[str, list[str]], dict[str, list[str]]]:
    definitions: dict[str, list[str]] = defaultdict(list)
    literals: dict[str, list[str]] = defaultdict(list)
    for module, (path, _) in sorted(module_files().items()):
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        for name in _defined_names(tree) & (HOMES.keys() | COPIES.keys()):
            definitions[name].append(module)
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                for literal in LITERALS:
                    if literal in node.value:
                        literals[literal].append(module)
    return definitions, literals


def test_each_shared_name_is_defined_in_its_home_only() -> None:
    definitions, _ = _scan()
    wrong = [
        f"{name}: defined in {', '.join(found)}; its one home is {HOMES[name]} (import it from there)"
        for name, found in sorted(definitions.items())
        if name in HOMES and found != [HOMES[name]]
    ]
    wrong += [
        f"{name}: defined in {', '.join(definitions[name])}; use {use}" for name, use in COPIES.items() if definitions.get(name)
    ]
    assert not wrong, "duplicated definitions:\n" + "\n".join(wrong)


def test_every_home_defines_its_names() -> None:
    definitions, _ = _scan()
    missing = [f"{name} in {home}" for name, home in HOMES.items() if home not in definitions.get(name, [])]
    assert not missing, f"a home that no longer defines its name (update HOMES): {missing}"


def test_copied_literals_live_in_one_module() -> None:
    _, literals = _scan()
    wrong = [f"{lit!r}: in {sorted(set(mods))}" for lit, mods in literals.items() if sorted(set(mods)) != [LITERALS[lit]]]
    assert not wrong, "a copied constant is back:\n" + "\n".join(wrong)


def test_the_scan_sees_the_package() -> None:
    assert (ROOT / "pnpy" / "core" / "levels.py").is_file()
    assert len(module_files()) > 50
