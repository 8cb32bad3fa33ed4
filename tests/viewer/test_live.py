"""The live sink and feed without a server: what the executor's thread is asked for, and sub-plans."""

from __future__ import annotations

from pnpy.core.clock import VirtualClock
from pnpy.core.executable import scripted_factory
from pnpy.core.executor import ActionEvent
from pnpy.formats.loader import load_plan
from pnpy.runtime.monitors.events import ActionStarted, MarkingChanged, StepDone, TransitionTaken
from pnpy.runtime.runner import Runner
from pnpy.viewer.live import LiveFeed, LiveSink
from tests.helpers import FIXTURES
from tests.helpers.viewer import ScriptedRun, two_actions


def test_the_hub_makes_no_per_step_event_for_the_viewer() -> None:
    sink = LiveSink()
    run = ScriptedRun(two_actions(), [sink])
    hub = run.runner.monitors
    assert not any(hub.sink_wants(kind) for kind in (StepDone, MarkingChanged, TransitionTaken, ActionStarted))
    run.step(20)
    assert [type(e).__name__ for e in sink.notes] == ["RunStarted", "RunEnded"]
    assert {type(e).__name__ for e in sink.queue} == {"RunMark", "TransitionFired"}  # no ActionEvent at a firing
    run.close()
    assert sink.closed and sink._tap not in run.runner.executor.observers  # closing takes the tap away


class _ActionRecorder:
    """An executor observer that reads the action events the tap does not ask for."""

    wants = frozenset({ActionEvent})

    def __init__(self) -> None:
        self.seen: list[tuple[str, str, str]] = []

    def on_event(self, event: object) -> None:
        assert isinstance(event, ActionEvent)
        self.seen.append((event.plan, event.action, event.kind.value))


def _listed_against_recorded(poll_every_step: bool) -> tuple[list[tuple[str, str, str]], list[tuple[str, str, str]]]:
    """The sub-plan fixture run to its end: (the action events the page lists, the executor's)."""
    plan = load_plan(FIXTURES / "run" / "subplan" / "parent.pnml")
    sink, recorder = LiveSink(), _ActionRecorder()
    feed = LiveFeed(sink, history=200, tail=10_000)
    clock = VirtualClock(dt=0.1)
    runner = Runner(plan, scripted_factory({}, default=2), clock, [sink])
    ex, hub = runner.executor, runner.monitors
    ex.observers.append(recorder)  # before the start: sub-plan executors copy the list
    hub.start()
    for _ in range(30):
        if ex.step() != "running":
            break
        hub.end_step()
        clock.tick()
        if poll_every_step:
            feed.poll()
    words = {"started": "start", "ended": "end", "interrupted": "interrupt", "resumed": "resume", "failed": "fail"}
    listed = [(e["plan"], *e["text"].rsplit(" ", 1)) for e in reversed(feed.poll()["events"])
              if e["kind"] in ("start", "end", "fail", "interrupt", "resume")]
    named = [(plan_path, action, words[word]) for plan_path, action, word in listed]
    runner.monitors.close()
    return named, recorder.seen


def test_the_page_names_the_action_events_each_fired_transition_made() -> None:
    named, seen = _listed_against_recorded(poll_every_step=True)
    assert len(seen) > 6 and any("/" in p for p, _, _ in seen)
    assert named == seen  # sub-plans' actions too, in the executor's order


def test_a_sub_plan_that_ran_between_two_polls_is_listed() -> None:
    named, seen = _listed_against_recorded(poll_every_step=False)  # one poll, after the run
    assert any("/" in p for p, _, _ in named)  # the sub-plan's executor was never seen running
    assert named == seen


def test_the_page_lists_the_action_events_no_transition_made() -> None:
    sink, recorder = LiveSink(), _ActionRecorder()
    feed = LiveFeed(sink, history=200, tail=10_000)
    run = ScriptedRun(two_actions("first_50", "second_50"), [sink])
    run.runner.executor.observers.append(recorder)
    run.step(3)
    feed.poll()
    run.runner.executor.stop()  # from outside: what runs is interrupted, no transition fires
    frame = feed.poll()
    stopped = [e for e in frame["events"] if e["kind"] == "interrupt"]
    assert [e["text"] for e in stopped] == ["first_50 interrupted"]
    assert recorder.seen[-1] == ("two", "first_50", "interrupt")  # the executor made it outside a firing
    assert {type(e).__name__ for e in sink.queue} <= {"RunMark", "TransitionFired", "ActionEvent"}
    run.close()


def test_sub_plan_actions_are_listed_with_their_path() -> None:
    plan = load_plan(FIXTURES / "run" / "subplan" / "parent.pnml")
    sink = LiveSink()
    feed = LiveFeed(sink)
    clock = VirtualClock(dt=0.1)
    runner = Runner(plan, scripted_factory({}, default=3), clock, [sink])
    ex, hub = runner.executor, runner.monitors
    hub.start()
    seen: list[list[tuple[str, str]]] = []
    for _ in range(12):
        ex.step()
        hub.end_step()
        clock.tick()
        seen.append([(r["plan"], r["action"]) for r in feed.poll()["running"]])
    assert [("parent", "inner"), ("parent/inner", "say_hi")] in seen
    assert [("parent", "inner"), ("parent/inner", "goto_B")] in seen
    assert seen[-1] == [("parent", "say_bye")]
    frame = feed.poll()
    inner = load_plan(FIXTURES / "run" / "subplan" / "inner.pnml")
    goto_b = next(p.id for p in inner.places if p.action == "goto_B")
    assert any(e["plan"] == "parent/inner" and e["place"] == goto_b and e["text"] == "goto_B started" for e in frame["events"])
    assert set(frame["marking"]) <= {p.id for p in plan.places}  # the root plan's marking only
    runner.monitors.close()
