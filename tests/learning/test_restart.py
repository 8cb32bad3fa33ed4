"""Crash safety of learning on the job: a real learning process is killed (SIGKILL) mid-run.

A child process runs museum tours with UCBVI (optimistic_init) and an episode store, and says
on stdout what it does: each episode begun, each step right after the store committed it, each
learnable action started, and after each tour the digest of its model. The parent kills it at
a random moment after k tours, then checks what the issue promises: every step the child saw
committed is in the store, at most the step in flight is lost, the tour cut short is marked
aborted on reopening, the completed episodes are the ones the child finished, and a fresh
session warm-started from those episodes has exactly the model the child had.
"""

from __future__ import annotations

import hashlib
import json
import os
import random
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from pnpy.learning.mdp import load_deployment
from pnpy.learning.session import LearningSession, state_from_key
from pnpy.learning.store import EpisodeStore, Step, Transition
from tests.helpers import ROOT

MUSEUM = ROOT / "plans" / "museum" / "tour.yaml"


# ----------------------------------------------------------------- model digests (child and parent)


def q_digest(agent: Any) -> str:
    """Digest of the optimised Q of every action at every stage, over all visited states."""
    states = sorted({s for s, _ in agent.visited_pairs()})
    h = hashlib.sha256()
    for stage in range(agent.horizon):
        for s in states:
            for a, q in sorted(agent.q_values(stage, s).items()):
                h.update(f"{stage},{s},{a},{q.hex()};".encode())
    return h.hexdigest()


def counts_digest(agent: Any) -> str:
    """Digest of what was observed: the number of transitions and the visited (s, a) pairs."""
    pairs = sorted(agent.visited_pairs())
    return hashlib.sha256(json.dumps([agent.n_observations, pairs]).encode()).hexdigest()


# ------------------------------------------------------------------------------- the child


CHILD = r'''
"""Museum tours with UCBVI and a store, reporting on stdout; runs until killed."""
import json, random, sys

sys.path.insert(0, sys.argv[4])
from tests.learning.test_restart import counts_digest, q_digest
from pnpy.core.executor import ActionEvent
from pnpy.learning.mdp import load_deployment
from pnpy.learning.session import LearningSession
from pnpy.learning.store import EpisodeStore
from pnpy.museum.exhibits import load_exhibits
from pnpy.museum.sim import TourSimulator
from pnpy.museum.visitor import load_visitor_model

db, seed, optimistic, plans = sys.argv[1], int(sys.argv[2]), sys.argv[3] == "1", sys.argv[5]


def say(**msg):
    sys.stdout.write(json.dumps(msg) + "\n")  # one short line: one atomic write to the pipe
    sys.stdout.flush()


class ReportingStore(EpisodeStore):
    """The real store; says what it committed, once committed."""

    def begin_episode(self, *args, **kwargs):
        episode_id = super().begin_episode(*args, **kwargs)
        say(begin=episode_id)
        return episode_id

    def record_step(self, episode_id, h, state, action, next_state, reward, policy, t):
        super().record_step(episode_id, h, state, action, next_state, reward, policy, t)
        say(step=[episode_id, h, state, action, next_state, reward])


class StartReporter:
    """An executor observer after the session's tracker: says when step h has started."""

    def __init__(self, session):
        self.session = session

    def on_event(self, event):
        ep = self.session.episode
        if ep is not None and isinstance(event, ActionEvent) and event.kind == "start" and not event.subplan \
                and event.action in self.session.deployment.action_id:
            say(start=[ep.episode_id, ep.h - 1])


class ReportingSession(LearningSession):
    def begin_episode(self, executor, t=0.0, episode_id=None, clock=None, owner=None):
        super().begin_episode(executor, t, episode_id, clock, owner)
        executor.observers.append(StartReporter(self))


deployment = load_deployment([plans])
store = ReportingStore(db)
session = ReportingSession(deployment, policy="ucbvi", seed=seed, store=store, optimistic_init=optimistic)
sim = TourSimulator(session, load_exhibits(), load_visitor_model(), seed=seed, store=store)
rng = random.Random(seed)
for n in range(1, 100_000):
    sim.run_tour(rng.choice(deployment.plan_names), n * 3600.0)  # ends with session.end_episode()
    say(tour=n, q=q_digest(session.agent), counts=counts_digest(session.agent))
'''


@dataclass
class Crash:
    """What one killed child said, and the store it left."""

    seed: int
    optimistic: bool
    k: int
    messages: list[dict[str, Any]]
    db: Path
    tours: list[dict[str, Any]] = field(default_factory=list)
    steps: dict[tuple[int, int], list[Any]] = field(default_factory=dict)
    started: dict[int, set[int]] = field(default_factory=dict)
    begun: list[int] = field(default_factory=list)
    open_after_kill: tuple[int, ...] = ()
    """Episodes without an outcome right after the kill (read before any writer reopened the file)."""
    aborted: tuple[int, ...] = ()
    """What the first reopening as a writer (the restart) marked aborted."""

    def __post_init__(self) -> None:
        for msg in self.messages:
            if "tour" in msg:
                self.tours.append(msg)
            elif "step" in msg:
                eid, h = msg["step"][:2]
                self.steps[(eid, h)] = msg["step"]
            elif "start" in msg:
                eid, h = msg["start"]
                self.started.setdefault(eid, set()).add(h)
            elif "begin" in msg:
                self.begun.append(msg["begin"])


def kill_child(tmp: Path, seed: int, optimistic: bool, k: int, rng: random.Random, mid_tour: bool = False) -> Crash:
    """Run the child until it reports k tours, then SIGKILL it a random moment later; with
    ``mid_tour``, as soon as it says an action of the next tour started (a tour is in flight:
    its action runs for many steps), so that the kill is tested where it matters whatever the
    speed of a tour against the child's work between tours."""
    tmp.mkdir(parents=True, exist_ok=True)
    script, db, err = tmp / "child.py", tmp / "episodes.db", tmp / "child.stderr"
    script.write_text(CHILD)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    args = [sys.executable, str(script), str(db), str(seed), "1" if optimistic else "0", str(ROOT), str(MUSEUM)]
    messages: list[dict[str, Any]] = []
    with err.open("w") as err_file:
        proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=err_file, text=True, cwd=tmp, env=env)
        try:
            assert proc.stdout is not None
            tours = 0
            while tours < k:
                line = proc.stdout.readline()
                assert line, f"the child ended before {k} tours:\n{err.read_text()}"
                messages.append(json.loads(line))
                tours += "tour" in messages[-1]
            if mid_tour:  # right after an action of the next tour started
                while "start" not in messages[-1]:
                    line = proc.stdout.readline()
                    assert line, f"the child ended before its next tour:\n{err.read_text()}"
                    messages.append(json.loads(line))
            else:  # a bit later, mid-tour or between two: after 0-3 more committed steps, then 0-20 ms
                for _ in range(rng.randrange(4)):
                    line = proc.stdout.readline()
                    messages.append(json.loads(line))
                    if "tour" in messages[-1]:
                        break
                time.sleep(rng.uniform(0.0, 0.02))
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            rest = proc.stdout.read()
        finally:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
            if proc.stdout is not None:
                proc.stdout.close()
    assert proc.returncode == -signal.SIGKILL, err.read_text()
    # What the child wrote before it died; a line cut by the kill (no newline) is dropped.
    messages.extend(json.loads(line) for line in rest.splitlines(keepends=True) if line.endswith("\n"))
    crash = Crash(seed, optimistic, k, messages, db)
    with EpisodeStore(db, read_only=True) as before:
        crash.open_after_kill = tuple(e.id for e in before.episodes() if e.outcome is None)
    with EpisodeStore(db) as restart:
        crash.aborted = restart.aborted_on_open
    return crash


SCENARIOS = [(11, True, 50, False), (12, True, 8, True), (13, True, 15, False), (14, False, 20, True)]
"""(seed, optimistic_init, k, mid_tour). With seed 11 the optimistic model's C_s matters from
tour 47 on. Two kills come at a random moment, two while an action of a tour runs."""


@pytest.fixture(scope="module")
def crashes(tmp_path_factory: pytest.TempPathFactory) -> list[Crash]:
    rng = random.Random(2024)
    return [
        kill_child(tmp_path_factory.mktemp(f"crash{seed}"), seed, optimistic, k, rng, mid_tour)
        for seed, optimistic, k, mid_tour in SCENARIOS
    ]


@pytest.fixture(scope="module")
def deployment():
    return load_deployment([str(MUSEUM)])


def reopened(crash: Crash) -> EpisodeStore:
    """The store after the restart (which marked the dead run aborted), read-only."""
    return EpisodeStore(crash.db, read_only=True)


class FirstEpisodes:
    """The steps of some episodes of a store, in (episode, h) order (a store for warm starts)."""

    def __init__(self, store: EpisodeStore, episode_ids: list[int]) -> None:
        self.store = store
        self.episode_ids = episode_ids

    def steps(self) -> Iterator[Step]:
        for eid in self.episode_ids:
            yield from self.store.steps(eid)

    def transitions(self) -> Iterator[Transition]:
        for st in self.steps():
            yield Transition(st.h, st.state, st.action, st.reward, st.next_state)

    def get_setting(self, key: str, default: object = None) -> object:
        return self.store.get_setting(key, default)


def rebuilt(deployment, crash: Crash, store: EpisodeStore, n: int, restore_allowed: bool = False) -> LearningSession:
    """A fresh session warm-started from the first n completed episodes of the store.

    `restore_allowed` first shows the agent C_s of every state the child's agent acted in
    (through `act`, the only public way), which `warm_start_from_store` does not do."""
    ids = [e.id for e in store.episodes(completed_only=True)][:n]
    session = LearningSession(deployment, policy="ucbvi", seed=crash.seed, optimistic_init=crash.optimistic)
    if restore_allowed:
        for eid in ids:
            for st in store.steps(eid):
                if st.policy != "ucbvi" or st.h >= deployment.horizon:
                    continue
                s = state_from_key(st.state)
                allowed = deployment.admissible(s) or []
                if len(allowed) > 1:  # a real choice: the child's session asked the agent
                    session.agent.act(st.h, deployment.encode(s), allowed)
    session.warm_start_from_store(FirstEpisodes(store, ids))
    return session


# --------------------------------------------------------------------------------- the tests


def test_the_child_was_killed_after_k_tours(crashes: list[Crash]) -> None:
    for crash in crashes:
        assert [t["tour"] for t in crash.tours] == list(range(1, len(crash.tours) + 1))
        assert len(crash.tours) >= crash.k


def test_reopening_marks_the_tour_in_flight_aborted(crashes: list[Crash]) -> None:
    mid_tour = 0
    for crash in crashes:
        with reopened(crash) as store:
            episodes = store.episodes()
            aborted = tuple(e.id for e in episodes if e.outcome == "aborted")
            assert crash.aborted == aborted == crash.open_after_kill  # the tour in flight, and only it
            assert len(aborted) <= 1
            assert all(e.outcome is not None for e in episodes)
            if aborted:
                mid_tour += 1
                assert aborted == (episodes[-1].id,)  # only the last one can be cut short
        with EpisodeStore(crash.db) as again:  # marking happens once
            assert again.aborted_on_open == ()
    if not mid_tour:
        pytest.skip("every kill came between two tours: no tour was in flight")


def test_completed_episodes_are_the_ones_the_child_finished(crashes: list[Crash]) -> None:
    for crash in crashes:
        with reopened(crash) as store:
            completed = store.episodes(completed_only=True)
            printed = len(crash.tours)
            # One more when the kill came after a tour ended but before its line was printed.
            assert len(completed) in (printed, printed + 1)
            if len(completed) == printed + 1:
                assert crash.aborted == ()  # the next tour had not begun
            assert [e.id for e in store.episodes()][: len(crash.begun)] == crash.begun
            # The store's own filter gives the same steps as this test's episode-by-episode view.
            view = FirstEpisodes(store, [e.id for e in completed])
            assert list(view.transitions()) == list(store.transitions(completed_only=True))


def test_every_step_seen_committed_is_in_the_store(crashes: list[Crash]) -> None:
    for crash in crashes:
        with reopened(crash) as store:
            stored = {(st.episode_id, st.h): st for st in store.steps()}
            for key, (_eid, _h, state, action, next_state, reward) in crash.steps.items():
                st = stored[key]
                assert (st.state, st.action, st.next_state, st.reward) == (state, action, next_state, reward)
            for ep in store.episodes():
                hs = sorted(h for (eid, h) in stored if eid == ep.id)
                assert hs == list(range(len(hs)))  # no hole: each step committed in turn
                if ep.outcome != "aborted":
                    # A finished tour: all its steps were committed (and seen, unless it is the
                    # one whose end the kill interrupted before the child could say so).
                    assert hs == sorted(h for (eid, h) in crash.steps if eid == ep.id) or ep.id == store.episodes()[-1].id


def test_a_killed_tour_loses_at_most_the_step_in_flight(crashes: list[Crash]) -> None:
    checked = 0
    for crash in crashes:
        with reopened(crash) as store:
            for eid in crash.aborted:
                m = sum(1 for _ in store.steps(eid))
                seen = sum(1 for (e, _) in crash.steps if e == eid)
                started = len(crash.started.get(eid, ()))
                # Committed: every step the child saw committed, plus at most one it had no time to say.
                assert seen <= m <= seen + 1
                # Lost: at most the step whose action was running (started, not yet written).
                assert started - 1 <= m <= started
                checked += 1
    if not checked:
        pytest.skip("every kill came between two tours: no tour was in flight")


def test_counts_rebuilt_from_the_store_are_the_childs(crashes: list[Crash], deployment) -> None:
    for crash in crashes:
        with reopened(crash) as store:
            for n, tour in enumerate(crash.tours, start=1):
                assert counts_digest(rebuilt(deployment, crash, store, n).agent) == tour["counts"], (crash.seed, n)


def test_model_rebuilt_from_the_store_is_the_childs_without_optimism(crashes: list[Crash], deployment) -> None:
    for crash in (c for c in crashes if not c.optimistic):
        with reopened(crash) as store:
            for n, tour in enumerate(crash.tours, start=1):
                assert q_digest(rebuilt(deployment, crash, store, n).agent) == tour["q"], (crash.seed, n)


def test_optimistic_model_rebuilt_once_C_s_is_restored(crashes: list[Crash], deployment) -> None:
    """The optimistic Q depends on C_s of the states acted in, which the store does not keep:
    shown the same C_s (here via `act`), the rebuilt agent is exactly the child's."""
    for crash in (c for c in crashes if c.optimistic):
        with reopened(crash) as store:
            for n, tour in enumerate(crash.tours, start=1):
                agent = rebuilt(deployment, crash, store, n, restore_allowed=True).agent
                assert q_digest(agent) == tour["q"], (crash.seed, n)


def test_optimistic_model_rebuilt_by_warm_start_alone(crashes: list[Crash], deployment) -> None:
    for crash in (c for c in crashes if c.optimistic):
        with reopened(crash) as store:
            for n, tour in enumerate(crash.tours, start=1):
                assert q_digest(rebuilt(deployment, crash, store, n).agent) == tour["q"], (crash.seed, n)
