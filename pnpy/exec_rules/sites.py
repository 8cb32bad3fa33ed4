"""Where a rule can act: the action places of a net under construction and their surroundings.

`NetView` reads a `PlanBuilder`'s labels and arcs once; `find_site` describes one action place
as a `Site`: the transitions that start and end it, the places before and after it, and, for
a PNPgen timed action (`a|30`), its timer (`wait_30.exec`), which rules treat as part of the
action. Timed actions are recognised by their structure, so a PNML net that PNPgen made
weaves the same way as the text plan it came from.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from pnpy.core.diagnostics import Location, PlanError
from pnpy.core.labels import LabelError, PlaceLabel, TransitionLabel, parse_place_label, parse_transition_label
from pnpy.core.plan import PlanBuilder

_WAIT = re.compile(r"wait_\d+")


@dataclass
class NetView:
    """Parsed labels and arcs of a builder, by index."""

    builder: PlanBuilder
    places: list[PlaceLabel]
    transitions: list[TransitionLabel]
    pre: list[dict[int, int]]
    post: list[dict[int, int]]

    def __post_init__(self) -> None:
        n = len(self.places)
        self.consumers: list[list[int]] = [[] for _ in range(n)]
        self.producers: list[list[int]] = [[] for _ in range(n)]
        for t, pre in enumerate(self.pre):
            for p in pre:
                self.consumers[p].append(t)
        for t, post in enumerate(self.post):
            for p in post:
                self.producers[p].append(t)
        self._ends = [[t for t in self.consumers[p] if self.calls(t, "end", p)] for p in range(n)]
        self._starts = [[t for t in self.producers[p] if self.calls(t, "start", p)] for p in range(n)]

    @classmethod
    def of(cls, builder: PlanBuilder) -> NetView:
        """Read a builder's labels (located errors for bad ones) and arcs."""
        places = [_place_label(text, loc) for _, text, loc, *_ in builder._places]
        transitions = [_transition_label(text, loc) for _, text, loc, _ in builder._transitions]
        net = builder.net
        pre = [dict(net.inputs(t)) for t in range(net.n_transitions)]
        post = [dict(net.outputs(t)) for t in range(net.n_transitions)]
        return cls(builder, places, transitions, pre, post)

    def action(self, p: int) -> str | None:
        return self.places[p].action

    def is_plain(self, p: int) -> bool:
        """Neither an action place nor a goal or fail place."""
        label = self.places[p]
        return label.action is None and not label.goal and not label.fail

    def calls(self, t: int, kind: str, p: int) -> bool:
        """Whether transition t makes call `kind` on the action of place p (explicit or bare)."""
        action = self.action(p)
        side = self.post[t] if kind in ("start", "resume") else self.pre[t]
        for call in self.transitions[t].calls:
            if call.kind == kind and (call.action == action or (call.action is None and p in side)):
                return True
        return False

    def starts(self, p: int) -> list[int]:
        """Transitions that put a token in action place p and start its action."""
        return self._starts[p]

    def ends(self, p: int) -> list[int]:
        """Transitions that take p's token and end its action."""
        return self._ends[p]

    def place_id(self, p: int) -> str:
        return self.builder.net.place_ids[p]

    def location(self, p: int) -> Location:
        return self.builder._places[p][2]


def _place_label(text: str, loc: Location) -> PlaceLabel:
    try:
        return parse_place_label(text)
    except LabelError as exc:
        raise PlanError(str(exc), loc) from None


def _transition_label(text: str, loc: Location) -> TransitionLabel:
    try:
        return parse_transition_label(text)
    except LabelError as exc:
        raise PlanError(str(exc), loc) from None


@dataclass(frozen=True)
class Site:
    """An action place a rule may guard, and what its endings need."""

    place: int
    action: str
    companions: tuple[int, ...]
    """Action places consumed together with it by its interrupts (the timer of a timed action)."""
    starts: tuple[int, ...]
    """Transitions whose firing starts it (for a timed action: the fork)."""
    ends: tuple[int, ...]
    """Transitions that end it normally (for a timed action: its own end)."""
    before: dict[int, int] | None
    """Places (weights) it starts from, for restart_action; None if not one well-defined set."""
    after: dict[int, int] | None
    """Places (weights) that follow it, for skip_action; None if not one well-defined set."""
    location: Location


def timed_pair(view: NetView, a: int) -> tuple[int, int] | None:
    """(other action place, interrupt of a's side) when `a` is half of a PNPgen timed action."""
    after_a = {q for t in view.ends(a) for q in view.post[t]}
    for t in view.consumers[a]:
        pre = view.pre[t]
        if len(pre) != 2 or not view.calls(t, "interrupt", a):
            continue
        (q,) = [x for x in pre if x != a]
        if not view.is_plain(q):
            continue
        feeders = {w for e in view.producers[q] for w in view.pre[e] if view.action(w) and e in view.ends(w)}
        for w in sorted(feeders - {a}):
            for t2 in view.consumers[w]:
                pre2 = view.pre[t2]
                if (
                    t2 != t
                    and len(pre2) == 2
                    and any(x in after_a for x in pre2 if x != w)
                    and view.calls(t2, "interrupt", w)
                    and view.post[t2] == view.post[t]
                ):
                    return w, t
    return None


def is_timer(view: NetView, a: int, w: int) -> bool:
    """Of a timed pair, whether `a` is the timer (named `wait_N` when the other is not; else
    the later place)."""
    a_wait = bool(_WAIT.fullmatch(view.action(a) or ""))
    w_wait = bool(_WAIT.fullmatch(view.action(w) or ""))
    if a_wait != w_wait:
        return a_wait
    return a > w


def find_site(view: NetView, a: int) -> Site | None:
    """The site of action place `a`, or None when `a` is the timer of a timed action."""
    action = view.action(a)
    assert action is not None
    starts = view.starts(a)
    ends = view.ends(a)
    pair = timed_pair(view, a)
    if pair is not None:
        w, own_interrupt = pair
        if is_timer(view, a, w):
            return None
        fork = _fork(view, a, w)
        if fork is not None:
            return Site(
                a,
                action,
                (w,),
                (fork,),
                tuple(ends),
                dict(view.pre[fork]),
                dict(view.post[own_interrupt]),
                view.location(a),
            )
    before = dict(view.pre[starts[0]]) if len(starts) == 1 else None
    after = dict(view.post[ends[0]]) if len(ends) == 1 else None
    return Site(a, action, (), tuple(starts), tuple(ends), before, after, view.location(a))


def _fork(view: NetView, a: int, w: int) -> int | None:
    """The transition that marks the start places of both a and its timer w."""
    sa, sw = view.starts(a), view.starts(w)
    if len(sa) != 1 or len(sw) != 1:
        return None
    ins = set(view.pre[sa[0]]) | set(view.pre[sw[0]])
    for t in view.producers[next(iter(ins))] if ins else ():
        if ins <= set(view.post[t]):
            return t
    return None


def find_sites(view: NetView, exclude: set[str]) -> list[Site]:
    """Sites of every action place (document order), except timers and ids in `exclude`."""
    sites = []
    for p in range(len(view.places)):
        if view.action(p) is None or view.place_id(p) in exclude:
            continue
        site = find_site(view, p)
        if site is not None:
            sites.append(site)
    return sites
