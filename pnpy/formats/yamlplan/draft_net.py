"""A small net the compiler draws into before handing it to `PlanBuilder`.

Why not write to the builder directly: structured constructs often learn only later where
their flow goes (a `goto` to a label defined further down, a loop body that returns to its
head, the branches of an `if` that meet again). Here a place can be *joined* into another one
(union-find), so the finished net has no empty hop transitions between constructs; only when
two places both mean something (two labels, a label and an outcome) is a joining transition
drawn instead, which costs one step.

Places and transitions keep creation order, which becomes the document order of the plan.
Place ids are stable words where the place has a name (`init`, labels, `describe`,
`gotoExhibit_1_done`, `ended_goal`, `goto_kitchen_exec`), so ids survive edits elsewhere in
the plan; anonymous places and transitions are numbered `p1...`, `t1...`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

from pnpy.core.diagnostics import Location
from pnpy.core.guards import Guard
from pnpy.core.plan import PlanBuilder


@dataclass
class IRPlace:
    label: str
    location: Location
    marking: int = 0
    params: dict[str, Any] = field(default_factory=dict)
    fixed_id: str | None = None
    """Raw places keep the id the plan gave them."""

    @property
    def fixed(self) -> bool:
        """Whether joining this place into another would lose something."""
        return bool(self.label) or self.fixed_id is not None


@dataclass
class IRTransition:
    location: Location
    guard: Guard | None = None
    calls: list[str] = field(default_factory=list)
    names: list[str] = field(default_factory=list)
    raw_label: str | None = None
    fixed_id: str | None = None

    def label(self) -> str:
        if self.raw_label is not None:
            return self.raw_label
        parts = [] if self.guard is None else [f"[{self.guard}]"]
        return " ".join(parts + self.calls + self.names)


@dataclass
class Arc:
    place: int
    transition: int
    weight: int
    direction: str
    """'in' (place -> transition), 'out' (transition -> place) or 'inhibit'."""
    location: Location | None = None


class IRNet:
    """Places, transitions and arcs by handle (int); places can be joined."""

    def __init__(self) -> None:
        self.places: list[IRPlace] = []
        self.transitions: list[IRTransition] = []
        self.arcs: list[Arc] = []
        self._parent: list[int] = []

    # -- building ------------------------------------------------------------------------

    def place(self, label: str, location: Location, marking: int = 0, **extra: Any) -> int:
        self.places.append(IRPlace(label, location, marking, **extra))
        self._parent.append(len(self._parent))
        return len(self.places) - 1

    def transition(
        self,
        location: Location,
        inputs: tuple[int, ...] = (),
        outputs: tuple[int, ...] = (),
        guard: Guard | None = None,
        calls: tuple[str, ...] = (),
        names: tuple[str, ...] = (),
    ) -> int:
        self.transitions.append(IRTransition(location, guard, list(calls), list(names)))
        t = len(self.transitions) - 1
        for p in inputs:
            self.arc_in(p, t)
        for p in outputs:
            self.arc_out(t, p)
        return t

    def arc_in(self, place: int, transition: int, weight: int = 1, location: Location | None = None) -> None:
        self.arcs.append(Arc(place, transition, weight, "in", location))

    def arc_out(self, transition: int, place: int, weight: int = 1, location: Location | None = None) -> None:
        self.arcs.append(Arc(place, transition, weight, "out", location))

    def inhibit(self, place: int, transition: int, location: Location | None = None) -> None:
        self.arcs.append(Arc(place, transition, 1, "inhibit", location))

    # -- joining -------------------------------------------------------------------------

    def find(self, p: int) -> int:
        root = p
        while self._parent[root] != root:
            root = self._parent[root]
        while self._parent[p] != root:
            self._parent[p], p = root, self._parent[p]
        return root

    def get(self, p: int) -> IRPlace:
        return self.places[self.find(p)]

    def join(self, source: int, target: int, location: Location) -> None:
        """Make the flow that reaches `source` go on at `target`: the two places become one,
        or, when both carry a name, a transition moves the token from one to the other."""
        a, b = self.find(source), self.find(target)
        if a == b:
            return
        pa, pb = self.places[a], self.places[b]
        if pa.fixed and pb.fixed:
            self.transition(location, inputs=(a,), outputs=(b,))
            return
        keep, drop = (a, b) if pa.fixed else (b, a)
        kept, dropped = self.places[keep], self.places[drop]
        kept.marking += dropped.marking
        kept.params = kept.params or dropped.params
        self._parent[drop] = keep

    def incoming(self, p: int) -> list[int]:
        root = self.find(p)
        return [a.transition for a in self.arcs if a.direction == "out" and self.find(a.place) == root]

    def outgoing(self, p: int) -> list[int]:
        root = self.find(p)
        return [a.transition for a in self.arcs if a.direction == "in" and self.find(a.place) == root]

    def inputs(self, t: int) -> list[int]:
        return [self.find(a.place) for a in self.arcs if a.direction == "in" and a.transition == t]

    # -- emitting ------------------------------------------------------------------------

    def emit(self, builder: PlanBuilder) -> tuple[dict[int, str], dict[int, str]]:
        """Add everything to `builder`; returns the ids given to place and transition handles."""
        reserved = {p.fixed_id for p in self.places if p.fixed_id is not None}
        reserved |= {t.fixed_id for t in self.transitions if t.fixed_id is not None}
        roots = [i for i in range(len(self.places)) if self.find(i) == i]
        place_ids = _place_ids(self.places, roots, reserved)
        taken = reserved | set(place_ids.values())
        transition_ids = _numbered([(t, tr.fixed_id) for t, tr in enumerate(self.transitions)], "t", taken)
        for i in roots:
            p = self.places[i]
            builder.add_place(place_ids[i], p.label, p.marking, p.location, params=p.params)
        for t, tr in enumerate(self.transitions):
            builder.add_transition(transition_ids[t], tr.label(), tr.location)
        for arc in self.arcs:
            pid, tid = place_ids[self.find(arc.place)], transition_ids[arc.transition]
            where = arc.location or self.transitions[arc.transition].location
            if arc.direction == "out":
                builder.add_arc(tid, pid, arc.weight, where)
            else:
                builder.add_arc(pid, tid, arc.weight, where, inhibitor=arc.direction == "inhibit")
        return {i: place_ids[self.find(i)] for i in range(len(self.places))}, transition_ids


_SLUG = re.compile(r"[^A-Za-z0-9_\-]+")


def _place_ids(places: list[IRPlace], roots: list[int], reserved: set[str]) -> dict[int, str]:
    """Raw ids first, then words made from labels, then numbers for the anonymous rest."""
    ids: dict[int, str] = {}
    taken = set(reserved)
    for i in roots:
        fixed = places[i].fixed_id
        if fixed is not None:
            ids[i] = fixed
            taken.add(fixed)
    for i in roots:
        if i in ids or not places[i].label:
            continue
        base = _SLUG.sub("_", places[i].label).strip("_") or "p"
        word, n = base, 1
        while word in taken:
            n += 1
            word = f"{base}_{n}"
        ids[i] = word
        taken.add(word)
    ids.update(_numbered([(i, None) for i in roots if i not in ids], "p", taken))
    return ids


def _numbered(items: list[tuple[int, str | None]], prefix: str, taken: set[str]) -> dict[int, str]:
    out: dict[int, str] = {}
    n = 0
    for handle, fixed in items:
        if fixed is not None:
            out[handle] = fixed
            continue
        n += 1
        while f"{prefix}{n}" in taken:
            n += 1
        out[handle] = f"{prefix}{n}"
    return out
