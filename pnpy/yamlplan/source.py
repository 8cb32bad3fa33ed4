"""From bytes to a checked YAML node tree, safely.

Only `yaml.SafeLoader`'s composer runs: it builds nodes and never constructs Python objects,
so loading a plan runs no code. Every node's mark carries the source name, so errors from
data files point into those files. The tree is checked once for what the compiler never
wants to see: custom tags (`!x`, also the trap of an unquoted `!cond` guard), merge keys,
recursive aliases, and alias bombs (a tree that expands past a node budget).
"""

from __future__ import annotations

from pathlib import Path

import yaml

from pnpy.diagnostics import Location, PlanError
from pnpy.yamlplan.nodes import fail

STANDARD_TAG = "tag:yaml.org,2002:"
CORE_TAGS = frozenset(STANDARD_TAG + t for t in ("str", "int", "float", "bool", "null", "seq", "map", "timestamp"))
"""The tags a plan may carry (YAML's core types); `!!python/...` and friends are refused."""
MAX_NODES = 200_000
"""Nodes a document may expand to (aliases counted each time they are used)."""
MAX_FILE_BYTES = 16 * 1024 * 1024


def parse_yaml(data: bytes, source: str) -> yaml.Node | None:
    """The single document in `data` as a node tree (None when it holds no document)."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise PlanError("not UTF-8 text", Location(source, line, col)) from None
    loader = yaml.SafeLoader(text)
    loader.name = source
    try:
        node = loader.get_single_node()
    except yaml.MarkedYAMLError as exc:
        raise _syntax_error(exc, source) from None
    except yaml.YAMLError as exc:
        raise _reader_error(exc, text, source) from None
    finally:
        loader.dispose()
    if node is not None:
        check_tree(node)
    return node


def read_data_file(path: Path, shown: str, where: yaml.Node) -> yaml.Node:
    """A YAML file a plan refers to (data, instances): parsed and checked like a plan."""
    if not path.is_file():
        raise fail(f"no such file: {shown}", where)
    if path.stat().st_size > MAX_FILE_BYTES:
        raise fail(f"{shown} is over the {MAX_FILE_BYTES >> 20} MB limit", where)
    node = parse_yaml(path.read_bytes(), shown)
    if node is None:
        raise PlanError("empty file", Location(shown, 1, 1))
    return node


def _syntax_error(exc: yaml.MarkedYAMLError, source: str) -> PlanError:
    mark = exc.problem_mark or exc.context_mark
    problem = exc.problem or exc.context or "cannot read this YAML"
    if "expected a single document" in (exc.context or ""):
        problem = "a plan file holds one YAML document, found another (`---`)"
    message = f"YAML syntax error: {problem}"
    if exc.context and exc.problem and "single document" not in exc.context:
        message += f" ({exc.context})"
    if mark is None:
        return PlanError(message, Location(source))
    return PlanError(message, Location(source, mark.line + 1, mark.column + 1))


def _reader_error(exc: yaml.YAMLError, text: str, source: str) -> PlanError:
    position = getattr(exc, "position", None)
    if position is None:
        return PlanError(f"YAML error: {exc}", Location(source))
    line = text.count("\n", 0, position) + 1
    col = position - (text.rfind("\n", 0, position) + 1) + 1
    return PlanError("YAML error: characters that YAML does not allow", Location(source, line, col))


def check_tree(root: yaml.Node) -> None:
    """Refuse custom tags, merge keys, recursive aliases and trees past MAX_NODES."""
    budget = [MAX_NODES]
    _check(root, set(), budget)


def _check(node: yaml.Node, ancestors: set[int], budget: list[int]) -> None:
    budget[0] -= 1
    if budget[0] < 0:
        raise fail(f"the document expands to more than {MAX_NODES} nodes (aliases?)", node)
    if node.tag not in CORE_TAGS and node.tag != STANDARD_TAG + "merge":
        raise fail(_tag_message(node), node)
    if isinstance(node, yaml.ScalarNode):
        return
    if id(node) in ancestors:
        raise fail("a YAML alias refers to a node that contains it", node)
    ancestors.add(id(node))
    if isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            if key.tag == STANDARD_TAG + "merge":
                raise fail("YAML merge keys (<<) are not supported; use `define:` and `use:`", key)
            _check(key, ancestors, budget)
            _check(value, ancestors, budget)
    else:
        for item in node.value:
            _check(item, ancestors, budget)
    ancestors.discard(id(node))


def _tag_message(node: yaml.Node) -> str:
    tag = node.tag
    if isinstance(node, yaml.ScalarNode) and tag.startswith("!") and not tag.startswith("!!"):
        return (
            f'YAML read {tag!r} as a tag: quote it ("{tag} ...") or write `not {tag[1:]}`'
            " (YAML tags are not part of the plan language)"
        )
    return f"YAML tag {tag!r} is not part of the plan language"
