"""Monitors: the hub's events, the console, the JSONL log, engagement per action, the recorder."""

from __future__ import annotations

import io
import json
import logging
from typing import Any

import pytest

from pnpy.core.clock import VirtualClock
from pnpy.core.states import ActionState
from pnpy.engagement.base import EngagementSample, ScriptedSource
from pnpy.formats.loader import load_plan
from pnpy.learning.store import EpisodeStore
from pnpy.runtime.actions import Action, Bindings, load_bindings
from pnpy.runtime.monitors import (
    ActionEnded,
    ActionEngagement,
    ActionInterrupted,
    ActionStarted,
    ConsoleMonitor,
    EngagementMonitor,
    EngagementRecord,
    EpisodeRecorder,
    JsonlLog,
    MarkingChanged,
    RunEnded,
    RunStarted,
    StepDone,
    TransitionTaken,
    level_of,
    read_jsonl,
)
from pnpy.runtime.runner import Runner, run_plan
from tests.helpers import FIXTURES as FIXTURE_ROOT

FIXTURES = FIXTURE_ROOT / "run"
TOUR_BINDINGS = FIXTURES / "tour_bindings.yaml"


class Events:
    def __init__(self) -> None:
        self.events: list[Any] = []

    def on_event(self, ev: object) -> None:
        self.events.append(ev)

    def of(self, kind: type) -> list[Any]:
        return [e for e in self.events if isinstance(e, kind)]


def tour_runner(*sinks: Any) -> Runner:
    return Runner(load_plan(FIXTURES / "tour.pnml"), load_bindings(TOUR_BINDINGS), VirtualClock(dt=0.1), list(sinks))


# The demo tour on a 0.1 s virtual clock: say_hello runs [0.0, 0.4], wait_2 [0.5, 2.5],
# goto_A [2.6, 6.6] (2 m at 0.5 m/s); the plan reaches its goal at 6.6 s.
SAMPLES = [
    EngagementSample(0.1, 0.0),
    EngagementSample(0.3, 0.0),  # say_hello: every sample 0 -> mean 0 -> LOW
    EngagementSample(0.45, 1.0),  # between two actions: nobody's
    EngagementSample(1.0, 0.5),
    EngagementSample(1.5, None),  # no face: unknown, not 0
    EngagementSample(2.0, 0.9),  # wait_2: mean 0.7 -> HIGH
]


# -- the hub ----------------------------------------------------------------------------------------


def test_hub_reports_actions_transitions_and_marking_changes():
    sink = Events()
    runner = tour_runner(sink)
    result = runner.run(max_seconds=60)
    assert result.outcome == "goal"
    kinds = [type(e) for e in sink.events if not isinstance(e, StepDone)]
    assert kinds[0] is RunStarted and kinds[-1] is RunEnded
    started = sink.of(ActionStarted)
    assert [(e.action, e.place, e.params) for e in started] == [
        ("say_hello", "p1", {"text": "hello", "phrase": "", "words_per_second": 2.5}),
        ("wait_2", "p2", {"seconds": 2.0}),
        ("goto_A", "p3", {"target": "A", "speed": 0.5, "distance": 2.0}),
    ]
    ended = sink.of(ActionEnded)
    assert [(e.action, e.status, e.reason) for e in ended] == [(n, "finished", None) for n in ("say_hello", "wait_2", "goto_A")]
    assert [round(e.duration, 6) for e in ended] == [0.4, 2.0, 4.0]
    assert [e.transition for e in sink.of(TransitionTaken)] == ["t1", "t2", "t3", "t4", "t5", "t6"]
    # replaying the changes from the initial marking gives the final marking, and every
    # change really is a change
    marking = dict(sink.of(RunStarted)[0].marking)
    for ev in sink.of(MarkingChanged):
        for place, count in ev.changes.items():
            assert marking.get(place, 0) != count
            marking[place] = count
    plan = runner.plan
    final = {plan.places[i].id: m for i, m in enumerate(runner.executor.marking)}
    assert {k: v for k, v in marking.items() if v} == {k: v for k, v in final.items() if v} == {"ok": 1}
    assert len(sink.of(MarkingChanged)) == 6  # one per step that fired, not one per step


def test_a_monitor_that_raises_is_logged_once_and_the_run_goes_on(caplog):
    class Broken:
        def on_event(self, ev: object) -> None:
            raise RuntimeError("disk full")

    sink = Events()
    with caplog.at_level(logging.ERROR, logger="pnpy.monitors"):
        result = tour_runner(Broken(), sink).run(max_seconds=60)
    assert result.outcome == "goal"
    assert sink.of(RunEnded)
    assert sum("disk full" in str(r.exc_info[1]) for r in caplog.records if r.exc_info) == 1


# -- console and JSONL -----------------------------------------------------------------------------


def test_console_lines():
    out = io.StringIO()
    tour_runner(ConsoleMonitor(out, live=False)).run(max_seconds=60)
    lines = out.getvalue().splitlines()
    assert lines[0] == "run tour (policy static)"
    assert "[    0.00s] start say_hello (text='hello', phrase='', words_per_second=2.5)" in lines
    assert "[    2.50s] end   wait_2: finished after 2.00 s" in lines
    assert lines[-1] == "[    6.60s] goal at step 67"


def test_console_live_status_line_is_rewritten_in_place():
    out = io.StringIO()
    tour_runner(ConsoleMonitor(out, live=True, refresh=0)).run(max_seconds=60)
    text = out.getvalue()
    assert "\rstep 30  2.9 s  running: goto_A" in text
    assert text.endswith("goal at step 67\n")


def test_jsonl_log(tmp_path):
    path = tmp_path / "logs" / "run.jsonl"
    log = JsonlLog(path)
    tour_runner(log).run(max_seconds=60)
    log.close()
    raw = path.read_text().splitlines()
    events = [json.loads(line) for line in raw]
    assert events == read_jsonl(path)
    names = [e["event"] for e in events]
    assert names[0] == "run_started" and names[-1] == "run_ended"
    assert "step_done" not in names  # a snapshot per step is not logged
    assert names.count("action_started") == names.count("action_ended") == 3
    first = events[0]
    assert first["plan"] == "tour" and first["policy"] == "static" and first["marking"] == {"init": 1}
    ended = [e for e in events if e["event"] == "action_ended"]
    assert ended[1] == {
        "event": "action_ended", "t": pytest.approx(2.5), "step": 26, "plan": "tour", "action": "wait_2",
        "place": "p2", "status": "finished", "reason": None, "duration": pytest.approx(2.0), "subplan": False,
    }
    changes = [e["changes"] for e in events if e["event"] == "marking_changed"]
    assert changes[0] == {"init": 0, "p1": 1} and changes[-1] == {"p3": 0, "ok": 1}
    assert events[-1] == {
        "event": "run_ended", "t": pytest.approx(6.6), "step": 67, "plan": "tour", "result": "goal", "outcome": "goal"
    }


# -- engagement --------------------------------------------------------------------------------------


def test_levels():
    assert [level_of(x) for x in (0.0, 0.2, 1 / 3, 0.34, 2 / 3, 0.7, 1.0)] == [
        "LOW", "LOW", "LOW", "MEDIUM", "MEDIUM", "HIGH", "HIGH",
    ]
    assert level_of(None) is None


def test_engagement_per_action_mean_count_unknown_and_level():
    monitor = EngagementMonitor(ScriptedSource(SAMPLES))
    seen: list[Any] = []
    monitor.subscribe(seen.append)
    sink = Events()
    tour_runner(monitor, sink).run(max_seconds=60)
    say, wait, goto = monitor.records
    assert (say.action, say.mean, say.count, say.unknown, say.level) == ("say_hello", 0.0, 2, 0, "LOW")
    assert (wait.action, wait.count, wait.unknown, wait.level) == ("wait_2", 2, 1, "HIGH")
    assert wait.mean == pytest.approx(0.7)
    assert (goto.action, goto.mean, goto.count, goto.level) == ("goto_A", None, 0, None)  # no samples, no level
    assert (wait.started_at, wait.ended_at) == (pytest.approx(0.5), pytest.approx(2.5))
    assert monitor.last is goto and seen == list(monitor.records)
    published = sink.of(ActionEngagement)
    assert [(e.action, e.level, e.status) for e in published] == [
        ("say_hello", "LOW", "finished"), ("wait_2", "HIGH", "finished"), ("goto_A", None, "finished"),
    ]


def test_engagement_record_as_event():
    rec = EngagementRecord("tour", "wait_2", "p3", 0.5, 2.5, 0.7, 2, 1, "HIGH", "finished")
    assert rec.event(2.5) == ActionEngagement(2.5, "tour", "wait_2", "p3", 0.5, 2.5, 0.7, 2, 1, "HIGH", "finished")


class Idle(Action):
    pass


def test_engagement_of_parallel_and_interrupted_actions():
    samples = [EngagementSample(t / 10, 0.5) for t in range(1, 60)]
    monitor = EngagementMonitor(ScriptedSource(samples))
    plan = load_plan(FIXTURES / "sense.pnml")
    result = run_plan(plan, Bindings.of({"*": Idle}), VirtualClock(dt=0.1), [monitor], max_seconds=60)
    assert result.outcome == "no_answer"
    (rec,) = monitor.records
    assert rec.status == "interrupted" and rec.level == "MEDIUM" and rec.count == 50  # 0.1 .. 5.0 s

    class TwoSteps(Action):
        def on_step(self) -> None:
            if self.elapsed >= 1.0:
                self.succeed()

    monitor = EngagementMonitor(ScriptedSource([EngagementSample(0.5, 0.9), EngagementSample(0.7, 0.8)]))
    plan = load_plan(FIXTURES / "fork_same.pnml")
    run_plan(plan, Bindings.of({"*": TwoSteps}), VirtualClock(dt=0.1), [monitor], max_seconds=60)
    a, b = monitor.records
    assert {a.place, b.place} == {"b1", "b2"}  # one record per place, both saw both samples
    assert a.count == b.count == 2 and a.mean == b.mean == pytest.approx(0.85) and a.level == "HIGH"


def test_interrupt_is_recorded_by_monitors():
    sink = Events()
    run_plan(load_plan(FIXTURES / "sense.pnml"), Bindings.of({"*": Idle}), VirtualClock(dt=0.1), [sink], max_seconds=60)
    (interrupted,) = sink.of(ActionInterrupted)
    assert interrupted.action == "look"
    (ended,) = sink.of(ActionEnded)  # the plan ended without resuming it
    assert (ended.status, ended.reason) == ("interrupted", "run ended")


# -- the episode recorder ------------------------------------------------------------------------------


def test_recorder_writes_episodes_to_a_real_store(tmp_path):
    db = tmp_path / "episodes.sqlite"
    with EpisodeStore(db) as store:
        recorder = EpisodeRecorder(store, meta={"visitor": 7})
        monitor = EngagementMonitor(ScriptedSource(SAMPLES))
        tour_runner(monitor, recorder).run(max_seconds=60)
        run_plan(load_plan(FIXTURES / "sense.pnml"), Bindings.of({"*": Idle}), VirtualClock(dt=0.1), [recorder], max_seconds=2)
        recorder.close()
        assert recorder.episodes == [1, 2]
    with EpisodeStore(db, read_only=True) as store:
        first, second = store.episodes()
        assert (first.plan, first.policy, first.outcome) == ("tour", "static", "goal")
        assert (first.started_at, first.ended_at) == (0.0, pytest.approx(6.6))
        assert first.meta["visitor"] == 7 and first.meta["source"].endswith("tour.pnml")
        rows = list(store.action_engagement(first.id))
        assert [(r.action, r.place, r.count, r.level) for r in rows] == [
            ("say_hello", "p1", 2, "LOW"), ("wait_2", "p2", 2, "HIGH"), ("goto_A", "p3", 0, None),
        ]
        assert rows[1].mean == pytest.approx(0.7) and rows[2].mean is None
        assert (second.plan, second.outcome) == ("sense", "time-limit")


def test_jsonl_encoding_matches_the_json_module():
    from pnpy.runtime.monitors.jsonl import encode_event

    events = [
        ActionEnded(1.5, 3, "tour", 'say_"hi"', "p\u00e91", "failed", "no path\n", None, False),
        MarkingChanged(0.25, 2, "tour", {"p1": 0, "p2": 1}, ("t1", "t2"), {"t2": "ucbvi"}),
        RunStarted(0.0, "tour", "x.pnml", "static", {"init": 1}, {"k": [1, 2.5, None], "on": True, "n": {"a": False}}),
        RunStarted(0.0, "tour", "x.pnml", "static", {"init": 1}, {1: "int key", "b": 2}),
        RunEnded(float("inf"), 9, "tour", "goal", None),
        # the scalars written inline: bools, a string enum, an empty dict, and the same fields otherwise
        ActionEnded(2.0, 4, "tour", "a", "p1", ActionState.FINISHED, None, 0.5, True),
        ActionEnded(2.0, 4, "tour", "a", "p1", ActionState.FAILED, "timeout", float("nan"), False),
        ActionStarted(0.5, 1, "tour", "a", "p1", {}, True),
        ActionStarted(0.5, 1, "tour", "a", "p1", {"target": "A", "speed": 0.5, "ok": False}, False),
        MarkingChanged(0.25, 2, "tour", {}, (), {}),
    ]
    from pnpy.runtime.monitors.events import to_dict

    for ev in events:
        line = encode_event(ev)
        assert line.endswith("\n") and "\n" not in line[:-1]
        expected = to_dict(ev)
        if isinstance(ev, RunEnded):
            expected["t"] = None  # JSON has no infinity
        if isinstance(ev, ActionEnded) and ev.duration != ev.duration:
            expected["duration"] = None  # nor NaN
        assert json.loads(line) == json.loads(json.dumps(expected))


def test_step_done_goes_only_to_the_sinks_that_ask_for_it():
    """`StepDone` (one a step) is delivered to the sinks whose `wants` holds it or who want
    everything; a sink that declares other events only does not get it."""

    class Steps(Events):
        wants = frozenset({StepDone, RunEnded})

    class Ends(Events):
        wants = frozenset({RunEnded})

    steps, ends, everything = Steps(), Ends(), Events()
    result = tour_runner(steps, ends, everything).run(max_seconds=60)
    assert steps.of(StepDone) == everything.of(StepDone)  # every step but the last (the run ended in it)
    assert len(steps.of(StepDone)) == result.steps - 1
    assert ends.of(StepDone) == [] and len(ends.of(RunEnded)) == 1


def test_engagement_records_are_the_same_when_polled_only_at_action_starts_and_ends():
    """`poll_each_step=False`: every sample goes by its own time, and an action's end polls before
    it closes, so the records do not change; the monitor then asks for no `StepDone`."""

    def records(each_step: bool) -> list[EngagementRecord]:
        mon = EngagementMonitor(ScriptedSource(SAMPLES), poll_each_step=each_step)
        tour_runner(mon).run(max_seconds=60)
        return list(mon.records)

    assert records(False) == records(True)
    assert [r.level for r in records(False)][:2] == ["LOW", "HIGH"]
    assert StepDone not in EngagementMonitor(ScriptedSource([]), poll_each_step=False).wants
