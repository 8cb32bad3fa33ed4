"""The session's policies as objects (pnpy.learning.policies): the executor's ChoicePolicy,
switched by assigning another object or by name."""

from __future__ import annotations

import pytest

from pnpy.core.executable import scripted_factory
from pnpy.core.executor import Executor
from pnpy.learning.mdp import load_deployment
from pnpy.learning.policies import (
    ExternalPolicy,
    GreedyPolicy,
    RandomPolicy,
    SessionPolicy,
    StaticPolicy,
    UcbviPolicy,
    policy_named,
)
from pnpy.learning.session import LearningSession
from tests.helpers import ROOT


class Conditions:
    def value(self, atom: str) -> bool:
        return False


@pytest.fixture(scope="module")
def deployment():
    return load_deployment([str(ROOT / "plans" / "museum" / "tour.yaml")])


def test_built_in_policies_by_name() -> None:
    kinds = {"static": StaticPolicy, "ucbvi": UcbviPolicy, "greedy": GreedyPolicy, "random": RandomPolicy}
    for name, cls in kinds.items():
        policy = policy_named(name)
        assert type(policy) is cls and policy.name == name
    with pytest.raises(ValueError, match="unknown policy 'clever'"):
        policy_named("clever")


def test_the_executor_gets_the_session_policy_and_switches_with_it(deployment) -> None:
    session = LearningSession(deployment, policy="static")
    assert isinstance(session.policy, StaticPolicy) and session.policy_name == "static"
    ex = Executor(deployment.plans["religion"], scripted_factory({}, 1), Conditions())
    session.begin_episode(ex)
    assert ex.policy is session.policy
    for _ in range(8):
        ex.step()
    greedy = GreedyPolicy()
    session.policy = greedy
    assert ex.policy is greedy and session.policy_name == "greedy" and greedy.session is session
    session.policy_name = "random"
    assert isinstance(ex.policy, RandomPolicy)
    ex.run(400)
    steps = session.end_episode()
    assert steps[0].policy == "static" and steps[-1].policy == "random"
    with pytest.raises(ValueError, match="unknown policy"):
        session.policy_name = "clever"


def test_a_policy_belongs_to_one_session(deployment) -> None:
    policy = RandomPolicy()
    LearningSession(deployment, policy=policy)
    with pytest.raises(ValueError, match="another learning session"):
        LearningSession(deployment, policy=policy)


def test_an_external_policy_decides_the_real_choices(deployment) -> None:
    asked: list[tuple[int, int, tuple[int, ...]]] = []

    def decide(h: int, s: int, allowed: tuple[int, ...]) -> int:
        asked.append((h, s, allowed))
        return allowed[-1]

    session = LearningSession(deployment, policy=ExternalPolicy(decide, name="mine"))
    session.learn = False
    ex = Executor(deployment.plans["art"], scripted_factory({}, 1), Conditions())
    session.begin_episode(ex)
    ex.run(2000)
    steps = session.end_episode()
    assert asked and all(len(allowed) > 1 and list(allowed) == sorted(allowed) for _, _, allowed in asked)
    assert {s.policy for s in steps} == {"mine"}
    assert session.last_episode is not None and session.last_episode.steps == steps


def test_a_policy_outside_a_session_says_so() -> None:
    with pytest.raises(RuntimeError, match="not bound"):
        SessionPolicy().choose(None)  # type: ignore[arg-type]
