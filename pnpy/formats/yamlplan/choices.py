"""Choice points: named places where the plan leaves the next move to the choice policy.

A `choice:` step's entry is the *choice place*; each option gets one *option transition*
from it (with no guard unless the option has `when:`), so the options conflict on that place and the executor asks its
choice policy (docs/semantics.md §2.1). When an option starts with a transition of its own (an
action's start, a fork), that transition *is* the option transition: choosing an option and
starting its first action happen in one step, as in the paper's Table I.

- `when: GUARD`: the option transition gets the guard, so the option is a candidate only
  while it holds (the policy, static or learned, chooses among the options offered now; when
  none is, the choice waits, as any guarded transition does).
- `once: true`: the option transition also consumes `<option>_available` (marked 1) and
  marks `<option>_done` (the "visited" state feature). Both places are per option *name*,
  plan-wide, so an option offered by several choice points is used up at all of them.
- `default:` is the static policy: an option, or a rule `{if: c, then: a, else: b}` /
  `{cases: [...]}`. The unconditional default (the option, or the rule's `else`) gets the
  first option transition, so document order is the default; the rule goes in the spec.
- `otherwise: STEPS` fires only when every `once` option of the choice is used up (inhibitor
  arcs from their `_available` places), so such a choice never blocks silently.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import yaml

from pnpy.core.diagnostics import Location
from pnpy.core.guards import Guard
from pnpy.formats.yamlplan.actions import plain_action
from pnpy.formats.yamlplan.nodes import (
    Map,
    boolean,
    did_you_mean,
    fail,
    is_null,
    loc,
    mapping,
    sequence,
    text,
)
from pnpy.formats.yamlplan.step_records import Exit
from pnpy.formats.yamlplan.syntax import (
    CALL_WORDS,
    CASE_KEYS,
    DEFAULT_KEYS,
    ELSE_KEYS,
    OPTION_KEYS,
    is_name,
)

if TYPE_CHECKING:
    from pnpy.formats.yamlplan.compiler import Compiler


@dataclass
class Option:
    name: str
    steps: yaml.Node | None
    """None: the option runs the action of the same name."""
    once: bool
    node: yaml.Node
    when: Guard | None = None
    """`when:`: the option is offered only while this guard holds (None: always)."""


@dataclass
class ChoiceRecord:
    """A compiled choice point, by net handles (turned into a ChoicePointSpec after emission)."""

    name: str
    location: Location
    place: int
    options: dict[str, int] = field(default_factory=dict)
    default: str | None = None
    rule: list[tuple[Guard, str]] = field(default_factory=list)
    once: dict[str, tuple[int, int]] = field(default_factory=dict)
    otherwise: bool = False
    actions: dict[str, str | None] = field(default_factory=dict)


def choice_step(c: Compiler, m: Map, entry: int) -> int | None:
    name_node = m["choice"]
    name = c.name(name_node, "a choice point name")
    for other in c.choices:
        if other.name == name:
            raise fail(f"choice point {name!r} is defined twice (first at line {other.location.line})", name_node)
    if name in c.labels:
        raise fail(
            f"{name!r} is already a label (line {loc(c.labels[name][1]).line}); name the choice point otherwise",
            name_node,
        )
    choice_place = c.net.get(entry)
    if not choice_place.fixed:
        choice_place.label = name
    options = _options(c, m.require("options", "a choice point"))
    rule, default = _default(c, m.get("default"), options)
    record = ChoiceRecord(name, loc(m.node), entry, default=default or next(iter(options)), rule=rule)
    c.choices.append(record)
    order = ([options[default]] if default else []) + [o for n, o in options.items() if n != default]
    exit = Exit(c.net, loc(m.node))
    for option in order:
        start = c.net.place("", loc(option.node))
        end: int | None
        if option.steps is None:
            end = plain_action(c, option.name, option.node, start)
        else:
            end = c.steps(option.steps, start, f"option {option.name!r}")
        t = _option_transition(c, entry, start, option.name, loc(option.node))
        if option.when is not None:
            c.net.transitions[t].guard = option.when
        record.options[option.name] = t
        record.actions[option.name] = _started(c, t)
        if option.once:
            available, done = _once_places(c, option.name, loc(option.node))
            c.net.arc_in(available, t)
            c.net.arc_out(t, done)
            record.once[option.name] = (available, done)
        exit.add(end)
    otherwise = m.get("otherwise")
    if otherwise is not None:
        if not record.once:
            raise fail(
                "`otherwise:` runs when every `once` option is used up, but no option has `once: true`",
                m.key_node("otherwise"),
            )
        if "otherwise" in options:
            raise fail(
                "an option is named 'otherwise', which is the name of the `otherwise:` way out", m.key_node("otherwise")
            )
        start = c.net.place("", loc(otherwise))
        end = c.steps(otherwise, start, "`otherwise:`")  # the options' `end` is int | None too
        t = _option_transition(c, entry, start, "otherwise", loc(otherwise))
        for available, _ in record.once.values():
            c.net.inhibit(available, t)
        record.options["otherwise"] = t
        record.actions["otherwise"] = _started(c, t)
        record.otherwise = True
        exit.add(end)
    return exit.place


def _options(c: Compiler, node: yaml.Node) -> dict[str, Option]:
    items = sequence(node, "`options:`")
    if not items:
        raise fail("a choice point needs at least one option", node)
    found: dict[str, Option] = {}
    for item in items:
        if isinstance(item, yaml.ScalarNode):
            option = Option(text(item, "an option"), None, False, item)
        else:
            entry = mapping(item, "an option")
            entry.check_keys(OPTION_KEYS, "an option")
            name_node = entry.require("option", "an option")
            once = entry.get("once")
            when = entry.get("when")
            option = Option(
                text(name_node, "an option name"),
                entry.get("do"),
                boolean(once, "`once:`") if once is not None else False,
                item,
                c.guard(when) if when is not None else None,
            )
        if not is_name(option.name) or option.name in CALL_WORDS:
            raise fail(
                f"option name {option.name!r} must be a word (letters, digits, _ -), and not goal,"
                " fail, init or a call word (start, end, fail...)",
                item,
            )
        if option.name in found:
            first = loc(found[option.name].node)
            raise fail(f"option {option.name!r} is listed twice (first at line {first.line})", item)
        found[option.name] = option
    return found


def _default(
    c: Compiler, node: yaml.Node | None, options: dict[str, Option]
) -> tuple[list[tuple[Guard, str]], str | None]:
    """The default rule (guard -> option, first match wins) and the unconditional default."""
    if node is None or is_null(node):
        return [], None
    if isinstance(node, yaml.ScalarNode):
        return [], _option_name(node, options)
    m = mapping(node, "`default:`")
    m.check_keys(DEFAULT_KEYS, "`default:`")
    rule: list[tuple[Guard, str]] = []
    other: str | None = None
    if "cases" in m:
        if "if" in m:
            raise fail("use either `if:`/`then:`/`else:` or `cases:`, not both", m.key_node("cases"))
        entries = sequence(m["cases"], "`cases:`")
        for i, item in enumerate(entries):
            case = mapping(item, "a default case")
            if "else" in case:
                case.check_keys(ELSE_KEYS, "an `else` case")
                if i != len(entries) - 1:
                    raise fail("the `else` case must be the last one", item)
                other = _option_name(case["else"], options)
                continue
            case.check_keys(CASE_KEYS, "a default case")
            rule.append((c.guard(case.require("if", "a case")), _option_name(case.require("then", "a case"), options)))
    else:
        if "if" not in m or "then" not in m:
            raise fail(
                "a conditional default is `{if: CONDITION, then: OPTION, else: OPTION}` or `{cases: [...]}`", node
            )
        rule.append((c.guard(m["if"]), _option_name(m["then"], options)))
        if "else" in m:
            other = _option_name(m["else"], options)
    return rule, other


def _option_name(node: yaml.Node, options: dict[str, Option]) -> str:
    name = text(node, "an option name")
    if name not in options:
        raise fail(f"no option {name!r} in this choice point{did_you_mean(name, options)}", node)
    return name


def _option_transition(c: Compiler, choice: int, start: int, name: str, where: Location) -> int:
    """The transition that takes an option: the option's own first transition when it has
    exactly one and nothing else leads into its start, else a new one named after it."""
    net = c.net
    out = net.outgoing(start)
    if (
        not net.get(start).fixed
        and not net.incoming(start)
        and len(out) == 1
        and net.inputs(out[0]) == [net.find(start)]
        and net.transitions[out[0]].guard is None
        and net.find(start) != net.find(choice)
    ):
        net.join(start, choice, where)
        return out[0]
    return net.transition(where, (choice,), (start,), names=(name,))


def _started(c: Compiler, t: int) -> str | None:
    """The executable an option transition starts, if any (the paper's action ids)."""
    for call in c.net.transitions[t].calls:
        head, _, kind = call.rpartition(".")
        if kind == "start":
            return head
    return None


def _once_places(c: Compiler, option: str, where: Location) -> tuple[int, int]:
    if option not in c.once_places:
        available = c.net.place(f"{option}_available", where, marking=1)
        done = c.net.place(f"{option}_done", where)
        c.once_places[option] = (available, done)
    return c.once_places[option]
