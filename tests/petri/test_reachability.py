"""Reachability on small nets whose answers are worked out by hand, plus consistency properties."""

from __future__ import annotations

import pytest
from hypothesis import given, settings

from pnpy.petri.net import NetError, PetriNet
from pnpy.petri.reachability import ReachabilityError, at_least, explore
from tests.helpers.petri_strategies import net_of, random_nets


def ring(n: int, name: str = "c", net: PetriNet | None = None) -> PetriNet:
    """A ring of n places c0..c(n-1) with one token in c0, transitions name_t0.."""
    net = net or PetriNet(name="ring")
    for i in range(n):
        net.add_place(f"{name}{i}", 1 if i == 0 else 0)
    for i in range(n):
        net.add_transition(f"{name}_t{i}")
        net.add_arc(f"{name}{i}", f"{name}_t{i}")
        net.add_arc(f"{name}_t{i}", f"{name}{(i + 1) % n}")
    return net


def fork_join() -> PetriNet:
    """init -fork-> a1, b1; ta: a1->a2; tb: b1->b2; join: a2, b2 -> end."""
    return net_of(
        {"init": 1, "a1": 0, "a2": 0, "b1": 0, "b2": 0, "end": 0},
        [("init", "fork"), ("fork", "a1"), ("fork", "b1"), ("a1", "ta"), ("ta", "a2"),
         ("b1", "tb"), ("tb", "b2"), ("a2", "join"), ("b2", "join"), ("join", "end")],
        ["fork", "ta", "tb", "join"],
    )


def test_cycle() -> None:
    r = explore(ring(3))
    # The token sits in c0, c1 or c2: three markings, one edge out of each.
    assert r.complete and r.message == "" and r.unbounded is None
    assert r.markings == [(1, 0, 0), (0, 1, 0), (0, 0, 1)]
    assert sorted(r.edges) == [(0, 0, 1), (1, 1, 2), (2, 2, 0)]
    assert r.successors(2) == [(2, 0)]
    assert r.predecessors(0) == [(2, 2)]
    assert r.deadlocks == [] and r.dead_transitions == []
    assert r.bounds == [1, 1, 1] and r.is_safe() and r.is_k_bounded(1)
    assert r.path_to(2) == [0, 1]
    assert r.path(2, 1) == [2, 0]


def test_fork_join() -> None:
    r = explore(fork_join())
    net = r.net
    # init; {a1,b1}; {a2,b1}; {a1,b2}; {a2,b2}; end: the branches interleave in 2 orders.
    assert len(r) == 6 and r.n_edges == 6 and r.complete
    end = r.index_of((0, 0, 0, 0, 0, 1))
    assert r.deadlocks == [end]
    assert r.marking_dict(1) == {"a1": 1, "b1": 1}
    assert r.enabled(1) == [net.transition("ta"), net.transition("tb")]
    path = r.find({"end": 1})
    assert path is not None and r.transition_names(path) == ["fork", "ta", "tb", "join"]
    both = r.index_of((0, 0, 1, 0, 1, 0))
    assert sorted(s for s, _ in r.predecessors(both)) == sorted([r.index_of((0, 0, 1, 1, 0, 0)),
                                                                r.index_of((0, 1, 0, 0, 1, 0))])
    assert r.is_safe() and r.dead_transitions == []
    assert r.reaching({"end": 1}) == set(range(6))  # the goal is reachable from everywhere


def test_deadlocking_net_and_dead_transition() -> None:
    # p chooses t1 (-> q) or t2 (-> r); t3 needs r AND s, and s is never marked.
    net = net_of({"p": 1, "q": 0, "r": 0, "s": 0, "goal": 0},
                 [("p", "t1"), ("t1", "q"), ("p", "t2"), ("t2", "r"), ("r", "t3"), ("s", "t3"), ("t3", "goal")],
                 ["t1", "t2", "t3"])
    r = explore(net)
    assert len(r) == 3 and r.complete
    assert [r.markings[i] for i in r.deadlocks] == [(0, 1, 0, 0, 0), (0, 0, 1, 0, 0)]
    assert r.dead_transitions == [net.transition("t3")]
    assert r.reachable({"goal": 1}) is False and r.find({"goal": 1}) is None
    assert r.reachable(lambda m: m[net.place("r")] == 1)
    # Only markings satisfying the predicate can reach it: no marking can reach goal.
    assert r.reaching(at_least(net, {"goal": 1})) == set()
    assert r.reaching({"q": 1}) == {0, r.index_of((0, 1, 0, 0, 0))}


def test_two_philosophers_deadlock() -> None:
    # Each process takes fork f1 or f2 first; taking one each blocks both forever.
    net = net_of(
        {"idle1": 1, "idle2": 1, "f1": 1, "f2": 1, "has1": 0, "has2": 0, "eat1": 0, "eat2": 0},
        [("idle1", "take1"), ("f1", "take1"), ("take1", "has1"), ("has1", "eat1t"), ("f2", "eat1t"),
         ("eat1t", "eat1"), ("eat1", "done1"), ("done1", "idle1"), ("done1", "f1"), ("done1", "f2"),
         ("idle2", "take2"), ("f2", "take2"), ("take2", "has2"), ("has2", "eat2t"), ("f1", "eat2t"),
         ("eat2t", "eat2"), ("eat2", "done2"), ("done2", "idle2"), ("done2", "f1"), ("done2", "f2")],
        ["take1", "eat1t", "done1", "take2", "eat2t", "done2"],
    )
    r = explore(net)
    assert r.complete and r.is_safe()
    (dl,) = r.deadlocks
    assert r.marking_dict(dl) == {"has1": 1, "has2": 1}
    assert r.transition_names(r.path_to(dl)) == ["take1", "take2"]


def test_unbounded_self_loop_producer() -> None:
    # t tests p and adds a token to q each time: q grows without bound.
    net = net_of({"p": 1, "q": 0}, [("p", "t"), ("t", "p"), ("t", "q")], ["t"])
    r = explore(net)
    u = r.unbounded
    assert u is not None and not r.complete
    assert u.place_ids == ("q",) and u.places == (1,)
    assert u.prefix == () and u.loop == (0,) and u.witness == (0,)
    assert r.markings[u.ancestor] == (1, 0) and r.markings[u.marking] == (1, 1)
    assert "unbounded" in r.message and "'q'" in r.message
    assert r.is_k_bounded(100) is False
    with pytest.raises(ReachabilityError, match="unbounded"):
        r.raise_if_incomplete()


def test_unbounded_after_a_prefix_reports_the_witness() -> None:
    # init -start-> a; a <-> b by t1, t2, and t2 also drops a token in "log" each round.
    net = net_of({"init": 1, "a": 0, "b": 0, "log": 0},
                 [("init", "start"), ("start", "a"), ("a", "t1"), ("t1", "b"), ("b", "t2"), ("t2", "a"),
                  ("t2", "log")],
                 ["start", "t1", "t2"])
    r = explore(net)
    u = r.unbounded
    assert u is not None
    assert u.place_ids == ("log",)
    assert r.transition_names(u.prefix) == ["start"]
    assert r.transition_names(u.loop) == ["t1", "t2"]
    # Replaying the witness reaches the covering marking.
    m = net.initial_marking()
    for t in u.witness:
        m = net.fire(m, t)
    assert m == r.markings[u.marking] == (0, 1, 0, 1)


def test_inhibitor_stops_a_producer_so_the_net_is_bounded() -> None:
    # t adds to q while q < 2: (0)->(1) covers (0), but q feeds t's inhibitor, so no proof.
    net = net_of({"q": 0}, [("q", "t", 2, True), ("t", "q")], ["t"])
    r = explore(net)
    assert r.complete and r.unbounded is None
    assert r.markings == [(0,), (1,), (2,)]
    assert r.deadlocks == [2]
    assert r.bound("q") == 2 and r.max_bound == 2
    assert r.is_k_bounded(2) and not r.is_k_bounded(1) and not r.is_safe()


def test_inhibitor_on_another_place_does_not_hide_unboundedness() -> None:
    net = net_of({"r": 0, "q": 0}, [("r", "t", 1, True), ("t", "q")], ["t"])
    r = explore(net)
    assert r.unbounded is not None and r.unbounded.place_ids == ("q",)


def test_k_bounded_by_weights() -> None:
    # p=2: t moves one token at a time to q; u needs 2 in q and puts 3 in s.
    net = net_of({"p": 2, "q": 0, "s": 0}, [("p", "t"), ("t", "q"), ("q", "u", 2), ("u", "s", 3)], ["t", "u"])
    r = explore(net)
    assert r.markings == [(2, 0, 0), (1, 1, 0), (0, 2, 0), (0, 0, 3)]
    assert r.bounds == [2, 2, 3]
    assert r.is_k_bounded(3) and not r.is_k_bounded(2)
    assert [r.markings[i] for i in r.deadlocks] == [(0, 0, 3)]


def test_bound_hit_gives_a_partial_result_not_an_exception() -> None:
    net = ring(5, "a", ring(6, "b"))  # 30 reachable markings
    r = explore(net, max_markings=10)
    assert not r.complete and len(r) == 10
    assert "max_markings=10" in r.message
    assert r.unbounded is None
    assert r.deadlocks == []  # markings not yet expanded are never reported as deadlocks
    assert all(i < r.n_expanded and j < len(r) for i, _, j in r.edges)
    assert r.n_edges == 2 * r.n_expanded
    with pytest.raises(ReachabilityError, match="max_markings"):
        r.is_k_bounded(1)
    with pytest.raises(ReachabilityError, match="incomplete"):
        r.reachable(lambda m: sum(m) == 0)
    assert r.reachable(lambda m: m == r.markings[9])
    with pytest.raises(ReachabilityError, match="not expanded"):
        r.successors(len(r) - 1)
    full = explore(net)
    assert full.complete and len(full) == 30 and full.n_edges == 60
    assert explore(net, max_markings=30).complete


def test_initial_override_and_its_errors() -> None:
    net = ring(3)
    r = explore(net, initial=[0, 0, 1])
    assert r.markings[0] == (0, 0, 1) and len(r) == 3
    with pytest.raises(NetError, match="3 places"):
        explore(net, initial=[1, 0])
    with pytest.raises(NetError, match="negative"):
        explore(net, initial=[1, -1, 0])
    with pytest.raises(ValueError, match="max_markings"):
        explore(net, max_markings=0)


def test_product_of_cycles_size() -> None:
    r = explore(ring(4, "a", ring(5, "b", ring(6, "c"))))
    assert len(r) == 4 * 5 * 6 and r.n_edges == 3 * len(r) and r.complete and r.is_safe()


# -- consistency properties on random nets ---------------------------------------------------


@settings(max_examples=150, deadline=None)
@given(net=random_nets())
def test_graph_agrees_with_the_firing_rule(net: PetriNet) -> None:
    r = explore(net, max_markings=300)
    assert r.markings[0] == net.initial_marking()
    assert len(set(r.markings)) == len(r)
    for i in range(r.n_expanded):
        m = r.markings[i]
        assert r.enabled(i) == net.enabled(m)
        for t, j in r.successors(i):
            assert net.fire(m, t) == r.markings[j]
    for i in range(len(r)):  # BFS tree paths replay to their marking
        m = net.initial_marking()
        for t in r.path_to(i):
            m = net.fire(m, t)
        assert m == r.markings[i]
    if r.unbounded is not None:
        u = r.unbounded
        a, b = r.markings[u.ancestor], r.markings[u.marking]
        assert all(x >= y for x, y in zip(b, a)) and a != b
        assert set(u.places) == {p for p in range(net.n_places) if b[p] > a[p]}
        m = net.initial_marking()  # the loop really pumps: it stays fireable and keeps growing
        for t in u.prefix + u.loop * 3:
            m = net.fire(m, t)
        assert m == tuple(b[p] + 2 * (b[p] - a[p]) for p in range(net.n_places))
    elif r.complete:
        reached = set(r.markings)
        for m in r.markings:
            assert all(net.fire(m, t) in reached for t in net.enabled(m))
        assert r.deadlocks == [i for i, m in enumerate(r.markings) if not net.enabled(m)]
