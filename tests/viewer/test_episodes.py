"""Replaying an episode store: positions through every episode's steps, frames with the step's
action running on its plan, the steps so far and the engagement measured by then."""

from __future__ import annotations

from pathlib import Path

from pnpy.cli.view import _store_plans
from pnpy.learning.store import EpisodeStore
from pnpy.viewer.episodes import StoredEpisode, StoreReplay


def replay_of(path: Path) -> StoreReplay:
    with EpisodeStore(path, read_only=True) as store:
        episodes = [
            StoredEpisode(ep.id, ep.plan, ep.policy, ep.started_at, ep.ended_at, ep.outcome, ep.meta,
                          list(store.steps(ep.id)), list(store.action_engagement(ep.id)))
            for ep in store.episodes()
        ]
    return StoreReplay(episodes, _store_plans(None))


def test_positions_go_through_every_step_and_every_end(study_store: Path) -> None:
    replay = replay_of(study_store)
    assert len(replay.episodes) == 40
    assert replay.positions == sum(len(ep.steps) + 1 for ep in replay.episodes)
    seen = [replay.locate(p) for p in range(replay.positions)]
    assert seen == [(i, k) for i, ep in enumerate(replay.episodes) for k in range(len(ep.steps) + 1)]
    assert replay.locate(-5) == (0, 0) and replay.locate(10**9) == (39, len(replay.episodes[-1].steps))


def test_a_frame_shows_the_step_running_and_what_was_measured_by_then(study_store: Path) -> None:
    replay = replay_of(study_store)
    i, ep = next((i, ep) for i, ep in enumerate(replay.episodes) if len(ep.steps) >= 3 and ep.policy == "ucbvi")
    frame = replay.frame_at(replay.starts[i] + 2)
    step = ep.steps[2]
    assert frame["plan"] == ep.plan and frame["policy"] == "ucbvi" and frame["t"] == step.t
    assert frame["result"] is None and frame["marking"] == {}
    [running] = frame["running"]
    plan = replay.plans[ep.plan]
    assert running["action"] == step.action
    assert running["place"] in {p.id for p in plan.places if p.action == step.action}
    assert frame["episode"]["current"] == 2 and frame["episode"]["phase"] == "learning"
    assert [s["action"] for s in frame["episode"]["steps"]] == [s.action for s in ep.steps]
    assert all(r["ended_at"] <= step.t for r in frame["engagement"])
    assert len(frame["engagement"]) == sum(1 for r in ep.engagement if r.ended_at <= step.t)
    end = replay.frame_at(replay.starts[i] + len(ep.steps))
    assert end["result"] == {"result": ep.outcome, "outcome": ep.outcome} and end["running"] == []
    assert end["episode"]["current"] is None and len(end["engagement"]) == len(ep.engagement)


def test_an_episode_of_an_unknown_plan_has_no_place() -> None:
    ep = StoredEpisode(1, "elsewhere", "static", 0.0, 1.0, "ended", {}, [], [])
    replay = StoreReplay([ep])
    assert replay.positions == 1 and replay.frame_at(0)["result"] == {"result": "ended", "outcome": "ended"}


def test_a_store_replay_shows_the_weekly_figures_of_the_episodes_finished_so_far(study_store: Path) -> None:
    from pnpy.cli.view import _tour_facts
    from pnpy.report.metrics import phase_table, weekly_series

    plain = replay_of(study_store)
    replay = StoreReplay(plain.episodes, plain.plans, _tour_facts(str(study_store)))
    assert "study" not in plain.frame_at(0)  # without the facts: no figures
    first = replay.frame_at(0)["study"]
    assert first["tours"] == 0 and first["weeks"] == [] and first["explored"] == 0
    end = replay.frame_at(replay.positions - 1)["study"]
    with EpisodeStore(study_store, read_only=True) as store:
        phases, weeks = phase_table(store), weekly_series(store)
    assert end["tours"] == 40 and end["ended"] is True
    shown = {n: (p["tours"], round(p["exhibits_mean"], 9), round(p["completion_rate"], 9)) for n, p in end["phases"].items()}
    assert shown == {name: (p.tours, round(p.exhibits_mean, 9), round(p.completion_rate, 9)) for name, p in phases.items()}
    assert [w["week"] for w in end["weeks"]] == [w.week for w in weeks]
    middle = replay.frame_at(replay.starts[20])["study"]  # the 21st episode's first step: 20 finished
    assert middle["tours"] == 20 and set(middle["phases"]) == {"static"} and middle["phase"] == "learning"
    assert 0 < middle["explored"] < end["explored"]
