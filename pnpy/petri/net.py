"""Place/transition nets with weighted and inhibitor arcs, and a fast token game.

`PetriNet` is the structure (places, transitions, arcs) built once by a loader. `TokenGame`
plays it: it owns one marking and keeps the set of enabled transitions up to date
incrementally, counting each transition's unmet arc conditions and, after each firing,
updating only the conditions whose threshold a changed place count crossed. Places and
transitions are identified by string ids in the API and by their
integer index (document order) inside; the index order is the order conflicts are resolved in.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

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
    def index(self) -> _Index:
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
        # The enabling conditions that read each place, as (weight w, transition, sign), sorted by
        # w; sign -1 for an input arc, +1 for an inhibitor arc: when the count rises past w the
        # transition's number of unmet conditions changes by `sign` (by -sign when it falls back).
        # TokenGame keeps those numbers and, after a firing, visits only the changed places'
        # conditions, stopping at the first w above both counts.
        conds: list[list[tuple[int, int, int]]] = [[] for _ in range(n_p)]
        for t in range(n_t):
            for p, w in self.pre[t]:
                conds[p].append((w, t, -1))
            for p, w in self.inhib[t]:
                conds[p].append((w, t, 1))
        self.conditions: list[tuple[tuple[int, int, int], ...]] = [tuple(sorted(c)) for c in conds]

    def enabled(self, m: Sequence[int], t: int) -> bool:
        for p, w in self.pre[t]:
            if m[p] < w:
                return False
        for p, w in self.inhib[t]:
            if m[p] >= w:
                return False
        return True


class TokenGame:
    """One marking of a net and its enabled set, kept up to date incrementally.

    For each transition it counts the enabling conditions (input arcs with enough tokens,
    inhibitor arcs with few enough) that are not met; a firing only visits the conditions on
    the places whose count changed, and only those whose threshold the count crossed change a
    counter. A transition is enabled exactly when its counter is zero.
    """

    def __init__(self, net: PetriNet, marking: Iterable[int] | None = None) -> None:
        self.net = net
        self._idx = net.index
        self._delta = self._idx.delta
        self._conditions = self._idx.conditions
        self.marking: list[int] = []
        self._missing: list[int] = []
        self._enabled: set[int] = set()
        self._sorted: list[int] | None = None
        self.reset(marking)

    def reset(self, marking: Iterable[int] | None = None) -> None:
        """Set a new marking (the initial one by default) and recompute the enabled set."""
        m = list(self.net.initial if marking is None else marking)
        if len(m) != self.net.n_places:
            raise NetError(f"marking has {len(m)} entries, the net has {self.net.n_places} places")
        if any(x < 0 for x in m):
            raise NetError("a marking cannot hold a negative count")
        idx = self._idx
        missing = [0] * self.net.n_transitions
        for t in range(self.net.n_transitions):
            missing[t] = sum(1 for p, w in idx.pre[t] if m[p] < w) + sum(1 for p, w in idx.inhib[t] if m[p] >= w)
        self.marking = m
        self._missing = missing
        self._enabled = {t for t, k in enumerate(missing) if k == 0}
        self._sorted = None

    def enabled(self) -> list[int]:
        """Enabled transitions in index order (do not modify the list)."""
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
        missing = self._missing
        enabled = self._enabled
        conditions = self._conditions
        for p, v in self._delta[t]:
            old = m[p]
            new = old + v
            m[p] = new
            # The body of _crossed(p, old, new), inlined: this is the executor's hot loop.
            if v > 0:
                for w, u, s in conditions[p]:
                    if w > new:
                        break
                    if w > old:
                        k = missing[u]
                        missing[u] = k + s
                        if k == 0:
                            enabled.discard(u)
                        elif k + s == 0:
                            enabled.add(u)
            else:
                for w, u, s in conditions[p]:
                    if w > old:
                        break
                    if w > new:
                        k = missing[u]
                        missing[u] = k - s
                        if k == 0:
                            enabled.discard(u)
                        elif k == s:
                            enabled.add(u)
        self._sorted = None

    def add_tokens(self, place: int, count: int) -> None:
        """Change one place's count by `count` (used by sub-plan resets and tests)."""
        m = self.marking
        old = m[place]
        if old + count < 0:
            raise NetError(f"place {self.net.place_ids[place]!r} would hold a negative count")
        m[place] = old + count
        self._crossed(place, old, old + count)
        self._sorted = None

    def _crossed(self, p: int, old: int, new: int) -> None:
        """Update the unmet-condition counts after place `p` went from `old` to `new` tokens."""
        lo, hi, sign = (old, new, 1) if new > old else (new, old, -1)
        missing = self._missing
        for w, u, s in self._conditions[p]:
            if w > hi:
                break
            if w > lo:
                k = missing[u]
                missing[u] = k + sign * s
                if k == 0:
                    self._enabled.discard(u)
                elif missing[u] == 0:
                    self._enabled.add(u)

    def snapshot(self) -> Marking:
        return tuple(self.marking)
