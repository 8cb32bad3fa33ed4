"""Replaying a JSONL log: its checks, its positions, its frames (engagement included), and a live
feed that shows what the log shows."""

from __future__ import annotations

import random
from pathlib import Path

import pytest

from pnpy.core.diagnostics import PlanError
from pnpy.engagement.base import EngagementSample, ScriptedSource
from pnpy.runtime.monitors.engagement import EngagementMonitor
from pnpy.runtime.monitors.jsonl import JsonlLog
from pnpy.viewer.live import LiveFeed, LiveSink
from pnpy.viewer.replay import ReplayFeed, read_log
from tests.helpers.viewer import ScriptedRun, two_actions


def logged_run(path: Path, engagement: bool = True) -> list[dict[str, object]]:
    """A two-action run to its goal, logged (engagement 0.9 while the first action runs, then 0.2)."""
    sinks: list[object] = [JsonlLog(path)]
    if engagement:
        samples = [EngagementSample(k * 0.5, 0.9 if k < 4 else 0.2) for k in range(40)]
        sinks.append(EngagementMonitor(ScriptedSource(samples)))
    run = ScriptedRun(two_actions(), sinks)
    assert run.step(20) == "goal"
    run.close()
    return read_log(path)


def test_positions_are_the_start_then_one_per_logged_step(tmp_path: Path) -> None:
    feed = ReplayFeed(logged_run(tmp_path / "run.jsonl"))
    assert feed.steps == [0, 1, 4, 7]
    marks = [feed.frame_at(k)["marking"] for k in range(feed.positions)]
    assert marks == [{"init": 1}, {"a": 1}, {"b": 1}, {"ok": 1}]
    frame = feed.frame_at(2)
    assert [(r["action"], r["elapsed"]) for r in frame["running"]] == [("second_3", 0.0)]
    assert [e["kind"] for e in frame["events"]] == ["start", "end", "start", "run"]
    assert frame["fired"][-1] == ["t_b", 4]


def test_engagement_means_and_levels_reach_the_frame(tmp_path: Path) -> None:
    feed = ReplayFeed(logged_run(tmp_path / "run.jsonl"))
    records = feed.frame_at(feed.positions - 1)["engagement"]
    assert [(r["action"], r["level"]) for r in records] == [("first_3", "HIGH"), ("second_3", "LOW")]
    assert records[0]["mean"] == pytest.approx(0.9)
    assert feed.frame_at(feed.positions - 1)["result"] == {"result": "goal", "outcome": "goal"}


def test_seeking_back_and_forth_gives_the_frames_of_a_straight_replay(tmp_path: Path) -> None:
    events = logged_run(tmp_path / "run.jsonl")
    events = events + events  # two runs in one log: the second starts from scratch
    straight = ReplayFeed(events)
    expected = [straight.frame_at(k) for k in range(straight.positions)]
    seeking = ReplayFeed(events, checkpoint_every=2)
    order = list(range(straight.positions)) * 3
    random.Random(1).shuffle(order)
    for k in order:
        assert seeking.frame_at(k) == expected[k], k


def test_a_live_feed_shows_the_marking_and_events_the_log_shows(tmp_path: Path) -> None:
    sink = LiveSink()
    log = tmp_path / "run.jsonl"
    run = ScriptedRun(two_actions(), [JsonlLog(log), sink])
    feed = LiveFeed(sink)
    seen = []
    run.step(0)
    for _ in range(12):
        frame = feed.poll()
        seen.append((frame["marking"], [r["action"] for r in frame["running"]]))
        run.step()
    live = feed.poll()
    run.close()
    assert seen[:2] == [({"init": 1}, []), ({"a": 1}, ["first_3"])]
    assert ({"b": 1}, ["second_3"]) in seen
    replayed = ReplayFeed(read_log(log)).frame_at(99)
    assert live["marking"] == replayed["marking"] == {"ok": 1}
    assert live["result"] == replayed["result"]
    assert [(e["kind"], e["action"]) for e in live["events"]] == [(e["kind"], e["action"]) for e in replayed["events"]]
    assert [e["t"] for e in live["events"]] == [e["t"] for e in replayed["events"]]  # times estimated from the steps


@pytest.mark.parametrize(
    ("text", "where", "message"),
    [
        ('{"event": "run_started"}\nnot json\n', ":2:1:", "not JSON"),
        ('{"event": "run_started"}\n[1, 2]\n', ":2:", "not an event"),
        ('{"no_event": 1}\n', ":1:", "not an event"),
        ("\n\n", ":", "no events"),
    ],
)
def test_a_garbled_log_is_one_error_naming_the_file_and_line(tmp_path: Path, text: str, where: str, message: str) -> None:
    path = tmp_path / "bad.jsonl"
    path.write_text(text)
    with pytest.raises(PlanError) as info:
        read_log(path)
    assert str(info.value).startswith(str(path) + where) and message in str(info.value)


def test_a_missing_or_binary_log(tmp_path: Path) -> None:
    with pytest.raises(PlanError, match="no such file"):
        read_log(tmp_path / "nope.jsonl")
    binary = tmp_path / "bin.jsonl"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(PlanError, match="not a text file"):
        read_log(binary)
