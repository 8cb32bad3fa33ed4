"""The step compiler: each construct of a `steps:` list becomes a piece of Petri net.

Every construct is compiled from an *entry* place (where its token arrives) and returns its
*exit* place (where the flow goes on), or None when the flow never goes on (`goto`, `goal`,
`fail`, `loop`, or branches that all end that way). The pieces (see docs/plan-language.md):

- sequence: each step's exit is the next step's entry;
- `if`/`cases`: one guarded transition per branch from the entry, first match wins (the
  guards are made exclusive), the branches meet again at one exit;
- `loop`: the body's exit is joined back into its entry; `while`: `[g]` into the body, whose
  exit returns to the head, `[not g]` out;
- `parallel`: a `fork` transition marks every branch, a `join` transition waits for all;
- `label`: the entry place gets the label as its text; `goto`: the entry is joined into the
  labelled place (resolved at the end, so labels may come later);
- `goal`/`fail`: the entry is joined into the (shared) outcome place `NAME goal`/`NAME fail`.

Actions, sensing, sub-plans and waits are in `actions.py`, choice points in `choices.py`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from pnpy.core.builtin_conditions import parse_builtin
from pnpy.core.diagnostics import Location, PlanError
from pnpy.core.guards import (
    Guard,
    GuardSyntaxError,
    Not,
    all_of,
    internal_condition,
    parse_guard,
)
from pnpy.formats.yamlplan.actions import action_step, plain_action, sense_step, subplan_step, wait_step
from pnpy.formats.yamlplan.choices import ChoiceRecord, choice_step
from pnpy.formats.yamlplan.draft_net import IRNet
from pnpy.formats.yamlplan.nodes import (
    Map,
    did_you_mean,
    fail,
    is_null,
    loc,
    mapping,
    sequence,
    text,
)
from pnpy.formats.yamlplan.step_records import Branch, Exit, Vocabulary
from pnpy.formats.yamlplan.syntax import (
    CASE_KEYS,
    ELSE_KEYS,
    STEP_KEYS,
    is_name,
)


@dataclass
class Compiler:
    """The state of compiling one plan: the net so far and the names defined in it."""

    plan_file: str
    base: Path
    on_disk: bool
    vocabulary: Vocabulary = field(default_factory=Vocabulary)
    net: IRNet = field(default_factory=IRNet)
    labels: dict[str, tuple[int, yaml.Node]] = field(default_factory=dict)
    raw_places: dict[str, int] = field(default_factory=dict)
    gotos: list[tuple[int, str, yaml.Node]] = field(default_factory=list)
    outcome_places: dict[tuple[str, str | None], int] = field(default_factory=dict)
    once_places: dict[str, tuple[int, int]] = field(default_factory=dict)
    choices: list[ChoiceRecord] = field(default_factory=list)
    subplan_files: dict[str, str] = field(default_factory=dict)
    init: int | None = None

    # -- sequences and dispatch ----------------------------------------------------------

    def steps(self, node: yaml.Node, entry: int | None, what: str = "steps") -> int | None:
        """Compile a list of steps from `entry`; returns the exit (None: never continues)."""
        current = entry
        for item in sequence(node, what):
            current = self.step(item, current)
        return current

    def step(self, node: yaml.Node, entry: int | None) -> int | None:
        """One step from `entry` (None after a step that never continues: only a label may
        follow, as the place a goto can reach)."""
        m = None if isinstance(node, yaml.ScalarNode) and not is_null(node) else mapping(node, "a step")
        head = _head(m) if m is not None else None
        if m is not None and head == "label":
            return self._label(m, entry)
        if entry is None:
            raise fail(
                "this step can never run: the step before it never continues"
                " (goto, goal, fail or loop); put a `label:` here if a goto should reach it",
                node,
            )
        if m is None or head is None:
            word = text(node, "a step")
            if word in ("goal", "fail"):
                self.outcome(word, None, node, entry)
                return None
            return plain_action(self, word, node, entry)
        external = _EXTERNAL.get(head)
        if external is not None:
            return external(self, m, entry)
        handler: Callable[[Map, int], int | None] = getattr(self, f"_{head}")
        return handler(m, entry)

    # -- flow constructs -----------------------------------------------------------------

    def _if(self, m: Map, entry: int) -> int | None:
        """`if`/`then`/`else` and `cases`: guarded transitions with no calls."""
        return self.branch_out(entry, self.branches(m), (), loc(m.node))

    _cases = _if

    def branches(self, m: Map) -> list[Branch]:
        """The branches of `if/then/else` or `cases`, with first-match guards and an `else`
        (given or empty) taken when no other guard holds."""
        found: list[tuple[Guard, yaml.Node, Location]] = []
        other: yaml.Node | None = None
        else_at = loc(m.node)
        if "cases" in m:
            if "if" in m:
                raise fail("use either `if:`/`then:`/`else:` or `cases:`, not both", m.key_node("cases"))
            entries = sequence(m["cases"], "`cases:`")
            if not entries:
                raise fail("`cases:` lists no case", m["cases"])
            for i, item in enumerate(entries):
                case = mapping(item, "a case")
                if "else" in case:
                    case.check_keys(ELSE_KEYS, "an `else` case")
                    if i != len(entries) - 1:
                        raise fail("the `else` case must be the last one", item)
                    other, else_at = case.get("else"), loc(item)
                    continue
                case.check_keys(CASE_KEYS, "a case")
                found.append((self.guard(case.require("if", "a case")), case.require("then", "a case"), loc(item)))
        else:
            if "if" not in m:
                raise fail("this step needs `if:` (with `then:`) or `cases:`", m.node)
            if "then" not in m:
                raise fail("`if:` needs `then:`", m.key_node("if"))
            found.append((self.guard(m["if"]), m["then"], loc(m.key_node("if"))))
            if "else" in m:
                other, else_at = m.get("else"), loc(m.key_node("else"))
        out: list[Branch] = []
        earlier: list[Guard] = []
        for guard, steps, where in found:
            out.append(Branch(all_of([guard] + [Not(g) for g in earlier]), steps, where))
            earlier.append(guard)
        out.append(Branch(all_of(Not(g) for g in earlier), other, else_at))
        return out

    def branch_out(self, source: int, branches: list[Branch], calls: tuple[str, ...], where: Location) -> int | None:
        """One transition per branch from `source` (making `calls`), then the branch steps."""
        exit = Exit(self.net, where)
        for b in branches:
            if b.steps is None or (isinstance(b.steps, yaml.SequenceNode) and not b.steps.value):
                self.net.transition(b.location, (source,), (exit.target(),), b.guard, calls)
                continue
            start = self.net.place("", b.location)
            self.net.transition(b.location, (source,), (start,), b.guard, calls)
            exit.add(self.steps(b.steps, start))
        return exit.place

    def _loop(self, m: Map, entry: int) -> int | None:
        body = m["loop"]
        if not sequence(body, "`loop:`"):
            raise fail("`loop:` needs at least one step", body)
        back = self.steps(body, entry, "`loop:`")
        if back is not None:
            self.net.join(back, entry, loc(m.node))
        return None

    def _while(self, m: Map, entry: int) -> int | None:
        guard = self.guard(m["while"])
        body = m.require("do", "`while:`")
        where = loc(m.node)
        start = self.net.place("", where)
        self.net.transition(where, (entry,), (start,), guard)
        back = self.steps(body, start, "`do:`")
        if back is not None:
            self.net.join(back, entry, where)
        out = self.net.place("", where)
        self.net.transition(where, (entry,), (out,), Not(guard))
        return out

    def _parallel(self, m: Map, entry: int) -> int | None:
        node = m["parallel"]
        items = sequence(node, "`parallel:`")
        if len(items) < 2:
            raise fail("`parallel:` needs at least two branches", node)
        where = loc(m.node)
        starts = [self.net.place("", loc(item)) for item in items]
        self.net.transition(where, (entry,), tuple(starts), names=("fork",))
        ends: list[tuple[int | None, yaml.Node]] = []
        for item, start in zip(items, starts):
            body = item
            if isinstance(item, yaml.MappingNode):
                branch = mapping(item, "a parallel branch")
                branch.check_keys(("do",), "a parallel branch")
                body = branch.require("do", "a parallel branch")
            ends.append((self.steps(body, start, "a parallel branch"), item))
        if all(p is None for p, _ in ends):
            return None
        for p, item in ends:
            if p is None:
                raise fail(
                    "this parallel branch never reaches the join (it ends with goto, goal, fail or"
                    " loop) while others do, so the join could never fire",
                    item,
                )
        out = self.net.place("", where)
        self.net.transition(where, tuple(p for p, _ in ends if p is not None), (out,), names=("join",))
        return out

    def _do(self, m: Map, entry: int) -> int | None:
        return self.steps(m["do"], entry, "`do:`")

    # -- labels, jumps and outcomes ------------------------------------------------------

    def _label(self, m: Map, entry: int | None) -> int:
        node = m["label"]
        name = self.name(node, "a label")
        if name in self.labels:
            first = loc(self.labels[name][1])
            raise fail(f"label {name!r} is defined twice (first at line {first.line})", node)
        for choice in self.choices:
            if choice.name == name:
                raise fail(f"{name!r} is already a choice point (line {choice.location.line})", node)
        where = loc(node)
        if entry is None:
            place = self.net.place(name, where)
        elif self.net.get(entry).fixed:
            place = self.net.place(name, where)
            self.net.join(entry, place, where)
        else:
            place = self.net.find(entry)
            self.net.places[place].label = name
            self.net.places[place].location = where
        self.labels[name] = (place, node)
        return place

    def _goto(self, m: Map, entry: int) -> None:
        node = m["goto"]
        self.gotos.append((entry, text(node, "`goto:`"), node))

    def _goal(self, m: Map, entry: int) -> None:
        self.outcome("goal", m["goal"], m.node, entry)

    def _fail(self, m: Map, entry: int) -> None:
        self.outcome("fail", m["fail"], m.node, entry)

    def outcome(self, kind: str, name_node: yaml.Node | None, node: yaml.Node, entry: int) -> None:
        """Join `entry` into the place of outcome `kind` (`goal`/`fail`), named or plain."""
        name = None if name_node is None or is_null(name_node) else self.name(name_node, f"a {kind} outcome")
        declared = self.vocabulary.outcomes
        if name is not None and declared is not None and name not in declared.get(kind, []):
            known = declared.get(kind, [])
            raise fail(
                f"{kind} outcome {name!r} is not declared in `outcomes: {{{kind}: [...]}}`{did_you_mean(name, known)}",
                name_node or node,
            )
        self.net.join(entry, self.outcome_place(kind, name, loc(node)), loc(node))

    def outcome_place(self, kind: str, name: str | None, where: Location) -> int:
        """The one place of an outcome (`ended goal`, `stopped fail`, or plain `goal`)."""
        key = (kind, name)
        if key not in self.outcome_places:
            label = kind if name is None else f"{name} {kind}"
            self.outcome_places[key] = self.net.place(label, where)
        return self.outcome_places[key]

    def resolve_gotos(self) -> None:
        """Join every `goto` into its target: a label, a raw place id, or `init`."""
        for entry, name, node in self.gotos:
            target = self.target(name, node)
            self.net.join(entry, target, loc(node))

    def target(self, name: str, node: yaml.Node) -> int:
        """The place a name refers to, or a located error with the closest name."""
        found = self.find_target(name)
        if found is not None:
            return found
        known = list(self.labels) + [ch.name for ch in self.choices] + list(self.raw_places)
        known += ["init"] if self.init is not None else []
        raise fail(f"no label {name!r}{did_you_mean(name, known)}", node)

    def find_target(self, name: str) -> int | None:
        """A label, a choice point (its place), a raw place id, or `init`."""
        if name in self.labels:
            return self.labels[name][0]
        for choice in self.choices:
            if choice.name == name:
                return choice.place
        if name in self.raw_places:
            return self.raw_places[name]
        if name == "init":
            return self.init
        return None

    # -- names and guards ----------------------------------------------------------------

    def name(self, node: yaml.Node, what: str) -> str:
        word = text(node, what)
        if not is_name(word):
            raise fail(
                f"{what} must be a word (letters, digits, _ and -; not goal, fail or init), got {word!r}",
                node,
            )
        return word

    def guard(self, node: yaml.Node) -> Guard:
        """A guard written in the plan, parsed, and checked against `conditions:`."""
        source = text(node, "a guard")
        try:
            guard = parse_guard(source)
        except GuardSyntaxError as exc:
            where = loc(node)
            shift = 1 if getattr(node, "style", None) in ("'", '"') else 0
            column = (where.column or 1) + shift + exc.column - 1 if "\n" not in source else where.column
            message = f"guard {source!r} does not parse: {exc.message}"
            raise PlanError(message, Location(where.file, where.line, column)) from None
        declared = self.vocabulary.conditions
        if declared is not None:
            for atom in sorted(guard.atoms()):
                if internal_condition(atom) or atom in declared or parse_builtin(atom) is not None:
                    continue
                raise fail(f"unknown condition {atom!r}{did_you_mean(atom, declared)} (see `conditions:`)", node)
        return guard


_EXTERNAL: dict[str, Callable[[Compiler, Map, int], int | None]] = {
    "action": action_step,
    "sense": sense_step,
    "subplan": subplan_step,
    "wait": wait_step,
    "choice": choice_step,
}
"""Constructs compiled outside this module (their own modules, one job each)."""


def _head(m: Map) -> str:
    """A step's construct key; every other key must belong to that construct."""
    head = next((h for h in STEP_KEYS if h in m), None)
    if head is None:
        first = m.keys()[0] if m.keys() else ""
        raise fail(
            f"unknown step {first!r}{did_you_mean(first, STEP_KEYS)}; a step is one of: {', '.join(STEP_KEYS)}",
            m.key_node(first) if first else m.node,
        )
    allowed = STEP_KEYS[head]
    for key in m.keys():
        if key in allowed:
            continue
        if key in STEP_KEYS:
            raise fail(f"one step, one construct: this step has both `{head}:` and `{key}:`", m.key_node(key))
        raise fail(f"unknown key {key!r} in this `{head}` step{did_you_mean(key, allowed)}", m.key_node(key))
    return head
