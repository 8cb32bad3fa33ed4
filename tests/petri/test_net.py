"""PetriNet structure errors, the firing rule, and TokenGame's incremental enabled set."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pnpy.petri.net import NetError, NotEnabled, PetriNet, TokenGame
from tests.helpers.petri_strategies import net_of, random_nets

# -- structure errors --------------------------------------------------------------------------


def test_indices_follow_insertion_order() -> None:
    net = PetriNet()
    assert net.add_place("a") == 0
    assert net.add_place("b", 2) == 1
    assert net.add_transition("t") == 0
    assert net.place("b") == 1 and net.transition("t") == 0
    assert net.initial_marking() == (0, 2)
    assert (net.n_places, net.n_transitions) == (2, 1)


@pytest.mark.parametrize("second", ["place", "transition"])
def test_duplicate_id_is_rejected(second: str) -> None:
    net = PetriNet()
    net.add_place("x")
    with pytest.raises(NetError, match="duplicate id 'x'"):
        net.add_place("x") if second == "place" else net.add_transition("x")


def test_arc_to_unknown_node_names_it() -> None:
    net = net_of({"p": 0}, [], ["t"])
    with pytest.raises(NetError, match="no node with id 'ghost'"):
        net.add_arc("p", "ghost")
    with pytest.raises(NetError, match="no node with id 'ghost'"):
        net.add_arc("ghost", "t")


@pytest.mark.parametrize("weight", [0, -1])
def test_bad_weight_is_rejected(weight: int) -> None:
    net = net_of({"p": 0}, [], ["t"])
    with pytest.raises(NetError, match="weight must be a positive integer"):
        net.add_arc("p", "t", weight)


def test_arcs_must_join_a_place_and_a_transition() -> None:
    net = net_of({"p": 0, "q": 0}, [], ["t", "u"])
    with pytest.raises(NetError, match="must join a place and a transition"):
        net.add_arc("p", "q")
    with pytest.raises(NetError, match="must join a place and a transition"):
        net.add_arc("t", "u")


def test_inhibitor_arc_must_start_at_a_place() -> None:
    net = net_of({"p": 0}, [], ["t"])
    with pytest.raises(NetError, match="inhibitor arc must go from a place"):
        net.add_arc("t", "p", inhibitor=True)


def test_negative_initial_marking_and_unknown_lookups() -> None:
    net = PetriNet()
    with pytest.raises(NetError, match="negative initial marking"):
        net.add_place("p", -1)
    with pytest.raises(NetError, match="no place with id 'nope'"):
        net.place("nope")
    with pytest.raises(NetError, match="no transition with id 'nope'"):
        net.transition("nope")


def test_token_game_rejects_a_marking_of_the_wrong_size() -> None:
    net = net_of({"p": 1}, [], [])
    with pytest.raises(NetError, match="1 places"):
        TokenGame(net, [1, 0])


# -- firing rule --------------------------------------------------------------------------------


def test_weights_consume_and_produce() -> None:
    net = net_of({"p": 3, "q": 0}, [("p", "t", 2), ("t", "q", 3)], ["t"])
    g = TokenGame(net)
    assert g.enabled() == [0]
    g.fire(0)
    assert g.snapshot() == (1, 3)
    assert g.enabled() == []  # one token left, the arc needs two
    with pytest.raises(NotEnabled, match="'t' is not enabled"):
        g.fire(0)
    assert g.snapshot() == (1, 3)


def test_parallel_arcs_add_up() -> None:
    net = net_of({"p": 1}, [("p", "t"), ("p", "t")], ["t"])
    assert net.inputs(0) == ((0, 2),)
    assert net.enabled((1,)) == [] and net.enabled((2,)) == [0]


def test_inhibitor_enables_only_below_its_weight() -> None:
    net = net_of({"p": 0, "q": 0}, [("p", "t", 2, True), ("t", "q")], ["t"])
    g = TokenGame(net)
    assert g.is_enabled(0)
    g.add_tokens(0, 1)  # one token: still below 2
    assert g.is_enabled(0)
    g.add_tokens(0, 1)
    assert not g.is_enabled(0)
    g.add_tokens(0, -2)
    assert g.is_enabled(0)
    g.fire(0)
    assert g.snapshot() == (0, 1)  # an inhibitor arc never moves tokens


def test_self_loop_tests_without_consuming() -> None:
    net = net_of({"p": 1, "q": 0}, [("p", "t"), ("t", "p"), ("t", "q")], ["t"])
    assert net.index.delta[0] == ((1, 1),)
    g = TokenGame(net)
    for _ in range(3):
        g.fire(0)
    assert g.snapshot() == (1, 3)
    assert net.is_enabled((0, 3), 0) is False


def test_source_transition_is_always_enabled() -> None:
    net = net_of({"q": 0}, [("src", "q")], ["src"])
    g = TokenGame(net)
    g.fire(0)
    g.fire(0)
    assert g.snapshot() == (2,) and g.enabled() == [0]
    assert net.index.sources == (0,)


def test_net_fire_is_pure_and_checks() -> None:
    net = net_of({"a": 1, "b": 0}, [("a", "t"), ("t", "b")], ["t"])
    m = net.initial_marking()
    assert net.fire(m, 0) == (0, 1)
    assert m == (1, 0)
    with pytest.raises(NotEnabled):
        net.fire((0, 1), 0)


def test_conflict_enabled_list_is_in_index_order() -> None:
    net = net_of({"p": 1, "a": 0, "b": 0}, [("p", "t2"), ("p", "t1"), ("t1", "a"), ("t2", "b")], ["t1", "t2"])
    g = TokenGame(net)
    assert g.enabled() == [0, 1]
    g.fire(1)
    assert g.enabled() == [] and g.snapshot() == (0, 0, 1)


def test_reset_and_add_tokens() -> None:
    net = net_of({"a": 1, "b": 0}, [("a", "t"), ("t", "b"), ("b", "u"), ("u", "a")], ["t", "u"])
    g = TokenGame(net)
    g.fire(0)
    assert g.enabled() == [1]
    g.reset()
    assert g.snapshot() == (1, 0) and g.enabled() == [0]
    g.reset([0, 0])
    assert g.enabled() == []
    g.add_tokens(1, 2)
    assert g.enabled() == [1]
    with pytest.raises(NetError, match="negative count"):
        g.add_tokens(0, -1)


def test_index_is_rebuilt_after_a_structural_change() -> None:
    net = net_of({"p": 1}, [], ["t"])
    assert net.enabled((1,)) == [0]
    net.add_arc("p", "t", 2)
    assert net.enabled((1,)) == []


# -- property tests on random nets ------------------------------------------------------------


def token_change(net: PetriNet, t: int) -> int:
    return sum(w for _, w in net.outputs(t)) - sum(w for _, w in net.inputs(t))


@settings(max_examples=300, deadline=None)
@given(net=random_nets(), data=st.data())
def test_incremental_enabled_set_matches_full_recomputation(net: PetriNet, data: st.DataObject) -> None:
    g = TokenGame(net)
    assert g.enabled() == net.enabled(g.snapshot())
    for _ in range(data.draw(st.integers(0, 30), label="steps")):
        before = g.snapshot()
        enabled = g.enabled()
        if data.draw(st.booleans(), label="poke tokens") or not enabled:
            p = data.draw(st.integers(0, net.n_places - 1), label="place")
            g.add_tokens(p, data.draw(st.integers(-before[p], 3), label="count"))
        else:
            t = data.draw(st.sampled_from(enabled), label="fire")
            g.fire(t)
            after = g.snapshot()
            assert sum(after) - sum(before) == token_change(net, t)
            assert after == net.fire(before, t)
            assert all(n >= 0 for n in after)
        assert g.enabled() == net.enabled(g.snapshot())
        assert all(g.is_enabled(t) == (t in g.enabled()) for t in range(net.n_transitions))


@settings(max_examples=200, deadline=None)
@given(net=random_nets(), data=st.data())
def test_firing_a_disabled_transition_raises_and_changes_nothing(net: PetriNet, data: st.DataObject) -> None:
    g = TokenGame(net)
    for _ in range(data.draw(st.integers(0, 10), label="steps")):
        disabled = [t for t in range(net.n_transitions) if not g.is_enabled(t)]
        if disabled:
            t = data.draw(st.sampled_from(disabled), label="disabled")
            before = g.snapshot()
            with pytest.raises(NotEnabled):
                g.fire(t)
            with pytest.raises(NotEnabled):
                net.fire(before, t)
            assert g.snapshot() == before and g.enabled() == net.enabled(before)
        if not g.enabled():
            break
        g.fire(data.draw(st.sampled_from(g.enabled()), label="enabled"))
