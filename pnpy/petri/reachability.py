"""Reachability analysis of a PetriNet's structure (guards ignored: any token-enabled transition may fire).

`explore` walks the reachable markings breadth first, so the firing sequence stored for each
marking (`path_to`) is a shortest one. It stops early, with `complete=False` and a `message`
(never an exception, so a CLI can warn and go on), in two cases:

- the net is unbounded: a new marking strictly covers one of its ancestors on its path (the
  Karp-Miller criterion); the growing places and a witness firing sequence are kept in
  `unbounded`. With inhibitor arcs a cover only counts when no place that grows is read by an
  inhibitor arc of a transition in the repeated part (otherwise repeating it might be blocked);
- `max_markings` markings were found and one more was reached.

Queries whose answer an incomplete exploration cannot decide (`is_k_bounded`, a `reachable` or
`find` that found nothing) raise `ReachabilityError` instead of guessing.

Internally markings are sparse: a sorted tuple of (place, count) pairs for the marked places
only, so a plan of 10,000 steps does not keep 10,000 counts per marking. `markings` shows them
as full tuples (built on access), `sparse(i)` as stored. They are numbered in discovery order
(0 = initial), and the edges are kept as compressed rows: the out-edges of marking `i` are
`_dst[_start[i]:_start[i + 1]]`, fired by the transitions at the same positions of `_via`, in
transition index order.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import overload

from .net import Marking, NetError, PetriNet

Sparse = tuple[tuple[int, int], ...]
"""A marking as stored: (place, count) pairs of the marked places, by place index."""

Predicate = Callable[[Marking], bool] | Mapping[str, int]
"""A marking test: a callable, or {place id: minimum count} (every listed place must hold that many)."""


class ReachabilityError(RuntimeError):
    """A question the (incomplete) exploration cannot answer, or an unusable query."""


@dataclass(frozen=True)
class Unbounded:
    """Proof that the net is unbounded: firing `loop` from `ancestor` adds tokens and can be repeated."""

    places: tuple[int, ...]
    """Indices of the places that gain tokens each time `loop` is fired."""
    place_ids: tuple[str, ...]
    ancestor: int
    """Index (in `Reachability.markings`) of the marking that is strictly covered."""
    marking: int
    """Index of the covering marking, reached from `ancestor` by firing `loop`."""
    prefix: tuple[int, ...]
    """Transitions fired from the initial marking to `ancestor`."""
    loop: tuple[int, ...]
    """Transitions fired from `ancestor` to `marking`; repeatable forever."""

    @property
    def witness(self) -> tuple[int, ...]:
        """The whole firing sequence from the initial marking to the covering marking."""
        return self.prefix + self.loop


def at_least(net: PetriNet, counts: Mapping[str, int]) -> Callable[[Marking], bool]:
    """A predicate true when every place in `counts` (by id) holds at least that many tokens."""
    need = [(net.place(pid), int(n)) for pid, n in counts.items()]
    return lambda m: all(m[p] >= n for p, n in need)


def _predicate(net: PetriNet, pred: Predicate) -> Callable[[Marking], bool]:
    if callable(pred):
        return pred
    if isinstance(pred, Mapping):
        return at_least(net, pred)
    raise ReachabilityError(f"a marking predicate must be a callable or a mapping, got {type(pred).__name__}")


def to_sparse(marking: Sequence[int]) -> Sparse:
    """A full marking as (place, count) pairs of its marked places."""
    return tuple((p, n) for p, n in enumerate(marking) if n)


def to_dense(sparse: Sparse, n_places: int) -> Marking:
    """(place, count) pairs back to a full marking of `n_places` counts."""
    m = [0] * n_places
    for p, n in sparse:
        m[p] = n
    return tuple(m)


class MarkingView(Sequence[Marking]):
    """The reachable markings as full tuples, built when asked for (storage stays sparse)."""

    def __init__(self, sparse: list[Sparse], n_places: int) -> None:
        self._sparse = sparse
        self._n = n_places

    def __len__(self) -> int:
        return len(self._sparse)

    @overload
    def __getitem__(self, i: int) -> Marking: ...

    @overload
    def __getitem__(self, i: slice) -> list[Marking]: ...

    def __getitem__(self, i: int | slice) -> Marking | list[Marking]:
        if isinstance(i, slice):
            return [to_dense(s, self._n) for s in self._sparse[i]]
        return to_dense(self._sparse[i], self._n)

    def __iter__(self) -> Iterator[Marking]:
        n = self._n
        return (to_dense(s, n) for s in self._sparse)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Sequence):
            return len(self) == len(other) and all(a == tuple(b) for a, b in zip(self, other))
        return NotImplemented

    def __repr__(self) -> str:
        return f"MarkingView({len(self)} markings)"


class Reachability:
    """The result of `explore`: reachable markings, the edges between them, and queries on them."""

    def __init__(
        self,
        net: PetriNet,
        markings: list[Sparse],
        index: dict[Sparse, int],
        parent: list[int],
        parent_via: list[int],
        start: list[int],
        via: list[int],
        dst: list[int],
        complete: bool,
        message: str,
        unbounded: Unbounded | None,
    ) -> None:
        self.net = net
        self._sparse = markings
        self.markings: MarkingView = MarkingView(markings, net.n_places)
        """Reachable markings found (full tuples), in breadth-first discovery order; 0 is the initial one."""
        self.complete = complete
        """True when every reachable marking was found and expanded."""
        self.message = message
        """Why the exploration stopped early ('' when complete)."""
        self.unbounded = unbounded
        """The unboundedness proof, when one was found (exploration stopped there)."""
        self.n_expanded = len(start) - 1
        """Markings 0 .. n_expanded-1 had all their successors computed; the rest were only reached."""
        self._index = index
        self._parent = parent
        self._parent_via = parent_via
        self._start = start
        self._via = via
        self._dst = dst
        self._rev: tuple[list[int], list[int], list[int]] | None = None
        self._edges: list[tuple[int, int, int]] | None = None
        self._bounds: list[int] | None = None

    # -- size and raw access -----------------------------------------------------------------

    def __len__(self) -> int:
        return len(self.markings)

    @property
    def n_edges(self) -> int:
        return len(self._dst)

    @property
    def edges(self) -> list[tuple[int, int, int]]:
        """Every edge as (source marking, transition, target marking), grouped by source."""
        if self._edges is None:
            out: list[tuple[int, int, int]] = []
            s, via, dst = self._start, self._via, self._dst
            for i in range(self.n_expanded):
                out.extend((i, via[k], dst[k]) for k in range(s[i], s[i + 1]))
            self._edges = out
        return self._edges

    def index_of(self, marking: Sequence[int]) -> int | None:
        """The index of `marking` (a full marking), or None when it was not reached."""
        return self._index.get(to_sparse(marking))

    def sparse(self, i: int) -> Sparse:
        """Marking `i` as stored: (place, count) pairs of its marked places."""
        return self._sparse[i]

    def is_expanded(self, i: int) -> bool:
        return 0 <= i < self.n_expanded

    # -- graph ----------------------------------------------------------------------------------

    def successors(self, i: int) -> list[tuple[int, int]]:
        """(transition, target marking) for each transition enabled in marking `i`, in index order."""
        self._check_expanded(i)
        s, e = self._start[i], self._start[i + 1]
        return list(zip(self._via[s:e], self._dst[s:e]))

    def enabled(self, i: int) -> list[int]:
        """Transitions enabled in marking `i`, in index order."""
        self._check_expanded(i)
        return self._via[self._start[i] : self._start[i + 1]]

    def predecessors(self, j: int) -> list[tuple[int, int]]:
        """(source marking, transition) for each edge into marking `j`."""
        if not 0 <= j < len(self.markings):
            raise IndexError(f"no marking {j}")
        rs, rsrc, rvia = self._reverse()
        return list(zip(rsrc[rs[j] : rs[j + 1]], rvia[rs[j] : rs[j + 1]]))

    def adjacency(self) -> dict[int, list[tuple[int, int]]]:
        """{marking: [(transition, target), ...]} for every expanded marking."""
        return {i: self.successors(i) for i in range(self.n_expanded)}

    def path_to(self, i: int) -> list[int]:
        """A shortest firing sequence (transition indices) from the initial marking to marking `i`."""
        if not 0 <= i < len(self.markings):
            raise IndexError(f"no marking {i}")
        path: list[int] = []
        parent, via = self._parent, self._parent_via
        while i > 0:
            path.append(via[i])
            i = parent[i]
        path.reverse()
        return path

    def path(self, src: int, dst: int) -> list[int] | None:
        """A shortest firing sequence from marking `src` to marking `dst`, or None if none was found."""
        if not (0 <= src < len(self.markings) and 0 <= dst < len(self.markings)):
            raise IndexError(f"no marking {src if not 0 <= src < len(self.markings) else dst}")
        back: dict[int, tuple[int, int]] = {src: (-1, -1)}
        queue = deque([src])
        s, via, out = self._start, self._via, self._dst
        while queue and dst not in back:
            i = queue.popleft()
            if i >= self.n_expanded:
                continue
            for k in range(s[i], s[i + 1]):
                j = out[k]
                if j not in back:
                    back[j] = (i, via[k])
                    queue.append(j)
        if dst not in back:
            return None
        path: list[int] = []
        while dst != src:
            dst, t = back[dst]
            path.append(t)
        path.reverse()
        return path

    def reaching(self, pred: Predicate) -> set[int]:
        """Markings from which some marking satisfying `pred` is reachable (including those markings).

        Use it to find markings that can no longer reach a goal: `set(range(len(r))) - r.reaching(goal)`.
        On an incomplete result the set is a lower bound.
        """
        test = self._matcher(pred)
        rs, rsrc, _ = self._reverse()
        seen = {i for i in range(len(self._sparse)) if test(i)}
        stack = list(seen)
        while stack:
            j = stack.pop()
            for k in range(rs[j], rs[j + 1]):
                i = rsrc[k]
                if i not in seen:
                    seen.add(i)
                    stack.append(i)
        return seen

    # -- queries -------------------------------------------------------------------------------

    def find_index(self, pred: Predicate) -> int | None:
        """The first marking (fewest firings from the initial one) satisfying `pred`, else None."""
        test = self._matcher(pred)
        for i in range(len(self._sparse)):
            if test(i):
                return i
        if not self.complete:
            raise ReachabilityError(f"no marking found, but the exploration is incomplete: {self.message}")
        return None

    def find(self, pred: Predicate) -> list[int] | None:
        """A shortest firing sequence to a marking satisfying `pred`, or None when none is reachable."""
        i = self.find_index(pred)
        return None if i is None else self.path_to(i)

    def reachable(self, pred: Predicate) -> bool:
        """Whether some reachable marking satisfies `pred` (raises when incomplete and not found)."""
        return self.find_index(pred) is not None

    @property
    def deadlocks(self) -> list[int]:
        """Indices of the expanded markings in which no transition is enabled."""
        s = self._start
        return [i for i in range(self.n_expanded) if s[i] == s[i + 1]]

    @property
    def dead_transitions(self) -> list[int]:
        """Transitions enabled in no explored marking (on an incomplete result: not seen so far)."""
        seen = set(self._via)
        return [t for t in range(self.net.n_transitions) if t not in seen]

    @property
    def bounds(self) -> list[int]:
        """The largest count each place holds in the explored markings (by place index)."""
        if self._bounds is None:
            bounds = [0] * self.net.n_places
            for m in self._sparse:
                for p, n in m:
                    if n > bounds[p]:
                        bounds[p] = n
            self._bounds = bounds
        return self._bounds

    def bound(self, place: int | str) -> int:
        """The largest count of one place (by index or id) over the explored markings."""
        p = self.net.place(place) if isinstance(place, str) else place
        return self.bounds[p]

    @property
    def max_bound(self) -> int:
        """The largest count of any place over the explored markings (the net's k when complete)."""
        return max(self.bounds, default=0)

    def is_k_bounded(self, k: int) -> bool:
        """Whether no reachable marking puts more than `k` tokens in a place."""
        if self.unbounded is not None or self.max_bound > k:
            return False
        if not self.complete:
            raise ReachabilityError(f"cannot tell whether the net is {k}-bounded: {self.message}")
        return True

    def is_safe(self) -> bool:
        """1-boundedness."""
        return self.is_k_bounded(1)

    # -- reporting -----------------------------------------------------------------------------

    def transition_names(self, path: Iterable[int]) -> list[str]:
        """Transition ids of a firing sequence given by indices."""
        ids = self.net.transition_ids
        return [ids[t] for t in path]

    def marking_dict(self, i: int) -> dict[str, int]:
        """Marking `i` as {place id: count} for the places that hold tokens."""
        ids = self.net.place_ids
        return {ids[p]: n for p, n in self._sparse[i]}

    def raise_if_incomplete(self) -> None:
        """Raise ReachabilityError with `message` unless the exploration was complete."""
        if not self.complete:
            raise ReachabilityError(self.message)

    def summary(self) -> str:
        """A few lines for a CLI: size, completeness, bound, deadlocks, dead transitions."""
        lines = [f"{len(self.markings)} markings, {self.n_edges} edges" + ("" if self.complete else " (incomplete)")]
        if self.message:
            lines.append(self.message)
        if self.unbounded is None:
            lines.append(f"max tokens in a place: {self.max_bound}")
        lines.append(f"deadlocks: {len(self.deadlocks)}")
        dead = self.dead_transitions
        if dead:
            lines.append("dead transitions: " + ", ".join(self.transition_names(dead)))
        return "\n".join(lines)

    def __repr__(self) -> str:
        state = "complete" if self.complete else "incomplete"
        return f"<Reachability of {self.net.name!r}: {len(self.markings)} markings, {self.n_edges} edges, {state}>"

    # -- internals -----------------------------------------------------------------------------

    def _matcher(self, pred: Predicate) -> Callable[[int], bool]:
        """`pred` as a test of a marking index ({place: count} tests read the sparse form)."""
        if isinstance(pred, Mapping) and not callable(pred):
            need = [(self.net.place(pid), int(n)) for pid, n in pred.items()]
            store = self._sparse

            def test(i: int) -> bool:
                counts = dict(store[i])
                return all(counts.get(p, 0) >= n for p, n in need)

            return test
        check = _predicate(self.net, pred)
        view = self.markings
        return lambda i: check(view[i])

    def _check_expanded(self, i: int) -> None:
        if not 0 <= i < self.n_expanded:
            if 0 <= i < len(self.markings):
                raise ReachabilityError(f"marking {i} was reached but not expanded: {self.message}")
            raise IndexError(f"no marking {i}")

    def _reverse(self) -> tuple[list[int], list[int], list[int]]:
        """Compressed rows of the reversed graph: (row starts, sources, transitions)."""
        if self._rev is None:
            n = len(self._sparse)
            counts = [0] * (n + 1)
            for j in self._dst:
                counts[j + 1] += 1
            for j in range(n):
                counts[j + 1] += counts[j]
            fill = counts[:-1].copy()
            src = [0] * len(self._dst)
            via = [0] * len(self._dst)
            s = self._start
            for i in range(self.n_expanded):
                for k in range(s[i], s[i + 1]):
                    j = self._dst[k]
                    src[fill[j]] = i
                    via[fill[j]] = self._via[k]
                    fill[j] += 1
            self._rev = (counts, src, via)
        return self._rev


def _initial(net: PetriNet, initial: Sequence[int] | None) -> Marking:
    m = net.initial_marking() if initial is None else tuple(int(x) for x in initial)
    if len(m) != net.n_places:
        raise NetError(f"initial marking has {len(m)} entries, the net has {net.n_places} places")
    if any(x < 0 for x in m):
        raise NetError("initial marking has a negative count")
    return m


def explore(net: PetriNet, initial: Sequence[int] | None = None, max_markings: int = 100_000) -> Reachability:
    """Breadth-first reachability graph of `net` from `initial` (its own initial marking by default).

    Stops at the first proof of unboundedness, or when `max_markings` markings are stored and
    another would be added; both give `complete=False` and a `message`. Work and memory per
    marking grow with its marked places and enabled transitions, not with the net's size.
    """
    if max_markings < 1:
        raise ValueError(f"max_markings must be at least 1, got {max_markings}")
    idx = net.index
    m0 = _initial(net, initial)
    delta = idx.delta
    affected = idx.affected
    affected_set = [frozenset(a) for a in affected]
    may_grow = any(sum(v for _, v in d) > 0 for d in delta)
    inhibited = [frozenset(p for p, _ in row) for row in idx.inhib]
    has_inhib = any(inhibited)
    pre, inhib = idx.pre, idx.inhib

    def enabled_in(counts: dict[int, int], t: int) -> bool:
        for p, w in pre[t]:
            if counts.get(p, 0) < w:
                return False
        for p, w in inhib[t]:
            if counts.get(p, 0) >= w:
                return False
        return True

    s0 = to_sparse(m0)
    markings: list[Sparse] = [s0]
    index: dict[Sparse, int] = {s0: 0}
    parent: list[int] = [-1]
    parent_via: list[int] = [-1]
    start: list[int] = [0]
    via: list[int] = []
    dst: list[int] = []
    # Enabled transitions of reached markings not yet expanded (dropped once expanded).
    pending: list[list[int] | None] = [net.enabled(m0)]
    # For the covering check: token sum of each marking, and the nearest ancestor with a smaller sum.
    tsum: list[int] = [sum(m0)]
    lower: list[int] = [-1]

    unbounded: Unbounded | None = None
    message = ""
    i = 0
    while i < len(markings):
        m = dict(markings[i])
        en = pending[i]
        pending[i] = None
        assert en is not None
        n_before = len(markings)
        overflow = False
        for t in en:
            m2 = dict(m)
            for p, v in delta[t]:
                n = m2.get(p, 0) + v
                if n:
                    m2[p] = n
                else:
                    del m2[p]
            key = tuple(sorted(m2.items()))
            j = index.get(key)
            if j is None:
                j = len(markings)
                if j >= max_markings:
                    overflow = True
                    break
                index[key] = j
                markings.append(key)
                parent.append(i)
                parent_via.append(t)
                affs = affected_set[t]
                en2 = [u for u in en if u not in affs]
                for u in affected[t]:
                    if enabled_in(m2, u):
                        en2.append(u)
                en2.sort()
                pending.append(en2)
                if may_grow:
                    s2 = tsum[i] + sum(v for _, v in delta[t])
                    c = i
                    while c >= 0 and tsum[c] >= s2:
                        c = lower[c]
                    tsum.append(s2)
                    lower.append(c)
                    if unbounded is None and c >= 0:
                        unbounded = _covered(net, m2, j, c, markings, parent, parent_via, tsum, lower,
                                             inhibited if has_inhib else None)
            via.append(t)
            dst.append(j)
        if overflow:
            # Roll back the partial expansion so edges exist exactly for expanded markings.
            del via[start[i] :], dst[start[i] :]
            for k in range(n_before, len(markings)):
                del index[markings[k]]
            del markings[n_before:], parent[n_before:], parent_via[n_before:], pending[n_before:]
            if may_grow:
                del tsum[n_before:], lower[n_before:]
            pending[i] = en
            message = (f"stopped at max_markings={max_markings}: {len(markings)} markings found, "
                       f"{i} fully explored; results are partial")
            if unbounded is not None:
                message = _unbounded_message(net, unbounded) + "; " + message
            break
        start.append(len(via))
        i += 1
        if unbounded is not None:
            message = _unbounded_message(net, unbounded)
            break
    complete = not message
    return Reachability(net, markings, index, parent, parent_via, start, via, dst, complete, message, unbounded)


def _covered(
    net: PetriNet,
    m2: dict[int, int],
    j: int,
    c: int,
    markings: list[Sparse],
    parent: list[int],
    parent_via: list[int],
    tsum: list[int],
    lower: list[int],
    inhibited: list[frozenset[int]] | None,
) -> Unbounded | None:
    """An ancestor of marking `j` that `m2` strictly covers (a valid pumping loop), else None.

    Only ancestors with a smaller token sum can be strictly covered; `c` is the nearest one and
    `lower` skips runs of ancestors whose sum is too large.
    """
    s2 = tsum[j]
    a = c
    while a >= 0:
        if tsum[a] < s2:
            ma = markings[a]
            if all(m2.get(p, 0) >= n for p, n in ma):
                found = _pumping(net, m2, j, a, dict(ma), parent, parent_via, inhibited)
                if found is not None:
                    return found
            a = parent[a]
        else:
            a = lower[a]
    return None


def _pumping(
    net: PetriNet,
    m2: dict[int, int],
    j: int,
    a: int,
    ma: dict[int, int],
    parent: list[int],
    parent_via: list[int],
    inhibited: list[frozenset[int]] | None,
) -> Unbounded | None:
    """The Unbounded proof for `ancestor a <= m2`, unless an inhibitor arc could stop the repetition."""
    loop: list[int] = []
    k = j
    while k != a:
        loop.append(parent_via[k])
        k = parent[k]
    loop.reverse()
    grow = tuple(sorted(p for p, n in m2.items() if n > ma.get(p, 0)))
    if inhibited is not None:
        blocked = set().union(*(inhibited[t] for t in loop))
        if blocked.intersection(grow):
            return None
    prefix: list[int] = []
    k = a
    while k > 0:
        prefix.append(parent_via[k])
        k = parent[k]
    prefix.reverse()
    return Unbounded(
        places=grow,
        place_ids=tuple(net.place_ids[p] for p in grow),
        ancestor=a,
        marking=j,
        prefix=tuple(prefix),
        loop=tuple(loop),
    )


def _unbounded_message(net: PetriNet, u: Unbounded) -> str:
    names = net.transition_ids
    places = ", ".join(repr(p) for p in u.place_ids)
    prefix = " ".join(names[t] for t in u.prefix) or "(nothing)"
    loop = " ".join(names[t] for t in u.loop)
    return (f"net is unbounded: place(s) {places} grow without bound; "
            f"fire {prefix} from the initial marking, then repeat {loop}")
