"""The learning session's choice policies, as objects.

Each policy is the executor's `ChoicePolicy` (`name`, `choose(choice)`) while its session runs
an episode: `LearningSession.begin_episode` gives the executor the session's policy, and
switching policies is assigning another object (`session.policy = GreedyPolicy()`, or by name,
`session.policy_name = "greedy"`). A policy is bound to one session (`bind`), whose deployment,
agent, random generator and episode it reads.

`choose` is shared: candidates that lead to learnable actions are mapped to C_s, and the
policy's `pick(h, s, allowed)` chooses among them; a conflict whose candidates do not all lead
to a learnable action, one of a choice point the learner does not own (`learning: choices:`),
any conflict outside an episode and every conflict of the static policy go to the plan's
defaults (`pnpy.core.choice_defaults`).

- `StaticPolicy` (`static`): the plan's defaults, always;
- `UcbviPolicy` (`ucbvi`): the agent's optimistic choice; it learns (the agent's episode ends
  with the session's);
- `GreedyPolicy` (`greedy`): the agent's greedy choice, no exploration;
- `RandomPolicy` (`random`): uniform over C_s, with the session's generator;
- `ExternalPolicy` (any name, e.g. ``gym``): a caller's function decides every real choice
  (|C_s| > 1); forced ones are taken at once.

From stage h >= H on (beyond the horizon), the built-in learning policies choose uniformly.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from pnpy.core.executor import Choice
from pnpy.settings import POLICIES

if TYPE_CHECKING:
    from pnpy.learning.session import LearningSession

__all__ = [
    "ExternalPolicy",
    "GreedyPolicy",
    "RandomPolicy",
    "SessionPolicy",
    "StaticPolicy",
    "UcbviPolicy",
    "policy_named",
]


class SessionPolicy:
    """The base of a session's policies: the shared `choose`, and `pick` for subclasses."""

    name = "policy"
    decides = True
    """False: every conflict goes to the plan's defaults (the static policy)."""
    learns = False
    """Whether the agent's episode ends with the session's (what UCBVI learns from)."""
    consults_agent = False
    """Whether `pick` reads the agent's values (its choice listeners are told them: `UCBVI.explain`)."""

    def __init__(self) -> None:
        self.session: LearningSession | None = None

    def bind(self, session: LearningSession) -> SessionPolicy:
        """Attach to `session` (done by the session when the policy is assigned); returns self."""
        if self.session is not None and self.session is not session:
            raise ValueError(f"policy {self.name!r} already belongs to another learning session")
        self.session = session
        return self

    def pick(self, h: int, s: int, allowed: list[int]) -> int:
        """The action id to take at stage `h` in encoded state `s`, one of `allowed` (C_s)."""
        raise NotImplementedError

    def choose(self, choice: Choice) -> int:
        session = self.session
        if session is None:
            raise RuntimeError(f"policy {self.name!r} is not bound to a learning session")
        ep = session.episode
        dep = session.deployment
        graph = dep.graphs[choice.executor.plan.name]
        action_of: dict[int, str] = {}
        net = choice.executor.plan.net
        marking = choice.executor.marking
        for t in choice.candidates:
            a = graph.start_of.get(t)
            if a is None:
                after = graph.next_from(net.fire(marking, t))
                a = next(iter(after)) if len(after) == 1 else None
            if a is None:
                return session.static.choose(choice)
            action_of[t] = a
        if not self.decides or ep is None or not session.learner_decides(choice):
            taken = session.static.choose(choice)
            if session.choice_listeners and ep is not None and not self.decides and session.learner_decides(choice):
                allowed = sorted({dep.action_id[a] for a in action_of.values()})
                session.tell_choice(None, allowed, dep.action_id[action_of[taken]])
            return taken
        if ep.open is not None:
            ep.resolve_open()
        state = ep.open.next_state if ep.open is not None and ep.open.next_state is not None else ep.state
        allowed = sorted({dep.action_id[a] for a in action_of.values()})
        if session.learn:
            session.tell_agent(state)  # C_s and the bounds before the first choice in a new state
        picked = session.pick(ep.h, dep.encode(state), allowed)
        if session.choice_listeners:
            session.tell_choice(state, allowed, picked)
        for t in choice.candidates:
            if dep.action_id[action_of[t]] == picked:
                return t
        return choice.candidates[0]

    def _bound(self) -> LearningSession:
        assert self.session is not None, "a policy picks only once bound to a session"
        return self.session

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class StaticPolicy(SessionPolicy):
    """The plan's defaults for every conflict (nothing is learned from the choice)."""

    name = "static"
    decides = False

    def pick(self, h: int, s: int, allowed: list[int]) -> int:
        return allowed[0]


class _AgentPolicy(SessionPolicy):
    """A learning policy: uniform beyond the horizon, else `_agent_pick`."""

    def pick(self, h: int, s: int, allowed: list[int]) -> int:
        session = self._bound()
        if h >= session.deployment.horizon:
            return session.rng.choice(allowed)
        return self._agent_pick(session, h, s, allowed)

    def _agent_pick(self, session: LearningSession, h: int, s: int, allowed: list[int]) -> int:
        raise NotImplementedError


class UcbviPolicy(_AgentPolicy):
    """UCBVI's optimistic choice (exploration); its episodes are learned from."""

    name = "ucbvi"
    learns = True
    consults_agent = True

    def _agent_pick(self, session: LearningSession, h: int, s: int, allowed: list[int]) -> int:
        return session.agent.act(h, s, allowed)


class GreedyPolicy(_AgentPolicy):
    """The agent's greedy choice (the learned policy, no exploration)."""

    name = "greedy"
    consults_agent = True

    def _agent_pick(self, session: LearningSession, h: int, s: int, allowed: list[int]) -> int:
        return session.agent.greedy(h, s, allowed)


class RandomPolicy(_AgentPolicy):
    """Uniform over C_s (the session's random generator)."""

    name = "random"

    def _agent_pick(self, session: LearningSession, h: int, s: int, allowed: list[int]) -> int:
        return session.rng.choice(allowed)


Decide = Callable[[int, int, tuple[int, ...]], int]
"""An external decider: (stage h, encoded state, C_s as sorted ids) -> the chosen action id."""


class ExternalPolicy(SessionPolicy):
    """A caller decides every real choice (|C_s| > 1) with `decide`; a forced one is taken at
    once. `name` is what each step records (the gym environment: ``gym``)."""

    def __init__(self, decide: Decide, name: str = "external") -> None:
        super().__init__()
        self.name = name
        self._decide = decide

    def pick(self, h: int, s: int, allowed: list[int]) -> int:
        if len(allowed) == 1:
            return allowed[0]
        return self._decide(h, s, tuple(sorted(allowed)))

    def __repr__(self) -> str:
        return f"ExternalPolicy(name={self.name!r})"


BUILT_IN: dict[str, type[SessionPolicy]] = {
    "static": StaticPolicy,
    "ucbvi": UcbviPolicy,
    "greedy": GreedyPolicy,
    "random": RandomPolicy,
}
"""The policies a session builds by name (`pnpy.settings.POLICIES`)."""


def policy_named(name: str) -> SessionPolicy:
    """A new built-in policy by its name; ValueError for an unknown one."""
    cls = BUILT_IN.get(name)
    if cls is None:
        raise ValueError(f"unknown policy {name!r}; choose one of {', '.join(POLICIES)}")
    return cls()
