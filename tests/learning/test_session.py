"""The learning session on the museum tours: policies pick inside C_s, steps are recorded."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from pnpy.core.executable import scripted_factory
from pnpy.core.executor import Executor
from pnpy.learning.mdp import load_deployment
from pnpy.learning.migration import LAYOUTS_SETTING
from pnpy.learning.session import LearningSession, state_from_key
from pnpy.learning.store import EpisodeStore
from tests.helpers import ROOT

MUSEUM = ROOT / "plans" / "museum" / "tour.yaml"


@pytest.fixture(scope="module")
def deployment():
    return load_deployment([str(MUSEUM)])


class Conditions:
    def __init__(self, true: set[str] | None = None) -> None:
        self.true = true or set()

    def value(self, atom: str) -> bool:
        return atom in self.true


def run_episode(session: LearningSession, plan_name: str, conditions=None, max_steps: int = 400):
    plan = session.deployment.plans[plan_name]
    ex = Executor(plan, scripted_factory({}, 1), conditions or Conditions())
    session.begin_episode(ex)
    ex.run(max_steps)
    return ex, session.end_episode()


def test_static_policy_is_the_fixed_tour(deployment) -> None:
    session = LearningSession(deployment, policy="static")
    ex, steps = run_episode(session, "tools")
    assert ex.status == "goal" and ex.outcome == "ended"
    actions = [s.action for s in steps]
    expected = ["describeTour"]
    for k in range(1, 6):
        expected += [f"gotoExhibit_{k}", "describeExhibit"]
    assert actions == expected + ["endTour"]
    assert [s.h for s in steps] == list(range(len(steps)))
    assert steps[-1].next_state.terminal == "ended"
    assert all(s.next_state.terminal == "none" for s in steps[:-1])
    assert steps[0].state.previous == "doNothing"  # the plan's declared initial action


def test_static_policy_describes_more_when_asked(deployment) -> None:
    session = LearningSession(deployment, policy="static")
    _, steps = run_episode(session, "art", Conditions({"visitorAsked"}))
    actions = [s.action for s in steps]
    assert actions[:4] == ["describeTour", "gotoExhibit_1", "describeExhibit", "describeMoreExhibit"]


@pytest.mark.parametrize("policy", ["ucbvi", "random", "greedy"])
def test_learning_policies_choose_inside_c_s(deployment, policy: str) -> None:
    session = LearningSession(deployment, policy=policy, seed=3, optimistic_init=True)
    seen_allowed: list[tuple[list[int], int]] = []
    original = session.pick

    def spy(h, s, allowed):
        a = original(h, s, allowed)
        seen_allowed.append((list(allowed), a))
        return a

    session.pick = spy  # type: ignore[method-assign]
    for i in range(30):
        ex, steps = run_episode(session, ["death", "tools", "religion", "art"][i % 4])
        assert ex.status == "goal"
        visited = [s.action for s in steps if s.action.startswith("gotoExhibit")]
        assert len(visited) == len(set(visited))  # each exhibit at most once
    assert seen_allowed and all(a in allowed for allowed, a in seen_allowed)
    assert any(len(allowed) > 1 for allowed, _ in seen_allowed)


def test_ucbvi_explores_beyond_the_static_order(deployment) -> None:
    session = LearningSession(deployment, policy="ucbvi", seed=0, optimistic_init=True)
    orders = set()
    for _ in range(20):
        _, steps = run_episode(session, "death")
        orders.add(tuple(s.action for s in steps))
    assert len(orders) > 5
    assert session.agent.n_visited_pairs > 40


def test_policy_switch_is_recorded_per_step(deployment) -> None:
    session = LearningSession(deployment, policy="static")
    plan = deployment.plans["religion"]
    ex = Executor(plan, scripted_factory({}, 1), Conditions())
    session.begin_episode(ex)
    for _ in range(8):
        ex.step()
    session.policy_name = "random"
    ex.run(400)
    steps = session.end_episode()
    policies = [s.policy for s in steps]
    assert policies[0] == "static" and policies[-1] == "random"


def test_store_records_steps_and_warm_start_rebuilds_the_model(deployment, tmp_path: Path) -> None:
    store = EpisodeStore(tmp_path / "tours.db")
    live = LearningSession(deployment, policy="ucbvi", seed=1, store=store, optimistic_init=True)
    for i in range(12):
        run_episode(live, ["art", "tools"][i % 2])
    assert store.count_episodes() == 12
    rows = list(store.steps())
    assert rows and state_from_key(rows[0].state).plan in {"art", "tools"}
    assert {e.outcome for e in store.episodes()} == {"ended"}
    rebuilt = LearningSession(deployment, policy="ucbvi", seed=1, optimistic_init=True)
    n = rebuilt.warm_start_from_store(store)
    assert n == sum(1 for r in rows if r.h < deployment.horizon)  # steps past the horizon are not learned from
    assert rebuilt.agent.n_visited_pairs == live.agent.n_visited_pairs
    for row in rows[:40]:
        s = deployment.encode(state_from_key(row.state))
        assert rebuilt.agent.q_values(row.h, s) == pytest.approx(live.agent.q_values(row.h, s))
    store.close()


def test_warm_start_reads_another_state_layout_by_meaning_or_skips_it(deployment, tmp_path: Path) -> None:
    """A store written by plans whose learner saw one bit more (the visitorAsked condition):
    with the layout the store recorded, warm start reads each step without that bit; a store
    that recorded none holds states this deployment cannot number, and warm start skips them
    instead of mistaking them for its own; the store warm-starts the plans that wrote it."""
    for f in MUSEUM.parent.iterdir():
        if f.is_file():
            (tmp_path / f.name).write_bytes(f.read_bytes())
    plan = tmp_path / MUSEUM.name
    plan.write_text(plan.read_text().replace("  features: [gotoExhibit_*]", "  features: [gotoExhibit_*, visitorAsked]", 1))
    wider = load_deployment([str(plan)])
    assert wider.n_flags == deployment.n_flags + 1
    store = EpisodeStore(tmp_path / "wide.db")
    run_episode(LearningSession(wider, policy="static", seed=1, store=store), "art")
    steps = list(store.steps())
    assert LearningSession(wider, policy="ucbvi", seed=1).warm_start_from_store(store) == len(steps) > 0
    by_meaning = LearningSession(deployment, policy="ucbvi", seed=1)
    assert by_meaning.warm_start_from_store(store) == len(steps)
    first = state_from_key(steps[0].state)
    narrowed = deployment.encode(replace(first, flags=first.flags[:-1]))
    assert by_meaning.agent.count(narrowed, deployment.action_id[steps[0].action]) == 1.0
    store.set_setting(LAYOUTS_SETTING, {})  # as a store written before layouts were recorded
    narrow = LearningSession(deployment, policy="ucbvi", seed=1)
    assert narrow.warm_start_from_store(store) == 0
    assert narrow.agent.n_visited_pairs == 0
    with pytest.raises(ValueError, match="flags, this deployment"):
        deployment.encode(state_from_key(next(iter(store.steps())).state))
    store.close()


def test_warm_cap_counts_a_pair_the_store_holds_often_as_that_many(deployment, tmp_path: Path) -> None:
    """The static tour takes the same first steps every tour: with `warm_cap`, those pairs count
    as `warm_cap` steps each (their mean kept), pairs seen less often keep every step."""
    from collections import Counter

    from pnpy.settings import LearnerConfig

    with EpisodeStore(tmp_path / "episodes.db") as store:
        for plan in ["art"] * 6 + ["tools"]:
            run_episode(LearningSession(deployment, policy="static", seed=1, store=store), plan)
        steps = [s for s in store.steps() if s.h < deployment.horizon]
        per_pair = Counter((s.state, s.action) for s in steps)
        (often, n_often), = [(k, n) for k, n in per_pair.most_common(1)]
        assert n_often == 6
        full = LearningSession(deployment, policy="ucbvi", seed=1, learner=LearnerConfig(share=0.0))
        capped = LearningSession(deployment, policy="ucbvi", seed=1, learner=LearnerConfig(share=0.0, warm_cap=2))
        assert full.warm_start_from_store(store) == capped.warm_start_from_store(store) == len(steps)
    s, a = deployment.encode(state_from_key(often[0])), deployment.action_id[often[1]]
    assert full.agent.count(s, a) == pytest.approx(6.0)
    assert capped.agent.count(s, a) == pytest.approx(2.0)
    rare = [k for k, n in per_pair.items() if n <= 2]
    assert rare, per_pair
    for state, action in rare[:5]:
        pair = deployment.encode(state_from_key(state)), deployment.action_id[action]
        assert capped.agent.count(*pair) == full.agent.count(*pair) == per_pair[state, action]


def test_unknown_policy_is_refused(deployment) -> None:
    with pytest.raises(ValueError, match="unknown policy"):
        LearningSession(deployment, policy="clever")


def test_last_step_is_written_although_the_recorder_sees_the_end_first(deployment, tmp_path: Path) -> None:
    """The episode recorder is an observer before the session's tracker: its `before_end` hook
    has the session write the last step (with the run's terminal outcome) before it closes."""
    from pnpy.museum.exhibits import load_exhibits
    from pnpy.museum.sim import TourSimulator
    from pnpy.museum.visitor import load_visitor_model

    with EpisodeStore(tmp_path / "episodes.db") as store:
        session = LearningSession(deployment, policy="static", store=store)
        sim = TourSimulator(session, load_exhibits(), load_visitor_model(), seed=3, store=store)
        results = [sim.run_tour("art", 600.0 * i) for i in range(5)]
        episodes = list(store.episodes())
        assert [e.outcome for e in episodes] == [r.outcome for r in results]
        for episode, result in zip(episodes, results):
            steps = list(store.steps(episode.id))
            assert len(steps) == result.actions
            assert [s.h for s in steps] == list(range(len(steps)))
            assert state_from_key(steps[-1].next_state).terminal == result.outcome


def test_an_owner_and_an_episode_id_together_are_refused(deployment) -> None:
    class Owner:
        episode_id = 1

        def before_end(self, hook) -> None:
            pass

    session = LearningSession(deployment)
    ex = Executor(deployment.plans["art"], scripted_factory({}, 1), Conditions())
    with pytest.raises(ValueError, match="not both"):
        session.begin_episode(ex, episode_id=2, owner=Owner())


def test_pnpys_bonus_ranges_over_what_an_option_can_still_earn_the_papers_over_the_horizon(deployment) -> None:
    """The same static tours seen by pnpy's learner and by one with the paper's range: every tried
    option's bonus is at most the paper's, and smaller where the nets allow fewer rewarded steps
    than the steps left; the paper's configuration keeps H - h."""
    from pnpy.museum.study import StudyConfig, learner_of
    from pnpy.settings import LearnerConfig

    assert learner_of(StudyConfig(out=Path("."), paper=True)).bonus_range == "horizon"
    assert learner_of(StudyConfig(out=Path("."))).bonus_range == LearnerConfig().bonus_range == "bound"
    sessions = {
        rng: LearningSession(deployment, policy="static", seed=3, learner=replace(LearnerConfig(share=0.0), bonus_range=rng))
        for rng in ("bound", "horizon")
    }
    seen: dict[str, list] = {}
    for rng, session in sessions.items():
        steps = []
        for _ in range(3):
            _, done = run_episode(session, "art", Conditions({"visitorAsked"}))
            steps += done
        session.agent.end_episode()
        seen[rng] = steps
    keys = [(s.h, s.state) for s in seen["bound"] if s.h < deployment.horizon]
    assert keys == [(s.h, s.state) for s in seen["horizon"] if s.h < deployment.horizon]  # the same tours
    smaller = 0
    for h, state in keys:
        allowed = deployment.admissible(state)
        if not allowed:
            continue
        s = deployment.encode(state)
        bound = sessions["bound"].agent.explain(h, s, allowed)
        horizon = sessions["horizon"].agent.explain(h, s, allowed)
        for a in allowed:
            b, hz = bound[a][1], horizon[a][1]
            assert (b is None) == (hz is None)
            if b is not None and hz is not None:
                assert 0.0 < b <= hz + 1e-12
                smaller += b < hz - 1e-9
    assert smaller > 0
