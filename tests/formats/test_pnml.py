"""PNML reading and writing in the PNP dialect, on pnpy's own fixtures."""

from __future__ import annotations

from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from pnpy.core.diagnostics import Location
from pnpy.core.plan import PlanBuilder
from pnpy.formats.loader import load_plan
from pnpy.formats.pnml import read_pnml, write_pnml
from tests.helpers import FIXTURES

PNML = FIXTURES / "pnml"


def signature(plan) -> tuple:
    """Everything that defines a plan's behaviour, independent of ids order in the file."""
    net = plan.net
    places = sorted((p.id, p.name, net.initial[p.index]) for p in plan.places)
    transitions = sorted((t.id, t.name) for t in plan.transitions)
    arcs = sorted(
        (
            net.transition_ids[a.transition] if a.output else net.place_ids[a.place],
            net.place_ids[a.place] if a.output else net.transition_ids[a.transition],
            a.weight,
            a.inhibitor,
        )
        for a in net.arcs
    )
    return plan.name, places, transitions, arcs


def test_labels_are_read() -> None:
    plan = load_plan(PNML / "sequence.pnml")
    assert plan.name == "sequence"
    assert plan.actions == ["greet", "goto_door"]
    assert [p.index for p in plan.places if p.label.goal] == [4]
    end = plan.transitions[3]
    assert [str(c) for c in end.calls] == ["goto_door.end"]  # bare `end` applies to the input place
    assert end.guard_text == "goto_door.finished" and end.default_guard


def test_order_independent_and_default_values() -> None:
    plan = load_plan(PNML / "unordered.pnml")
    assert plan.name == "reorder"  # from the PLAN NAME comment
    net = plan.net
    assert net.initial[net.place("in")] == 2
    assert dict(net.inputs(net.transition("pick"))) == {net.place("in"): 2}


def test_inhibitor_arc() -> None:
    plan = load_plan(PNML / "interrupt.pnml")
    net = plan.net
    t0 = net.transition("t0")
    assert dict(net.inhibitors(t0)) == {net.place("busy"): 1}
    assert net.is_enabled(net.initial, t0)
    blocked = list(net.initial)
    blocked[net.place("busy")] = 1
    assert not net.is_enabled(blocked, t0)


def test_explicit_and_implicit_calls_order() -> None:
    plan = load_plan(PNML / "forkjoin.pnml")
    fork = plan.transitions[plan.net.transition("fork")]
    assert [str(c) for c in fork.calls] == ["wave.start", "wave.start", "say.start"]
    assert [len(c.places) for c in fork.calls] == [1, 1, 1]
    er = plan.transitions[plan.net.transition("er")]
    assert er.guard_text == "wave.finished"  # only the first end call gives the default guard


def test_subplan_resolved_by_file_name() -> None:
    plan = load_plan(PNML / "parent.pnml")
    assert set(plan.subplans) == {"child"}
    assert plan.subplans["child"].actions == ["beep"]


def test_round_trip_of_fixtures(tmp_path: Path) -> None:
    for path in sorted(PNML.glob("*.pnml")):
        plan = load_plan(path)
        out = tmp_path / path.name
        out.write_text(write_pnml(plan))
        again = load_plan(out)
        assert signature(again) == signature(plan), path.name


def test_written_files_carry_positions(tmp_path: Path) -> None:
    plan = load_plan(PNML / "sequence.pnml")  # has no graphics at all
    text = write_pnml(plan)
    assert text.count("<position") == len(plan.places) + len(plan.transitions) + 1  # + the name comment
    again = read_pnml(text.encode(), "x.pnml")
    assert all(p.position is not None for p in again.places)
    assert len({p.position for p in again.places}) == len(again.places)  # no two on one spot


# -- property test of the round trip ----------------------------------------------------

place_labels = st.sampled_from(["", "P", "init", "wait.exec", "goal", "fail", "goal(2)", "ex.look", "stopped fail", "a b"])
transition_labels = st.sampled_from(["", "T", "[c] x", "[(and a (not b))]", "[a && !b]", "fork", "[] join"])


@st.composite
def random_plans(draw):
    n_p = draw(st.integers(1, 8))
    n_t = draw(st.integers(0, 8))
    b = PlanBuilder("rt", "rt.pnml")
    for i in range(n_p):
        b.add_place(f"p{i}", draw(place_labels), draw(st.integers(0, 3)), Location("rt.pnml"))
    for j in range(n_t):
        b.add_transition(f"t{j}", draw(transition_labels), Location("rt.pnml"))
    arc = st.tuples(st.integers(0, n_p - 1), st.integers(0, max(n_t - 1, 0)), st.booleans(), st.integers(1, 3))
    pairs = draw(st.lists(arc, max_size=20))
    seen = set()
    for p, t, out, w in pairs if n_t else []:
        key = (p, t, out)
        if key in seen:
            continue
        seen.add(key)
        if out:
            b.add_arc(f"t{t}", f"p{p}", w, Location("rt.pnml"))
        else:
            b.add_arc(f"p{p}", f"t{t}", w, Location("rt.pnml"), inhibitor=draw(st.booleans()) and w == 1)
    return b.build()


@settings(max_examples=150, deadline=None)
@given(random_plans())
def test_write_then_read_gives_the_same_plan(plan) -> None:
    again = read_pnml(write_pnml(plan).encode(), "rt.pnml")
    assert signature(again) == signature(plan)
    assert [t.guard_text for t in again.transitions] == [t.guard_text for t in plan.transitions]
    assert [p.outcome for p in again.places] == [p.outcome for p in plan.places]
