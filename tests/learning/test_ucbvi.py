"""Behaviour of the plan-independent UCBVI agent: learning on small MDPs, the formulas of Algorithms 1
and 2 against a naive reference, unseen pairs, warm start, determinism and input checks."""

from __future__ import annotations

import math
import random
from collections import Counter, defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pnpy.learning import UCBVI


def staged(*args, optimistic_init: bool = False, **kwargs) -> UCBVI:
    """The paper's agent (one set of counts per stage, untried pairs at Q = 0 unless asked),
    for the tests that pin the stage-dependent model."""
    return UCBVI(*args, optimistic_init=optimistic_init, stage_counts=True, cap_q=False, **kwargs)

# ---- small MDPs, written here -----------------------------------------------------------------------


@dataclass
class MDP:
    """A finite MDP with Bernoulli rewards of mean R[s, a] and state-dependent allowed sets."""

    P: np.ndarray  # (S, A, S)
    R: np.ndarray  # (S, A), means in [0, 1]
    start: int
    allowed: list[list[int]] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.allowed:
            self.allowed = [list(range(self.R.shape[1])) for _ in range(self.R.shape[0])]
        assert np.allclose(self.P.sum(axis=2), 1.0)

    @property
    def n_states(self) -> int:
        return self.R.shape[0]

    @property
    def n_actions(self) -> int:
        return self.R.shape[1]

    def step(self, rng: np.random.Generator, s: int, a: int) -> tuple[float, int]:
        r = float(rng.random() < self.R[s, a])
        return r, int(rng.choice(self.n_states, p=self.P[s, a]))

    def optimal_value(self, horizon: int) -> float:
        """V*_0(start) by finite-horizon value iteration restricted to the allowed sets."""
        v = np.zeros(self.n_states)
        mask = np.full(self.R.shape, -np.inf)
        for s, acts in enumerate(self.allowed):
            mask[s, acts] = 0.0
        for _ in range(horizon):
            v = (self.R + self.P @ v + mask).max(axis=1)
        return float(v[self.start])


def riverswim(n: int = 6) -> MDP:
    """Left is safe and pays 0.005 at the left bank; right fights the current towards a reward of 1."""
    P = np.zeros((n, 2, n))
    R = np.zeros((n, 2))
    for s in range(n):
        P[s, 0, max(s - 1, 0)] = 1.0
        if s == 0:
            P[s, 1, 0], P[s, 1, 1] = 0.4, 0.6
        elif s == n - 1:
            P[s, 1, s - 1], P[s, 1, s] = 0.4, 0.6
        else:
            P[s, 1, s - 1], P[s, 1, s], P[s, 1, s + 1] = 0.05, 0.6, 0.35
    R[0, 0] = 0.005
    R[n - 1, 1] = 1.0
    return MDP(P, R, start=0)


def chain(n: int = 8, fail: float = 0.1) -> MDP:
    """Left/right on a line; a move fails (goes the other way) with probability `fail`."""
    P = np.zeros((n, 2, n))
    for s in range(n):
        left, right = max(s - 1, 0), min(s + 1, n - 1)
        P[s, 0, left] += 1 - fail
        P[s, 0, right] += fail
        P[s, 1, right] += 1 - fail
        P[s, 1, left] += fail
    R = np.zeros((n, 2))
    R[0, :] = 0.1
    R[n - 1, :] = 1.0
    return MDP(P, R, start=0)


def grid(size: int = 4, slip: float = 0.2) -> MDP:
    """A size x size grid from the top-left corner; reward 1 in the bottom-right corner.

    Moves that would leave the grid are not allowed (C_s); an allowed move slips to a uniformly
    chosen allowed move with probability `slip`."""
    moves = [(-1, 0), (1, 0), (0, -1), (0, 1)]
    n = size * size
    P = np.zeros((n, 4, n))
    R = np.zeros((n, 4))
    allowed: list[list[int]] = []
    for s in range(n):
        r, c = divmod(s, size)
        ok = [a for a, (dr, dc) in enumerate(moves) if 0 <= r + dr < size and 0 <= c + dc < size]
        allowed.append(ok)
        for a in range(4):
            for b in ok:
                dr, dc = moves[b]
                p = (1 - slip) * (b == a) + slip / len(ok) if a in ok else 1.0 / len(ok)
                P[s, a, (r + dr) * size + c + dc] += p
        if s == n - 1:
            R[s, :] = 1.0
    return MDP(P, R, start=0, allowed=allowed)


def run_episode(agent: UCBVI, mdp: MDP, horizon: int, rng: np.random.Generator) -> float:
    """One episode of the agent's policy, the model update included; returns the return."""
    s, total = mdp.start, 0.0
    for h in range(horizon):
        a = agent.act(h, s, mdp.allowed[s])
        r, s_next = mdp.step(rng, s, a)
        agent.observe(h, s, a, r, s_next)
        total += r
        s = s_next
    agent.end_episode()
    return total


def policy_value(agent: UCBVI, mdp: MDP, horizon: int) -> float:
    """Exact expected return of the policy ``act`` follows until the next ``end_episode``.

    ``act`` takes the argmax of ``q_values`` over the allowed set and breaks exact ties uniformly at
    random, so the policy is evaluated on the true model with that distribution over the ties."""
    v = np.zeros(mdp.n_states)
    for h in reversed(range(horizon)):
        new_v = np.zeros(mdp.n_states)
        for s in range(mdp.n_states):
            q = agent.q_values(h, s)
            best = max(q[a] for a in mdp.allowed[s])
            ties = [a for a in mdp.allowed[s] if q[a] == best]
            new_v[s] = np.mean([mdp.R[s, a] + mdp.P[s, a] @ v for a in ties])
        v = new_v
    return float(v[mdp.start])


def learn(agent: UCBVI, mdp: MDP, horizon: int, episodes: int, seed: int = 0) -> np.ndarray:
    """Run episodes; returns the expected return of the policy played in each of them."""
    rng = np.random.default_rng(seed)
    values = []
    for _ in range(episodes):
        values.append(policy_value(agent, mdp, horizon))
        run_episode(agent, mdp, horizon, rng)
    return np.array(values)


def random_episodes(mdp: MDP, horizon: int, episodes: int, seed: int) -> list[tuple[int, int, int, float, int]]:
    """Transitions of a uniformly random policy, as a static-policy log to warm-start from."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(episodes):
        s = mdp.start
        for h in range(horizon):
            a = int(rng.choice(mdp.allowed[s]))
            r, s_next = mdp.step(rng, s, a)
            out.append((h, s, a, r, s_next))
            s = s_next
    return out


# ---- learning: near-optimal return and sublinear regret -------------------------------------------

# (name, mdp, horizon, episodes). Budgets are about twice what the optimistic agent needs here.
CASES = [
    ("riverswim", riverswim(), 20, 600),
    ("chain", chain(), 15, 400),
    ("grid", grid(), 10, 1000),
]


def assert_near_optimal(values: np.ndarray, v_star: float, last: int = 100) -> None:
    """The policies of the last episodes are worth at least 90% of V* on average.

    Values are exact expectations (no sampling noise), so the 10% only covers the exploration the
    bonus still asks for: sqrt(1/N) decays slowly, and near the end sub-optimal pairs whose gap is
    below their bonus are still tried now and then (measured over 6 seeds: 92-99% of V*)."""
    assert values[-last:].mean() >= 0.9 * v_star, (values[-last:].mean(), v_star)


def assert_regret_slows(values: np.ndarray, v_star: float) -> None:
    """It started far from optimal, and the regret of the second half of the episodes is at most a
    third of the first half's (a learner with linear regret has equal halves; 6 seeds gave 0.09-0.21)."""
    n = len(values)
    assert values[: n // 10].mean() < 0.5 * v_star  # so there was something to learn
    regret = v_star - values
    first, second = regret[: n // 2].sum(), regret[n // 2 :].sum()
    assert second < first / 3, (first, second)


@pytest.mark.parametrize("name,mdp,horizon,episodes", CASES, ids=[c[0] for c in CASES])
def test_optimistic_ucbvi_learns_the_optimal_return(name: str, mdp: MDP, horizon: int, episodes: int) -> None:
    agent = staged(mdp.n_states, mdp.n_actions, horizon, optimistic_init=True, seed=1)
    values = learn(agent, mdp, horizon, episodes, seed=2)
    v_star = mdp.optimal_value(horizon)
    assert_near_optimal(values, v_star)
    assert_regret_slows(values, v_star)


def episodes_to_near_optimal(values: np.ndarray, v_star: float, window: int = 20) -> int:
    """The first episode from which the policies of `window` episodes average 90% of V*."""
    for i in range(len(values) - window + 1):
        if values[i : i + window].mean() >= 0.9 * v_star:
            return i
    return len(values)


@pytest.mark.parametrize("name,mdp,horizon,episodes", CASES, ids=[c[0] for c in CASES])
def test_default_agent_learns_with_its_defaults_and_faster_than_stage_counts(
    name: str, mdp: MDP, horizon: int, episodes: int
) -> None:
    """UCBVI(n_states, n_actions, horizon) learns on any finite MDP as it is: optimistic, and with
    counts shared by the stages it needs fewer episodes than the stage-dependent model (these MDPs
    are time-homogeneous, so a pair tried at one stage is known at all of them)."""
    default = UCBVI(mdp.n_states, mdp.n_actions, horizon, seed=1)
    assert default.optimistic_init and not default.stage_counts
    v_star = mdp.optimal_value(horizon)
    shared = learn(default, mdp, horizon, episodes, seed=2)
    staged_agent = staged(mdp.n_states, mdp.n_actions, horizon, optimistic_init=True, seed=1)
    staged_values = learn(staged_agent, mdp, horizon, episodes, seed=2)
    assert shared[0] < 0.5 * v_star  # the first policy knew nothing
    assert_near_optimal(shared, v_star)
    assert episodes_to_near_optimal(shared, v_star) < episodes_to_near_optimal(staged_values, v_star)


def test_paper_configuration_is_the_stage_dependent_zero_init_agent() -> None:
    paper = UCBVI.paper(5, 3, 4, sigma=7.0, seed=2)
    assert (paper.optimistic_init, paper.stage_counts, paper.cap_q, paper.sigma) == (False, True, False, 7.0)


def test_paper_default_stays_near_optimal_after_a_warm_start_that_covers_the_grid() -> None:
    """Q = 0 for unseen pairs, as in the paper: it explores among the warm-started pairs only."""
    mdp, horizon = grid(), 10
    agent = staged(mdp.n_states, mdp.n_actions, horizon, seed=1)
    agent.warm_start(random_episodes(mdp, horizon, 300, seed=3))
    assert_near_optimal(learn(agent, mdp, horizon, 300, seed=2), mdp.optimal_value(horizon))


def test_paper_default_without_warm_start_commits_to_the_first_action_tried() -> None:
    """With Q = 0 for unseen pairs and a bonus > 0, the first action tried at (h, s) keeps the largest
    Q there for good: every (h, s) ever visited sees exactly one action."""
    mdp, horizon = riverswim(), 20
    agent = staged(mdp.n_states, mdp.n_actions, horizon, seed=4)
    rng = np.random.default_rng(5)
    tried: dict[tuple[int, int], set[int]] = defaultdict(set)
    for _ in range(100):
        s = mdp.start
        for h in range(horizon):
            a = agent.act(h, s, [0, 1])
            tried[(h, s)].add(a)
            r, s_next = mdp.step(rng, s, a)
            agent.observe(h, s, a, r, s_next)
            s = s_next
        agent.end_episode()
    assert len(tried) > horizon  # several states per stage were visited
    assert all(len(actions) == 1 for actions in tried.values())
    assert {a for actions in tried.values() for a in actions} == {0, 1}  # first choices are random


def test_greedy_policy_of_a_trained_agent_is_optimal_on_the_chain() -> None:
    mdp, horizon = chain(), 15
    agent = staged(mdp.n_states, mdp.n_actions, horizon, optimistic_init=True, seed=0)
    learn(agent, mdp, horizon, 300, seed=0)
    # Exact value of the greedy policy, evaluated on the true model.
    v = np.zeros(mdp.n_states)
    for h in reversed(range(horizon)):
        pi = [agent.greedy(h, s, mdp.allowed[s]) for s in range(mdp.n_states)]
        v = np.array([mdp.R[s, pi[s]] + mdp.P[s, pi[s]] @ v for s in range(mdp.n_states)])
    assert v[mdp.start] == pytest.approx(mdp.optimal_value(horizon), rel=1e-2)


# ---- the formulas, against a naive reference of Algorithms 1 and 2 --------------------------------


def reference_q(
    n_states: int,
    n_actions: int,
    horizon: int,
    sigma: float,
    data: list[tuple[int, int, int, float, int, bool]],
    optimistic: bool,
    allowed: Callable[[int], list[int]],
    bonus: bool = True,
    shared: bool = False,
) -> dict[tuple[int, int, int], float]:
    """Q_h(s, a) for every (h, s, a), computed literally over the whole S x A (API stages 0..H-1);
    `shared`: one set of counts for all stages (the time-homogeneous model)."""
    counts: dict[tuple[int, int, int], Counter[int]] = defaultdict(Counter)
    rewards: dict[tuple[int, int, int], float] = defaultdict(float)
    terminal = {s_next for (_, _, _, _, s_next, term) in data if term}
    for h0, s, a, r, s_next, _ in data:
        for h in (range(horizon) if shared else (h0,)):
            counts[(h, s, a)][s_next] += 1
            rewards[(h, s, a)] += r
    q: dict[tuple[int, int, int], float] = {}
    v_next = [0.0] * n_states
    for h in reversed(range(horizon)):
        left = horizon - h
        v = [0.0] * n_states
        for s in range(n_states):
            candidates = []
            for a in range(n_actions):
                c = counts.get((h, s, a))
                if c:
                    n = sum(c.values())
                    b = min(math.sqrt(1 / n) + left / (sigma * n), left) if bonus else 0.0
                    q[(h, s, a)] = rewards[(h, s, a)] / n + b + sum(k / n * v_next[t] for t, k in c.items())
                    if shared and bonus:  # the default agent caps Q at H - h (Azar et al.)
                        q[(h, s, a)] = min(q[(h, s, a)], left)
                    candidates.append(q[(h, s, a)])
                else:
                    q[(h, s, a)] = left if (optimistic and bonus) else 0.0
                    if a in allowed(s) or not (optimistic and bonus):
                        candidates.append(q[(h, s, a)])
            v[s] = 0.0 if s in terminal else min(left, max(candidates))
        v_next = v
    return q


transition_lists = st.integers(1, 4).flatmap(
    lambda n_s: st.integers(1, 3).flatmap(
        lambda n_a: st.integers(1, 4).flatmap(
            lambda hor: st.tuples(
                st.just((n_s, n_a, hor)),
                st.lists(
                    st.tuples(
                        st.integers(0, hor - 1),
                        st.integers(0, n_s - 1),
                        st.integers(0, n_a - 1),
                        st.floats(0.0, 1.0),
                        st.integers(0, n_s - 1),
                        st.booleans() if n_s > 1 else st.just(False),
                    ),
                    max_size=25,
                ),
                st.lists(st.integers(0, 25), max_size=4),
                st.booleans(),
                st.lists(st.sets(st.integers(0, n_a - 1), min_size=1), min_size=n_s, max_size=n_s),
                st.booleans(),
            )
        )
    )
)


@settings(max_examples=120, deadline=None)
@given(transition_lists)
def test_q_matches_the_reference_with_incremental_updates(case: tuple) -> None:
    (n_s, n_a, hor), data, cuts, optimistic, allowed_sets, shared = case
    allowed = [sorted(x) for x in allowed_sets]
    agent = UCBVI(n_s, n_a, hor, sigma=3.0, optimistic_init=optimistic, stage_counts=not shared, cap_q=shared, seed=0)
    for s in range(n_s):
        agent.act(0, s, allowed[s])  # tells the agent C_s
    # end_episode at arbitrary cut points: the incremental update must equal a full recomputation.
    cut_points = set(cuts)
    for i, t in enumerate(data):
        if i in cut_points:
            agent.end_episode()
        agent.observe(*t)
    agent.end_episode()
    ref = reference_q(n_s, n_a, hor, 3.0, data, optimistic, lambda s: allowed[s], shared=shared)
    ref_greedy = reference_q(n_s, n_a, hor, 3.0, data, optimistic, lambda s: allowed[s], bonus=False, shared=shared)
    for h in range(hor):
        for s in range(n_s):
            got = agent.q_values(h, s)
            for a in range(n_a):
                assert got[a] == pytest.approx(ref[(h, s, a)], rel=1e-9, abs=1e-12)
            g = agent.greedy(h, s, allowed[s])
            assert g in allowed[s]
            assert ref_greedy[(h, s, g)] >= max(ref_greedy[(h, s, a)] for a in allowed[s]) - 1e-9
            chosen = agent.act(h, s, allowed[s])
            assert ref[(h, s, chosen)] >= max(ref[(h, s, a)] for a in allowed[s]) - 1e-9
    assert agent.n_observations == len(data)
    assert agent.visited_pairs() == {(s, a) for (_, s, a, _, _, _) in data}


@settings(max_examples=80, deadline=None)
@given(
    st.integers(1, 6),
    st.integers(1, 6),
    st.integers(1, 5),
    st.booleans(),
    st.integers(0, 2**16),
    st.lists(st.tuples(st.integers(0, 5), st.sets(st.integers(0, 5), min_size=1)), min_size=1, max_size=40),
)
def test_act_and_greedy_stay_in_allowed(
    n_s: int, n_a: int, hor: int, optimistic: bool, seed: int, queries: list[tuple[int, set[int]]]
) -> None:
    agent = staged(n_s, n_a, hor, optimistic_init=optimistic, seed=seed)
    rng = random.Random(seed)
    for i, (s, allowed) in enumerate(queries):
        s %= n_s
        acts = sorted({a % n_a for a in allowed})
        h = i % hor
        a = agent.act(h, s, acts)
        assert a in acts
        assert agent.greedy(h, s, acts) in acts
        agent.observe(h, s, a, rng.random(), rng.randrange(n_s))
        if h == hor - 1:
            agent.end_episode()


# ---- bonus details, unseen pairs, optimistic init ---------------------------------------------------


def test_bonus_and_value_cap_follow_algorithm_2() -> None:
    """One pair at the last stage, seen n times: Q = r + min(sqrt(1/n) + 1/(sigma n), 1)."""
    for n, sigma in [(1, 0.5), (1, 20.0), (4, 20.0), (100, 2.0)]:
        agent = staged(2, 1, 3, sigma=sigma)
        for _ in range(n):
            agent.observe(2, 0, 0, 0.3, 1)
        agent.end_episode()
        assert agent.q_values(2, 0)[0] == pytest.approx(0.3 + min(math.sqrt(1 / n) + 1 / (sigma * n), 1.0))


@pytest.mark.parametrize("bonus_range", ["bound", "horizon"])
def test_the_bonus_range_is_the_pairs_return_bound_or_the_horizon(bonus_range: str) -> None:
    """sqrt(1/N) + range/(sigma N): range min(H - h, the pair's bound) with "bound", H - h with "horizon"."""
    n, sigma, horizon = 4, 20.0, 10
    agent = UCBVI(2, 2, horizon, sigma=sigma, bonus_range=bonus_range)
    agent.set_allowed(0, [0, 1], bounds=[2.0, math.inf])
    for _ in range(n):
        for a in (0, 1):
            agent.observe(0, 0, a, 0.0, 1, terminal=True)
    agent.end_episode()
    explained = agent.explain(0, 0, [0, 1])
    bounded = 2.0 if bonus_range == "bound" else horizon
    assert explained[0][1] == pytest.approx(math.sqrt(1 / n) + bounded / (sigma * n))
    assert explained[1][1] == pytest.approx(math.sqrt(1 / n) + horizon / (sigma * n))  # unbounded: H - h


def test_the_bonus_ranges_over_the_horizon_unless_asked() -> None:
    assert UCBVI.paper(2, 2, 5).bonus_range == "horizon" and UCBVI(2, 2, 5).bonus_range == "horizon"
    with pytest.raises(ValueError, match="bonus_range"):
        UCBVI(2, 2, 5, bonus_range="wide")


@pytest.mark.parametrize("scale", [0.0, 0.25, 1.0])
def test_bonus_scale_multiplies_the_whole_bonus(scale: float) -> None:
    n, sigma = 4, 20.0
    agent = staged(2, 1, 3, sigma=sigma, bonus_scale=scale)
    for _ in range(n):
        agent.observe(2, 0, 0, 0.3, 1)
    agent.end_episode()
    assert agent.q_values(2, 0)[0] == pytest.approx(0.3 + scale * (math.sqrt(1 / n) + 1 / (sigma * n)))


def test_greedy_pessimism_keeps_a_well_known_pair_over_a_lucky_one() -> None:
    """One lucky reward of 1.0 against 200 rewards of 0.8: the plain estimate picks the lucky pair,
    a lower confidence bound of 0.3 / sqrt(N) the known one."""

    def trained(pessimism: float) -> UCBVI:
        agent = UCBVI(3, 2, 2, greedy_pessimism=pessimism)
        agent.observe(0, 0, 0, 1.0, 2, terminal=True)
        for _ in range(200):
            agent.observe(0, 0, 1, 0.8, 2, terminal=True)
        agent.end_episode()
        return agent

    assert trained(0.0).greedy(0, 0, [0, 1]) == 0
    assert trained(0.3).greedy(0, 0, [0, 1]) == 1


def test_step_optimism_is_not_drawn_into_a_subtree_of_untried_pairs() -> None:
    """Action 0 is known (50 tours of 0.6, then the end); action 1 was tried 20 times (0.5) and
    leads to a state whose actions were never tried. UCBVI's path optimism values that state at
    its cap and goes there; step optimism values it by what is known (nothing yet: 0) plus the
    pair's own bonus, and keeps action 0."""

    def trained(optimism: str) -> UCBVI:
        agent = UCBVI(4, 2, 2, optimism=optimism)
        agent.act(1, 1, [0, 1])
        for _ in range(50):
            agent.observe(0, 0, 0, 0.6, 3, terminal=True)
        for _ in range(20):
            agent.observe(0, 0, 1, 0.5, 1)
        agent.end_episode()
        return agent

    assert trained("path").act(0, 0, [0, 1]) == 1
    step = trained("step")
    assert step.act(0, 0, [0, 1]) == 0
    assert step.q_values(0, 0)[1] == pytest.approx(0.5 + math.sqrt(1 / 20) + 2 / (20 * 20))
    # In the new state itself both actions are still untried, so the agent tries them when there.
    assert step.q_values(1, 1) == {0: 1.0, 1: 1.0}


def test_local_untried_optimism_tries_an_action_in_its_state_without_pulling_paths() -> None:
    """`untried="local"`: in a state where one action was tried, an untried one is tried first
    (worth just above the best tried), and the state's value is its best tried action's."""
    agent = UCBVI(4, 3, 2, untried="local", optimism="path")
    agent.act(1, 1, [0, 1])
    for _ in range(30):
        agent.observe(0, 0, 0, 0.2, 1)
        agent.observe(1, 1, 0, 0.1, 3, terminal=True)
    agent.end_episode()
    q1 = agent.q_values(1, 1)
    assert q1[1] == pytest.approx(q1[0] + 1e-6)
    assert agent.act(1, 1, [0, 1]) == 1
    expected_v1 = q1[0]
    assert agent.q_values(0, 0)[0] == pytest.approx(min(0.2 + expected_v1 + math.sqrt(1 / 30) + 2 / (20 * 30), 2.0))


def test_unseen_pairs_are_worth_zero_by_default_so_tried_actions_are_kept() -> None:
    horizon = 4
    agent = staged(3, 3, horizon, seed=0)
    agent.observe(0, 0, 2, 0.0, 1)
    agent.end_episode()
    q = agent.q_values(0, 0)
    assert q[0] == 0.0 and q[1] == 0.0 and q[2] > 0.0
    assert {agent.act(0, 0, [0, 1, 2]) for _ in range(50)} == {2}
    # A state never acted in: every action ties at 0, ties are broken at random (seeded).
    assert all(v == 0.0 for v in agent.q_values(1, 2).values())
    assert {agent.act(1, 2, [0, 1, 2]) for _ in range(60)} == {0, 1, 2}


def test_optimistic_init_values_unseen_pairs_at_h_minus_h_and_tries_them() -> None:
    horizon = 5
    agent = staged(3, 2, horizon, optimistic_init=True, seed=0)
    for h in range(horizon):
        assert agent.q_values(h, 0) == {0: horizon - h, 1: horizon - h}
    # Action 0 well explored at stage 0; it leads to a state never acted in (worth H-1 there).
    for _ in range(400):
        agent.observe(0, 0, 0, 0.5, 1)
    agent.end_episode()
    q = agent.q_values(0, 0)
    assert q[1] == horizon
    assert q[0] == pytest.approx(0.5 + math.sqrt(1 / 400) + horizon / (20 * 400) + (horizon - 1))
    assert agent.act(0, 0, [0, 1]) == 1
    # The same data without optimism keeps the tried action.
    plain = staged(3, 2, horizon, seed=0)
    for _ in range(400):
        plain.observe(0, 0, 0, 0.5, 1)
    plain.end_episode()
    assert plain.act(0, 0, [0, 1]) == 0


def test_optimistic_value_uses_the_allowed_set() -> None:
    """With C_s = {0} fully tried, V_h(s) is the learned value, not H-h for the unallowed action."""
    horizon = 3
    agent = staged(3, 2, horizon, optimistic_init=True)
    agent.act(1, 1, [0])
    for _ in range(50):
        agent.observe(0, 0, 0, 0.0, 1)
        agent.observe(1, 1, 0, 0.0, 2, terminal=True)
    agent.end_episode()
    q1 = agent.q_values(1, 1)[0]
    assert q1 < horizon - 1
    expected_v1 = min(horizon - 1, q1)
    b0 = math.sqrt(1 / 50) + horizon / (20 * 50)
    assert agent.q_values(0, 0)[0] == pytest.approx(b0 + expected_v1)


def test_terminal_states_are_worth_zero_even_when_optimistic() -> None:
    horizon = 6
    data = [(0, 0, 0, 0.4, 1)] * 3
    ends = staged(2, 1, horizon, optimistic_init=True)
    ends.warm_start([(*t, True) for t in data])
    goes_on = staged(2, 1, horizon, optimistic_init=True)
    goes_on.warm_start(data)
    plain = staged(2, 1, horizon)
    plain.warm_start(data)
    assert ends.q_values(0, 0)[0] == pytest.approx(plain.q_values(0, 0)[0])
    assert goes_on.q_values(0, 0)[0] == pytest.approx(plain.q_values(0, 0)[0] + horizon - 1)


def test_policy_only_changes_at_end_episode() -> None:
    agent = staged(2, 2, 2, seed=0)
    agent.observe(0, 0, 1, 1.0, 1)
    assert agent.q_values(0, 0) == {0: 0.0, 1: 0.0}
    agent.end_episode()
    assert agent.q_values(0, 0)[1] > 0.0


def test_custom_reward_replaces_the_observed_mean() -> None:
    known = staged(2, 2, 3, reward=lambda h, s, a: 0.25)
    observed = staged(2, 2, 3)
    for h in range(3):
        known.observe(h, 0, 1, 1.0, 0)
        observed.observe(h, 0, 1, 0.25, 0)
    known.end_episode()
    observed.end_episode()
    for h in range(3):
        assert known.q_values(h, 0) == pytest.approx(observed.q_values(h, 0))


# ---- warm start, determinism, bookkeeping -----------------------------------------------------------


def test_warm_start_equals_observing_the_same_transitions() -> None:
    mdp, horizon = grid(), 10
    data = random_episodes(mdp, horizon, 50, seed=4)
    warm = staged(mdp.n_states, mdp.n_actions, horizon, optimistic_init=True, seed=5)
    warm.warm_start(data)
    stepwise = staged(mdp.n_states, mdp.n_actions, horizon, optimistic_init=True, seed=5)
    for i, t in enumerate(data):
        stepwise.observe(*t)
        if t[0] == horizon - 1 and i % 3 == 0:
            stepwise.end_episode()
    stepwise.end_episode()
    for h in range(horizon):
        for s in range(mdp.n_states):
            assert warm.q_values(h, s) == stepwise.q_values(h, s)
    assert warm.visited_pairs() == stepwise.visited_pairs()
    assert warm.n_observations == stepwise.n_observations == len(data)
    assert warm.n_visited_pairs == len(warm.visited_pairs())
    # And they go on to act identically.
    assert np.array_equal(learn(warm, mdp, horizon, 20, seed=6), learn(stepwise, mdp, horizon, 20, seed=6))


def test_same_seed_same_behaviour() -> None:
    mdp, horizon = riverswim(), 20

    def trace(seed: int) -> list[int]:
        agent = staged(mdp.n_states, mdp.n_actions, horizon, seed=seed)
        rng = np.random.default_rng(0)
        actions = []
        for _ in range(30):
            s = mdp.start
            for h in range(horizon):
                a = agent.act(h, s, [0, 1])
                actions.append(a)
                r, s_next = mdp.step(rng, s, a)
                agent.observe(h, s, a, r, s_next)
                s = s_next
            agent.end_episode()
        return actions

    assert trace(7) == trace(7)
    assert any(trace(7) != trace(k) for k in range(8, 12))  # the seed does drive the tie-breaking


def test_greedy_breaks_ties_by_lowest_id_without_touching_the_rng() -> None:
    a = staged(2, 4, 2, seed=3)
    b = staged(2, 4, 2, seed=3)
    assert a.greedy(0, 0, [3, 2, 1]) == 1
    assert [a.act(0, 1, [0, 1, 2, 3]) for _ in range(20)] == [b.act(0, 1, [0, 1, 2, 3]) for _ in range(20)]


def test_museum_size_space_costs_nothing_until_visited() -> None:
    agent = staged(64 * 4 * 11 * 3 * 4, 11, 15)
    agent.end_episode()
    assert agent.act(14, 33_791, [10]) == 10
    agent.observe(14, 33_791, 10, 1.0, 0)
    agent.end_episode()
    assert agent.visited_pairs() == {(33_791, 10)}


# ---- input checks -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "call,match",
    [
        (lambda ag: ag.act(-1, 0, [0]), "h must be in 0..2"),
        (lambda ag: ag.act(3, 0, [0]), "h must be in 0..2"),
        (lambda ag: ag.act(1.5, 0, [0]), "h must be an integer"),
        (lambda ag: ag.act(0, 4, [0]), "s must be in 0..3"),
        (lambda ag: ag.act(0, 0, []), "allowed must be a non-empty"),
        (lambda ag: ag.act(0, 0, [0, 2]), "allowed action 2 is not in 0..1"),
        (lambda ag: ag.greedy(0, 0, []), "allowed must be a non-empty"),
        (lambda ag: ag.q_values(0, -1), "s must be in 0..3"),
        (lambda ag: ag.observe(0, 0, 2, 0.5, 1), "a must be in 0..1"),
        (lambda ag: ag.observe(0, 0, 0, 0.5, 9), "s_next must be in 0..3"),
        (lambda ag: ag.observe(0, 0, 0, 1.5, 1), r"reward must be in \[0, 1\]"),
        (lambda ag: ag.observe(0, 0, 0, -0.1, 1), r"reward must be in \[0, 1\]"),
        (lambda ag: ag.observe(0, 0, 0, float("nan"), 1), r"reward must be in \[0, 1\]"),
        (lambda ag: ag.observe(0, 0, 0, "x", 1), "reward must be a number"),
        (lambda ag: ag.warm_start([(0, 0, 0)]), "transition 0 must be"),
    ],
)
def test_bad_arguments_raise_clear_value_errors(call: Callable[[UCBVI], object], match: str) -> None:
    agent = staged(4, 2, 3)
    with pytest.raises(ValueError, match=match):
        call(agent)
    assert agent.n_observations == 0


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(n_states=0, n_actions=1, horizon=1), "n_states must be >= 1"),
        (dict(n_states=1, n_actions=0, horizon=1), "n_actions must be >= 1"),
        (dict(n_states=1, n_actions=1, horizon=0), "horizon must be >= 1"),
        (dict(n_states=1, n_actions=1, horizon=1, sigma=0.0), "sigma must be"),
        (dict(n_states=1, n_actions=1, horizon=1, reward="mean"), "reward must be 'observed'"),
        (dict(n_states=1, n_actions=1, horizon=1, bonus_scale=-1.0), "bonus_scale must be"),
        (dict(n_states=1, n_actions=1, horizon=1, greedy_pessimism=float("nan")), "greedy_pessimism must be"),
        (dict(n_states=1, n_actions=1, horizon=1, optimism="tree"), "optimism must be one of"),
        (dict(n_states=1, n_actions=1, horizon=1, untried="all"), "untried must be one of"),
    ],
)
def test_bad_constructor_arguments(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        UCBVI(**kwargs)


def test_custom_reward_outside_unit_interval_is_rejected() -> None:
    agent = staged(2, 1, 1, reward=lambda h, s, a: 2.0)
    with pytest.raises(ValueError, match=r"custom reward\(0, 0, 0\)"):
        agent.observe(0, 0, 0, 0.5, 1)


# ---- discounted counts (memory) --------------------------------------------------------------------


def test_memory_halves_a_count_in_that_many_episodes_and_keeps_its_mean() -> None:
    agent = UCBVI(2, 2, 1, memory=10)
    agent.observe(0, 0, 0, 0.8, 1, terminal=True)
    agent.end_episode()
    for _ in range(10):
        agent.observe(0, 0, 1, 0.2, 1, terminal=True)
        agent.end_episode()
    assert agent.count(0, 0) == pytest.approx(0.5 ** (11 / 10))
    f = 0.5 ** 0.1
    assert agent.count(0, 1) == pytest.approx(sum(f**k for k in range(1, 11)))
    greedy = UCBVI(2, 2, 1, memory=10, greedy_pessimism=0.0, optimism="step")
    greedy.observe(0, 0, 0, 0.8, 1, terminal=True)
    greedy.end_episode()
    for _ in range(30):
        greedy.end_episode()  # nothing new observed: nothing forgotten
    assert greedy.count(0, 0) == pytest.approx(0.5**0.1)
    assert greedy.greedy(0, 0, [0]) == 0


def _episodes_until_switch(memory: float) -> int:
    """A two-armed bandit whose better arm turns bad after 300 episodes: episodes until the
    learner mostly takes the other arm again."""
    rng = np.random.default_rng(5)
    agent = UCBVI(2, 2, 1, memory=memory, seed=5)
    means = [0.9, 0.5]
    recent: list[int] = []
    for episode in range(3000):
        if episode == 300:
            means = [0.1, 0.5]
        a = agent.act(0, 0, [0, 1])
        agent.observe(0, 0, a, float(rng.random() < means[a]), 1, terminal=True)
        agent.end_episode()
        if episode >= 300:
            recent = (recent + [a])[-20:]
            if len(recent) == 20 and recent.count(1) >= 16:
                return episode - 300
    return 3000


def test_a_learner_that_forgets_follows_a_change_the_stationary_one_is_slow_to_see() -> None:
    stationary, forgetting = _episodes_until_switch(math.inf), _episodes_until_switch(30)
    assert forgetting < stationary / 2, (forgetting, stationary)


def test_memory_must_be_positive() -> None:
    with pytest.raises(ValueError, match="memory"):
        UCBVI(2, 2, 1, memory=0)
