"""The gymnasium adapter: real tours through the executor, driven by an agent from outside."""

from __future__ import annotations

import gc
import random
import subprocess
import sys
import threading

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="needs gymnasium (pip install 'pnpy[gym]')")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from pnpy.core.executable import scripted_factory  # noqa: E402
from pnpy.core.executor import Executor  # noqa: E402
from pnpy.core.levels import LEVEL_BINS  # noqa: E402
from pnpy.learning.mdp import load_deployment  # noqa: E402
from pnpy.learning.session import LearningSession  # noqa: E402
from pnpy.museum.gym_env import MuseumEnv, PlanEnv  # noqa: E402
from tests.helpers import ROOT  # noqa: E402

MUSEUM = ROOT / "plans" / "museum" / "tour.yaml"


def workers() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "pnpy-gym-episode"]


def play(env, rng: np.random.Generator, seed: int | None = None, options=None):
    """One episode with a random masked agent: [(obs, mask, reward, terminated, truncated)], last info."""
    obs, info = env.reset(seed=seed, options=options)
    out = [(np.asarray(obs).tolist(), info["action_mask"].tolist(), None, False, False)]
    while True:
        a = int(rng.choice(np.flatnonzero(info["action_mask"])))
        obs, reward, terminated, truncated, info = env.step(a)
        out.append((np.asarray(obs).tolist(), info["action_mask"].tolist(), reward, terminated, truncated))
        if terminated or truncated:
            return out, info


@pytest.fixture
def env():
    env = MuseumEnv(seed=7)
    yield env
    env.close()


def allowed_first_sample(env) -> None:
    """Seed the action space so that its first sample is in the tours' first C_s.

    check_env steps once with `action_space.sample()`, and the env refuses actions outside C_s
    (a museum tour always starts with C_s = {doNothing, describeTour})."""
    first = np.flatnonzero(env.reset(seed=0)[1]["action_mask"])
    for k in range(1000):
        env.action_space.seed(k)
        if env.action_space.sample() in first:
            env.action_space.seed(k)
            return
    raise AssertionError("no seed found")


@pytest.mark.parametrize("observation", ["discrete", "multidiscrete"])
def test_check_env_passes(observation: str) -> None:
    env = MuseumEnv(observation=observation)
    try:
        allowed_first_sample(env)
        check_env(env, skip_render_check=True)
    finally:
        env.close()
    assert workers() == []


def test_spaces_and_first_observation(env) -> None:
    dep = env.deployment
    assert env.action_space == gym.spaces.Discrete(dep.n_actions)
    assert env.observation_space == gym.spaces.Discrete(dep.n_states)
    obs, info = env.reset(seed=1, options={"plan": "art"})
    assert obs in env.observation_space
    state = env.decode(obs)
    assert (state.plan, state.flags, state.previous, state.terminal) == ("art", (0,) * 6, "doNothing", "none")
    mask = info["action_mask"]
    assert mask.dtype == np.int8 and mask.shape == (dep.n_actions,)
    assert [dep.actions[i] for i in np.flatnonzero(mask)] == ["doNothing", "describeTour"]
    assert np.array_equal(env.action_masks(), mask)
    assert info["h"] == 0 and info["state"] == state.key()


def test_multidiscrete_observation_is_the_papers_state() -> None:
    env = MuseumEnv(observation="multidiscrete", seed=2)
    try:
        obs, info = env.reset(options={"plan": "death"})
        describe_tour = env.deployment.action_id["describeTour"]
        obs, _, _, _, info = env.step(describe_tour)
        assert obs in env.observation_space
        state = env.decode(obs)
        assert state.key() == info["state"]
        # <v1..v6, n, a_p, e, t>: nothing visited yet, tour "death", previous = describeTour
        assert obs.tolist()[:8] == [0] * 6 + [env.deployment.plan_names.index("death"), describe_tour]
        assert state.previous == "describeTour"
    finally:
        env.close()


def test_action_outside_the_mask_is_refused_and_the_decision_stays(env) -> None:
    _, info = env.reset(seed=3)
    bad = int(np.flatnonzero(info["action_mask"] == 0)[0])
    with pytest.raises(ValueError, match=r"not allowed in state .*C_s = \{0 \(doNothing\), 1 \(describeTour\)\}"):
        env.step(bad)
    with pytest.raises(ValueError, match="integer action id"):
        env.step(0.5)
    with pytest.raises(ValueError, match="no such action"):
        env.step(99)
    obs, reward, terminated, truncated, info = env.step(np.int64(1))  # still waiting: a good action goes
    assert 0.0 <= reward <= 1.0 and not truncated


def test_step_without_a_pending_decision_is_an_error() -> None:
    env = MuseumEnv()
    try:
        with pytest.raises(RuntimeError, match="reset"):
            env.step(0)
        play(env, np.random.default_rng(0), seed=0)
        with pytest.raises(RuntimeError, match="reset"):
            env.step(0)
    finally:
        env.close()


def test_random_masked_agent_plays_whole_tours(env) -> None:
    rng = np.random.default_rng(0)
    outcomes = set()
    decisions = mdp_steps = forced = 0
    for i in range(12):
        steps, info = play(env, rng, seed=100 + i)
        assert steps[-1][3] or steps[-1][4]
        if steps[-1][3]:
            outcomes.add(info["outcome"])
            assert info["outcome"] in env.deployment.terminals
            assert env.decode(steps[-1][0]).terminal == info["outcome"]
            assert info["result"].outcome == info["outcome"]
        assert not any(m for m in info["action_mask"])  # nothing to decide at the end
        # The return is the tour's: the session's rewards of every MDP step, forced ones included.
        ep_steps = env.episode_steps
        assert sum(r for _, _, r, _, _ in steps[1:]) == pytest.approx(sum(s.reward for s in ep_steps))
        for s in ep_steps:
            lo, hi = LEVEL_BINS[s.next_state.level]
            assert lo <= s.reward <= hi
        decisions += len(steps) - 1
        mdp_steps += len(ep_steps)
        forced += sum(1 for s in ep_steps if s.action == "describeExhibit")
        assert len(steps) - 1 <= len(ep_steps)
        assert workers() == []  # the finished tour's worker is joined
    assert outcomes & {"ended", "stopped", "abandoned"}
    assert forced > 0 and decisions + forced <= mdp_steps  # forced steps were not surfaced


def test_only_real_choices_are_surfaced(env) -> None:
    rng = np.random.default_rng(1)
    for i in range(6):
        env.reset(seed=i)
        while True:
            mask = env.action_masks()
            assert mask.sum() >= 2
            obs, _, term, trunc, info = env.step(int(rng.choice(np.flatnonzero(mask))))
            if term or trunc:
                break
    # gotoExhibit_k -> describeExhibit is forced: describeExhibit never is a decision's option,
    # yet every visit describes the exhibit.
    describe = env.deployment.action_id["describeExhibit"]
    env.reset(seed=0, options={"plan": "tools"})
    obs, *_ = env.step(env.deployment.action_id["describeTour"])
    obs, _, term, trunc, info = env.step(env.deployment.action_id["gotoExhibit_3"])
    assert not (term or trunc), "the visitor left (seed-dependent)"
    assert env.action_masks()[describe] == 0
    assert env.decode(obs).previous == "describeExhibit"
    assert [s.action for s in env.episode_steps][-2:] == ["gotoExhibit_3", "describeExhibit"]


def test_same_seed_same_trajectory() -> None:
    a, b = MuseumEnv(), MuseumEnv()
    try:
        runs_a = [play(a, np.random.default_rng(5), seed=s)[0] for s in (11, 12, 13)]
        runs_b = [play(b, np.random.default_rng(5), seed=s)[0] for s in (11, 12, 13)]
        assert runs_a == runs_b
        again = [play(a, np.random.default_rng(5), seed=s)[0] for s in (11, 12, 13)]
        assert again == runs_a
        # Unseeded resets continue the seeded stream deterministically.
        a.reset(seed=42)
        b.reset(seed=42)
        rng_a, rng_b = np.random.default_rng(9), np.random.default_rng(9)
        assert [play(a, rng_a)[0] for _ in range(4)] == [play(b, rng_b)[0] for _ in range(4)]
        others = [play(a, np.random.default_rng(5), seed=s)[0] for s in (21, 22, 23)]
        assert others != runs_a
    finally:
        a.close()
        b.close()


def test_constructor_seed_is_the_first_resets() -> None:
    a, b = MuseumEnv(seed=4), MuseumEnv()
    try:
        assert play(a, np.random.default_rng(0))[0] == play(b, np.random.default_rng(0), seed=4)[0]
    finally:
        a.close()
        b.close()


def test_interleaved_envs_do_not_share_a_world() -> None:
    """Two museum envs stepped in turn play exactly the tours each plays alone."""
    alone = []
    for seed in (1, 2):
        env = MuseumEnv()
        try:
            alone.append(play(env, np.random.default_rng(seed), seed=seed)[0])
        finally:
            env.close()
    envs = [MuseumEnv(), MuseumEnv()]
    try:
        rngs = [np.random.default_rng(1), np.random.default_rng(2)]
        traj: list[list] = [[], []]
        infos = []
        for i, env in enumerate(envs):
            obs, info = env.reset(seed=i + 1)
            traj[i].append((np.asarray(obs).tolist(), info["action_mask"].tolist(), None, False, False))
            infos.append(info)
        done = [False, False]
        while not all(done):
            for i, env in enumerate(envs):
                if done[i]:
                    continue
                a = int(rngs[i].choice(np.flatnonzero(infos[i]["action_mask"])))
                obs, r, term, trunc, infos[i] = env.step(a)
                traj[i].append((np.asarray(obs).tolist(), infos[i]["action_mask"].tolist(), r, term, trunc))
                done[i] = term or trunc
        assert traj == alone
    finally:
        for env in envs:
            env.close()


def test_truncated_at_the_horizon() -> None:
    env = MuseumEnv(horizon=3, seed=0)
    try:
        env.reset()
        do_nothing = env.deployment.action_id["doNothing"]
        for _ in range(3):
            obs, reward, terminated, truncated, info = env.step(do_nothing)
            assert not terminated, "the visitor left before the horizon (seed-dependent)"
        assert (terminated, truncated, info["outcome"], info["h"]) == (False, True, "horizon", 3)
        assert not info["action_mask"].any()
        assert workers() == []
        with pytest.raises(RuntimeError):
            env.step(do_nothing)
    finally:
        env.close()


def test_time_limit_truncates() -> None:
    env = MuseumEnv(max_seconds=20.0, seed=0)
    try:
        env.reset(options={"plan": "art"})
        obs, reward, terminated, truncated, info = env.step(env.deployment.action_id["describeTour"])
        assert (terminated, truncated, info["outcome"]) == (False, True, "time-limit")
    finally:
        env.close()


def test_reset_close_and_garbage_leave_no_thread() -> None:
    env = MuseumEnv(seed=0)
    env.reset()
    assert len(workers()) == 1
    env.reset()  # mid-episode: the old tour is abandoned, its worker joined
    assert len(workers()) == 1
    env.close()
    assert workers() == []
    env.close()  # idempotent
    forgotten = MuseumEnv(seed=0)
    forgotten.reset()
    assert len(workers()) == 1
    del forgotten
    gc.collect()
    assert workers() == []


def test_error_in_the_episode_reaches_the_caller() -> None:
    dep = load_deployment([str(MUSEUM)])

    def broken(session: LearningSession, rng: random.Random, options: dict) -> None:
        raise RuntimeError("the simulator broke")

    env = PlanEnv(dep, broken)
    with pytest.raises(RuntimeError, match="the simulator broke"):
        env.reset(seed=0)
    assert workers() == []
    env.close()


def test_plan_env_over_another_world() -> None:
    """PlanEnv is not tied to the museum: here, scripted actions and no visitor at all."""
    dep = load_deployment([str(MUSEUM)], condition_features=False, reward_all_steps=True)  # the paper's MDP

    def scripted_tour(session: LearningSession, rng: random.Random, options: dict) -> str:
        plan = dep.plans[options.get("plan", "tools")]
        ex = Executor(plan, scripted_factory({}, 1))
        session.begin_episode(ex)
        try:
            ex.run(400)
        finally:
            session.end_episode()
        return ex.outcome

    env = PlanEnv(dep, scripted_tour, observation="multidiscrete")
    try:
        check_env_first = env.reset(seed=0)[1]
        assert check_env_first["plan"] == "tools"
        ids = dep.action_id
        plan = [ids["describeTour"]] + [ids[f"gotoExhibit_{k}"] for k in (5, 4, 3, 2, 1)] + [ids["endTour"]]
        for i, a in enumerate(plan):
            obs, reward, terminated, truncated, info = env.step(a)
            assert 1 / 3 <= reward <= 2 * (2 / 3)  # no engagement seen: MEDIUM, plus forced describes
            if i < len(plan) - 1:
                assert not (terminated or truncated)
        assert terminated and info["outcome"] == "ended" and info["result"] == "ended"
        visited = [s.action for s in env.episode_steps if s.action.startswith("goto")]
        assert visited == [f"gotoExhibit_{k}" for k in (5, 4, 3, 2, 1)]
        assert env.decode(obs).flags == (1, 1, 1, 1, 1, 0)
    finally:
        env.close()


def test_registered_with_gymnasium() -> None:
    env = gym.make("pnpy/Museum-v0", seed=1)
    try:
        obs, info = env.reset()
        assert obs in env.observation_space
        assert np.array_equal(env.unwrapped.action_masks(), info["action_mask"])
    finally:
        env.close()
    assert workers() == []


def test_core_does_not_import_gymnasium() -> None:
    code = (
        "import sys, pnpy, pnpy.cli, pnpy.learning, pnpy.learning.session, pnpy.learning.store, "
        "pnpy.museum.sim, pnpy.museum.study; assert 'gymnasium' not in sys.modules, 'imported'"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr
