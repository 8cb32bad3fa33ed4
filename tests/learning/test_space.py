"""Plans to MDP: the museum tours' admissible successors equal Table I of the paper."""

from __future__ import annotations

from pathlib import Path

import pytest

from pnpy.learning.mdp import Deployment, MdpState, load_deployment
from pnpy.learning.session import state_from_key
from tests.helpers import ROOT, run_cli

MUSEUM = ROOT / "plans" / "museum" / "tour.yaml"

# Table I: id -> successors; "c" = grey (only while not executed yet), "d" = death tour only.
TABLE_I = {
    0: {0: "", 1: "c"},
    1: {2: "", 3: "", 4: "", 5: "", 6: "", 7: "d"},
    2: {8: ""}, 3: {8: ""}, 4: {8: ""}, 5: {8: ""}, 6: {8: ""}, 7: {8: "d"},
    8: {2: "c", 3: "c", 4: "c", 5: "c", 6: "c", 7: "cd", 9: "", 10: ""},
    9: {2: "c", 3: "c", 4: "c", 5: "c", 6: "c", 7: "cd", 10: ""},
    10: {0: ""},
}


@pytest.fixture(scope="module")
def museum() -> Deployment:
    """The museum with the paper's state <v, n, a_p, e, t> (no condition features)."""
    return load_deployment([str(MUSEUM)], condition_features=False)


@pytest.fixture(scope="module")
def museum_pnpy() -> Deployment:
    """The museum as pnpy learns it: the plan's features and rewarded steps."""
    return load_deployment([str(MUSEUM)])


@pytest.fixture(scope="module")
def museum_asked(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of the museum plans whose learner also sees whether the visitor asked for more."""
    folder = tmp_path_factory.mktemp("museum")
    for f in MUSEUM.parent.iterdir():
        if f.is_file():
            (folder / f.name).write_bytes(f.read_bytes())
    plan = folder / MUSEUM.name
    text = plan.read_text()
    assert "  features: [gotoExhibit_*]" in text
    plan.write_text(text.replace("  features: [gotoExhibit_*]", "  features: [gotoExhibit_*, visitorAsked]", 1))
    return plan


def test_condition_features_add_state_bits_read_from_the_conditions(museum_asked: Path) -> None:
    dep = load_deployment([str(museum_asked)])
    assert (dep.n_place_flags, dep.n_condition_flags, dep.n_flags) == (6, 1, 7)
    assert dep.n_states == 2**7 * 4 * 11 * 3 * 4
    m0 = dep.plans["art"].net.initial
    asked = {"visitorAsked": True}
    assert dep.flags("art", m0, asked.get) == (0,) * 6 + (1,)
    assert dep.flags("art", m0, {}.get) == (0,) * 7
    # C_s and the return bounds ignore the condition bits: the net decides them
    s = dep.state("death", m0, "describeTour", "LOW", conditions=asked.get)
    s_no = dep.state("death", m0, "describeTour", "LOW")
    assert dep.admissible(s) == dep.admissible(s_no) and dep.admissible(s)
    assert dep.admissible_pairs() == 2 * load_deployment([str(museum_asked)], condition_features=False).admissible_pairs()


def test_rewarded_steps_follow_the_plan_unless_every_step_pays(museum_pnpy: Deployment, museum: Deployment) -> None:
    assert museum_pnpy.paid == {"describeExhibit"}
    assert load_deployment([str(MUSEUM)], reward_all_steps=True).paid == set(museum.actions)
    assert museum_pnpy.learned_choices["art"] == {"firstExhibit", "afterExhibit", "afterMore"}


def test_return_bounds_count_the_rewarded_steps_still_possible(museum_pnpy: Deployment) -> None:
    dep = museum_pnpy
    start = MdpState("death", (0,) * 7, "describeTour", "MEDIUM")
    assert dep.return_bounds(start) == [6.0] * 6  # any first exhibit: all six still to describe
    one = MdpState("art", (1, 1, 1, 1, 0, 0, 1), "describeExhibit", "HIGH")
    names = [dep.actions[a] for a in dep.admissible(one)]
    assert dict(zip(names, dep.return_bounds(one))) == {"gotoExhibit_5": 1.0, "describeMoreExhibit": 1.0, "endTour": 0.0}


def test_museum_successors_equal_table_one(museum: Deployment) -> None:
    table = museum.successor_table()
    ids = museum.action_id
    got = {}
    for action, row in table.items():
        cells = {}
        for b in row.all:
            mark = "c" if b in row.conditional else ""
            if row.plans[b] != {"death", "tools", "religion", "art"}:
                assert row.plans[b] == {"death"}
                mark += "d"
            cells[ids[b]] = mark
        got[ids[action]] = cells
    assert got == TABLE_I


def test_museum_state_space_is_the_papers(museum: Deployment) -> None:
    assert museum.actions[0] == "doNothing" and museum.actions[10] == "endTour"
    assert museum.n_flags == 6
    assert museum.terminals == ["none", "ended", "stopped", "abandoned"]
    assert museum.n_states == 2**6 * 4 * 11 * 3 * 4
    # every exhibit order is possible: the death tour alone has sum_k 6!/(6-k)! visit prefixes
    decision = museum.decision_states()
    death_flags = {flags for (plan, flags, _prev) in decision if plan == "death"}
    assert len(death_flags) == 2**6


def test_encoding_round_trips(museum: Deployment) -> None:
    s = MdpState("religion", (1, 0, 1, 0, 0, 0), "describeExhibit", "HIGH", "stopped")
    assert museum.decode(museum.encode(s)) == s
    assert state_from_key(s.key()) == s
    assert {museum.encode(museum.decode(i)) for i in range(0, museum.n_states, 97)} == set(range(0, museum.n_states, 97))


def test_allowed_follows_the_marking(museum: Deployment) -> None:
    plan = museum.plans["art"]
    m0 = plan.net.initial
    assert [museum.actions[a] for a in museum.allowed("art", m0)] == ["doNothing", "describeTour"]
    assert museum.return_bounds(museum.state("art", m0, "doNothing", None)) is not None
    assert museum.flags("art", m0) == (0,) * 6


def test_horizon_counts_the_longest_tour(museum: Deployment) -> None:
    # idle, describeTour, 6 x (goto, describe, more), endTour, idle again
    assert museum.horizon == 1 + 1 + 18 + 1 + 1


def test_learn_space_command(museum_asked: Path) -> None:
    res = run_cli("learn", "space", str(MUSEUM))
    assert res.code == 0, res.err
    assert "= 33792 states" in res.out  # the paper's state space
    assert "condition features" not in res.out and "rewarded steps: describeExhibit" in res.out
    res = run_cli("learn", "space", str(museum_asked))
    assert res.code == 0, res.err
    assert "= 67584 states" in res.out  # the paper's 33,792 states x the visitorAsked bit
    assert "condition features: visitorAsked" in res.out
    assert "8 describeExhibit      2*, 3*, 4*, 5*, 6*, 7*+, 9, 10" in res.out


def test_plain_plan_without_choices_is_refused(tmp_path: Path) -> None:
    res = run_cli("learn", "space", str(ROOT / "tests" / "fixtures" / "pnml" / "sequence.pnml"))
    assert res.code == 1 and "no learnable actions" in res.err
