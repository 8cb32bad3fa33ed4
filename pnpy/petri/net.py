"""Place/transition nets with weighted and inhibitor arcs, and a fast token game.

`PetriNet` is the structure (places, transitions, arcs) built once by a loader. `TokenGame`
plays it: it owns one marking and keeps the set of enabled transitions up to date
incrementally, re-checking after each firing only the transitions that read a place whose
count changed. Places and transitions are identified by string ids in the API and by their
integer index (document order) inside; the index order is the order conflicts are resolved in.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Sequence

Marking = tuple[int, ...]
"""A marking: the token count of every place, by place index."""


class NetError(ValueError):
    """A structural mistake in a net: an unknown node, a duplicate id, a bad weight."""


class NotEnabled(RuntimeError):
    """Firing was asked of a transition that is not enabled in the current marking."""


@dataclass(frozen=True)
class Arc:
    """An arc between a place and a transition; `inhibitor` arcs only test for absence."""

    place: int
    transition: int
    weight: int
    output: bool
    inhibitor: bool = False


@dataclass
class PetriNet:
    """A place/transition net: ordered places and transitions with weighted arcs."""

    name: str = "net"
    place_ids: list[str] = field(default_factory=list)
    transition_ids: list[str] = field(default_factory=list)
    initial: list[int] = field(default_factory=list)
    arcs: list[Arc] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._place_index: dict[str, int] = {p: i for i, p in enumerate(self.place_ids)}
        self._transition_index: dict[str, int] = {t: i for i, t in enumerate(self.transition_ids)}
        self._compiled: _Index | None = None

    # -- building -------------------------------------------------------------------------

    def add_place(self, pid: str, initial: int = 0) -> int:
        """Add a place with `initial` tokens; returns its index."""
        self._check_new_id(pid)
        if initial < 0:
            raise NetError(f"place {pid!r}: negative initial marking {initial}")
        self._place_index[pid] = len(self.place_ids)
        self.place_ids.append(pid)
        self.initial.append(int(initial))
        self._compiled = None
        return self._place_index[pid]

    def add_transition(self, tid: str) -> int:
        """Add a transition; returns its index."""
        self._check_new_id(tid)
        self._transition_index[tid] = len(self.transition_ids)
        self.transition_ids.append(tid)
        self._compiled = None
        return self._transition_index[tid]

    def add_arc(self, source: str, target: str, weight: int = 1, inhibitor: bool = False) -> Arc:
        """Add an arc; its direction follows from which end is the place."""
        if weight < 1:
            raise NetError(f"arc {source}->{target}: weight must be a positive integer, got {weight}")
        if source in self._place_index and target in self._transition_index:
            arc = Arc(self._place_index[source], self._transition_index[target], int(weight), False, inhibitor)
        elif source in self._transition_index and target in self._place_index:
            if inhibitor:
                raise NetError(f"arc {source}->{target}: an inhibitor arc must go from a place to a transition")
            arc = Arc(self._place_index[target], self._transition_index[source], int(weight), True)
        else:
            missing = [n for n in (source, target) if n not in self._place_index and n not in self._transition_index]
            if missing:
                raise NetError(f"arc {source}->{target}: no node with id {missing[0]!r}")
            raise NetError(f"arc {source}->{target}: an arc must join a place and a transition")
        self.arcs.append(arc)
        self._compiled = None
        return arc

    def _check_new_id(self, nid: str) -> None:
        if nid in self._place_index or nid in self._transition_index:
            raise NetError(f"duplicate id {nid!r}")

    # -- queries --------------------------------------------------------------------------

    @property
    def n_places(self) -> int:
        return len(self.place_ids)

    @property
    def n_transitions(self) -> int:
        return len(self.transition_ids)

    def place(self, pid: str) -> int:
        """Index of the place with id `pid`."""
        try:
            return self._place_index[pid]
        except KeyError:
            raise NetError(f"no place with id {pid!r}") from None

    def transition(self, tid: str) -> int:
        """Index of the transition with id `tid`."""
        try:
            return self._transition_index[tid]
        except KeyError:
            raise NetError(f"no transition with id {tid!r}") from None

    def initial_marking(self) -> Marking:
        return tuple(self.initial)

    @property
    def index(self) -> "_Index":
        """The precompiled firing index (rebuilt lazily after any structural change)."""
        if self._compiled is None:
            self._compiled = _Index(self)
        return self._compiled

    def inputs(self, t: int) -> Sequence[tuple[int, int]]:
        """(place, weight) pairs consumed by transition `t`."""
        return self.index.pre[t]

    def outputs(self, t: int) -> Sequence[tuple[int, int]]:
        """(place, weight) pairs produced by transition `t`."""
        return self.index.post[t]

    def inhibitors(self, t: int) -> Sequence[tuple[int, int]]:
        """(place, weight) pairs: `t` is enabled only while the place holds fewer tokens."""
        return self.index.inhib[t]

    def is_enabled(self, marking: Sequence[int], t: int) -> bool:
        return self.index.enabled(marking, t)

    def enabled(self, marking: Sequence[int]) -> list[int]:
        """Enabled transitions in `marking`, in index order."""
        check = self.index.enabled
        return [t for t in range(self.n_transitions) if check(marking, t)]

    def fire(self, marking: Sequence[int], t: int) -> Marking:
        """The marking reached by firing `t` (raises NotEnabled)."""
        idx = self.index
        if not idx.enabled(marking, t):
            raise NotEnabled(f"transition {self.transition_ids[t]!r} is not enabled")
        m = list(marking)
        for p, w in idx.pre[t]:
            m[p] -= w
        for p, w in idx.post[t]:
            m[p] += w
        return tuple(m)


class _Index:
    """Arrays derived from the arcs, so firing and enabling never scan the arc list."""

    def __init__(self, net: PetriNet) -> None:
        n_p, n_t = net.n_places, net.n_transitions
        pre: list[dict[int, int]] = [{} for _ in range(n_t)]
        post: list[dict[int, int]] = [{} for _ in range(n_t)]
        inhib: list[dict[int, int]] = [{} for _ in range(n_t)]
        for arc in net.arcs:
            table = inhib if arc.inhibitor else (post if arc.output else pre)
            table[arc.transition][arc.place] = table[arc.transition].get(arc.place, 0) + arc.weight
        self.pre: list[tuple[tuple[int, int], ...]] = [tuple(d.items()) for d in pre]
        self.post: list[tuple[tuple[int, int], ...]] = [tuple(d.items()) for d in post]
        self.inhib: list[tuple[tuple[int, int], ...]] = [tuple(d.items()) for d in inhib]
        # Net effect of each transition on each place it touches (zero changes dropped).
        delta: list[tuple[tuple[int, int], ...]] = []
        for t in range(n_t):
            d: dict[int, int] = {}
            for p, w in self.pre[t]:
                d[p] = d.get(p, 0) - w
            for p, w in self.post[t]:
                d[p] = d.get(p, 0) + w
            delta.append(tuple((p, v) for p, v in d.items() if v))
        self.delta = delta
        # Transitions whose enabledness depends on each place.
        readers: list[set[int]] = [set() for _ in range(n_p)]
        for t in range(n_t):
            for p, _ in self.pre[t]:
                readers[p].add(t)
            for p, _ in self.inhib[t]:
                readers[p].add(t)
        self.readers: list[tuple[int, ...]] = [tuple(sorted(r)) for r in readers]
        # After firing t, only these transitions can change enabledness.
        self.affected: list[tuple[int, ...]] = []
        for t in range(n_t):
            aff: set[int] = set()
            for p, _ in delta[t]:
                aff.update(readers[p])
            self.affected.append(tuple(sorted(aff)))
        self.sources: tuple[int, ...] = tuple(t for t in range(n_t) if not self.pre[t] and not self.inhib[t])

    def enabled(self, m: Sequence[int], t: int) -> bool:
        for p, w in self.pre[t]:
            if m[p] < w:
                return False
        for p, w in self.inhib[t]:
            if m[p] >= w:
                return False
        return True


class TokenGame:
    """One marking of a net and its enabled set, kept up to date incrementally."""

    def __init__(self, net: PetriNet, marking: Iterable[int] | None = None) -> None:
        self.net = net
        self._idx = net.index
        self.marking: list[int] = list(net.initial if marking is None else marking)
        if len(self.marking) != net.n_places:
            raise NetError(f"marking has {len(self.marking)} entries, the net has {net.n_places} places")
        self._enabled: set[int] = set()
        self._sorted: list[int] | None = None
        self.reset(self.marking)

    def reset(self, marking: Iterable[int] | None = None) -> None:
        """Set a new marking (the initial one by default) and recompute the enabled set."""
        self.marking = list(self.net.initial if marking is None else marking)
        check = self._idx.enabled
        m = self.marking
        self._enabled = {t for t in range(self.net.n_transitions) if check(m, t)}
        self._sorted = None

    def enabled(self) -> list[int]:
        """Enabled transitions in index order."""
        if self._sorted is None:
            self._sorted = sorted(self._enabled)
        return self._sorted

    def is_enabled(self, t: int) -> bool:
        return t in self._enabled

    def fire(self, t: int) -> None:
        """Fire `t`: consume its inputs, produce its outputs, update the enabled set."""
        if t not in self._enabled:
            raise NotEnabled(f"transition {self.net.transition_ids[t]!r} is not enabled")
        m = self.marking
        idx = self._idx
        for p, v in idx.delta[t]:
            m[p] += v
        check = idx.enabled
        enabled = self._enabled
        for u in idx.affected[t]:
            if check(m, u):
                enabled.add(u)
            else:
                enabled.discard(u)
        self._sorted = None

    def add_tokens(self, place: int, count: int) -> None:
        """Change one place's count by `count` (used by sub-plan resets and tests)."""
        m = self.marking
        if m[place] + count < 0:
            raise NetError(f"place {self.net.place_ids[place]!r} would hold a negative count")
        m[place] += count
        check = self._idx.enabled
        for u in self._idx.readers[place]:
            if check(m, u):
                self._enabled.add(u)
            else:
                self._enabled.discard(u)
        self._sorted = None

    def snapshot(self) -> Marking:
        return tuple(self.marking)
