"""Execution rules written in YAML: a sequence of mappings, read from the nodes of the located-YAML
reader (`pnpy.core.located_yaml`) so that every error names the file, line and column it comes from.

    - if: lowbattery                 # during: interrupt the running action
      during: goto*
      do: [goto_rechargeStation, {fail_plan: stopped}]
    - before: gotoExhibit*           # precondition, checked when the action would start
      require: path_clear
      do: [say_blocked, restart_action]
    - after: grasp*                  # postcondition, checked when the action ends
      ensure: holding
      do: [release, restart_action]
    - on_failure: goto*              # the action's own failure (X.fail)
      do: [say_sorry, skip_action]

See docs/execution-rules.md for the whole syntax.
"""

from __future__ import annotations

from dataclasses import replace

import yaml

from pnpy.core.checks import closest
from pnpy.core.diagnostics import Location, PlanError
from pnpy.core.guards import TRUE, Guard
from pnpy.core.located_yaml import compose_located, node_location
from pnpy.exec_rules.er_format import parse_condition, parse_recovery
from pnpy.exec_rules.model import (
    ENDING_WORDS,
    ActionPattern,
    Ending,
    RecoveryAction,
    Rule,
    RuleSyntaxError,
    check_outcome,
    parse_ending_word,
    parse_recovery_action,
)

KIND_KEYS = {"during": "during", "before": "before", "after": "after", "on_failure": "failure"}
RULE_KEYS = (*KIND_KEYS, "if", "require", "ensure", "on", "do", "name")
FILE_KEYS = ("rules",)
_ENDING_KEYS = {"fail_plan": "fail_plan", "goal": "goal", "goto": "goto"}


def _where(node: yaml.Node, source: str) -> Location:
    """Where a YAML node starts, named `source` (rules inline in a plan carry the plan's name)."""
    at = node_location(node)
    return Location(source, at.line, at.column)


def _error(message: str, node: yaml.Node, source: str) -> PlanError:
    return PlanError(message, _where(node, source))


def _suggest(key: str, allowed: tuple[str, ...]) -> str:
    """`; did you mean 'x'?` for the closest allowed key, else the list of them."""
    close = closest(key, allowed)
    return f"; did you mean {close!r}?" if close is not None else f"; expected one of {', '.join(allowed)}"


def _scalar(node: yaml.Node, source: str, what: str) -> str:
    """The text of a non-empty scalar node (the text as written, never a YAML-typed value)."""
    if not isinstance(node, yaml.ScalarNode):
        raise _error(f"{what} must be a string", node, source)
    text = str(node.value).strip()
    if not text:
        raise _error(f"{what} is empty", node, source)
    return text


def _at(exc: RuleSyntaxError, node: yaml.Node, source: str, offset: int = 0) -> PlanError:
    """A RuleSyntaxError inside a scalar, located at its column when the scalar is plain."""
    loc = _where(node, source)
    col = loc.column
    if col is not None and isinstance(node, yaml.ScalarNode) and not node.style:  # plain: None (PyYAML) or "" (libyaml)
        col += offset + exc.column - 1
    return PlanError(exc.message, Location(source, loc.line, col))


def parse_rules_node(node: yaml.Node, source: str) -> list[Rule]:
    """The rules of a YAML sequence node (from `pnpy.core.located_yaml`)."""
    if isinstance(node, yaml.ScalarNode) and node.tag.endswith(":null"):
        return []
    if not isinstance(node, yaml.SequenceNode):
        raise _error("rules must be a list of rules (each a mapping such as {if: ..., during: ..., do: ...})", node, source)
    return [parse_rule_node(item, source) for item in node.value]


def parse_rules_yaml(data: bytes, source: str) -> list[Rule]:
    """A rules file: a mapping with a `rules:` list (a bare list is accepted too)."""
    root = compose_located(data, source)
    if root is None:
        return []
    if isinstance(root, yaml.SequenceNode):
        return parse_rules_node(root, source)
    if not isinstance(root, yaml.MappingNode):
        raise _error("a rules file is a mapping with a 'rules:' list", root, source)
    rules: list[Rule] = []
    for key_node, value in root.value:
        key = _scalar(key_node, source, "a key")
        if key not in FILE_KEYS:
            raise _error(f"unknown key {key!r} in a rules file{_suggest(key, FILE_KEYS)}", key_node, source)
        rules.extend(parse_rules_node(value, source))
    return rules


def parse_rule_node(node: yaml.Node, source: str) -> Rule:
    """One rule mapping."""
    if not isinstance(node, yaml.MappingNode):
        raise _error("a rule is a mapping such as {if: COND, during: ACTION, do: [...]}", node, source)
    fields: dict[str, tuple[yaml.Node, yaml.Node]] = {}
    for key_node, value in node.value:
        key = _scalar(key_node, source, "a key")
        if key not in RULE_KEYS:
            raise _error(f"unknown rule key {key!r}{_suggest(key, RULE_KEYS)}", key_node, source)
        if key in fields:
            raise _error(f"rule key {key!r} given twice", key_node, source)
        fields[key] = (key_node, value)
    kinds = [k for k in KIND_KEYS if k in fields]
    if len(kinds) != 1:
        found = " and ".join(kinds) if kinds else "none"
        raise _error(f"a rule needs exactly one of during, before, after, on_failure (found {found})", node, source)
    kind_key = kinds[0]
    kind = KIND_KEYS[kind_key]
    pattern_node = fields[kind_key][1]
    try:
        pattern = ActionPattern(_scalar(pattern_node, source, f"{kind_key}"))
    except RuleSyntaxError as exc:
        raise _error(exc.message, pattern_node, source) from None
    if "on" in fields:
        on_node = fields["on"][1]
        if _scalar(on_node, source, "on") != "failure" or kind != "during":
            raise _error("'on:' takes the value 'failure', with 'during:' (or write 'on_failure: ACTION')", on_node, source)
        kind = "failure"
    condition, negated = _condition(fields, kind, node, source)
    if "do" not in fields:
        raise _error("a rule needs 'do:' (the recovery, ending with an ending such as skip_action)", node, source)
    do_node = fields["do"][1]
    actions, ending = parse_recovery_node(do_node, source)
    name = _scalar(fields["name"][1], source, "name") if "name" in fields else None
    given = [fields[k][1] for k in ("if", "require", "ensure") if k in fields]
    return Rule(
        kind,
        pattern,
        condition,
        actions,
        ending,
        _where(node, source),
        negated,
        name,
        condition_location=_where(given[0], source) if given else None,
        ending_location=_where(_last(do_node), source),
    )


def _last(do_node: yaml.Node) -> yaml.Node:
    """The node of a `do:` that holds its ending (the last item of a list)."""
    if isinstance(do_node, yaml.SequenceNode) and do_node.value:
        items: list[yaml.Node] = do_node.value  # PyYAML's stubs leave a node's value untyped
        return items[-1]
    return do_node


def _condition(
    fields: dict[str, tuple[yaml.Node, yaml.Node]], kind: str, node: yaml.Node, source: str
) -> tuple[Guard, bool]:
    """(condition, negated) from `if` / `require` / `ensure`, checked against the rule kind."""
    allowed = {"during": ("if",), "failure": ("if",), "before": ("if", "require"), "after": ("if", "ensure")}[kind]
    given = [k for k in ("if", "require", "ensure") if k in fields]
    for key in given:
        if key not in allowed:
            raise _error(f"'{key}:' does not go with a {kind} rule (use {' or '.join(allowed)})", fields[key][0], source)
    if len(given) > 1:
        raise _error(f"give either {' or '.join(given)}, not both", fields[given[1]][0], source)
    if not given:
        if kind == "failure":
            return TRUE, False
        raise _error(f"a {kind} rule needs {' or '.join(repr(k + ':') for k in allowed)}", node, source)
    value = fields[given[0]][1]
    text = _scalar(value, source, given[0])
    try:
        return parse_condition(text, 1), given[0] != "if"
    except RuleSyntaxError as exc:
        raise _at(exc, value, source) from None


def parse_recovery_node(node: yaml.Node, source: str) -> tuple[tuple[RecoveryAction, ...], Ending]:
    """`do:` as a list of actions and an ending, or as `.er`-style text (`say_sorry; fail_plan`)."""
    if isinstance(node, yaml.ScalarNode):
        text = _scalar(node, source, "do")
        try:
            return parse_recovery(text, 1)
        except RuleSyntaxError as exc:
            raise _at(exc, node, source) from None
    if isinstance(node, yaml.MappingNode):
        return (), _ending_mapping(node, source)
    if not isinstance(node, yaml.SequenceNode) or not node.value:
        raise _error(f"'do:' must be a list of actions ending with one of {', '.join(ENDING_WORDS)}", node, source)
    *body, last = node.value
    actions: list[RecoveryAction] = []
    for item in body:
        text = _scalar(item, source, "a recovery action")
        try:
            if parse_ending_word(text) is not None:
                raise RuleSyntaxError(f"{text} ends a recovery: it must come last")
            actions.append(replace(parse_recovery_action(text), location=_where(item, source)))
        except RuleSyntaxError as exc:
            raise _error(exc.message, item, source) from None
    if isinstance(last, yaml.MappingNode):
        return tuple(actions), _ending_mapping(last, source)
    text = _scalar(last, source, "the ending")
    try:
        ending = parse_ending_word(text)
    except RuleSyntaxError as exc:
        raise _error(exc.message, last, source) from None
    if ending is None:
        raise _error(f"the recovery must end with one of {', '.join(ENDING_WORDS)}, not {text!r}", last, source)
    return tuple(actions), ending


def _ending_mapping(node: yaml.MappingNode, source: str) -> Ending:
    """`{fail_plan: stopped}`, `{goal: delivered}` or `{goto: label}`."""
    if len(node.value) != 1:
        raise _error("an ending mapping has one key: fail_plan, goal or goto", node, source)
    key_node, value = node.value[0]
    key = _scalar(key_node, source, "an ending")
    if key not in _ENDING_KEYS:
        raise _error(f"unknown ending {key!r}{_suggest(key, tuple(_ENDING_KEYS))}", key_node, source)
    arg = _scalar(value, source, f"{key}")
    try:
        if key == "goto":
            return Ending("goto", _label(arg))
        return Ending(key, check_outcome(key, arg))
    except RuleSyntaxError as exc:
        raise _error(exc.message, value, source) from None


def _label(text: str) -> str:
    ending = parse_ending_word(f"GOTO_{text.removeprefix('LABEL_')}")
    assert ending is not None and ending.arg is not None
    return ending.arg
