"""What a plan's `learning:` block gives the learner: state features (visited flags, declared
conditions, `last:` groups), the level in or out of the state, rewarded steps, owned choices."""

from __future__ import annotations

import pytest

from pnpy.core.executable import scripted_factory
from pnpy.core.executor import Executor
from pnpy.learning.mdp import Deployment, MdpState
from pnpy.learning.session import LearningSession
from tests.helpers.yamlplan import error_of, plan_of

MINI = """\
plan: mini
conditions: [asked]
learning:
  actions: [a, b, c]
  features: [b, asked, last: "[ab]"]
  reward: [c]
  level: false
  choices: [first]
steps:
  - choice: first
    options: [a, {option: b, once: true}]
  - c
  - goal
"""


class Conditions:
    def __init__(self, true: set[str] | None = None) -> None:
        self.true = true or set()

    def value(self, atom: str) -> bool:
        return atom in self.true


def run(dep: Deployment, conditions: Conditions, policy: str = "static"):
    session = LearningSession(dep, policy=policy, seed=3)
    ex = Executor(dep.plans["mini"], scripted_factory({}, 1), conditions)
    session.begin_episode(ex)
    ex.run(200)
    return session.end_episode()


@pytest.fixture
def mini() -> Deployment:
    return Deployment([plan_of(MINI)])


def test_features_are_flags_then_conditions_then_last_groups(mini: Deployment) -> None:
    assert (mini.n_place_flags, mini.n_condition_flags, mini.n_last_flags) == (1, 1, 2)
    assert mini.last_groups["mini"] == [("a", "b")]
    steps = run(mini, Conditions({"asked"}))
    assert [s.action for s in steps] == ["a", "c"]
    assert steps[0].state.flags == (0, 1, 0, 0)  # nothing started yet; asked read as true
    assert steps[0].next_state.flags == (0, 1, 1, 0)  # `a` started last
    assert steps[1].next_state.flags == (0, 1, 1, 0)  # `c` is in no group: `a` stays the last


def test_rewarded_steps_are_the_plans_and_the_others_pay_zero(mini: Deployment) -> None:
    steps = run(mini, Conditions())
    assert steps[0].reward == 0.0  # `a` is not in `learning: reward:`
    assert 1 / 3 <= steps[1].reward <= 2 / 3  # `c` pays U(bin) of its level (MEDIUM: no samples)
    paper = Deployment([plan_of(MINI)], condition_features=False, reward_all_steps=True)
    assert paper.paid == {"a", "b", "c"} and paper.n_flags == 1 and paper.level_in_state


def test_without_the_level_states_that_differ_only_in_level_are_one(mini: Deployment) -> None:
    low = MdpState("mini", (0, 0, 1, 0), "a", "LOW")
    high = MdpState("mini", (0, 0, 1, 0), "a", "HIGH")
    assert not mini.level_in_state
    assert mini.encode(low) == mini.encode(high)
    assert low.key() != high.key()  # the store still records the level seen


def test_a_choice_the_learner_does_not_own_follows_the_plan() -> None:
    text = MINI.replace("choices: [first]", "choices: []")
    dep = Deployment([plan_of(text)])
    for seed in range(5):
        session = LearningSession(dep, policy="random", seed=seed)
        ex = Executor(dep.plans["mini"], scripted_factory({}, 1), Conditions())
        session.begin_episode(ex)
        ex.run(200)
        assert [s.action for s in session.end_episode()] == ["a", "c"]  # document order, never b


@pytest.mark.parametrize(
    "old,new,message",
    [
        (
            "features: [b, asked",
            "features: [b, askd",
            "matches no `once` option and no declared condition (did you mean 'asked'?)",
        ),
        ('last: "[ab]"', 'last: "z*"', "`last:` 'z*' matches no learning action"),
        ("reward: [c]", "reward: [d*]", "`learning: reward:` 'd*' matches no learning action"),
        (
            "choices: [first]",
            "choices: [frist]",
            "`learning: choices:` 'frist' is not a choice point of this plan (did you mean 'first'?)",
        ),
        ("level: false", "level: maybe", "`learning: level:` must be true or false"),
    ],
)
def test_mistakes_in_the_learning_block_are_located(old: str, new: str, message: str) -> None:
    text = MINI.replace(old, new)
    assert text != MINI
    err = error_of(text)
    assert err.startswith("plan.yaml:") and message in err
    line = next(i for i, ln in enumerate(text.splitlines(), 1) if new.split(":")[0].strip() in ln)
    assert err.split(":")[1] == str(line)
