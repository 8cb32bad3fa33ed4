"""Plan-independent tabular UCBVI (Algorithms 1 and 2 of the paper) on a sparse model.

The agent knows nothing of Petri nets: states and actions are integer ids, and the caller passes the
allowed set C_s at every decision. Only visited (s, a) pairs are stored; a pair never tried has a
closed-form Q (H-h by default: optimism in the face of uncertainty, as Azar et al.; 0 with
``optimistic_init=False``, as the paper's sparse update), so backward induction runs over the visited
pairs only, vectorised per stage with numpy.

By default the model is time-homogeneous, as Azar et al.'s UCBVI assumes: one set of counts
N(s, a, s') shared by every stage h (the state carries what matters), so a pair tried at one stage is
known at all of them. ``stage_counts=True`` keeps one set of counts per stage, as the paper's
implementation (N_h(s, a, s')).

Stage convention: the API counts stages h = 0..H-1 (the paper counts 1..H). ``H - h`` is the number of
steps left including the current one, i.e. the largest return reachable from stage h with rewards in
[0, 1]; it is used for the value cap, the bonus cap, the bonus numerator and the optimistic value.
"""

from __future__ import annotations

import math
import operator
import random
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

RewardFn = Callable[[int, int, int], float]
BONUSES = ("bernstein", "hoeffding")
"""The exploration bonus: the paper's Hoeffding-style sqrt(1/N) + (H-h)/(sigma N), or an empirical
Bernstein one, sqrt(2 (Var r + Var V') / N) + (H-h)/(sigma N), that scales with how much the
pair's returns actually vary (Azar et al.'s UCBVI-BF idea)."""
OPTIMISM = ("path", "step")
"""Where the exploration bonus counts: "path" (UCBVI: Q = r + P V' + b with V' optimistic, so the
bonuses of a whole path add up) or "step" (the bonus of the pair taken now only; what follows is
valued by the greedy policy's lower confidence bound, so a subtree full of rarely tried pairs does not
draw every tour into it)."""
BONUS_RANGES = ("bound", "horizon")
"""The range in the bonus's second term, (range)/(sigma N): "horizon" (the paper's H - h, the most
any return from stage h can be) or "bound" (the pair's own return bound where `set_allowed` gave
one, at most H - h: an option that can earn at most two more rewarded steps is not explored as if
it could earn twenty; the same as "horizon" when no bounds are given)."""
_LOCAL_MARGIN = 1e-6
UNTRIED = ("local", "propagate")
"""How optimism for untried pairs spreads (optimistic mode): "propagate" (Azar et al.: a state with
an untried allowed action is worth its bound, and that value pulls every path toward it) or "local"
(an untried action is tried when the robot is in its state, but the state's value is that of its
best tried action, so exploration is not chased through the tree; docs/learning.md)."""
Transition = Sequence[Any]


class _GrowArray:
    """A 1-D numpy array with amortised O(1) append, so counts can be updated in place."""

    __slots__ = ("data", "size")

    def __init__(self, dtype: Any) -> None:
        self.data: np.ndarray = np.zeros(16, dtype=dtype)
        self.size: int = 0

    def append(self, value: float) -> int:
        """Append one value and return its index."""
        if self.size == len(self.data):
            self.data = np.concatenate([self.data, np.zeros_like(self.data)])
        self.data[self.size] = value
        self.size += 1
        return self.size - 1

    def view(self) -> np.ndarray:
        """The filled part (a view, not a copy)."""
        return self.data[: self.size]


class _Counts:
    """Visited pairs (s, a) and, per pair, the successors seen: of one stage, or of all stages."""

    __slots__ = (
        "pair_index",
        "pair_state",
        "pair_action",
        "pair_count",
        "pair_reward",
        "pair_reward_sq",
        "pair_shared",
        "entry_index",
        "entry_pair",
        "entry_next",
        "entry_count",
    )

    def __init__(self) -> None:
        self.pair_index: dict[int, int] = {}  # s * n_actions + a -> local pair id
        self.pair_state = _GrowArray(np.int64)  # compact state index of each pair
        self.pair_action = _GrowArray(np.int64)
        self.pair_count = _GrowArray(np.float64)  # N_h(s, a, .)
        self.pair_reward = _GrowArray(np.float64)  # sum of observed rewards, or the known reward
        self.pair_reward_sq = _GrowArray(np.float64)  # sum of squared observed rewards (Bernstein bonus)
        self.pair_shared = _GrowArray(np.float64)  # how much of pair_count is shared evidence (weight < 1)
        self.entry_index: dict[int, int] = {}  # pair id * n_states + s' -> entry id
        self.entry_pair = _GrowArray(np.int64)
        self.entry_next = _GrowArray(np.int64)  # compact state index of s'
        self.entry_count = _GrowArray(np.float64)  # N_h(s, a, s')


class UCBVI:
    """Episodic UCBVI with the paper's bonus and constrained action sets.

    Defaults are Azar et al.'s: untried pairs are optimistic (Q = H-h), the counts are shared by
    all stages, and Q is capped at H-h like V. The paper's configuration is
    ``optimistic_init=False, stage_counts=True, cap_q=False`` (``UCBVI.paper(...)``).

    ``act`` follows the policy of the last optimisation (argmax over ``allowed`` of the optimistic Q,
    ties broken uniformly at random with the seeded RNG); ``observe`` adds one step to the counts;
    ``end_episode`` recomputes Q and V backward from the counts (Algorithm 1's policy optimisation).
    """

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        horizon: int,
        sigma: float = 20.0,
        seed: int | None = 0,
        optimistic_init: bool = True,
        reward: str | RewardFn = "observed",
        stage_counts: bool = False,
        cap_q: bool = True,
        bonus: str = "hoeffding",
        bonus_scale: float = 1.0,
        untried: str = "propagate",
        greedy_pessimism: float = 0.0,
        optimism: str = "path",
        shared_cap: float = math.inf,
        memory: float = math.inf,
        bonus_range: str = "horizon",
    ) -> None:
        self.n_states = _positive_int(n_states, "n_states")
        self.n_actions = _positive_int(n_actions, "n_actions")
        self.horizon = _positive_int(horizon, "horizon")
        if not (isinstance(sigma, (int, float)) and math.isfinite(sigma) and sigma > 0):
            raise ValueError(f"sigma must be a finite number > 0, got {sigma!r}")
        self.sigma = float(sigma)
        self.optimistic_init = bool(optimistic_init)
        self.stage_counts = bool(stage_counts)
        self.cap_q = bool(cap_q)
        if bonus not in BONUSES:
            raise ValueError(f"bonus must be one of {', '.join(BONUSES)}, got {bonus!r}")
        self.bonus = bonus
        self.bonus_scale = _non_negative(bonus_scale, "bonus_scale")
        if bonus_range not in BONUS_RANGES:
            raise ValueError(f"bonus_range must be one of {', '.join(BONUS_RANGES)}, got {bonus_range!r}")
        self.bonus_range = bonus_range
        if untried not in UNTRIED:
            raise ValueError(f"untried must be one of {', '.join(UNTRIED)}, got {untried!r}")
        self.untried = untried
        self.greedy_pessimism = _non_negative(greedy_pessimism, "greedy_pessimism")
        if optimism not in OPTIMISM:
            raise ValueError(f"optimism must be one of {', '.join(OPTIMISM)}, got {optimism!r}")
        self.optimism = optimism
        if not (isinstance(shared_cap, (int, float)) and shared_cap > 0):
            raise ValueError(f"shared_cap must be a number > 0, got {shared_cap!r}")
        self.shared_cap = float(shared_cap)
        """The most shared evidence (observations of weight < 1) one pair takes in all: a prior of
        bounded strength, so a pair's own steps soon outweigh what its neighbours saw."""
        if not (isinstance(memory, (int, float)) and memory > 0):
            raise ValueError(f"memory must be a number of episodes > 0 (inf: never forget), got {memory!r}")
        self.memory = float(memory)
        """Half-life of the counts in episodes (discounted counts): each ``end_episode`` after new
        steps multiplies every count and reward sum by 0.5 ** (1 / memory), so the estimates keep
        their means while their confidence fades and the bonus re-opens what was not seen lately.
        inf: never forget (the stationary UCBVI)."""
        self._forget_factor = 0.5 ** (1.0 / self.memory) if math.isfinite(self.memory) else 1.0
        self._forgotten_at = 0  # n_observations at the last forgetting
        if isinstance(reward, str):
            if reward != "observed":
                raise ValueError(f"reward must be 'observed' or a callable (h, s, a) -> [0, 1], got {reward!r}")
            self._reward_fn: RewardFn | None = None
        elif callable(reward):
            self._reward_fn = reward
        else:
            raise ValueError(f"reward must be 'observed' or a callable (h, s, a) -> [0, 1], got {reward!r}")
        self._rng = random.Random(seed)
        H = self.horizon
        shared = _Counts()
        self._stages = [_Counts() for _ in range(H)] if self.stage_counts else [shared] * H
        self._q: list[np.ndarray] = [np.zeros(0) for _ in range(H)]  # Q_h of each pair, last optimisation
        self._bonus_q: list[np.ndarray] = [np.zeros(0) for _ in range(H)]  # the bonus each Q_h above holds
        self._cap = [float(H - h) for h in range(H)]
        # Q of a pair never tried at stage h.
        self._unseen_q = [self._cap[h] if self.optimistic_init else 0.0 for h in range(H)]
        # Compact state indexing: only states seen (as s or s') get a slot in the V arrays.
        self._compact: dict[int, int] = {}
        self._terminal = _GrowArray(np.bool_)
        # C_s as last passed to act (optimistic mode only); unknown C_s means "all actions".
        self._allowed: dict[int, frozenset[int]] = {}
        self._allowed_rows = np.ones((16, self.n_actions), dtype=bool)
        self._allowed_size = _GrowArray(np.float64)
        # Upper bounds of the return of (s, a), this step included (set_allowed's `bounds`; inf: H-h).
        self._bound_rows = np.full((16, self.n_actions), np.inf)
        self._bounds: dict[int, tuple[float, ...]] = {}
        self._bounds_version = 0
        self._pair_bound_cache: tuple[tuple[int, int, int] | None, np.ndarray] = (None, np.zeros(0))
        self._v: list[np.ndarray] = [np.zeros(0) for _ in range(H + 1)]  # V_0..V_H (V_H = 0)
        self._dirty_from = -1  # highest stage whose Q may be stale; -1: nothing to do
        self._visited: set[int] = set()  # s * n_actions + a, any stage
        self.n_observations = 0
        self._version = 0
        self._greedy_version = -1
        self._stage_cache: tuple[tuple[int, int, int, int], tuple[np.ndarray, ...]] = ((-1, -1, -1, -1), ())
        self._greedy_q: list[np.ndarray] = [np.zeros(0) for _ in range(H)]
        self._greedy_v: list[np.ndarray] = [np.zeros(0) for _ in range(H + 1)]

    @classmethod
    def paper(
        cls, n_states: int, n_actions: int, horizon: int, sigma: float = 20.0, seed: int | None = 0,
        reward: str | RewardFn = "observed",
    ) -> UCBVI:
        """The paper's configuration: untried pairs at Q = 0, one set of counts per stage, Q not
        capped, the Hoeffding-style bonus over the horizon's range."""
        return cls(
            n_states, n_actions, horizon, sigma=sigma, seed=seed, optimistic_init=False, reward=reward,
            stage_counts=True, cap_q=False, bonus="hoeffding", bonus_range="horizon",
        )

    # ---- acting -----------------------------------------------------------------------------------

    def act(self, h: int, s: int, allowed: Sequence[int]) -> int:
        """The action of the current (optimistic) policy at stage h in state s, chosen in ``allowed``."""
        h = self._check_h(h)
        s = self._check_state(s, "s")
        actions = self._check_allowed(allowed)
        if self.optimistic_init:
            self._record_allowed(s, actions)
        values = self._action_values(h, s, actions, self._q[h])
        best = max(values.values())
        ties = [a for a in actions if values[a] == best]
        return ties[0] if len(ties) == 1 else ties[self._rng.randrange(len(ties))]

    def greedy(self, h: int, s: int, allowed: Sequence[int]) -> int:
        """argmax over ``allowed`` of the learned model's Q without bonus (ties: lowest action id).

        Pairs never tried count as 0 whatever ``optimistic_init``; no RNG is used, so a verification
        phase is reproducible and does not perturb the exploration policy's random stream.
        """
        h = self._check_h(h)
        s = self._check_state(s, "s")
        actions = self._check_allowed(allowed)
        self._update_greedy()
        stage, q = self._stages[h], self._greedy_q[h]
        base = s * self.n_actions
        best_a, best = -1, -math.inf
        for a in sorted(actions):
            lp = stage.pair_index.get(base + a)
            value = float(q[lp]) if lp is not None and lp < len(q) else 0.0
            if value > best:
                best_a, best = a, value
        return best_a

    def q_values(self, h: int, s: int) -> dict[int, float]:
        """Q_h(s, a) with bonus for every action, as used by ``act`` (values of the last optimisation)."""
        h = self._check_h(h)
        s = self._check_state(s, "s")
        return self._action_values(h, s, range(self.n_actions), self._q[h])

    def explain(self, h: int, s: int, allowed: Sequence[int]) -> dict[int, tuple[float, float | None, float]]:
        """What ``act`` weighs at stage h in state s: per action of ``allowed``, (its optimistic Q,
        the exploration bonus that Q holds (before the cap at H - h; None for an untried pair,
        whose Q is the untried value), N(s, a) at h). Reads only; no RNG is used."""
        h = self._check_h(h)
        s = self._check_state(s, "s")
        actions = self._check_allowed(allowed)
        values = self._action_values(h, s, actions, self._q[h])
        stage, base, bonus = self._stages[h], s * self.n_actions, self._bonus_q[h]
        out: dict[int, tuple[float, float | None, float]] = {}
        for a in actions:
            lp = stage.pair_index.get(base + a)
            tried = lp is not None and lp < len(bonus)
            out[a] = (values[a], float(bonus[lp]) if tried else None, self.count(s, a, h))
        return out

    def _action_values(self, h: int, s: int, actions: Iterable[int], q: np.ndarray) -> dict[int, float]:
        """The optimistic Q of each action in s: a tried pair's value, else the untried value."""
        stage, base, n_q = self._stages[h], s * self.n_actions, len(q)
        tried: dict[int, float] = {}
        untried: list[int] = []
        for a in actions:
            lp = stage.pair_index.get(base + a)
            if lp is not None and lp < n_q:
                tried[a] = float(q[lp])
            else:
                untried.append(a)
        if not untried:
            return tried
        value = self._unseen_q[h]
        bounds = self._bound_rows[self._compact[s]] if self.optimistic_init and s in self._compact else None
        best_tried = max(tried.values()) if tried and self.untried == "local" else None
        out = dict(tried)
        for a in untried:
            v = value if bounds is None else min(value, float(bounds[a]))
            if best_tried is not None and self.optimistic_init:
                v = min(v, best_tried + _LOCAL_MARGIN)  # tried before the rest, worth no more than them
            out[a] = v
        return out

    # ---- learning ---------------------------------------------------------------------------------

    def observe(
        self,
        h: int,
        s: int,
        a: int,
        r: float,
        s_next: int,
        terminal: bool = False,
        weight: float = 1.0,
        shared: bool | None = None,
    ) -> None:
        """Add one step to the counts: at stage h, action a in s gave reward r and led to s_next.

        ``r`` is the reward of this step, in [0, 1], drawn by the caller (in the paper, from
        U(bin) of the engagement level of the state reached). ``terminal=True`` marks ``s_next`` as
        a state where episodes end: its value is 0 at every stage (matters with ``optimistic_init``,
        where a never-acted state would otherwise be worth H-h). ``weight`` in (0, 1] counts the
        step as that fraction of one; ``shared`` says whether it is evidence shared from a similar
        state (pnpy.learning.sharing, bounded by ``shared_cap``; default: when weight < 1) or a
        step of this pair's own counted at less than one (a down-weighted warm start).
        ``n_observations`` counts the pair's own steps. The policy changes only at ``end_episode``.
        """
        h = self._check_h(h)
        s = self._check_state(s, "s")
        a = self._check_action(a)
        s_next = self._check_state(s_next, "s_next")
        r = _check_reward(r)
        if not (isinstance(weight, (int, float)) and 0.0 < weight <= 1.0):
            raise ValueError(f"weight must be in (0, 1], got {weight!r}")
        if shared is None:
            shared = weight < 1.0
        stage = self._stages[h]
        key = s * self.n_actions + a
        lp = stage.pair_index.get(key)
        if shared:  # shared evidence: at most `shared_cap` of it per pair
            taken = stage.pair_shared.data[lp] if lp is not None else 0.0
            weight = min(weight, self.shared_cap - taken)
            if weight <= 0.0:
                return
        if lp is None:
            lp = len(stage.pair_index)
            stage.pair_index[key] = lp
            stage.pair_state.append(self._index_of(s))
            stage.pair_action.append(a)
            stage.pair_count.append(0.0)
            stage.pair_reward.append(0.0 if self._reward_fn is None else self._known_reward(h, s, a))
            stage.pair_reward_sq.append(0.0)
            stage.pair_shared.append(0.0)
        stage.pair_count.data[lp] += weight
        if shared:
            stage.pair_shared.data[lp] += weight
        if self._reward_fn is None:
            stage.pair_reward.data[lp] += weight * r
            stage.pair_reward_sq.data[lp] += weight * r * r
        entry_key = lp * self.n_states + s_next
        le = stage.entry_index.get(entry_key)
        if le is None:
            le = len(stage.entry_index)
            stage.entry_index[entry_key] = le
            stage.entry_pair.append(lp)
            stage.entry_next.append(self._index_of(s_next))
            stage.entry_count.append(0.0)
        stage.entry_count.data[le] += weight
        if terminal:
            idx = self._compact[s_next]
            if not self._terminal.data[idx]:
                self._terminal.data[idx] = True
                self._dirty_from = self.horizon - 1
        self._visited.add(key)
        if not shared:
            self.n_observations += 1
        # Shared counts: a new observation changes every stage's Q.
        self._dirty_from = max(self._dirty_from, h if self.stage_counts else self.horizon - 1)
        self._version += 1

    def end_episode(self) -> None:
        """Policy optimisation of Algorithm 1: backward induction over the visited pairs (with a
        finite ``memory``, after the counts forgot one episode's share)."""
        if self._forget_factor < 1.0 and self.n_observations > self._forgotten_at:
            self._forget()
        self._optimise()

    def _forget(self) -> None:
        """Discount every count and observed reward sum by the forgetting factor (``memory``)."""
        f = self._forget_factor
        seen: set[int] = set()
        for stage in self._stages:
            if id(stage) in seen:
                continue
            seen.add(id(stage))
            for arr in (stage.pair_count, stage.pair_shared, stage.entry_count, stage.pair_reward_sq):
                arr.view()[:] *= f
            if self._reward_fn is None:  # a known reward is not a sum
                stage.pair_reward.view()[:] *= f
        self._forgotten_at = self.n_observations
        self._dirty_from = self.horizon - 1
        self._version += 1

    def warm_start(self, transitions: Iterable[Transition]) -> None:
        """Observe earlier episodes' steps (h, s, a, r, s_next[, terminal]), then optimise once."""
        for i, t in enumerate(transitions):
            if len(t) not in (5, 6):
                raise ValueError(f"transition {i} must be (h, s, a, r, s_next[, terminal]), got {t!r}")
            self.observe(*t)
        self._optimise()

    def count(self, s: int, a: int, h: int = 0) -> float:
        """N(s, a): how often a was observed in s (shared evidence at its weight); at stage h
        with ``stage_counts``, else over all stages."""
        stage = self._stages[self._check_h(h)]
        lp = stage.pair_index.get(s * self.n_actions + a)
        return 0.0 if lp is None else float(stage.pair_count.data[lp])

    def visited_pairs(self) -> set[tuple[int, int]]:
        """The (s, a) pairs observed at least once, at any stage."""
        return {divmod(k, self.n_actions) for k in self._visited}

    @property
    def n_visited_pairs(self) -> int:
        """How many distinct (s, a) pairs were observed, at any stage."""
        return len(self._visited)

    # ---- backward induction -------------------------------------------------------------------------

    def _optimise(self) -> None:
        """Recompute Q and V of the stages that may have changed (dirty_from down to 0)."""
        top = self._dirty_from
        if top < 0:
            return
        n = self._terminal.size
        if self.optimism == "step":  # the bonus of this step over the greedy values of what follows
            self._update_greedy()
            for h in range(self.horizon - 1, -1, -1):
                self._q[h], _ = self._stage_q(self._stages[h], h, self._greedy_v[h + 1], n, bonus=True)
            self._dirty_from = -1
            return
        terminal = self._terminal.view()
        H = self.horizon
        # V_{top+1} is reused; pad it for the states that appeared since it was computed.
        self._v[top + 1] = self._pad(self._v[top + 1], top + 1, n, terminal)
        untried: np.ndarray | None = None  # with shared counts, the same for every stage
        for h in range(top, -1, -1):
            stage = self._stages[h]
            self._q[h], best = self._stage_q(stage, h, self._v[h + 1], n, bonus=True)
            cap = self._cap[h]
            if self.optimistic_init:
                if untried is None or self.stage_counts:
                    untried = self._untried_value(stage, n)
                if self.untried == "local":  # a state some action was tried in is worth its best one
                    v = np.minimum(np.where(np.isfinite(best), best, untried), cap)
                else:
                    v = np.minimum(np.maximum(best, untried), cap)
            else:
                v = np.minimum(np.maximum(best, 0.0), cap)
            v[terminal] = 0.0
            self._v[h] = v
        self._v[H] = np.zeros(n)
        self._dirty_from = -1

    def _update_greedy(self) -> None:
        """Recompute the bonus-free Q (unseen pairs worth 0) if the counts changed since last time."""
        if self._greedy_version == self._version:
            return
        n = self._terminal.size
        terminal = self._terminal.view()
        v_next = np.zeros(n)
        self._greedy_v[self.horizon] = v_next
        for h in range(self.horizon - 1, -1, -1):
            q, best = self._stage_q(self._stages[h], h, v_next, n, bonus=False)
            self._greedy_q[h] = q
            v_next = np.minimum(np.maximum(best, 0.0), self._cap[h])
            v_next[terminal] = 0.0
            self._greedy_v[h] = v_next
        self._greedy_version = self._version

    def _stage_q(
        self, stage: _Counts, h: int, v_next: np.ndarray, n_states_seen: int, bonus: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """Q_h of every visited pair of this stage, and max_a Q_h(s, a) per state (-inf if none);
        `bonus`: with the exploration bonus (optimism), else the learned model alone, less
        `greedy_pessimism` * sqrt(1/N) (a pair seen a few times cannot win by luck)."""
        n_pairs = stage.pair_count.size
        best = np.full(n_states_seen, -np.inf)
        if n_pairs == 0:
            if bonus:
                self._bonus_q[h] = np.zeros(0)
            return np.zeros(0), best
        counts, entry_next, entry_count, pairs, mean_reward, root = self._stage_arrays(stage)
        v_seen = v_next[entry_next]
        weighted = entry_count * v_seen
        q = np.bincount(pairs, weights=weighted, minlength=n_pairs) / counts
        expected_v = q.copy()
        q += mean_reward
        if bonus:
            cap = self._cap[h]
            scale = np.minimum(cap, self._pair_bounds(stage)) if self._bounds and self.bonus_range == "bound" else cap
            raw = self._bonus(stage, pairs, weighted, v_seen, expected_v, counts, root, mean_reward) + scale / (
                self.sigma * counts
            )
            added = np.minimum(self.bonus_scale * raw, cap)
            q += added
            self._bonus_q[h] = added
            if self.cap_q:  # Azar et al.: no return above H - h (nor above the pair's own bound)
                np.minimum(q, cap, out=q)
                if self._bounds:
                    np.minimum(q, self._pair_bounds(stage), out=q)
        elif self.greedy_pessimism:
            q -= self.greedy_pessimism * root
        np.maximum.at(best, stage.pair_state.view(), q)
        return q, best

    def _stage_arrays(self, stage: _Counts) -> tuple[np.ndarray, ...]:
        """What every stage's Q reads of these counts but not of V_{h+1}: N(s, a), the entries
        (s', N(s, a, s'), their pair), the mean (or known) reward and sqrt(1/N). With counts
        shared by the stages one backward induction reads them H times: made once per change of
        the counts, not per stage. Read-only."""
        key = (id(stage), self._version, stage.pair_count.size, stage.entry_count.size)
        if self._stage_cache[0] != key:
            counts = stage.pair_count.view()
            reward = stage.pair_reward.view()
            self._stage_cache = (
                key,
                (
                    counts,
                    stage.entry_next.view(),
                    stage.entry_count.view(),
                    stage.entry_pair.view(),
                    reward / counts if self._reward_fn is None else reward,
                    np.sqrt(1.0 / counts),
                ),
            )
        return self._stage_cache[1]

    def _pair_bounds(self, stage: _Counts) -> np.ndarray:
        """The return bound of each visited pair of a stage (cached until pairs or bounds change)."""
        key = (id(stage), stage.pair_count.size, self._bounds_version)
        if self._pair_bound_cache[0] != key:
            self._pair_bound_cache = (key, self._bound_rows[stage.pair_state.view(), stage.pair_action.view()])
        return self._pair_bound_cache[1]

    def _bonus(
        self,
        stage: _Counts,
        pairs: np.ndarray,
        weighted: np.ndarray,
        v_seen: np.ndarray,
        expected_v: np.ndarray,
        counts: np.ndarray,
        root: np.ndarray,
        mean_reward: np.ndarray,
    ) -> np.ndarray:
        """The first term of the bonus: sqrt(1/N) (Hoeffding: ``root``, from `_stage_arrays`), or
        sqrt(2 (Var r + Var V') / N)."""
        if self.bonus == "hoeffding":
            return root
        var_v = np.bincount(pairs, weights=weighted * v_seen, minlength=len(counts)) / counts - expected_v**2
        if self._reward_fn is None:
            var_r = stage.pair_reward_sq.view() / counts - mean_reward**2
        else:
            var_r = 0.0
        bernstein: np.ndarray = np.sqrt(2.0 * np.maximum(var_v + var_r, 0.0) / counts)
        return bernstein

    def _untried_value(self, stage: _Counts, n_states_seen: int) -> np.ndarray:
        """Per state: the bound of its best allowed action not tried yet (at this stage, or at any
        with shared counts; inf: unbounded, the caller caps it at H-h); -inf when every allowed
        action was tried."""
        untried = self._allowed_rows[:n_states_seen].copy()
        untried[stage.pair_state.view(), stage.pair_action.view()] = False
        values = np.where(untried, self._bound_rows[:n_states_seen], -np.inf)
        return values.max(axis=1) if self.n_actions else np.full(n_states_seen, -np.inf)

    def _pad(self, v: np.ndarray, h: int, n: int, terminal: np.ndarray) -> np.ndarray:
        """Extend V_h with the closed-form value of states it has no entry for (no pair at stage h)."""
        if len(v) >= n:
            return v
        fill = self._cap[h] if (self.optimistic_init and h < self.horizon) else 0.0
        extra = np.full(n - len(v), fill)
        extra[terminal[len(v) :]] = 0.0
        return np.concatenate([v, extra])

    # ---- bookkeeping --------------------------------------------------------------------------------

    def _index_of(self, s: int) -> int:
        """Compact index of state s, allocated on first sight."""
        idx = self._compact.get(s)
        if idx is None:
            idx = len(self._compact)
            self._compact[s] = idx
            self._terminal.append(False)
            self._allowed_size.append(float(self.n_actions))
            if idx == len(self._allowed_rows):
                self._allowed_rows = np.concatenate([self._allowed_rows, np.ones_like(self._allowed_rows)])
                self._bound_rows = np.concatenate([self._bound_rows, np.full_like(self._bound_rows, np.inf)])
        return idx

    def set_allowed(self, s: int, allowed: Sequence[int], bounds: Sequence[float] | None = None) -> None:
        """Tell the agent C_s of state `s` without acting there (optimistic mode: an untried
        allowed action keeps V_h(s) at H-h; a state whose C_s is unknown counts every action).

        `bounds`, aligned with `allowed`, are known upper bounds of the return of each action in
        s, this step included (e.g. how many rewarded steps the plan still allows after it): an
        untried pair is then worth min(H-h, bound), and no Q exceeds its bound, so exploration
        is not spent on options that cannot pay (an early end of the tour). A model rebuilt from
        stored episodes calls this for the states of the stored steps, so it values them exactly
        as the live agent that acted in them did.
        """
        s = self._check_state(s, "s")
        actions = self._check_allowed(allowed)
        if bounds is not None:
            if len(bounds) != len(allowed):
                raise ValueError(f"bounds must have one value per allowed action, got {len(bounds)} for {len(allowed)}")
            self._record_bounds(s, list(allowed), [float(b) for b in bounds])
        if self.optimistic_init:
            self._record_allowed(s, actions)

    def _record_bounds(self, s: int, actions: list[int], bounds: list[float]) -> None:
        """Remember the return bounds of state s (only the given actions change)."""
        for b in bounds:
            if math.isnan(b) or b < 0:
                raise ValueError(f"bounds must be >= 0, got {b!r}")
        key = tuple(bounds)
        if self._bounds.get(s) == key:
            return
        self._bounds[s] = key
        idx = self._index_of(s)
        for a, b in zip(actions, bounds):
            self._bound_rows[idx, operator.index(a)] = b
        self._bounds_version += 1
        self._dirty_from = self.horizon - 1

    def _record_allowed(self, s: int, actions: list[int]) -> None:
        """Remember C_s (optimistic mode: V_h(s) = H-h while an allowed action is untried)."""
        fs = frozenset(actions)
        if self._allowed.get(s) == fs:
            return
        self._allowed[s] = fs
        idx = self._index_of(s)
        row = np.zeros(self.n_actions, dtype=bool)
        row[list(fs)] = True
        self._allowed_rows[idx] = row
        self._allowed_size.data[idx] = float(len(fs))
        self._dirty_from = self.horizon - 1

    def _known_reward(self, h: int, s: int, a: int) -> float:
        """The custom reward of (h, s, a), checked to lie in [0, 1]."""
        assert self._reward_fn is not None
        value = self._reward_fn(h, s, a)
        try:
            return _check_reward(value)
        except ValueError as exc:
            raise ValueError(f"custom reward({h}, {s}, {a}): {exc}") from None

    def _check_h(self, h: int) -> int:
        return _bounded_int(h, self.horizon, "h")

    def _check_state(self, s: int, name: str) -> int:
        return _bounded_int(s, self.n_states, name)

    def _check_action(self, a: int) -> int:
        return _bounded_int(a, self.n_actions, "a")

    def _check_allowed(self, allowed: Sequence[int]) -> list[int]:
        """The allowed actions, validated and de-duplicated (first occurrence order kept)."""
        if allowed is None or len(allowed) == 0:
            raise ValueError("allowed must be a non-empty collection of action ids")
        out: list[int] = []
        for a in allowed:
            try:
                a = operator.index(a)
            except TypeError:
                raise ValueError(f"allowed must hold integer action ids, got {a!r}") from None
            if not 0 <= a < self.n_actions:
                raise ValueError(f"allowed action {a} is not in 0..{self.n_actions - 1}")
            out.append(a)
        return list(dict.fromkeys(out)) if len(out) > 1 else out


def _bounded_int(x: Any, bound: int, name: str) -> int:
    """x as an int in 0..bound-1, or a ValueError naming the argument."""
    try:
        i = operator.index(x)
    except TypeError:
        raise ValueError(f"{name} must be an integer in 0..{bound - 1}, got {x!r}") from None
    if not 0 <= i < bound:
        raise ValueError(f"{name} must be in 0..{bound - 1}, got {i}")
    return i


def _positive_int(x: Any, name: str) -> int:
    """x as an int >= 1, or a ValueError."""
    try:
        i = operator.index(x)
    except TypeError:
        raise ValueError(f"{name} must be an integer >= 1, got {x!r}") from None
    if i < 1:
        raise ValueError(f"{name} must be >= 1, got {i}")
    return i


def _non_negative(x: Any, name: str) -> float:
    """x as a finite float >= 0, or a ValueError naming the argument."""
    if not (isinstance(x, (int, float)) and math.isfinite(x) and x >= 0):
        raise ValueError(f"{name} must be a finite number >= 0, got {x!r}")
    return float(x)


def _check_reward(r: Any) -> float:
    """r as a float in [0, 1], or a ValueError."""
    try:
        value = float(r)
    except (TypeError, ValueError):
        raise ValueError(f"reward must be a number in [0, 1], got {r!r}") from None
    if not 0.0 <= value <= 1.0:  # also rejects NaN
        raise ValueError(f"reward must be in [0, 1], got {r!r}")
    return value
