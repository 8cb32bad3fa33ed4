"""Gymnasium environments over a deployment's plans: the ecosystem's agents on pnpy's task.

`PlanEnv(deployment, run_episode)` is a `gymnasium.Env` whose episodes are runs of the
deployment's plans through the real executor; `MuseumEnv()` is the museum of the paper (the
four tours of plans/museum/tour.yaml, simulated visitors on a virtual clock). Needs the
optional extra `gym` (``pip install 'pnpy[gym]'``); nothing else in pnpy imports this module.

- observation: the encoded MDP state s = <v_1..v_F, n, a_p, e, t> (`Discrete(n_states)`), or
  with ``observation="multidiscrete"`` its digits ``[v_1..v_F, n, a_p, e, t]``;
- action: a learnable action id (`Discrete(n_actions)`); C_s is ``info["action_mask"]`` and
  ``env.action_masks()`` (np.int8, 1 = allowed); an action outside C_s raises ValueError;
- only real choices (|C_s| > 1) are surfaced: forced steps run by themselves, and the reward
  of ``step(a)`` is the sum of the session's step rewards from this decision to the next (the
  chosen action's step, then the forced ones), so an episode's return is the tour's;
- terminated when the plan ends by itself (``info["outcome"]``), truncated when a decision
  comes at h >= horizon or the run hits its time limit.

The executor asks its choice policy inside ``executor.step()``, so control is inverted: the
episode runs in a worker thread whose policy hands each decision to the env and blocks until
``step()`` brings the action back. Exactly one of the two threads runs at any time (they hand
over through queues), so a seeded env is deterministic; ``reset()``/``close()`` stop and join
the worker, and so does garbage collection of a forgotten env.
"""

from __future__ import annotations

import operator
import queue
import random
import threading
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError as exc:  # pragma: no cover - depends on the installed extras
    raise ImportError("pnpy.museum.gym_env needs gymnasium: pip install 'pnpy[gym]'") from exc

from pnpy.core.levels import LEVELS
from pnpy.learning.mdp import Deployment, MdpState
from pnpy.learning.policies import ExternalPolicy
from pnpy.learning.session import LearningSession, Step
from pnpy.runtime.runner import INTERRUPTED, STEP_LIMIT, TIME_LIMIT

__all__ = ["Decision", "MuseumEnv", "PlanEnv", "RunEpisode"]

OBSERVATIONS = ("discrete", "multidiscrete")
CUT_SHORT = (TIME_LIMIT, STEP_LIMIT, INTERRUPTED)
"""Run outcomes that truncate an episode rather than terminate it (the plan did not end)."""

RunEpisode = Callable[[LearningSession, random.Random, dict[str, Any]], Any]
"""Runs one episode: attach `session` to an executor of one of the deployment's plans
(``session.begin_episode(executor)``), run it, ``session.end_episode()``; all randomness from
the `random.Random` given; the dict is reset's ``options``. What it returns is ``info["result"]``."""


MAX_EPISODES_WITHOUT_CHOICE = 100
"""How many episodes `reset` plays, at most, to find one that reaches a real choice."""


@dataclass(frozen=True)
class Decision:
    """A real choice of the running episode: stage h, encoded state, C_s (sorted ids)."""

    h: int
    state: int
    allowed: tuple[int, ...]


class _Abandon(BaseException):
    """Unwinds an episode the env gave up on (reset, close, horizon): not an error.

    A BaseException, so that no ``except Exception`` on the way out of the executor keeps it."""


class _EpisodeThread:
    """One episode in a worker thread, handing each decision to the env and waiting for its answer."""

    def __init__(self, run: Callable[[], Any], save_context: Callable[[], Callable[[], None]] | None) -> None:
        self._run = run
        self._save_context = save_context
        self._to_worker: queue.Queue[int | None] = queue.Queue(maxsize=1)
        self._to_env: queue.Queue[tuple[str, Any]] = queue.Queue(maxsize=1)
        self._thread = threading.Thread(target=self._main, name="pnpy-gym-episode", daemon=True)
        self.waiting = False
        """The worker is blocked at a decision (env side: an action or a stop is expected)."""

    # -- env side

    def start(self) -> tuple[str, Any]:
        """Start the episode; returns its first message (a decision, or how it ended)."""
        self._thread.start()
        return self._receive()

    def resume(self, action: int) -> tuple[str, Any]:
        """Answer the pending decision; returns the next message."""
        self.waiting = False
        self._to_worker.put(action)
        return self._receive()

    def stop(self) -> None:
        """Abandon the episode (if still running) and join the worker."""
        if self.waiting:
            self.waiting = False
            self._to_worker.put(None)
            self._receive()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join()

    def _receive(self) -> tuple[str, Any]:
        while True:
            try:
                msg = self._to_env.get(timeout=1.0)
            except queue.Empty:
                if not self._thread.is_alive() and self._to_env.empty():
                    raise RuntimeError("the episode's worker thread died without a word") from None
                continue
            self.waiting = msg[0] == "decision"
            return msg

    # -- worker side

    def decide(self, decision: Decision) -> int:
        """Hand `decision` to the env and block until it answers (raises _Abandon on a stop)."""
        restore = self._save_context() if self._save_context is not None else None
        self._to_env.put(("decision", decision))
        action = self._to_worker.get()
        if restore is not None:
            restore()
        if action is None:
            raise _Abandon()
        return action

    def _main(self) -> None:
        try:
            msg: tuple[str, Any] = ("done", self._run())
        except _Abandon:
            msg = ("abandoned", None)
        except BaseException as exc:  # noqa: BLE001 - re-raised in the env's thread
            msg = ("error", exc)
        self._to_env.put(msg)


class _Holder:
    """The env's current worker, reachable without the env (so a forgotten env can be collected)."""

    def __init__(self) -> None:
        self.thread: _EpisodeThread | None = None

    def decide(self, decision: Decision) -> int:
        assert self.thread is not None
        return self.thread.decide(decision)

    def stop(self) -> None:
        thread, self.thread = self.thread, None
        if thread is not None:
            thread.stop()


class PlanEnv(gym.Env[Any, Any]):
    """A deployment's episodes as a gymnasium environment (see the module docstring).

    `run_episode(session, rng, options)` runs one episode with the session attached (see
    `RunEpisode`); `reward` is the session's (``bin``: U(bin) of the level reached, ``mean``:
    the observed mean); `horizon` defaults to the deployment's. `save_context`, if given, is
    called in the worker before it hands over a decision and returns a function that restores
    what it saved when the worker resumes: for process-wide state an episode relies on (the
    museum's current world) while other envs of the process run theirs.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        deployment: Deployment,
        run_episode: RunEpisode,
        reward: str = "bin",
        horizon: int | None = None,
        observation: str = "discrete",
        save_context: Callable[[], Callable[[], None]] | None = None,
        seed: int | None = None,
    ) -> None:
        if observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {', '.join(OBSERVATIONS)}, got {observation!r}")
        if horizon is not None and horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {horizon}")
        self.deployment = deployment
        # An external agent decides every choice point, a tour's start included.
        deployment.learned_choices = {name: None for name in deployment.learned_choices}
        self.horizon = horizon or deployment.horizon
        self.observation_kind = observation
        self._run_episode = run_episode
        self._save_context = save_context
        self._default_seed = seed
        self._holder = _Holder()
        self._finalizer = weakref.finalize(self, self._holder.stop)
        holder = self._holder
        # The env's caller decides the real choices (each step records policy `gym`); the
        # session's own agent stays out of it.
        policy = ExternalPolicy(lambda h, s, allowed: holder.decide(Decision(h, s, allowed)), name="gym")
        self._session = LearningSession(deployment, policy=policy, reward=reward)
        self._session.learn = False
        self.action_space = spaces.Discrete(deployment.n_actions)
        if observation == "discrete":
            self.observation_space: spaces.Space[Any] = spaces.Discrete(deployment.n_states)
        else:
            self.observation_space = spaces.MultiDiscrete(self._radix())
        self._decision: Decision | None = None
        self._counted = 0  # steps of the current episode whose reward was already returned
        self._pending_reward = 0.0  # reward earned before the first decision

    # -- gymnasium API

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """Abandon any episode in progress, start a new one and run it to its first real choice."""
        if seed is None and self._default_seed is not None and self._np_random is None:
            seed = self._default_seed
        super().reset(seed=seed)
        self._holder.stop()
        self._decision = None
        # A tour can end before its first real choice (a visitor who leaves during the
        # introduction): that tour offers nothing to decide, so the next one is played.
        for _ in range(MAX_EPISODES_WITHOUT_CHOICE):
            episode_seed = int(self.np_random.integers(0, 2**63 - 1))
            rng = random.Random(episode_seed)
            session = self._session
            session.rng = random.Random(rng.getrandbits(64))  # the rewards drawn in U(bin)
            session.last_episode = None
            run, opts = self._run_episode, dict(options or {})
            # Bound per iteration: the thread starts (and is waited on) before the loop goes on.
            thread = _EpisodeThread(lambda: run(session, rng, opts), self._save_context)  # noqa: B023
            self._holder.thread = thread
            self._counted = 0
            kind, payload = thread.start()
            if kind == "error":
                self._holder.stop()
                raise payload
            if kind == "decision":
                break
            self._holder.stop()
        else:
            raise RuntimeError(
                f"{MAX_EPISODES_WITHOUT_CHOICE} episodes in a row ended before their first choice: nothing for an agent to decide"
            )
        self._pending_reward = self._collect_reward()
        self._decision = payload
        return self._observation(payload.state), self._info(payload)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Take `action` (in C_s) and run the episode to its next real choice or its end."""
        d = self._decision
        if d is None:
            raise RuntimeError("no decision pending: call reset() (first, or after the episode ended)")
        a = self._check_action(action, d)
        thread = self._holder.thread
        assert thread is not None
        kind, payload = thread.resume(a)
        reward = self._pending_reward + self._collect_reward()
        self._pending_reward = 0.0
        self._decision = None
        if kind == "error":
            self._holder.stop()
            raise payload
        if kind == "decision":
            if payload.h >= self.horizon:
                self._holder.stop()  # the tour is abandoned: the agent's episode is over
                info = self._info(payload)  # no decision pending: an all-zero mask
                info["outcome"] = "horizon"
                return self._observation(payload.state), reward, False, True, info
            self._decision = payload
            return self._observation(payload.state), reward, False, False, self._info(payload)
        self._holder.stop()
        ep = self._session.last_episode
        outcome = ep.executor.outcome if ep is not None else None
        state = self._final_state()
        info = {
            "action_mask": np.zeros(self.deployment.n_actions, dtype=np.int8),
            "state": state.key(),
            "plan": state.plan,
            "h": ep.h if ep is not None else 0,
            "outcome": outcome,
            "result": payload,
        }
        cut = outcome in CUT_SHORT
        return self._observation(self.deployment.encode(state)), reward, not cut, cut, info

    def action_masks(self) -> np.ndarray:
        """C_s of the pending decision as an np.int8 mask (all zeros when none is pending)."""
        mask = np.zeros(self.deployment.n_actions, dtype=np.int8)
        if self._decision is not None:
            mask[list(self._decision.allowed)] = 1
        return mask

    def close(self) -> None:
        """Stop and join the worker of the episode in progress, if any (idempotent)."""
        self._holder.stop()
        self._decision = None
        super().close()  # type: ignore[no-untyped-call]  # gymnasium's Env.close is not annotated

    @property
    def episode_steps(self) -> list[Step]:
        """The MDP steps (h, s, a, r, s') of the current or last episode, as the session made them."""
        ep = self._session.last_episode
        return list(ep.steps) if ep is not None else []

    # -- helpers

    def decode(self, observation: Any) -> MdpState:
        """The MDP state of an observation of this env (either form)."""
        if self.observation_kind == "discrete":
            return self.deployment.decode(int(observation))
        dep = self.deployment
        digits = [int(x) for x in np.asarray(observation)]
        flags, (plan, prev, level, term) = tuple(digits[: dep.n_flags]), digits[dep.n_flags :]
        return MdpState(dep.plan_names[plan], flags, dep.actions[prev], LEVELS[level], dep.terminals[term])

    def _radix(self) -> list[int]:
        dep = self.deployment
        return [2] * dep.n_flags + [len(dep.plan_names), dep.n_actions, len(LEVELS), len(dep.terminals)]

    def _observation(self, s: int) -> Any:
        if self.observation_kind == "discrete":
            return np.int64(s)
        dep = self.deployment
        st = dep.decode(s)
        digits = [
            *st.flags, dep.plan_names.index(st.plan), dep.action_id[st.previous],
            LEVELS.index(st.level), dep.terminals.index(st.terminal),
        ]
        return np.array(digits, dtype=np.int64)

    def _info(self, d: Decision) -> dict[str, Any]:
        """The info of a handover at decision `d`: C_s's mask (of the pending decision), h, the state."""
        state = self.deployment.decode(d.state)
        return {"action_mask": self.action_masks(), "h": d.h, "state": state.key(), "plan": state.plan}

    def _collect_reward(self) -> float:
        """Rewards of the episode's steps since the last collection (all resolved at a handover)."""
        ep = self._session.last_episode
        if ep is None:
            return 0.0
        steps = ep.steps[self._counted :]
        self._counted = len(ep.steps)
        return float(sum(s.reward for s in steps))

    def _final_state(self) -> MdpState:
        ep = self._session.last_episode
        if ep is None:
            dep = self.deployment
            return MdpState(dep.plan_names[0], (0,) * dep.n_flags, dep.initial_previous, dep.initial_level)
        last = ep.steps[-1].next_state if ep.steps else None
        return last if last is not None else ep.state

    def _check_action(self, action: Any, d: Decision) -> int:
        try:
            a = operator.index(action)
        except TypeError:
            try:
                a = operator.index(np.asarray(action).item())
            except (TypeError, ValueError):
                raise ValueError(f"action must be an integer action id, got {action!r}") from None
        if a not in d.allowed:
            dep = self.deployment
            name = dep.actions[a] if 0 <= a < dep.n_actions else "no such action"
            allowed = ", ".join(f"{i} ({dep.actions[i]})" for i in d.allowed)
            raise ValueError(
                f"action {a} ({name}) is not allowed in state {dep.decode(d.state).key()}: C_s = {{{allowed}}}"
                " (see info['action_mask'] or env.action_masks())"
            )
        return a


class _MuseumTours:
    """run_episode of the museum: one simulated tour (the plan from options, else drawn)."""

    def __init__(self, sim: Any, tours: Sequence[str], t0: float) -> None:
        self.sim = sim
        self.tours = list(tours)
        self.t0 = t0

    def __call__(self, session: LearningSession, rng: random.Random, options: dict[str, Any]) -> Any:
        plan = options.get("plan")
        if plan is None:
            plan = self.tours[rng.randrange(len(self.tours))]
        elif plan not in session.deployment.plans:
            raise ValueError(f"unknown tour {plan!r}; the deployment has {', '.join(session.deployment.plan_names)}")
        self.sim.rng = random.Random(rng.getrandbits(64))  # the visitor and the world
        return self.sim.run_tour(plan, float(options.get("t0", self.t0)))


class MuseumEnv(PlanEnv):
    """The paper's museum: tours of `plans` (default plans/museum/tour.yaml) with simulated visitors.

    Each episode is one tour, drawn uniformly from `tours` (default: every plan) unless
    ``reset(options={"plan": name})`` names it; `visitor_model` is a "module:Class" spec or a
    `VisitorModel`; `max_seconds` is the tour's time limit on the simulated clock (truncation).
    ``info["result"]`` at the end is the simulator's `TourResult`.
    """

    def __init__(
        self,
        plans: Sequence[str] | None = None,
        visitor_model: Any = None,
        seed: int | None = None,
        exhibits: str | None = None,
        tours: Sequence[str] | None = None,
        reward: str = "bin",
        observation: str = "discrete",
        horizon: int | None = None,
        max_seconds: float = 4 * 3600.0,
    ) -> None:
        from pnpy.learning.mdp import load_deployment
        from pnpy.museum.exhibits import load_exhibits
        from pnpy.museum.sim import TourSimulator
        from pnpy.museum.study import default_plan
        from pnpy.museum.visitor import DEFAULT_MODEL, load_visitor_model

        # The paper's MDP (<v, n, a_p, e, t>, every step paid), so external agents face its task.
        deployment = load_deployment(
            list(plans) if plans else [str(default_plan())], condition_features=False, reward_all_steps=True
        )
        if visitor_model is None or isinstance(visitor_model, str):
            model = load_visitor_model(visitor_model or DEFAULT_MODEL)
        else:
            model = visitor_model
        tours = list(tours) if tours else list(deployment.plan_names)
        unknown = [t for t in tours if t not in deployment.plans]
        if unknown:
            raise ValueError(f"unknown tours {unknown}; the deployment has {', '.join(deployment.plan_names)}")
        self._tours = _MuseumTours(None, tours, 0.0)
        super().__init__(deployment, self._tours, reward, horizon, observation, None, seed)
        self._tours.sim = TourSimulator(self._session, load_exhibits(exhibits), model, max_seconds=max_seconds)


if "pnpy/Museum-v0" not in gym.registry:
    gym.register("pnpy/Museum-v0", entry_point="pnpy.museum.gym_env:MuseumEnv")
