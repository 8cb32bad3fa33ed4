#!/usr/bin/env python3
"""Regret and speed of pnpy's UCBVI, side by side with rlberry-scool's UCBVIAgent, plus the museum-size update.

Run `python benchmarks/bench_ucbvi.py` (or `--quick` for a short run). It prints:

1. Cumulative regret and time per episode on rlberry-scool's own Chain and GridWorld environments,
   for pnpy's UCBVI (paper default and `optimistic_init=True`) and rlberry-scool's `UCBVIAgent`
   (`stage_dependent=True`, the same model class as pnpy's N_h(s, a, s'), and its default stationary
   model). Regret is sum over episodes of V*_0(s_0) - realised return, V* by backward induction on the
   true model, mean over seeds. rlberry-scool's episode time is that of its `_run_episode` (H env
   steps plus one dense backward induction); pnpy's is H env steps with act/observe plus
   `end_episode`. Ratios are printed, never asserted.
2. The museum-size model of the paper (2^6 visit flags x 4 tours x 11 previous actions x 3 engagement
   levels x 4 terminal values = 33,792 states, 11 actions, H = 15): 10,000 episodes in the model,
   then the time of `end_episode` after one more episode, and the memory of the model (tracemalloc).

If rlberry-scool is not importable the script says so and runs only the pnpy parts.
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import time
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pnpy.learning import UCBVI  # noqa: E402

try:
    import rlberry.utils.logging as _rl_logging
    from rlberry_scool.agents import UCBVIAgent
    from rlberry_scool.envs import Chain, GridWorld

    _rl_logging.set_level("WARNING")
    HAVE_RLBERRY = True
except ImportError as _exc:  # pragma: no cover - depends on the environment
    HAVE_RLBERRY = False
    _RLBERRY_ERROR = str(_exc)

# ---- regret on rlberry-scool's environments -----------------------------------------------------------


@dataclass
class Result:
    """Cumulative regret (mean and spread over seeds), seconds per episode, and the same without env steps."""

    regrets: list[float]
    seconds_per_episode: float
    agent_seconds_per_episode: float

    @property
    def regret(self) -> float:
        return statistics.fmean(self.regrets)

    @property
    def spread(self) -> float:
        return statistics.pstdev(self.regrets) if len(self.regrets) > 1 else 0.0


def optimal_value(env: Any, horizon: int) -> float:
    """V*_0(s_0) of a FiniteMDP (stationary R, P) by backward induction."""
    v = np.zeros(env.S)
    for _ in range(horizon):
        v = (env.R + env.P @ v).max(axis=1)
    s0 = env.initial_state_distribution
    return float(v[s0] if np.isscalar(s0) else s0 @ v)


class StepTimer:
    """Wraps an environment's `step` to add up the time spent simulating (not learning)."""

    def __init__(self, env: Any) -> None:
        self.seconds = 0.0
        self._step = env.step
        env.step = self

    def __call__(self, action: int) -> Any:
        start = time.perf_counter()
        out = self._step(action)
        self.seconds += time.perf_counter() - start
        return out


Run = tuple[list[float], float, float]  # returns, seconds per episode, of which in env.step


def run_pnpy(make_env: Callable[[], Any], horizon: int, episodes: int, seed: int, **kwargs: Any) -> Run:
    """Returns and mean seconds per episode of pnpy's UCBVI on a fresh environment."""
    env = make_env()
    env.reseed(seed)
    timer = StepTimer(env)
    agent = UCBVI(env.S, env.A, horizon, seed=seed, **kwargs)
    allowed = list(range(env.A))
    returns: list[float] = []
    start = time.perf_counter()
    for _ in range(episodes):
        s, _ = env.reset()
        total = 0.0
        for h in range(horizon):
            a = agent.act(h, s, allowed)
            s_next, r, _, _, _ = env.step(a)
            agent.observe(h, s, a, r, s_next)
            total += r
            s = s_next
        agent.end_episode()
        returns.append(total)
    return returns, (time.perf_counter() - start) / episodes, timer.seconds / episodes


def run_rlberry(make_env: Callable[[], Any], horizon: int, episodes: int, seed: int, stage_dependent: bool) -> Run:
    """Returns and mean seconds per episode of rlberry-scool's UCBVIAgent (one `_run_episode` each)."""
    agent = UCBVIAgent(make_env(), horizon=horizon, stage_dependent=stage_dependent, seeder=seed)
    timer = StepTimer(agent.env)
    returns: list[float] = []
    start = time.perf_counter()
    for _ in range(episodes):
        returns.append(float(agent._run_episode()))
    return returns, (time.perf_counter() - start) / episodes, timer.seconds / episodes


def compare(
    name: str, make_env: Callable[[], Any], horizon: int, episodes: int, seeds: list[int], rl_episodes: int | None = None
) -> None:
    """Print one regret/time table for an environment."""
    rl_episodes = episodes if rl_episodes is None else rl_episodes
    v_star = optimal_value(make_env(), horizon)
    print(f"\n{name}  (H={horizon}, V*_0 = {v_star:.3f}, seeds {seeds})")
    agents: list[tuple[str, Callable[[int, int], Run]]] = [
        ("pnpy UCBVI (paper: unseen Q=0)", lambda n, s: run_pnpy(make_env, horizon, n, s)),
        ("pnpy UCBVI optimistic_init", lambda n, s: run_pnpy(make_env, horizon, n, s, optimistic_init=True)),
    ]
    if HAVE_RLBERRY:
        agents += [
            ("rlberry-scool stage_dependent", lambda n, s: run_rlberry(make_env, horizon, n, s, True)),
            ("rlberry-scool stationary", lambda n, s: run_rlberry(make_env, horizon, n, s, False)),
        ]
    results: dict[str, dict[int, Result]] = {}
    counts = sorted({episodes, rl_episodes})
    for label, run in agents:
        n = episodes if label.startswith("pnpy") else rl_episodes
        per_seed = [run(n, s) for s in seeds]
        total = statistics.fmean(t for _, t, _ in per_seed)
        env_part = statistics.fmean(e for _, _, e in per_seed)
        results[label] = {
            k: Result([sum(v_star - r for r in rets[:k]) for rets, _, _ in per_seed], total, total - env_part)
            for k in counts
            if k <= n
        }
    header = f"  {'agent':34s} {'s/episode':>10s} {'w/o env':>10s}" + "".join(
        f" {'regret@' + str(k):>18s}" for k in counts
    )
    print(header)
    for label, by_k in results.items():
        first = next(iter(by_k.values()))
        cells = "".join(
            f" {by_k[k].regret:10.1f} ±{by_k[k].spread:6.1f}" if k in by_k else f" {'-':>18s}" for k in counts
        )
        print(f"  {label:34s} {first.seconds_per_episode:10.5f} {first.agent_seconds_per_episode:10.5f}{cells}")
    if HAVE_RLBERRY:
        rl, k = results["rlberry-scool stage_dependent"], rl_episodes
        for mine in ("pnpy UCBVI optimistic_init", "pnpy UCBVI (paper: unseen Q=0)"):
            ours = results[mine]
            speed = rl[k].seconds_per_episode / ours[k].seconds_per_episode
            agent_speed = rl[k].agent_seconds_per_episode / ours[k].agent_seconds_per_episode
            print(
                f"  {mine} vs rlberry stage_dependent: {speed:5.0f}x faster per episode "
                f"({agent_speed:5.0f}x without env steps), regret@{k} ratio "
                f"{ours[k].regret / max(rl[k].regret, 1e-9):.2f} (<= 1: pnpy equal or lower)"
            )


# ---- the museum-size model ---------------------------------------------------------------------------

N_FLAGS, N_TOURS, N_ACTIONS, N_LEVELS, N_TERMINAL = 64, 4, 11, 3, 4
MUSEUM_STATES = N_FLAGS * N_TOURS * N_ACTIONS * N_LEVELS * N_TERMINAL
MUSEUM_H = 15


def museum_state(flags: int, tour: int, prev: int, level: int, terminal: int) -> int:
    """The paper's state <v1..v6, n, a_p, e, t> as one integer."""
    return (((flags * N_TOURS + tour) * N_ACTIONS + prev) * N_LEVELS + level) * N_TERMINAL + terminal


def museum_allowed(flags: int, tour: int, prev: int) -> list[int]:
    """C_s from Table I: successors of the previous action; exhibit 6 only on the 'death' tour (0)."""
    exhibits = [2 + k for k in range(6 if tour == 0 else 5) if not flags >> k & 1]
    if prev == 0:
        return [0, 1]
    if prev == 1:
        return exhibits
    if 2 <= prev <= 7:
        return [8]
    if prev == 8:
        return exhibits + [9, 10]
    if prev == 9:
        return exhibits + [10]
    return [0]


def museum_episode(rng: random.Random, choose: Callable[[int, int, list[int]], int]) -> list[tuple]:
    """One synthetic guided tour: engagement drifts, low engagement makes visitors leave (terminal)."""
    flags, tour, prev, level = 0, rng.randrange(N_TOURS), 0, rng.randrange(N_LEVELS)
    steps = []
    for h in range(MUSEUM_H):
        s = museum_state(flags, tour, prev, level, 0)
        a = choose(h, s, museum_allowed(flags, tour, prev))
        if 2 <= a <= 7:
            flags |= 1 << (a - 2)
        level = min(N_LEVELS - 1, max(0, level + rng.choice((-1, 0, 0, 1))))
        terminal = 1 if a == 10 else (rng.choice((2, 3)) if rng.random() < 0.04 * (3 - level) else 0)
        prev = a
        s_next = museum_state(flags, tour, prev, level, terminal)
        r = (level + rng.random()) / N_LEVELS  # U(bin) of the engagement level reached
        steps.append((h, s, a, r, s_next, terminal != 0))
        if terminal:
            break
    return steps


def worst_case_episode(rng: random.Random) -> list[tuple]:
    """A full-length episode through uniformly random states: every transition is new to the model."""
    steps, s = [], rng.randrange(MUSEUM_STATES)
    for h in range(MUSEUM_H):
        s_next = rng.randrange(MUSEUM_STATES)
        steps.append((h, s, rng.randrange(N_ACTIONS), rng.random(), s_next, False))
        s = s_next
    return steps


def museum(episodes: int, extra: int, optimistic: bool, worst_case: bool) -> dict[str, float]:
    """Model with `episodes` episodes, then `extra` more: end_episode time stats and model memory."""
    rng = random.Random(1)

    def static_policy(h: int, s: int, allowed: list[int]) -> int:
        return rng.choice(allowed)

    def make_log() -> list[tuple]:
        log = []
        for _ in range(episodes):
            log.extend(worst_case_episode(rng) if worst_case else museum_episode(rng, static_policy))
        return log

    log = make_log()
    tracemalloc.start()
    agent = UCBVI(MUSEUM_STATES, N_ACTIONS, MUSEUM_H, optimistic_init=optimistic, seed=0)
    agent.warm_start(log)
    memory = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    del agent
    agent = UCBVI(MUSEUM_STATES, N_ACTIONS, MUSEUM_H, optimistic_init=optimistic, seed=0)
    start = time.perf_counter()
    agent.warm_start(log)
    warm_s = time.perf_counter() - start
    updates, episode_s = [], []
    for _ in range(extra):
        start = time.perf_counter()
        steps = worst_case_episode(rng) if worst_case else museum_episode(rng, agent.act)
        for t in steps:
            agent.observe(*t)
        mid = time.perf_counter()
        agent.end_episode()
        end = time.perf_counter()
        updates.append(end - mid)
        episode_s.append(end - start)
    return {
        "transitions": len(log),
        "pairs": agent.n_visited_pairs,
        "warm_s": warm_s,
        "update_median_ms": 1e3 * statistics.median(updates),
        "update_max_ms": 1e3 * max(updates),
        "episode_median_ms": 1e3 * statistics.median(episode_s),
        "memory_mb": memory / 2**20,
    }


def museum_table(episodes: int, extra: int) -> None:
    """Print the museum-size update timings."""
    print(
        f"\nMuseum-size model: {MUSEUM_STATES:,} states x {N_ACTIONS} actions, H={MUSEUM_H}; "
        f"{episodes:,} episodes in the model, then {extra} more (goal: update < 50 ms)"
    )
    print(
        f"  {'log':28s} {'init':10s} {'transitions':>11s} {'(s,a) seen':>10s} {'warm start s':>12s} "
        f"{'update ms med/max':>18s} {'episode ms':>10s} {'model MiB':>9s} {'50 ms / update':>14s}"
    )
    for worst in (False, True):
        for optimistic in (False, True):
            m = museum(episodes, extra, optimistic, worst)
            kind = "worst case (all new)" if worst else "synthetic tours (static)"
            init = "optimistic" if optimistic else "paper"
            print(
                f"  {kind:28s} {init:10s} {m['transitions']:11,d} {m['pairs']:10,d} {m['warm_s']:12.2f} "
                f"{m['update_median_ms']:8.2f}/{m['update_max_ms']:<8.2f} {m['episode_median_ms']:10.2f} "
                f"{m['memory_mb']:9.1f} {50 / m['update_median_ms']:13.0f}x"
            )
    stationary = MUSEUM_STATES * N_ACTIONS * MUSEUM_STATES * 8
    print(
        f"  (dense float64 P(s'|s,a) as rlberry-scool allocates it: {stationary / 2**30:,.0f} GiB stationary, "
        f"{MUSEUM_H * stationary / 2**40:,.1f} TiB stage-dependent)"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="a short run (a few seconds to a minute)")
    args = parser.parse_args(argv)
    q = args.quick
    if not HAVE_RLBERRY:
        print(f"rlberry-scool is not importable ({_RLBERRY_ERROR}): running the pnpy parts only")
        print("(the Chain and GridWorld comparisons need rlberry-scool's environments and are skipped).")
        museum_table(1000 if q else 10_000, 5 if q else 30)
        return
    seeds = [0] if q else [0, 1, 2]
    compare("rlberry-scool Chain(L=10, fail_prob=0.1)", lambda: Chain(L=10, fail_prob=0.1), 30, 100 if q else 1000, seeds)
    compare("rlberry-scool GridWorld 5x5", lambda: GridWorld(nrows=5, ncols=5), 15, 100 if q else 1000, seeds)
    compare(
        "rlberry-scool GridWorld 10x10",
        lambda: GridWorld(nrows=10, ncols=10),
        30,
        200 if q else 3000,
        [0],
        rl_episodes=5 if q else 100,
    )
    museum_table(1000 if q else 10_000, 5 if q else 30)


if __name__ == "__main__":
    main()
