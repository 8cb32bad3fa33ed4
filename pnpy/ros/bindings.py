"""Bindings files with a ``ros:`` section: pnpy's bindings plus ROS 2 interfaces.

A ROS bindings file is an ordinary pnpy bindings file (``actions:``, ``timeout:``,
``conditions:``... see docs/actions.md) with one more top-level key, ``ros:`` (see
`pnpy.ros.config` and docs/ros.md). The ordinary part is read by `pnpy.runtime.actions.bindings`
itself: the ``ros:`` block is blanked out line for line (so every other line keeps its number)
and the rest goes to `parse_bindings`. Each ``ros.actions`` entry then becomes a binding entry
whose implementation is a generated `Action` class (`pnpy.ros.actions.action_class`), so
`pnpy.runtime.actions.bind` checks plan parameters against it like any other action, and exact names
and globs match in file order across both sections.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from pnpy.core.diagnostics import Location
from pnpy.core.located_yaml import Node, YamlLocError, load_located
from pnpy.ros.actions import Endpoint, action_class
from pnpy.ros.config import RosConfig, parse_ros_section
from pnpy.runtime.actions.bindings import (
    BindingEntry,
    BindingError,
    Bindings,
    parse_bindings,
    read_bindings_text,
)

__all__ = ["RosBindings", "load_ros_bindings", "parse_ros_bindings"]

SECTION = "ros"


@dataclass
class RosBindings:
    """A parsed ROS bindings file: the pnpy `Bindings` and the ROS configuration behind them."""

    bindings: Bindings
    ros: RosConfig
    endpoints: list[Endpoint] = field(default_factory=list)

    @property
    def source(self) -> str:
        return self.bindings.source


def load_ros_bindings(path: str | Path) -> RosBindings:
    """Read a bindings file with an optional ``ros:`` section; `BindingError` (located) if wrong."""
    text, shown, base = read_bindings_text(path)
    return parse_ros_bindings(text, shown, base=base)


def parse_ros_bindings(text: str, source: str = "<bindings>", base: Path | None = None) -> RosBindings:
    """Parse bindings text with an optional ``ros:`` section (see the module docstring)."""
    try:
        root = load_located(text, source)
    except YamlLocError as exc:
        raise BindingError(exc.message, exc.location) from None
    if root is None or not root.is_mapping:
        if root is None:
            raise BindingError("empty bindings file: expected 'actions:' and/or 'ros:'", Location(source, 1, 1))
        raise BindingError("a bindings file is a mapping with 'actions:' and/or 'ros:'", root.loc)
    top: dict[str, Node] = root.value
    ros_node = top.get(SECTION)
    rest = _without_section(text, top, source) if ros_node is not None else text
    if "actions" not in top:
        rest = rest.rstrip("\n") + "\nactions: {}\n"
    bindings = parse_bindings(rest, source, base)
    ros = parse_ros_section(ros_node, source)
    out = RosBindings(bindings, ros)
    standard = {e.pattern: e for e in bindings.entries}
    for rb in ros.actions:
        if rb.pattern in standard:
            first = standard[rb.pattern].location
            raise BindingError(f"{rb.pattern!r} is bound under actions: too (line {first.line})", rb.location)
        endpoint = Endpoint(rb)
        out.endpoints.append(endpoint)
        ref = f"ros:{rb.pattern}"
        bindings.classes[ref] = action_class(endpoint)
        bindings.entries.append(BindingEntry(rb.pattern, ref, {}, rb.timeout, rb.location, rb.location))
    bindings.entries.sort(key=lambda e: (e.location.line or 0, e.location.column or 0))
    return out


def _without_section(text: str, top: dict[str, Node], source: str) -> str:
    """``text`` with the ``ros:`` block replaced by empty lines (line numbers unchanged)."""
    node = top[SECTION]
    key = node.key_loc or node.loc
    if key.column != 1 or key.line is None:
        raise BindingError("write ros: as a block at the top level of the bindings file (not in {...})", key)
    start = key.line
    later = [n.key_loc.line for k, n in top.items() if k != SECTION and n.key_loc and n.key_loc.line]
    if any(line == start for line in later):
        raise BindingError("write ros: on its own line, as a block at the top level", key)
    following = [line for line in later if line > start]
    end = min(following) - 1 if following else None
    lines = text.splitlines(keepends=True)
    stop = len(lines) if end is None else end
    for i in range(start - 1, stop):
        lines[i] = "\n"
    return "".join(lines)
