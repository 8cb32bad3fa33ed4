"""The plan model: a Petri net whose labels have been read into actions, calls, guards,
goal and fail places, plus the sub-plans it refers to.

Every loader (PNML, YAML, PNPgen text plans) feeds a `PlanBuilder` with located places,
transitions and arcs; `PlanBuilder.build()` applies PNP's label rules once (implicit calls,
default guards, guard parsing) so the executor and the analyses never look at label text.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeVar

from pnpy.core.diagnostics import Diagnostic, Location, PlanError
from pnpy.core.guards import Guard, GuardSyntaxError, internal_condition, parse_guard
from pnpy.core.labels import (
    Call,
    LabelError,
    PlaceLabel,
    TransitionLabel,
    looks_like_call,
    parse_place_label,
    parse_transition_label,
)
from pnpy.core.plan_meta import ChoiceMeta, PlanMeta
from pnpy.petri.net import NetError, PetriNet

T = TypeVar("T")
_MISSING = object()


@dataclass(frozen=True)
class ResolvedCall:
    """A call bound to the action places it applies to."""

    kind: str
    action: str
    places: tuple[int, ...]
    explicit: bool

    def __str__(self) -> str:
        return f"{self.action}.{self.kind}"


@dataclass
class PlanPlace:
    index: int
    id: str
    label: PlaceLabel
    location: Location
    outcome: str | None = None
    """For goal and fail places: the outcome a run reports (`goal`/`fail` unless named)."""
    position: tuple[float, float] | None = None
    params: dict[str, Any] = field(default_factory=dict)
    """Named parameters of the action in this place (YAML plans); PNML plans have none."""

    @property
    def action(self) -> str | None:
        return self.label.action

    @property
    def name(self) -> str:
        return self.label.text


@dataclass
class PlanTransition:
    index: int
    id: str
    label: TransitionLabel
    location: Location
    guard: Guard
    guard_text: str | None
    default_guard: bool
    calls: tuple[ResolvedCall, ...]
    internal: dict[str, tuple[str, tuple[int, ...]]] = field(default_factory=dict)
    """Internal atoms of the guard: atom -> (condition, action places it reads first)."""
    position: tuple[float, float] | None = None

    @property
    def name(self) -> str:
        return self.label.text


@dataclass
class ChoicePointSpec:
    """A named choice point declared by a plan: its options map to transitions."""

    name: str
    options: dict[str, tuple[int, ...]]
    default: str | None = None
    location: Location | None = None
    meta: ChoiceMeta = field(default_factory=ChoiceMeta)


@dataclass
class Plan:
    """A loaded plan, ready to execute, analyse, render or write back."""

    name: str
    source: str
    net: PetriNet
    places: list[PlanPlace]
    transitions: list[PlanTransition]
    subplans: dict[str, Plan] = field(default_factory=dict)
    warnings: list[Diagnostic] = field(default_factory=list)
    comments: list[tuple[str, tuple[float, float] | None]] = field(default_factory=list)
    choice_points: list[ChoicePointSpec] = field(default_factory=list)
    meta: PlanMeta = field(default_factory=PlanMeta)

    def __post_init__(self) -> None:
        self.action_places: dict[int, str] = {p.index: p.action for p in self.places if p.action}
        self.goal_places: list[tuple[int, int]] = [(p.index, p.label.goal) for p in self.places if p.label.goal]
        self.fail_places: list[tuple[int, int]] = [(p.index, p.label.fail) for p in self.places if p.label.fail]
        self._derived: dict[str, Any] = {}

    def derived(self, key: str, make: Callable[[Plan], T]) -> T:
        """``make(self)``, computed once per plan and kept under ``key``: the facts every run
        of the plan reads (the executor's tables, whether a guard reads the clock), not
        recomputed for each of a study's thousands of runs. A loaded plan does not change."""
        found = self._derived.get(key, _MISSING)
        if found is _MISSING:
            found = self._derived[key] = make(self)
        return found  # type: ignore[no-any-return]

    @property
    def actions(self) -> list[str]:
        """Executable names in document order, without repeats."""
        return list(dict.fromkeys(self.action_places.values()))

    def place_named(self, name: str) -> PlanPlace:
        for p in self.places:
            if p.name == name or p.id == name:
                return p
        raise KeyError(name)

    def external_atoms(self) -> set[str]:
        """Atoms of guards that come from outside (conditions the world must provide)."""
        atoms: set[str] = set()
        for t in self.transitions:
            atoms.update(a for a in t.guard.atoms() if a not in t.internal)
        return atoms


class PlanBuilder:
    """Collects located nodes and arcs from a loader, then builds a `Plan`."""

    def __init__(self, name: str, source: str, strict_calls: bool = True, any_names: bool = False) -> None:
        self.name = name
        self.source = source
        self.net = PetriNet(name)
        self._places: list[tuple[str, str, Location, str | None, tuple[float, float] | None]] = []
        """(id, label, location, outcome, position) per place, in index order."""
        self._transitions: list[tuple[str, str, Location, tuple[float, float] | None]] = []
        """(id, label, location, position) per transition, in index order."""
        self._arc_keys: dict[tuple[str, str], int] = {}
        self._params: dict[int, dict[str, Any]] = {}
        self.warnings: list[Diagnostic] = []
        self.comments: list[tuple[str, tuple[float, float] | None]] = []
        self.choice_points: list[ChoicePointSpec] = []
        self.meta = PlanMeta()
        self.woven: set[str] = set()
        """Exec places that execution rules were woven at (pnpy.exec_rules.weave)."""
        self.strict_calls = strict_calls
        self.any_names = any_names
        """PNML input: guard atoms may be any name without blanks or operators (`5.finished`)."""

    def warn(self, message: str, location: Location) -> None:
        self.warnings.append(Diagnostic("warning", message, location))

    def add_place(
        self,
        pid: str,
        label: str,
        initial: int,
        location: Location,
        outcome: str | None = None,
        position: tuple[float, float] | None = None,
        params: dict[str, Any] | None = None,
    ) -> int:
        """Add a place; `label` follows PNP's place-label rules (`X.exec`, `goal`...)."""
        try:
            index = self.net.add_place(pid, initial)
        except NetError as exc:
            raise PlanError(str(exc), location) from None
        self._places.append((pid, label, location, outcome, position))
        self._params[index] = dict(params or {})
        return index

    def add_transition(
        self, tid: str, label: str, location: Location, position: tuple[float, float] | None = None
    ) -> int:
        try:
            index = self.net.add_transition(tid)
        except NetError as exc:
            raise PlanError(str(exc), location) from None
        self._transitions.append((tid, label, location, position))
        return index

    def transition_label(self, index: int) -> str:
        """The label text of transition `index` as added so far."""
        return self._transitions[index][1]

    def set_transition_label(self, index: int, label: str) -> None:
        """Replace the label of transition `index` (used by net transformations such as
        execution rules, which add guards to existing transitions)."""
        tid, _, loc, pos = self._transitions[index]
        self._transitions[index] = (tid, label, loc, pos)

    def add_arc(self, source: str, target: str, weight: int, location: Location, inhibitor: bool = False) -> None:
        key = (source, target)
        if key in self._arc_keys and not inhibitor:
            # Upstream treats a repeated arc as the same arc; keep the larger weight.
            self.warn(f"duplicate arc {source} -> {target}: counted once", location)
            old = self._arc_keys[key]
            if weight <= old:
                return
            self._drop_arc(source, target)
        try:
            self.net.add_arc(source, target, weight, inhibitor)
        except NetError as exc:
            raise PlanError(str(exc), location) from None
        if not inhibitor:
            self._arc_keys[key] = weight

    def _drop_arc(self, source: str, target: str) -> None:
        net = self.net
        kept = []
        for arc in net.arcs:
            s = net.place_ids[arc.place] if not arc.output else net.transition_ids[arc.transition]
            t = net.transition_ids[arc.transition] if not arc.output else net.place_ids[arc.place]
            if (s, t) != (source, target) or arc.inhibitor:
                kept.append(arc)
        net.arcs[:] = kept
        net._compiled = None

    def build(self) -> Plan:
        places = self._build_places()
        transitions = [self._build_transition(i, places) for i in range(len(self._transitions))]
        if self.any_names:
            self.meta.any_names = True
        plan = Plan(
            name=self.name,
            source=self.source,
            net=self.net,
            places=places,
            transitions=transitions,
            warnings=self.warnings,
            comments=self.comments,
            choice_points=self.choice_points,
            meta=self.meta,
        )
        return plan

    def _build_places(self) -> list[PlanPlace]:
        places = []
        for i, (pid, text, loc, outcome, pos) in enumerate(self._places):
            try:
                label = parse_place_label(text)
            except LabelError as exc:
                raise PlanError(str(exc), loc) from None
            if outcome is None and (label.goal or label.fail):
                # A named goal/fail place (`stopped fail`) reports its name as the outcome.
                outcome = label.names[0] if label.names else ("goal" if label.goal else "fail")
            places.append(PlanPlace(i, pid, label, loc, outcome, pos, self._params.get(i, {})))
        return places

    def _build_transition(self, index: int, places: list[PlanPlace]) -> PlanTransition:
        tid, text, loc, pos = self._transitions[index]
        try:
            label = parse_transition_label(text)
        except LabelError as exc:
            raise PlanError(str(exc), loc) from None
        for name in label.names:
            if looks_like_call(name):
                raise PlanError(
                    f"unknown call {name!r} in transition label {text!r}"
                    " (calls are X.start, X.end, X.interrupt, X.resume, X.fail)",
                    loc,
                )
        net = self.net
        inputs = [p for p, _ in net.inputs(index)]
        outputs = [p for p, _ in net.outputs(index)]
        calls = self._resolve_calls(label.calls, inputs, outputs, places, loc, text)
        guard_text = label.guard
        default_guard = False
        if guard_text is None:
            for call in calls:
                if call.kind in ("end", "fail"):
                    guard_text = f"{call.action}.{'finished' if call.kind == 'end' else 'failed'}"
                    default_guard = True
                    break
        try:
            guard = parse_guard(guard_text or "", self.any_names)
        except GuardSyntaxError as exc:
            col = (loc.column or 1) if loc.column else None
            where = Location(loc.file, loc.line, col)
            raise PlanError(f"guard [{guard_text}] does not parse: {exc}", where) from None
        internal: dict[str, tuple[str, tuple[int, ...]]] = {}
        for atom in guard.atoms():
            ic = internal_condition(atom)
            if ic is None:
                continue
            action, condition = ic
            near = tuple(p for p in inputs if places[p].action == action)
            if not near:
                near = tuple(p.index for p in places if p.action == action)
            internal[atom] = (condition, near)
        return PlanTransition(index, tid, label, loc, guard, guard_text, default_guard, tuple(calls), internal, pos)

    def _resolve_calls(
        self,
        calls: tuple[Call, ...],
        inputs: list[int],
        outputs: list[int],
        places: list[PlanPlace],
        loc: Location,
        text: str,
    ) -> list[ResolvedCall]:
        explicit: list[ResolvedCall] = []
        implicit: list[ResolvedCall] = []
        for call in calls:
            side = outputs if call.on_outputs else inputs
            if call.action is None:
                for p in side:
                    action = places[p].action
                    if action:
                        implicit.append(ResolvedCall(call.kind, action, (p,), False))
                continue
            near = tuple(p for p in side if places[p].action == call.action)
            if not near:
                near = tuple(p.index for p in places if p.action == call.action)
            if not near and self.strict_calls:
                raise PlanError(
                    f"call {call} in {text!r}: the plan has no action place {call.action}.exec",
                    loc,
                )
            explicit.append(ResolvedCall(call.kind, call.action, near, True))
        return explicit + implicit


def action_name_parts(executable: str) -> tuple[str | None, str, list[str]]:
    """Split `robot#action_p1_p2` into (robot, action, params) by PNP's naming convention."""
    robot: str | None
    robot, hash_, rest = executable.partition("#")
    if not hash_:
        robot, rest = None, executable
    action, *params = rest.split("_")
    return robot, action, params
