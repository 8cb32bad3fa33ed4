"""Parametric plans: variables, `${...}` substitution, `for_each` and `use` expansion.

A plan file may declare `parameters:` and list `instances:` (inline or in a data file); each
instance is the same definition with its own values, so one tour definition gives four tour
plans. Expansion works on YAML nodes and keeps their marks, so an error in an expanded step
still points at the line that wrote it. It runs before the compiler: the compiler never sees
`for_each`, `use` or `${...}`.

- `${name}` or `${name.key.0}` in a text scalar is replaced by the variable's text; a scalar
  that is exactly `${name}` takes the variable's value itself (a number, a list...).
  `$${` writes a literal `${`.
- In any list, an entry `{for_each: LIST, as: VAR, ...rest}` becomes one copy of `rest` per
  item of LIST (a list, or the name of a variable holding one), with VAR bound to the item.
- In any list, an entry `{use: NAME, with: {var: value}}` is replaced by the entries of the
  fragment `define: {NAME: [...]}`, expanded with the variables in scope plus `with`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from pnpy.core.diagnostics import PlanError
from pnpy.formats.yamlplan.nodes import (
    STR,
    Map,
    did_you_mean,
    fail,
    is_null,
    kind,
    mapping,
    scalar,
    sequence,
    text,
)
from pnpy.formats.yamlplan.source import MAX_NODES, read_data_file
from pnpy.formats.yamlplan.syntax import (
    FOR_EACH_KEYS,
    TEMPLATE_KEYS,
    USE_KEYS,
    VARIABLE,
    is_name,
)

_REF = re.compile(r"\$\$\{|\$\{([^}]*)\}")
_WHOLE = re.compile(r"\s*\$\{([^}]*)\}\s*")
_PATH = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z0-9_]+)*")

Env = dict[str, yaml.Node]


@dataclass
class Instance:
    """One plan a file defines: its instance name (None for a plain plan) and variables."""

    name: str | None
    env: Env
    values: dict[str, yaml.Node] = field(default_factory=dict)
    """The parameter values of this instance (for `Plan.meta.parameters`)."""


def read_instances(doc: Map, base: Path) -> list[Instance]:
    """The instances a document defines, from `data:`, `parameters:` and `instances:`."""
    data = _variables(doc.get("data"), base, "data") if "data" in doc else {}
    params = _parameters(doc.get("parameters")) if "parameters" in doc else {}
    if "instances" not in doc:
        missing = [name for name, default in params.items() if default is None]
        if missing:
            raise fail(
                f"parameter {missing[0]!r} has no value: give it a default or list `instances:`",
                doc.key_node("parameters"),
            )
        defaults = {name: node for name, node in params.items() if node is not None}
        return [Instance(None, {**data, **defaults}, defaults)]
    if "parameters" not in doc:
        raise fail(
            "`instances:` gives values to parameters: declare them with `parameters:`", doc.key_node("instances")
        )
    table = _instance_table(doc.require("instances", "a template"), base)
    found: list[Instance] = []
    for name, (key_node, value_node) in table.entries.items():
        if not is_name(name):
            raise fail(f"instance name {name!r} must be a word (letters, digits, _ and -)", key_node)
        given = mapping(value_node, f"instance {name!r}") if not is_null(value_node) else None
        values: dict[str, yaml.Node] = {}
        for pname, default in params.items():
            node = given.get(pname) if given else None
            if node is None:
                if default is None:
                    raise fail(
                        f"instance {name!r} gives no value to parameter {pname!r}", value_node if given else key_node
                    )
                node = default
            values[pname] = node
        if given:
            for pname, (pkey, _) in given.entries.items():
                if pname not in params:
                    raise fail(f"instance {name!r}: unknown parameter {pname!r}{did_you_mean(pname, params)}", pkey)
        env = {**data, **values, "instance": scalar(name, key_node)}
        found.append(Instance(name, env, values))
    if not found:
        raise fail("`instances:` lists no instance", doc.get("instances") or doc.node)
    return found


def _instance_table(node: yaml.Node, base: Path) -> Map:
    """The instances mapping: inline, a data file, or `FILE#KEY` (one key of a data file,
    so the tours and the rest of a deployment's data can share one file)."""
    if isinstance(node, yaml.ScalarNode):
        name, _, key = text(node, "a data file name").partition("#")
        path = base / name
        table = read_data_file(path, str(path), node)
        if key:
            top = mapping(table, "the instances file")
            if key not in top.entries:
                raise fail(f"the data file {name} has no key {key!r}{did_you_mean(key, list(top.entries))}", node)
            table = top.entries[key][1]
        return mapping(table, "the instances file")
    return mapping(node, "`instances:`")


def _data_file(node: yaml.Node, base: Path) -> yaml.Node:
    name = text(node, "a data file name")
    path = base / name
    return read_data_file(path, str(path), node)


def _variables(node: yaml.Node | None, base: Path, what: str) -> Env:
    if node is None:
        return {}
    if isinstance(node, yaml.ScalarNode):
        node = _data_file(node, base)
    table = mapping(node, f"`{what}:`")
    env: Env = {}
    for name, (key_node, value) in table.entries.items():
        if not VARIABLE.fullmatch(name):
            raise fail(f"variable name {name!r} must be letters, digits and _", key_node)
        env[name] = value
    return env


def _parameters(node: yaml.Node | None) -> dict[str, yaml.Node | None]:
    """Parameter name -> default node (None = required)."""
    if node is None:
        return {}
    out: dict[str, yaml.Node | None] = {}
    if isinstance(node, yaml.MappingNode):
        for name, (key_node, value) in mapping(node, "`parameters:`").entries.items():
            _check_var(name, key_node)
            out[name] = None if is_null(value) else value
        return out
    for item in sequence(node, "`parameters:`"):
        name = text(item, "a parameter name")
        _check_var(name, item)
        if name in out:
            raise fail(f"parameter {name!r} is declared twice", item)
        out[name] = None
    return out


def _check_var(name: str, node: yaml.Node) -> None:
    if not VARIABLE.fullmatch(name) or name == "instance":
        raise fail(f"parameter name {name!r} must be letters, digits and _ (and not `instance`)", node)


def read_defines(doc: Map) -> dict[str, yaml.Node]:
    """The `define:` fragments: name -> list node."""
    node = doc.get("define")
    if node is None:
        return {}
    out: dict[str, yaml.Node] = {}
    for name, (key_node, value) in mapping(node, "`define:`").entries.items():
        if not is_name(name):
            raise fail(f"fragment name {name!r} must be a word", key_node)
        sequence(value, f"fragment {name!r}")
        out[name] = value
    return out


class Expander:
    """Expands one instance of a document: substitution, `for_each`, `use`."""

    def __init__(self, defines: dict[str, yaml.Node]) -> None:
        self.defines = defines
        self.budget = MAX_NODES
        self._using: list[str] = []

    def document(self, doc: Map, env: Env) -> Map:
        """The document without its template keys, every other value expanded."""
        pairs = [
            (key_node, self.expand(value, env))
            for key, (key_node, value) in doc.entries.items()
            if key not in TEMPLATE_KEYS
        ]
        node = yaml.MappingNode(doc.node.tag, pairs, doc.node.start_mark, doc.node.end_mark)
        return mapping(node, "the plan")

    def expand(self, node: yaml.Node, env: Env) -> yaml.Node:
        self.budget -= 1
        if self.budget < 0:
            raise fail(f"the plan expands to more than {MAX_NODES} nodes", node)
        if isinstance(node, yaml.ScalarNode):
            return self._scalar(node, env)
        if isinstance(node, yaml.MappingNode):
            pairs = [(k, self.expand(v, env)) for k, v in node.value]
            return yaml.MappingNode(node.tag, pairs, node.start_mark, node.end_mark, node.flow_style)
        assert isinstance(node, yaml.SequenceNode)
        items: list[yaml.Node] = []
        for item in node.value:
            items.extend(self._entry(item, env))
        return yaml.SequenceNode(node.tag, items, node.start_mark, node.end_mark, node.flow_style)

    def _entry(self, item: yaml.Node, env: Env) -> list[yaml.Node]:
        """One list entry, which `for_each` and `use` turn into several."""
        if isinstance(item, yaml.MappingNode):
            keys = {k.value for k, _ in item.value if isinstance(k, yaml.ScalarNode)}
            if "for_each" in keys:
                return self._for_each(item, env)
            if "use" in keys:
                return self._use(item, env)
        return [self.expand(item, env)]

    def _for_each(self, item: yaml.Node, env: Env) -> list[yaml.Node]:
        entry = mapping(item, "a for_each entry")
        items_node = self.expand(entry.require("for_each", "a for_each entry"), env)
        if isinstance(items_node, yaml.ScalarNode) and _PATH.fullmatch(str(items_node.value)):
            items_node = self.lookup(str(items_node.value), env, items_node)
        if not isinstance(items_node, yaml.SequenceNode):
            raise fail(f"for_each needs a list (or the name of a variable holding one), got {kind(items_node)}", item)
        var = "item"
        if "as" in entry:
            var = text(entry["as"], "`as:`")
            if not VARIABLE.fullmatch(var):
                raise fail(f"`as: {var}` must name a variable (letters, digits and _)", entry["as"])
        rest = [(entry.key_node(k), v) for k, v in entry.items() if k not in FOR_EACH_KEYS]
        if not rest:
            raise fail("a for_each entry needs the entry to repeat beside `for_each:` and `as:`", item)
        template = yaml.MappingNode(item.tag, rest, item.start_mark, item.end_mark, entry.node.flow_style)
        out: list[yaml.Node] = []
        for value in items_node.value:
            out.extend(self._entry(template, {**env, var: value}))
        return out

    def _use(self, item: yaml.Node, env: Env) -> list[yaml.Node]:
        entry = mapping(item, "a `use:` entry")
        entry.check_keys(USE_KEYS, "a `use:` entry")
        name_node = entry.require("use", "a `use:` entry")
        name = text(name_node, "`use:`")
        if name not in self.defines:
            raise fail(f"no fragment {name!r} in `define:`{did_you_mean(name, self.defines)}", name_node)
        if name in self._using:
            chain = " -> ".join(self._using[self._using.index(name) :] + [name])
            raise fail(f"fragment {name!r} uses itself ({chain})", name_node)
        bound = dict(env)
        with_node = entry.get("with")
        if with_node is not None:
            for var, (key_node, value) in mapping(with_node, "`with:`").entries.items():
                if not VARIABLE.fullmatch(var):
                    raise fail(f"variable name {var!r} must be letters, digits and _", key_node)
                bound[var] = self.expand(value, env)
        self._using.append(name)
        try:
            out: list[yaml.Node] = []
            for sub in self.defines[name].value:
                out.extend(self._entry(sub, bound))
            return out
        finally:
            self._using.pop()

    def _scalar(self, node: yaml.ScalarNode, env: Env) -> yaml.Node:
        value = node.value
        if node.tag != STR or "$" not in value:
            return node
        whole = _WHOLE.fullmatch(value)
        if whole and "${" not in whole.group(1):
            found = self.lookup(whole.group(1).strip(), env, node)
            if isinstance(found, yaml.ScalarNode):
                return yaml.ScalarNode(found.tag, found.value, node.start_mark, node.end_mark, found.style)
            return found

        def replace(m: re.Match[str]) -> str:
            if m.group(0) == "$${":
                return "${"
            found = self.lookup(m.group(1).strip(), env, node)
            if not isinstance(found, yaml.ScalarNode) or is_null(found):
                raise fail(f"${{{m.group(1)}}} is {kind(found)}, not text that can go inside other text", node)
            return str(found.value)

        new = _REF.sub(replace, value)
        return yaml.ScalarNode(STR, new, node.start_mark, node.end_mark, node.style)

    def lookup(self, path: str, env: Env, where: yaml.Node) -> yaml.Node:
        """The node a variable path (`name.key.0`) names."""
        head, *rest = path.split(".")
        if head not in env:
            known = sorted(env)
            hint = did_you_mean(head, known) or (f" (variables here: {', '.join(known)})" if known else "")
            raise fail(f"undefined variable {head!r}{hint}", where)
        node = env[head]
        for part in rest:
            node = _step_into(node, part, path, where)
        return node


def _step_into(node: yaml.Node, part: str, path: str, where: yaml.Node) -> yaml.Node:
    # PyYAML's stubs leave a node's value untyped: a mapping's is its (key, value) node pairs,
    # a sequence's its item nodes.
    if isinstance(node, yaml.MappingNode):
        pairs: list[tuple[yaml.Node, yaml.Node]] = node.value
        for k, v in pairs:
            if isinstance(k, yaml.ScalarNode) and k.value == part:
                return v
        keys = [k.value for k, _ in pairs if isinstance(k, yaml.ScalarNode)]
        raise fail(f"${{{path}}}: no key {part!r}{did_you_mean(part, keys)}", where)
    if isinstance(node, yaml.SequenceNode) and part.isdigit():
        items: list[yaml.Node] = node.value
        index = int(part)
        if index < len(items):
            return items[index]
        raise fail(f"${{{path}}}: index {index} is past the end of a list of {len(items)}", where)
    raise fail(f"${{{path}}}: cannot take {part!r} of {kind(node)}", where)


def instance_error(exc: PlanError, instance: str | None) -> PlanError:
    """The same error, saying which instance of a template it is in."""
    if instance is None:
        return exc
    return PlanError(f"{exc.message} (in instance {instance!r})", exc.location)
