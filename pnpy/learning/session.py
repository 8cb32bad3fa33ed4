"""Learning on the job: the executor's choice policy and the tracker of MDP steps.

A `LearningSession` serves a deployment for many episodes. Per episode it gives the
executor a choice policy (`session.policy`) and an observer (`session.tracker`):

- the tracker turns action events into MDP steps: each start of a learnable action is step h;
  when that action ends, the state reached is read (visited flags from the marking, the
  action as `previous`, the engagement level the engagement monitor recorded for it), and the
  step (h, s, a, r, s') is handed to the agent and the episode store once the next step starts
  or the episode ends (so the terminal outcome is known);
- the policy (`session.policy`, an object of pnpy.learning.policies: `StaticPolicy`,
  `UcbviPolicy`, `GreedyPolicy`, `RandomPolicy`, `ExternalPolicy`) is the executor's choice
  policy: candidates that lead to learnable actions are mapped to C_s and chosen by it; any
  other conflict (an interrupt racing an end) keeps document order.

The policy can be switched at any moment by assigning another one (`session.policy =
GreedyPolicy()`, or by name: `session.policy_name = "greedy"`); each recorded step says which
policy chose it.
"""

from __future__ import annotations

import random
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Protocol

from pnpy.core.choice_defaults import PlanDefaults, StaticChoice, choice_point_of, static_default
from pnpy.core.executor import ActionEvent, Choice, Executor, PlanEnded, TransitionFired
from pnpy.core.levels import LEVEL_BINS
from pnpy.learning.choices import ChoiceMade, OptionValue
from pnpy.learning.mdp import NO_TERMINAL, Deployment, MdpState
from pnpy.learning.migration import MigrationReport, StepMapping, record_layout
from pnpy.learning.policies import (
    ExternalPolicy,
    GreedyPolicy,
    RandomPolicy,
    SessionPolicy,
    StaticPolicy,
    UcbviPolicy,
    policy_named,
)
from pnpy.learning.sharing import EvidenceSharing
from pnpy.learning.ucbvi import UCBVI
from pnpy.settings import POLICIES, LearnerConfig

if TYPE_CHECKING:
    from pnpy.learning.store import EpisodeStore

__all__ = [
    "POLICIES",
    "ExternalPolicy",
    "GreedyPolicy",
    "LearningSession",
    "MonitorRecords",
    "PlanDefaults",
    "RandomPolicy",
    "SessionPolicy",
    "StaticChoice",
    "StaticPolicy",
    "UcbviPolicy",
    "state_from_key",
    "static_default",
]

class EpisodeOwner(Protocol):
    """Who owns the store episode a session writes its steps into (the runtime's episode
    recorder): its id, and a hook run just before it closes the episode, so the session writes
    its last step first whatever the order of the executor's observers."""

    @property
    def episode_id(self) -> int | None: ...

    def before_end(self, hook: Callable[[], object]) -> None: ...


class EngagementRecords(Protocol):
    """What the session needs of the engagement monitor: the record of an ended action."""

    def record_for(self, place: int, action: str) -> tuple[float | None, str | None] | None: ...


@dataclass
class Step:
    h: int
    state: MdpState
    action: str
    policy: str
    reward: float = 0.0
    next_state: MdpState | None = None
    t: float = 0.0


class MonitorRecords:
    """The engagement monitor's records as the learning session reads them."""

    def __init__(self, monitor: Any) -> None:
        self.monitor = monitor

    def record_for(self, place: int, action: str) -> tuple[float | None, str | None] | None:
        last = self.monitor.last
        if last is not None and last.action == action:
            return last.mean, last.level
        for rec in reversed(self.monitor.records):
            if rec.action == action:
                return rec.mean, rec.level
        return None


class LearningSession:
    """One deployment's learner across episodes: policy, tracker, agent, store."""

    def __init__(
        self,
        deployment: Deployment,
        agent: UCBVI | None = None,
        policy: str | SessionPolicy = "static",
        seed: int = 0,
        reward: str = "bin",
        store: EpisodeStore | None = None,
        sigma: float | None = None,
        optimistic_init: bool | None = None,
        engagement: EngagementRecords | None = None,
        default_of: Callable[[Choice], int | None] | None = None,
        learner: LearnerConfig | None = None,
    ) -> None:
        """`learner` configures the agent (default: `LearnerConfig()`); `sigma` and
        `optimistic_init`, when given, override its fields. Build the deployment with the same
        configuration's `deployment_options()`. `policy` is a built-in policy's name or a
        policy object (pnpy.learning.policies)."""
        chosen = policy_named(policy) if isinstance(policy, str) else policy
        if reward not in ("bin", "mean"):
            raise ValueError("reward must be 'bin' (U(bin) of the level, as the paper) or 'mean' (observed)")
        self.deployment = deployment
        cfg = learner or LearnerConfig()
        if sigma is not None:
            cfg = replace(cfg, sigma=float(sigma))
        if optimistic_init is not None:
            cfg = replace(cfg, optimistic=bool(optimistic_init))
        self.learner = cfg
        self.agent = agent or UCBVI(
            deployment.n_states,
            deployment.n_actions,
            deployment.horizon,
            sigma=cfg.sigma,
            seed=seed,
            optimistic_init=cfg.optimistic,
            stage_counts=cfg.stage_counts,
            cap_q=cfg.cap_q,
            bonus=cfg.bonus,
            bonus_scale=cfg.bonus_scale,
            bonus_range=cfg.bonus_range,
            untried=cfg.untried,
            greedy_pessimism=cfg.greedy_pessimism,
            optimism=cfg.optimism,
            shared_cap=cfg.share_cap,
            memory=cfg.memory,
        )
        self.migration: MigrationReport | None = None
        """What the last warm start kept of the store's steps, and why it dropped the others."""
        self._layouts_noted: set[tuple[int, str]] = set()
        self.sharing = EvidenceSharing(deployment, cfg.share, cfg.share_conditions) if cfg.share else None
        """Who else a step teaches (`LearnerConfig.share`); None: each state learns alone."""
        self._episode: _Episode | None = None
        self._policy: SessionPolicy = chosen.bind(self)
        self.reward_mode = reward
        self.rng = random.Random(seed + 1)
        self.store = store
        self.engagement = engagement
        self.static = StaticChoice(default_of)
        self.last_episode: _Episode | None = None
        """The episode in progress, else the last one run (kept after `end_episode`)."""
        self.completed: list[list[Step]] = []
        self.keep_history = False
        self.learn = True
        """Whether steps are given to the agent (off: record only, e.g. a static phase)."""
        self.choice_listeners: list[Callable[[ChoiceMade], object]] = []
        """Called with a `ChoiceMade` after each choice among C_s (`pnpy.learning.choices`); empty:
        no record is made."""

    # -- the policy -----------------------------------------------------------------------

    @property
    def policy(self) -> SessionPolicy:
        """The policy in force: the executor's choice policy during an episode."""
        return self._policy

    @policy.setter
    def policy(self, policy: SessionPolicy) -> None:
        self._policy = policy.bind(self)
        if self._episode is not None:
            self._episode.executor.policy = policy  # from the next conflict on

    @property
    def policy_name(self) -> str:
        """The name of the policy in force; setting a built-in name switches to a new policy
        of that kind (ValueError for an unknown name)."""
        return self._policy.name

    @policy_name.setter
    def policy_name(self, name: str) -> None:
        if name != self._policy.name:
            self.policy = policy_named(name)

    # -- episodes -------------------------------------------------------------------------

    def begin_episode(
        self,
        executor: Executor,
        t: float = 0.0,
        episode_id: int | Callable[[], int | None] | None = None,
        clock: Callable[[], float] | None = None,
        owner: EpisodeOwner | None = None,
    ) -> None:
        """Attach to an executor about to run one episode of one of the deployment's plans.

        With a store, the session writes the episode's steps: into its own new episode, into
        the episode of `owner` (an observer of the same run that owns it, such as the episode
        recorder: its last step is written in the owner's `before_end` hook), or into
        `episode_id` (a number, or a callable read when steps are written). `clock` stamps
        each step (the run's clock; default: every step at `t`).
        """
        if executor.plan.name not in self.deployment.plans:
            raise ValueError(f"plan {executor.plan.name!r} is not part of this deployment")
        if owner is not None and episode_id is not None:
            raise ValueError("give the episode's owner or its id, not both")
        executor.policy = self._policy
        executor.observers.append(_SessionTracker(self))
        if owner is not None:
            episode_id = _episode_of(owner)
        store = self.store
        owns = episode_id is None and store is not None
        if owns and store is not None:
            episode_id = store.begin_episode(executor.plan.name, self.policy_name, t)
        episode = self._episode = self.last_episode = _Episode(self, executor, episode_id, owns)
        episode.clock = clock or (lambda: t)
        if owner is not None:
            owner.before_end(episode.flush_last)

    def end_episode(self, t: float = 0.0) -> list[Step]:
        """Close the episode (called after the executor stopped): flush, learn, store."""
        ep = self._episode
        if ep is None:
            return []
        ep.finish(t)
        if self._policy.learns and self.learn:
            self.agent.end_episode()
        self._episode = None
        if self.keep_history:
            self.completed.append(ep.steps)
        return ep.steps

    @property
    def episode(self) -> _Episode | None:
        return self._episode

    # -- rewards and choices --------------------------------------------------------------

    def reward(self, level: str, mean: float | None) -> float:
        if self.reward_mode == "mean" and mean is not None:
            return min(1.0, max(0.0, float(mean)))
        lo, hi = LEVEL_BINS[level]
        return self.rng.uniform(lo, hi)

    def pick(self, h: int, s: int, allowed: list[int]) -> int:
        """The policy in force's choice at stage `h` in encoded state `s` among `allowed` (C_s)."""
        return self._policy.pick(h, s, allowed)

    def tell_choice(self, state: MdpState | None, allowed: list[int], picked: int) -> None:
        """Give the choice listeners a `ChoiceMade` (``state`` None: the static policy, which reads none)."""
        ep = self._episode
        if ep is None:
            return
        dep = self.deployment
        values: dict[int, tuple[float, float | None, float]] = {}
        if state is not None and ep.h < dep.horizon and self._policy.consults_agent:
            values = self.agent.explain(ep.h, dep.encode(state), allowed)
        options = tuple(
            OptionValue(dep.actions[a], *values[a]) if a in values else OptionValue(dep.actions[a]) for a in allowed
        )
        made = ChoiceMade(ep.clock(), ep.plan, ep.h, state.key() if state is not None else None, self._policy.name,
                          options, dep.actions[picked])
        for listener in self.choice_listeners:
            listener(made)

    def learner_decides(self, choice: Choice) -> bool:
        """Whether the conflict belongs to a choice point the learner owns (`learning: choices:`)."""
        owned = self.deployment.learned_choices.get(choice.executor.plan.name)
        if owned is None:
            return True
        cp = choice_point_of(choice)
        return cp is None or cp.name in owned

    def tell_agent(self, state: MdpState) -> None:
        """Give the agent what the nets say of a state: C_s, and (`LearnerConfig.net_bounds`)
        each option's return bound, so optimism is not spent on options that cannot pay."""
        dep = self.deployment
        if state.terminal != NO_TERMINAL:
            return
        allowed = dep.admissible(state)
        if not allowed:
            return
        bounds = dep.return_bounds(state) if self.learner.net_bounds else None
        self.agent.set_allowed(dep.encode(state), allowed, bounds)

    def observe(
        self, h: int, state: MdpState, action: str, reward: float, next_state: MdpState, weight: float = 1.0
    ) -> None:
        """Give the agent one step counted at `weight` (and, with `LearnerConfig.share`, its
        siblings at that weight times the share).

        ValueError or KeyError for a state or action outside this deployment."""
        dep = self.deployment
        terminal = next_state.terminal != NO_TERMINAL
        s, a, s2 = dep.encode(state), dep.action_id[action], dep.encode(next_state)
        self.tell_agent(state)
        self.tell_agent(next_state)
        self.agent.observe(h, s, a, reward, s2, terminal=terminal, weight=weight, shared=False)
        if self.sharing is None:
            return
        weight *= self.sharing.weight
        for sibling, sibling_next in self.sharing.siblings(state, action, next_state):
            self.tell_agent(sibling)
            self.tell_agent(sibling_next)
            self.agent.observe(h, dep.encode(sibling), a, reward, dep.encode(sibling_next), terminal=terminal, weight=weight)

    def note_layout(self, episode_id: int, plan: str) -> None:
        """Record in the store what the flags of `plan`'s states mean from `episode_id` on (once
        per store and plan in a session), so later plans can read the steps by meaning."""
        store = self.store
        if store is None or (id(store), plan) in self._layouts_noted:
            return
        record_layout(store, self.deployment, plan, episode_id)
        self._layouts_noted.add((id(store), plan))

    def warm_start_from_store(self, store: EpisodeStore | None = None) -> int:
        """Initialise the agent's counts from every step in the store (default: the session's),
        each mapped onto this deployment's plans by meaning (`pnpy.learning.migration`: steps
        the plans of today cannot take are dropped; `self.migration` says what was kept);
        returns how many steps were used. With `LearnerConfig.warm_cap`, a pair the store holds
        more steps of counts as that many: each of its steps at weight cap / steps."""
        store = store or self.store
        if store is None:
            raise ValueError("no episode store to warm start from: give one")
        dep = self.deployment
        mapping = StepMapping.for_store(dep, store)
        steps: list[tuple[int, MdpState, str, float, MdpState]] = []
        for step in store.steps():
            if step.h >= dep.horizon:
                continue
            mapped = mapping.map(step.episode_id, step.state, step.action, step.next_state)
            if mapped is None:
                continue  # a step the plans of today cannot take (pnpy.learning.migration)
            steps.append((step.h, mapped[0], step.action, step.reward, mapped[1]))
        by_stage = self.agent.stage_counts
        pairs = [(h if by_stage else 0, state, action) for h, state, action, _, _ in steps]
        per_pair = Counter(pairs)
        cap = self.learner.warm_cap
        for (h, state, action, reward, next_state), pair in zip(steps, pairs):
            self.observe(h, state, action, reward, next_state, weight=min(1.0, cap / per_pair[pair]))
        n = len(steps)
        self.agent.end_episode()
        self.migration = mapping.report
        return n


def _episode_of(owner: EpisodeOwner) -> Callable[[], int | None]:
    """The owner's episode id, read when a step is written (the owner opens it on run start)."""
    return lambda: owner.episode_id


state_from_key = MdpState.from_key
"""Inverse of `MdpState.key()` (the store's string form)."""


class _Episode:
    """The steps of one run in progress."""

    def __init__(
        self, session: LearningSession, executor: Executor, episode_id: int | Callable[[], int | None] | None, owns: bool
    ) -> None:
        self.session = session
        self.executor = executor
        self.plan = executor.plan.name
        self._episode_id = episode_id
        self.owns = owns
        self.finished = False
        dep = session.deployment
        self.state = dep.state(
            self.plan, executor.marking, dep.initial_previous, dep.initial_level, conditions=executor.conditions.value
        )
        self.h = 0
        self.steps: list[Step] = []
        self.open: Step | None = None
        self.running: tuple[int, str] | None = None  # (place, action) of the step's action
        self.pending_end: tuple[tuple[int, ...], int, str] | None = None  # (flags, place, action)
        self.last_level = dep.initial_level
        self.last: list[str | None] = [None] * len(dep.last_groups[self.plan])
        """Per `last:` feature group: its action started last in this episode."""
        self.clock: Callable[[], float] = lambda: 0.0

    @property
    def episode_id(self) -> int | None:
        eid = self._episode_id
        return eid() if callable(eid) else eid

    def action_started(self, place: int, action: str) -> None:
        self._flush()
        for i, group in enumerate(self.session.deployment.last_groups[self.plan]):
            if action in group:
                self.last[i] = action
        step = Step(self.h, self.state, action, self.session.policy_name, t=self.clock())
        self.steps.append(step)
        self.open = step
        self.running = (place, action)
        self.h += 1

    def action_ended(self, place: int, action: str) -> None:
        if self.running != (place, action) or self.open is None:
            return
        self.pending_end = (self._flags_now(), place, action)
        self.running = None

    def _flags_now(self) -> tuple[int, ...]:
        """The state's feature bits now: the marking's feature places and the feature conditions."""
        ex = self.executor
        return self.session.deployment.flags(self.plan, ex.marking, ex.conditions.value, self.last)

    def resolve_open(self) -> None:
        """Read the open step's next state and reward now (a choice is made in that state)."""
        self._resolve_next(NO_TERMINAL)

    def _resolve_next(self, terminal: str) -> None:
        """Fill in the open step's next state and reward (the monitor has closed its record)."""
        step = self.open
        if step is None:
            return
        dep = self.session.deployment
        if step.next_state is not None:  # already read (at a choice): only the terminal may change
            if terminal != NO_TERMINAL:
                prev = step.next_state
                step.next_state = prev.ended(terminal)
            return
        if self.pending_end is not None:
            flags, place, action = self.pending_end
        else:
            flags, place, action = self._flags_now(), -1, step.action
        mean, level = None, None
        if self.session.engagement is not None:
            rec = self.session.engagement.record_for(place, action)
            if rec is not None:
                mean, level = rec
        level = level or self.last_level  # no samples: the visitor's level is taken as unchanged
        self.last_level = level
        step.next_state = MdpState(self.plan, flags, action, level, terminal)
        # Only the steps the plans pay for (`learning: reward:`) earn their engagement.
        step.reward = self.session.reward(level, mean) if dep.reward_counts(action) else 0.0

    def _flush(self, terminal: str = NO_TERMINAL) -> None:
        step = self.open
        if step is None:
            return
        self._resolve_next(terminal)
        self.open = None
        self.pending_end = None
        session = self.session
        dep = session.deployment
        assert step.next_state is not None
        if step.h < dep.horizon and session.learn:
            session.observe(step.h, step.state, step.action, step.reward, step.next_state)
        episode_id = self.episode_id
        if session.store is not None and episode_id is not None:
            session.note_layout(episode_id, self.plan)
            session.store.record_step(
                episode_id, step.h, step.state.key(), step.action, step.next_state.key(), step.reward, step.policy, step.t
            )
        self.state = step.next_state

    def flush_last(self) -> str:
        """Write the last step with the run's terminal outcome (once); returns the outcome."""
        ex = self.executor
        outcome = ex.outcome if ex.status != "running" else "aborted"
        if not self.finished:
            self.finished = True
            terminal = outcome if outcome in self.session.deployment.terminals else NO_TERMINAL
            self._flush(terminal)
        return outcome or "aborted"

    def finish(self, t: float) -> None:
        """The episode is over: last step written, an episode the session owns ended at `t`."""
        outcome = self.flush_last()
        episode_id = self.episode_id
        if self.owns and self.session.store is not None and episode_id is not None:
            self.session.store.end_episode(episode_id, outcome, t)


class _SessionTracker:
    """Observer: learnable-action starts and ends of the top-level plan become steps."""

    wants = frozenset({ActionEvent, TransitionFired, PlanEnded})
    """What it reads (not the executor's `StepStarted`, one a step)."""

    def __init__(self, session: LearningSession) -> None:
        self.session = session

    def on_event(self, event: object) -> None:
        ep = self.session.episode
        if ep is None:
            return
        if isinstance(event, PlanEnded):
            if event.plan == ep.executor.path:
                ep.flush_last()
            return
        if isinstance(event, TransitionFired):
            option = self.session.deployment.option_steps[ep.plan].get(event.transition)
            if option is not None and event.plan == ep.executor.path:
                ep.action_started(-1, option)  # an option with no action of its own: a step at once
                ep.action_ended(-1, option)
            return
        if not isinstance(event, ActionEvent) or event.subplan:
            return
        if event.action not in self.session.deployment.action_id:
            return
        if event.kind == "start":
            ep.action_started(event.place, event.action)
        elif event.kind in ("end", "interrupt", "fail"):
            ep.action_ended(event.place, event.action)
