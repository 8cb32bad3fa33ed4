"""Typed, located reads of YAML nodes: every wrong type or unknown key becomes a PlanError
that points at the node (`file:line:col`), so the compiler never handles raw PyYAML nodes.

Scalars are read from their text as written: `label: no` is the text `no`, not YAML's
boolean, because names and guards are words, not values.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import yaml

from pnpy.core.checks import did_you_mean  # re-exported for the compiler's modules
from pnpy.core.located_yaml import fail  # re-exported: the compiler's located errors
from pnpy.core.located_yaml import node_location as loc

__all__ = [
    "BOOL",
    "FLOAT",
    "INT",
    "NULL",
    "STR",
    "Map",
    "boolean",
    "construct",
    "did_you_mean",
    "fail",
    "integer",
    "is_null",
    "kind",
    "loc",
    "mapping",
    "scalar",
    "seconds",
    "sequence",
    "text",
    "text_list",
]

STR = "tag:yaml.org,2002:str"
INT = "tag:yaml.org,2002:int"
FLOAT = "tag:yaml.org,2002:float"
BOOL = "tag:yaml.org,2002:bool"
NULL = "tag:yaml.org,2002:null"


def kind(node: yaml.Node) -> str:
    """A short word for a node's YAML type, for error messages."""
    if isinstance(node, yaml.MappingNode):
        return "a mapping"
    if isinstance(node, yaml.SequenceNode):
        return "a list"
    if node.tag == NULL:
        return "nothing"
    return repr(node.value)


def is_null(node: yaml.Node | None) -> bool:
    return node is None or (isinstance(node, yaml.ScalarNode) and node.tag == NULL)


@dataclass
class Map:
    """A YAML mapping with text keys in document order; duplicate keys are an error."""

    node: yaml.MappingNode
    entries: dict[str, tuple[yaml.Node, yaml.Node]]

    def get(self, key: str) -> yaml.Node | None:
        found = self.entries.get(key)
        return found[1] if found else None

    def __getitem__(self, key: str) -> yaml.Node:
        """The value of a key the caller knows is there (a step's head key)."""
        return self.entries[key][1]

    def key_node(self, key: str) -> yaml.Node:
        return self.entries[key][0]

    def __contains__(self, key: str) -> bool:
        return key in self.entries

    def keys(self) -> list[str]:
        return list(self.entries)

    def items(self) -> list[tuple[str, yaml.Node]]:
        return [(k, v) for k, (_, v) in self.entries.items()]

    def require(self, key: str, what: str) -> yaml.Node:
        node = self.get(key)
        if node is None:
            raise fail(f"{what} needs `{key}:`", self.node)
        return node

    def check_keys(self, allowed: Iterable[str], what: str) -> None:
        """Unknown keys are errors, with the closest allowed key suggested."""
        allowed = list(allowed)
        for key, (key_node, _) in self.entries.items():
            if key not in allowed:
                raise fail(f"unknown key {key!r} in {what}{did_you_mean(key, allowed)}", key_node)


def mapping(node: yaml.Node, what: str) -> Map:
    """Read a mapping; keys must be plain text and appear once."""
    if not isinstance(node, yaml.MappingNode):
        raise fail(f"{what} must be a mapping, got {kind(node)}", node)
    entries: dict[str, tuple[yaml.Node, yaml.Node]] = {}
    for key_node, value_node in node.value:
        if not isinstance(key_node, yaml.ScalarNode) or key_node.tag == NULL:
            raise fail(f"keys of {what} must be words, got {kind(key_node)}", key_node)
        key = key_node.value
        if key in entries:
            first = loc(entries[key][0])
            raise fail(f"duplicate key {key!r} in {what} (first at line {first.line})", key_node)
        entries[key] = (key_node, value_node)
    return Map(node, entries)


def sequence(node: yaml.Node, what: str) -> list[yaml.Node]:
    if not isinstance(node, yaml.SequenceNode):
        raise fail(f"{what} must be a list, got {kind(node)}", node)
    return list(node.value)


def text(node: yaml.Node, what: str) -> str:
    """A non-empty scalar's text, as written."""
    if not isinstance(node, yaml.ScalarNode) or node.tag == NULL or not str(node.value).strip():
        raise fail(f"{what} must be text, got {kind(node)}", node)
    return str(node.value).strip()


def integer(node: yaml.Node, what: str, minimum: int = 0) -> int:
    if not isinstance(node, yaml.ScalarNode) or node.tag != INT:
        raise fail(f"{what} must be a whole number, got {kind(node)}", node)
    value = int(construct(node))
    if value < minimum:
        raise fail(f"{what} must be at least {minimum}, got {value}", node)
    return value


def seconds(node: yaml.Node, what: str) -> int | float:
    """A positive number of seconds (whole or not)."""
    if not isinstance(node, yaml.ScalarNode) or node.tag not in (INT, FLOAT):
        raise fail(f"{what} must be a number of seconds, got {kind(node)}", node)
    value = construct(node)
    if not value > 0 or value == float("inf"):
        raise fail(f"{what} must be a positive number of seconds, got {node.value}", node)
    return int(value) if float(value).is_integer() else float(value)


def boolean(node: yaml.Node, what: str) -> bool:
    if not isinstance(node, yaml.ScalarNode) or node.tag != BOOL:
        raise fail(f"{what} must be true or false, got {kind(node)}", node)
    return bool(construct(node))


def text_list(node: yaml.Node, what: str) -> list[tuple[str, yaml.Node]]:
    """A list of words (a single word counts as a list of one)."""
    items = [node] if isinstance(node, yaml.ScalarNode) else sequence(node, what)
    return [(text(item, f"each entry of {what}"), item) for item in items]


def construct(node: yaml.Node) -> Any:
    """The plain Python value of a node (safe constructors only: no code runs)."""
    loader = yaml.SafeLoader("")
    try:
        return loader.construct_object(node, deep=True)
    except yaml.constructor.ConstructorError as exc:
        raise fail(f"cannot read this value: {exc.problem}", node) from None


def scalar(value: str, like: yaml.Node) -> yaml.ScalarNode:
    """A text scalar placed where `like` is (for values the compiler makes up)."""
    return yaml.ScalarNode(STR, value, like.start_mark, like.end_mark)
