"""PNPgen text plans (`.plan`) compiled to PNP nets the way PNPgen builds them.

`a; b` a sequence, `a|30` a timed action, `< c1 ? p1 : c2 ? p2 >` a conditional, `{p} || {q}`
parallel branches, `LABEL_x` / `GOTO_x` jumps, and `! *if* c *do* r1; ENDING !` inline rules on
the previous action. The first place is `init` (one token); the place where the plan ends is
the goal. The rules in `X.er` / `X.rules.yaml` beside `X.plan` are woven in afterwards (inline
rules first). The syntax lives in `textsyntax`, the net patterns in `netparts`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pnpy.core.diagnostics import Location, PlanError
from pnpy.core.plan import Plan, PlanBuilder
from pnpy.exec_rules.files import decode_text, parse_rules_file, sidecar_rule_files
from pnpy.exec_rules.model import Rule
from pnpy.exec_rules.netparts import add_action, add_timed_action
from pnpy.exec_rules.weave import weave, weave_at
from pnpy.formats.pnml import plan_name_from_path
from pnpy.formats.textsyntax import Action, Cond, Goto, InlineRule, Label, Node, Par, Seq, parse_text_plan


@dataclass
class _Place:
    """A draft place; `auto` while it still has its generated name."""

    id: str
    label: str
    initial: int
    location: Location
    auto: bool
    outcome: str | None = None


class Draft:
    """A `NetSink` whose place labels can still change (labels, the goal), emitted once."""

    def __init__(self) -> None:
        self.places: list[_Place] = []
        self.transitions: list[tuple[str, str, Location]] = []
        self.arcs: list[tuple[str, str, int, Location]] = []
        self._by_id: dict[str, _Place] = {}
        self._n = 0

    def _next(self) -> int:
        n = self._n
        self._n += 1
        return n

    def place(self, label: str | None, location: Location, prefix: str = "X", initial: int = 0) -> str:
        """A new place `n<k>`; label None = the generated name `<prefix><k>`, as PNPgen."""
        n = self._next()
        pid = f"n{n}"
        place = _Place(pid, label if label is not None else f"{prefix}{n}", initial, location, label is None)
        self.places.append(place)
        self._by_id[pid] = place
        return pid

    def transition(self, label: str, location: Location) -> str:
        """A new transition `n<k>`."""
        tid = f"n{self._next()}"
        self.transitions.append((tid, label, location))
        return tid

    def arc(self, source: str, target: str, location: Location, weight: int = 1) -> None:
        """An arc between two draft nodes."""
        self.arcs.append((source, target, weight, location))

    def add_name(self, pid: str, name: str, outcome: str | None = None) -> None:
        """Give a place a name (a label, `goal`): it replaces a generated name."""
        place = self._by_id[pid]
        place.label = name if place.auto else f"{place.label} {name}"
        place.auto = False
        if outcome is not None and place.label != name:
            place.outcome = outcome

    def emit(self, builder: PlanBuilder) -> None:
        """Write the draft into a builder, in creation order (the document order)."""
        for p in self.places:
            builder.add_place(p.id, p.label, p.initial, p.location, outcome=p.outcome)
        for tid, label, loc in self.transitions:
            builder.add_transition(tid, label, loc)
        for src, dst, w, loc in self.arcs:
            builder.add_arc(src, dst, w, loc)


class _Compiler:
    """Walks the syntax tree, threading the current place (None after a GOTO)."""

    def __init__(self, draft: Draft) -> None:
        self.draft = draft
        self.labels: dict[str, tuple[str, Location]] = {}
        self.gotos: list[tuple[str, str, Location]] = []
        self.last_action: str | None = None
        self.inline: list[tuple[Rule, str]] = []

    def node(self, node: Node, cur: str | None) -> str | None:
        """Compile one node from place `cur`; returns the place after it (None: no way on)."""
        if isinstance(node, Seq):
            for item in node.items:
                cur = self.node(item, cur)
            return cur
        if isinstance(node, InlineRule):
            if self.last_action is None:
                raise PlanError("an inline rule applies to the previous action, and there is none", node.location)
            self.inline.append((node.rule, self.last_action))
            return cur
        if isinstance(node, Label):
            return self.label(node, cur)
        if cur is None:
            raise PlanError("unreachable: nothing leads here after the GOTO (add a LABEL_ first)", node.location)
        if isinstance(node, Goto):
            t = self.draft.transition("", node.location)
            self.draft.arc(cur, t, node.location)
            self.gotos.append((t, node.name, node.location))
            return None
        if isinstance(node, Action):
            return self.action(node, cur)
        if isinstance(node, Par):
            return self.parallel(node, cur)
        assert isinstance(node, Cond)
        return self.conditional(node, cur)

    def action(self, node: Action, cur: str) -> str:
        """An action or timed action; remembered for the inline rules after it."""
        if node.seconds is not None:
            parts = add_timed_action(self.draft, node.name, node.seconds, cur, node.location)
        else:
            parts = add_action(self.draft, node.name, cur, node.location)
        self.last_action = parts.exec_place
        return parts.end_place

    def parallel(self, node: Par, cur: str) -> str:
        """Fork, one start place per branch, join (PNPgen's order: fork, join, its place, branches)."""
        d, loc = self.draft, node.location
        fork = d.transition("[]", loc)
        d.arc(cur, fork, loc)
        join = d.transition("[]", loc)
        out = d.place(None, loc)
        d.arc(join, out, loc)
        for branch in node.branches:
            start = d.place(None, loc, prefix="P")
            d.arc(fork, start, loc)
            end = self.node(branch, start)
            if end is None:
                raise PlanError("a branch of '||' cannot end with a GOTO", _location(branch, loc))
            d.arc(end, join, loc)
        return out

    def conditional(self, node: Cond, cur: str) -> str | None:
        """Guarded transitions into each branch, then every live branch end into one merge place."""
        d = self.draft
        starts = []
        for branch in node.branches:
            t = d.transition(f"[{branch.guard}]", branch.location)
            d.arc(cur, t, branch.location)
            s = d.place(None, branch.location, prefix="S")
            d.arc(t, s, branch.location)
            starts.append(s)
        ends = [self.node(branch.body, s) for branch, s in zip(node.branches, starts)]
        live = [e for e in ends if e is not None]
        if not live:
            return None
        merge = d.place(None, node.location)
        for end in live:
            t = d.transition("", node.location)
            d.arc(end, t, node.location)
            d.arc(t, merge, node.location)
        return merge

    def label(self, node: Label, cur: str | None) -> str:
        """Name the current place (a fresh one after a GOTO) `LABEL_x`."""
        if node.name in self.labels:
            first = self.labels[node.name][1]
            raise PlanError(f"LABEL_{node.name} is already defined at {first}", node.location)
        if cur is None:
            cur = self.draft.place(f"LABEL_{node.name}", node.location)
        else:
            self.draft.add_name(cur, f"LABEL_{node.name}")
        self.labels[node.name] = (cur, node.location)
        return cur

    def resolve_gotos(self) -> None:
        """Point every GOTO transition at its label (labels may come after the GOTO)."""
        for t, name, loc in self.gotos:
            if name not in self.labels:
                raise PlanError(f"GOTO_{name}: the plan has no LABEL_{name}", loc)
            self.draft.arc(t, self.labels[name][0], loc)


def _location(node: Node, default: Location) -> Location:
    """Where a node was written."""
    return getattr(node, "location", default)


def compile_text_plan(text: str, source: str) -> tuple[Draft, list[tuple[Rule, str]]]:
    """The draft net of a text plan, and its inline rules with the exec place each guards."""
    tree = parse_text_plan(text, source)
    draft = Draft()
    init = draft.place("init", Location(source, 1, 1), initial=1)
    compiler = _Compiler(draft)
    end = compiler.node(tree, init)
    if compiler.last_action is None:
        raise PlanError("the plan has no action", Location(source, 1, 1))
    compiler.resolve_gotos()
    if end is not None:
        draft.add_name(end, "goal", outcome="goal")
    return draft, compiler.inline


def read_text_plan(data: bytes, source: str, *, sidecar: bool = True, rules: list[Rule] | None = None) -> Plan:
    """Read a `.plan` file's bytes into a Plan; `source` is its path as shown in messages.

    With `sidecar`, the rule files beside it (`X.er`, `X.rules.yaml`) are woven in, after its
    inline rules; `rules` are woven in last.
    """
    text = decode_text(data, source)
    draft, inline = compile_text_plan(text, source)
    builder = PlanBuilder(plan_name_from_path(source), source)
    draft.emit(builder)
    for rule, place in inline:
        weave_at(builder, rule, place)
    file_rules: list[Rule] = []
    if sidecar:
        for path in sidecar_rule_files(Path(source)):
            file_rules.extend(parse_rules_file(path))
    file_rules.extend(rules or [])
    weave(builder, file_rules)
    return builder.build()
