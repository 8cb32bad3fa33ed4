"""The located-YAML reader: from bytes to a checked YAML node tree, safely, and from that tree
to located values for configuration files. Plans, data files, rule files, bindings files, the
``ros:`` section, exhibit maps and settings all read YAML through here.

Only `yaml.SafeLoader`'s composer runs: it builds nodes and never constructs Python objects,
so loading a plan runs no code (libyaml's composer when PyYAML has it: fast, and it does not
recurse in Python). Every node's mark carries the source name, so errors from data files point
into those files. The tree is checked once for what the compiler never wants to see: custom
tags (`!x`, also the trap of an unquoted `!cond` guard), merge keys, recursive aliases, nesting
deeper than MAX_DEPTH, and alias bombs (a tree that expands past a node or a text budget).

Two views of the tree: the plan compiler reads the raw nodes (`parse_yaml`; scalars as
written, through `pnpy.formats.yamlplan.nodes`), configuration files read `Node`s
(`load_located`: values typed as safe YAML types them, each with its `Location`).
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from yaml.constructor import SafeConstructor
from yaml.nodes import MappingNode, ScalarNode, SequenceNode

from pnpy.core.diagnostics import Location, PlanError

__all__ = [
    "MAX_DEPTH",
    "MAX_EXPANDED_CHARS",
    "MAX_FILE_BYTES",
    "MAX_NODES",
    "Node",
    "YamlLocError",
    "check_tree",
    "compose_located",
    "fail",
    "load_located",
    "node_location",
    "parse_yaml",
]

STANDARD_TAG = "tag:yaml.org,2002:"
CORE_TAGS = frozenset(STANDARD_TAG + t for t in ("str", "int", "float", "bool", "null", "seq", "map", "timestamp"))
"""The tags a plan may carry (YAML's core types); `!!python/...` and friends are refused."""
MAX_NODES = 200_000
"""Nodes a document may expand to (aliases counted each time they are used)."""
MAX_FILE_BYTES = 16 * 1024 * 1024
MAX_EXPANDED_CHARS = 16 * 1024 * 1024
"""Characters of scalar text a document may expand to (aliases counted each time): no more
than a plan file may hold, so aliases cannot make a plan bigger than a file could."""
MAX_DEPTH = 200
"""How deep lists and mappings may nest; the compiler recurses on them."""

_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def node_location(node: yaml.Node) -> Location:
    """The 1-based location of a node; the file is the stream name given when parsing."""
    mark = node.start_mark
    return Location(mark.name, mark.line + 1, mark.column + 1)


def fail(message: str, node: yaml.Node) -> PlanError:
    """A PlanError located at `node` (to `raise`)."""
    return PlanError(message, node_location(node))


def parse_yaml(data: bytes, source: str) -> yaml.Node | None:
    """The single document in `data` as a node tree (None when it holds no document)."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise PlanError("not UTF-8 text", Location(source, line, col)) from None
    try:
        node = _compose(_Loader, text, source)
    except yaml.YAMLError as exc:
        raise _error(_python_error(text, source) or exc, text, source) from None
    except RecursionError:
        raise PlanError(f"YAML nests deeper than {MAX_DEPTH} levels", _too_deep_at(text, source)) from None
    if node is not None:
        check_tree(node)
    return node


def _compose(loader_class: type, text: str, source: str) -> yaml.Node | None:
    """One composer run; the constructor already reads and checks characters, so the caller
    catches errors around all of it."""
    loader = loader_class(_named(text, source))
    try:
        node: yaml.Node | None = loader.get_single_node()
        return node
    finally:
        loader.dispose()


def _too_deep_at(text: str, source: str) -> Location:
    """Where the nesting first goes past MAX_DEPTH, read from the parser's events (the parser
    keeps a stack, not recursion, so this works where composing the tree overflowed)."""
    depth = 0
    try:
        for event in yaml.parse(_named(text, source), Loader=yaml.SafeLoader):
            if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                depth += 1
                mark = event.start_mark
                if depth > MAX_DEPTH and mark is not None:
                    return Location(source, mark.line + 1, mark.column + 1)
            elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
    except (yaml.YAMLError, RecursionError):
        pass
    return Location(source)


def _python_error(text: str, source: str) -> yaml.YAMLError | None:
    """PyYAML's own wording of an error libyaml found (clearer, and the one the docs show)."""
    if _Loader is yaml.SafeLoader:
        return None
    try:
        _compose(yaml.SafeLoader, text, source)
    except yaml.YAMLError as exc:
        return exc
    except RecursionError:
        return None
    return None


def _error(exc: yaml.YAMLError, text: str, source: str) -> PlanError:
    if isinstance(exc, yaml.MarkedYAMLError):
        return _syntax_error(exc, source)
    return _reader_error(exc, text, source)


def _named(text: str, source: str) -> io.StringIO:
    """The text as a stream named `source`: both composers take the marks' name from it."""
    stream = io.StringIO(text)
    stream.name = source
    return stream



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
    character = getattr(exc, "character", None)
    code = character if isinstance(character, int) else ord(character) if isinstance(character, str) and character else None
    what = f"the character U+{code:04X}" if code is not None else "characters"
    message = f"YAML error: {what} is not allowed in YAML (control characters, U+FFFE, U+FFFF)"
    return PlanError(message, Location(source, line, col))


def check_tree(root: yaml.Node) -> None:
    """Refuse custom tags, merge keys, recursive aliases, deep nesting and trees past the
    node and text budgets (MAX_NODES, MAX_EXPANDED_CHARS)."""
    nodes, chars = 0, 0
    for node, depth in _walk(root):
        nodes += 1
        if nodes > MAX_NODES:
            raise fail(f"the document expands to more than {MAX_NODES} nodes (aliases?)", node)
        if depth > MAX_DEPTH and not isinstance(node, yaml.ScalarNode):
            raise fail(f"steps and values nest deeper than {MAX_DEPTH} levels", node)
        if node.tag not in CORE_TAGS and node.tag != STANDARD_TAG + "merge":
            raise fail(_tag_message(node), node)
        if isinstance(node, yaml.ScalarNode):
            chars += len(node.value)
            if chars > MAX_EXPANDED_CHARS:
                raise fail(f"the document expands to more than {MAX_EXPANDED_CHARS >> 20} MiB of text (aliases?)", node)
        elif isinstance(node, yaml.MappingNode):
            for key, _ in node.value:
                if key.tag == STANDARD_TAG + "merge":
                    raise fail("YAML merge keys (<<) are not supported; use `define:` and `use:`", key)


def _walk(root: yaml.Node) -> Iterator[tuple[yaml.Node, int]]:
    """Every node with its depth, aliases followed each time they are used, without
    recursion; a node inside itself (a recursive alias) is an error."""
    inside: set[int] = set()
    stack: list[tuple[yaml.Node, int, bool]] = [(root, 1, False)]
    while stack:
        node, depth, leaving = stack.pop()
        if leaving:
            inside.discard(id(node))
            continue
        yield node, depth
        if isinstance(node, yaml.ScalarNode):
            continue
        if id(node) in inside:
            raise fail("a YAML alias refers to a node that contains it", node)
        inside.add(id(node))
        stack.append((node, depth, True))
        children = [n for pair in node.value for n in pair] if isinstance(node, yaml.MappingNode) else node.value
        stack.extend((child, depth + 1, False) for child in reversed(children))


def _tag_message(node: yaml.Node) -> str:
    tag = node.tag
    if isinstance(node, yaml.ScalarNode) and tag.startswith("!") and not tag.startswith("!!"):
        return (
            f'YAML read {tag!r} as a tag: quote it ("{tag} ...") or write `not {tag[1:]}`'
            " (YAML tags are not part of the plan language)"
        )
    return f"YAML tag {tag!r} is not part of the plan language"


# ----------------------------------------------------------------------------- located values


class YamlLocError(PlanError):
    """A YAML document that cannot be read, located in its file."""


@dataclass
class Node:
    """One value of the document and where it starts (1-based line and column)."""

    value: Any
    """dict[str, Node] | list[Node] | str | int | float | bool | None."""
    loc: Location
    key_loc: Location | None = None
    """For a mapping value: where its key was written."""

    @property
    def is_mapping(self) -> bool:
        return isinstance(self.value, dict)

    def plain(self) -> Any:
        """The value without locations (nested dicts and lists of plain values)."""
        if isinstance(self.value, dict):
            return {k: v.plain() for k, v in self.value.items()}
        if isinstance(self.value, list):
            return [v.plain() for v in self.value]
        return self.value


def _loc(source: str, node: yaml.Node) -> Location:
    mark = node.start_mark
    return Location(source, mark.line + 1, mark.column + 1)


def compose_located(data: bytes, source: str) -> yaml.Node | None:
    """`parse_yaml` for a configuration file: its errors read ``YAML does not parse: ...``."""
    try:
        return parse_yaml(data, source)
    except PlanError as exc:
        message = exc.message
        for prefix in ("YAML syntax error: ", "YAML error: "):
            if message.startswith(prefix):
                message = "YAML does not parse: " + message[len(prefix) :]
        raise YamlLocError(message, exc.location) from None


def load_located(text: str, source: str) -> Node | None:
    """Parse one YAML document into `Node`s; None for an empty one.

    The plan reader's composer does the parsing (`parse_yaml`), so a configuration file gets
    the same limits and located errors as a plan: bad characters, deep nesting, alias bombs, tags.
    """
    root = compose_located(text.encode("utf-8", "surrogatepass"), source)
    if root is None:
        return None
    return _convert(root, source, SafeConstructor())


def load_located_file(path: str | Path, what: str) -> Node | None:
    """`load_located` of a file (`what` names it in errors: "settings file"); one located
    PlanError when it cannot be read or is not UTF-8 text."""
    shown = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise PlanError(f"cannot read {what}: {exc.strerror}", Location(shown)) from None
    except UnicodeDecodeError as exc:
        raise PlanError(f"{what} is not UTF-8 text: {exc.reason}", Location(shown)) from None
    return load_located(text, shown)


def _convert(node: yaml.Node, source: str, constructor: SafeConstructor) -> Node:
    loc = _loc(source, node)
    if isinstance(node, MappingNode):
        out: dict[str, Node] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, ScalarNode):
                raise YamlLocError("mapping keys must be plain names", _loc(source, key_node))
            key = constructor.construct_object(key_node)
            if key is None or isinstance(key, (dict, list)):
                raise YamlLocError("mapping keys must be plain names", _loc(source, key_node))
            key = str(key)
            if key in out:
                first = out[key].key_loc
                message = f"duplicate key {key!r} (first at line {first.line if first else '?'})"
                raise YamlLocError(message, _loc(source, key_node))
            child = _convert(value_node, source, constructor)
            child.key_loc = _loc(source, key_node)
            out[key] = child
        return Node(out, loc)
    if isinstance(node, SequenceNode):
        return Node([_convert(item, source, constructor) for item in node.value], loc)
    try:
        value = constructor.construct_object(node)
    except yaml.YAMLError as exc:
        raise YamlLocError(f"bad YAML value: {exc}", loc) from None
    return Node(value, loc)
