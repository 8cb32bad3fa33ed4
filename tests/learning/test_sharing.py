"""Evidence sharing: which states a step also teaches, and at what weight."""

from __future__ import annotations

import pytest

from pnpy.learning.mdp import MdpState, load_deployment
from pnpy.learning.session import LearningSession
from pnpy.learning.sharing import EvidenceSharing
from pnpy.settings import LearnerConfig
from tests.helpers import ROOT

MUSEUM = ROOT / "plans" / "museum" / "tour.yaml"


@pytest.fixture(scope="module")
def deployment():
    return load_deployment([str(MUSEUM)])


def _state(dep, plan: str, shown: set[int], previous: str, terminal: str = "none") -> MdpState:
    flags = tuple(1 if k + 1 in shown else 0 for k in range(dep.n_flags))
    return MdpState(plan, flags, previous, "MEDIUM", terminal)


def _shown(state: MdpState) -> set[int]:
    return {k + 1 for k, f in enumerate(state.flags) if f}


def test_siblings_are_the_same_step_after_as_many_other_exhibits(deployment) -> None:
    sharing = EvidenceSharing(deployment, 0.2)
    s = _state(deployment, "art", {1, 2}, "describeExhibit")
    s2 = _state(deployment, "art", {1, 2, 4}, "gotoExhibit_4")
    pairs = list(sharing.siblings(s, "gotoExhibit_4", s2))
    # art has five exhibits: every other pair of shown exhibits that leaves 4 unshown.
    assert sorted(sorted(_shown(a)) for a, _ in pairs) == [[1, 3], [1, 5], [2, 3], [2, 5], [3, 5]]
    for sibling, sibling_next in pairs:
        assert _shown(sibling_next) == _shown(sibling) | {4}
        assert sibling.previous == "describeExhibit" and sibling_next.previous == "gotoExhibit_4"
        assert deployment.action_id["gotoExhibit_4"] in deployment.admissible(sibling)


def test_a_terminal_step_is_shared_as_terminal(deployment) -> None:
    sharing = EvidenceSharing(deployment, 0.5)
    s = _state(deployment, "tools", {3}, "describeExhibit")
    ended = _state(deployment, "tools", {3}, "endTour", terminal="abandoned")
    pairs = list(sharing.siblings(s, "endTour", ended))
    assert sorted(_shown(a).pop() for a, _ in pairs) == [1, 2, 4, 5]
    assert all(b.terminal == "abandoned" and _shown(b) == _shown(a) for a, b in pairs)


def test_a_step_the_nets_do_not_admit_teaches_nothing(deployment) -> None:
    sharing = EvidenceSharing(deployment, 0.5)
    s = _state(deployment, "art", {1, 2}, "describeExhibit")
    assert list(sharing.siblings(s, "gotoExhibit_1", _state(deployment, "art", {1, 2}, "gotoExhibit_1"))) == []


@pytest.mark.parametrize("weight", [0.0, -0.1, 1.5])
def test_weight_outside_0_1_is_refused(deployment, weight: float) -> None:
    with pytest.raises(ValueError, match="weight"):
        EvidenceSharing(deployment, weight)


def test_session_counts_siblings_at_the_weight(deployment) -> None:
    session = LearningSession(deployment, policy="ucbvi", learner=LearnerConfig(share=0.25))
    s = _state(deployment, "art", {1, 2}, "describeExhibit")
    s2 = _state(deployment, "art", {1, 2, 4}, "gotoExhibit_4")
    session.observe(2, s, "gotoExhibit_4", 0.0, s2)
    agent, a = session.agent, deployment.action_id["gotoExhibit_4"]
    assert agent.n_observations == 1
    assert agent.count(deployment.encode(s), a) == pytest.approx(1.0)
    sibling = _state(deployment, "art", {3, 5}, "describeExhibit")
    assert agent.count(deployment.encode(sibling), a) == pytest.approx(0.25)
    # A state with another number of exhibits shown learns nothing from it.
    assert agent.count(deployment.encode(_state(deployment, "art", {3}, "describeExhibit")), a) == 0.0
    alone = LearningSession(deployment, policy="ucbvi", learner=LearnerConfig(share=0.0))
    alone.observe(2, s, "gotoExhibit_4", 0.0, s2)
    assert alone.agent.count(deployment.encode(sibling), a) == 0.0


def test_shared_evidence_is_a_prior_of_bounded_strength() -> None:
    from pnpy.learning.ucbvi import UCBVI

    agent = UCBVI(4, 2, 3, shared_cap=0.5)
    for _ in range(4):
        agent.observe(0, 1, 0, 1.0, 2, weight=0.2)
    assert agent.count(1, 0) == pytest.approx(0.5)  # 0.2 + 0.2 + the 0.1 left
    agent.observe(0, 1, 0, 0.0, 3)
    agent.observe(0, 1, 0, 0.0, 3, weight=0.2)  # the cap is spent: ignored
    assert agent.count(1, 0) == pytest.approx(1.5) and agent.n_observations == 1
    agent.end_episode()
    greedy = UCBVI(4, 2, 3)
    greedy.observe(0, 1, 0, 1.0, 2, weight=0.2)
    greedy.observe(0, 1, 0, 1.0, 2, weight=0.2)
    assert greedy.count(1, 0) == pytest.approx(0.4)  # no cap by default
    with pytest.raises(ValueError, match="weight"):
        greedy.observe(0, 1, 0, 1.0, 2, weight=1.5)
    with pytest.raises(ValueError, match="shared_cap"):
        UCBVI(4, 2, 3, shared_cap=0)


@pytest.fixture(scope="module")
def asked_deployment(tmp_path_factory):
    """The museum plans with the `visitorAsked` condition as a state bit."""
    folder = tmp_path_factory.mktemp("asked")
    for f in MUSEUM.parent.iterdir():
        if f.is_file():
            (folder / f.name).write_bytes(f.read_bytes())
    plan = folder / MUSEUM.name
    plan.write_text(plan.read_text().replace("  features: [gotoExhibit_*]", "  features: [gotoExhibit_*, visitorAsked]", 1))
    return load_deployment([str(plan)])


def test_across_conditions_a_step_also_teaches_the_other_condition_values(asked_deployment) -> None:
    dep = asked_deployment
    assert dep.n_condition_flags == 1
    n = dep.n_place_flags

    def state(shown: set[int], asked: int, previous: str) -> MdpState:
        place = tuple(1 if k + 1 in shown else 0 for k in range(n))
        rest = (asked,) + (0,) * (dep.n_flags - n - 1)
        return MdpState("art", place + rest, previous, "MEDIUM", "none")

    s, s2 = state({1, 2}, 1, "describeExhibit"), state({1, 2, 4}, 0, "gotoExhibit_4")
    plain = list(EvidenceSharing(dep, 0.2).siblings(s, "gotoExhibit_4", s2))
    across = list(EvidenceSharing(dep, 0.2, across_conditions=True).siblings(s, "gotoExhibit_4", s2))
    assert all(a.flags[n] == 1 for a, _ in plain)  # the plain siblings keep the condition bit
    extra = [pair for pair in across if pair not in plain]
    # the state itself and each plain sibling, with visitorAsked the other way round
    assert len(extra) == len(plain) + 1
    assert (state({1, 2}, 0, "describeExhibit"), s2) in extra
    for sibling, sibling_next in extra:
        assert sibling.flags[n] == 0 and sibling_next.flags[n:] == s2.flags[n:]
        assert sibling.flags[:n] in {a.flags[:n] for a, _ in plain} | {s.flags[:n]}
    # nothing for a step the nets do not admit
    assert list(EvidenceSharing(dep, 0.2, across_conditions=True).siblings(s, "gotoExhibit_1", s2)) == []


def test_across_conditions_changes_nothing_without_condition_bits(deployment) -> None:
    s = _state(deployment, "art", {1, 2}, "describeExhibit")
    s2 = _state(deployment, "art", {1, 2, 4}, "gotoExhibit_4")
    assert list(EvidenceSharing(deployment, 0.2, across_conditions=True).siblings(s, "gotoExhibit_4", s2)) == list(
        EvidenceSharing(deployment, 0.2).siblings(s, "gotoExhibit_4", s2)
    )
