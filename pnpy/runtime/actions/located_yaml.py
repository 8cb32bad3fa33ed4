"""YAML with a location on every value, so configuration errors can name file:line:col.

`load_located(text, source)` returns a `Node` tree: mappings (str keys, duplicates refused),
sequences and plain scalars (typed as safe YAML types them), each with the `Location` it was
written at. Only the standard safe YAML types are built; no tags run code.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import yaml
from yaml.constructor import SafeConstructor
from yaml.nodes import MappingNode, ScalarNode, SequenceNode

from pnpy.core.diagnostics import Location, PlanError

__all__ = ["Node", "YamlLocError", "load_located"]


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


def load_located(text: str, source: str) -> Node | None:
    """Parse one YAML document; None for an empty one.

    The plan reader's composer does the parsing (`pnpy.formats.yamlplan.source.parse_yaml`), so a
    configuration file gets the same limits and located errors as a plan: bad characters,
    deep nesting, alias bombs, tags.
    """
    from pnpy.formats.yamlplan.source import parse_yaml

    try:
        root = parse_yaml(text.encode("utf-8", "surrogatepass"), source)
    except PlanError as exc:
        message = exc.message
        for prefix in ("YAML syntax error: ", "YAML error: "):
            if message.startswith(prefix):
                message = "YAML does not parse: " + message[len(prefix) :]
        raise YamlLocError(message, exc.location) from None
    if root is None:
        return None
    return _convert(root, source, SafeConstructor())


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
                raise YamlLocError(f"duplicate key {key!r} (first at line {first.line if first else '?'})", _loc(source, key_node))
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
