"""The engagement monitor from the step trace: the records the hub's events give, at less cost."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from pnpy.core.clock import VirtualClock
from pnpy.core.executable import scripted_factory
from pnpy.engagement.base import EngagementSample, ScriptedSource
from pnpy.formats.loader import load_plan
from pnpy.runtime.monitors import EngagementMonitor, EngagementRecord, JsonlLog
from pnpy.runtime.monitors.events import ActionEnded, ActionStarted
from pnpy.runtime.monitors.tracelog import TraceLog
from pnpy.runtime.runner import Runner
from pnpy.tools.dryrun import WindowConditions, parse_window
from tests.helpers import FIXTURES, SHARED_PNP, restarted_plan
from tests.helpers.viewer import ring

LOCAL_PLANS = sorted(FIXTURES.rglob("*.pnml"))
CASES = json.loads((SHARED_PNP / "traces" / "cases.json").read_text()) if SHARED_PNP.is_dir() else []


def samples() -> ScriptedSource:
    """A sample every 50 ms, some unknown (no face), values all over [0, 1]."""
    return ScriptedSource([EngagementSample(k / 20, ((k * 7) % 11) / 10 if k % 9 else None) for k in range(2000)])


def records(
    plan: Any, factory: Any, from_trace: bool, steps: int = 80, conditions: Any = None, batched: bool = True,
    source: Any = None, **kw: Any,
) -> list[EngagementRecord]:
    source = source if source is not None else samples()
    monitor = EngagementMonitor(source, from_trace=from_trace, batches=batched, **kw)
    runner = Runner(plan, factory, VirtualClock(dt=0.1), [monitor], conditions=conditions)
    runner.run(max_steps=steps)
    assert monitor.trace_every_step is (from_trace and not batched)
    runner.monitors.close()
    return list(monitor.records)


def same_records(plan: Any, factory: Any, **kw: Any) -> list[EngagementRecord]:
    """The hub's events, the trace read every step and the trace read in batches give the same records."""
    by_events = records(plan, factory, False, **kw)
    assert records(plan, factory, True, batched=False, **kw) == by_events
    assert records(plan, factory, True, **kw) == by_events
    return by_events


@pytest.mark.parametrize("path", LOCAL_PLANS, ids=[str(p.relative_to(FIXTURES)) for p in LOCAL_PLANS])
def test_the_records_of_the_hubs_events_on_local_plans(path: Path) -> None:
    plan = load_plan(path)
    for each_step in (True, False):
        assert same_records(plan, scripted_factory({}, 2), poll_each_step=each_step)
    for name in sorted({p.action for p in plan.places if p.action and p.action not in plan.subplans})[:3]:
        same_records(plan, scripted_factory({}, 2, failures={name: 1}))


def test_a_start_that_replaces_a_running_action() -> None:
    """The replaced run closes with its executable's status, the new one opens: as the hub says."""
    got = same_records(restarted_plan(), scripted_factory({"a": 6, "b": 2}, 1), steps=30)
    assert [(r.action, r.status) for r in got] == [("b", "finished"), ("a", "ended"), ("a", "finished")]


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_the_records_of_the_hubs_events_on_the_pnp_corpus(case: dict, shared_pnp: Path) -> None:
    plan = load_plan(shared_pnp / case["plan"])
    windows = {atom: [parse_window(w)] for atom, w in case["conditions"].items()}
    same_records(plan, scripted_factory(case["durations"], 2), steps=case["steps"] + 5, conditions=WindowConditions(windows))


def test_the_hub_makes_no_action_event_for_it() -> None:
    """Watched only by the monitor (from the trace), the hub makes no action events at all."""
    made: list[type] = []

    class Counting(EngagementMonitor):
        def on_event(self, ev: object) -> None:
            made.append(type(ev))
            super().on_event(ev)

    monitor = Counting(samples())
    runner = Runner(load_plan(FIXTURES / "run" / "sense.pnml"), scripted_factory({}, 2), VirtualClock(dt=0.1), [monitor])
    runner.run(max_steps=40)
    assert monitor.records and ActionStarted not in made and ActionEnded not in made
    assert ActionStarted not in runner.monitors.wants and not runner.monitors.sink_wants(ActionEnded)


def test_its_records_reach_the_logs_after_the_step_they_close(tmp_path: Path) -> None:
    """Published at the step's end: both logs show each `action_engagement` after the step's
    marking change, the same lines in both."""
    plan = load_plan(FIXTURES / "run" / "tour.pnml")
    hub_log, trace_log = tmp_path / "hub.jsonl", tmp_path / "trace.jsonl"
    sinks = [EngagementMonitor(samples()), JsonlLog(hub_log), TraceLog(trace_log, process=False)]
    runner = Runner(plan, scripted_factory({}, 3), VirtualClock(dt=0.1), sinks)
    runner.run(max_steps=60)
    runner.monitors.close()
    lines = hub_log.read_text().splitlines()
    assert lines == trace_log.read_text().splitlines()
    kinds = [json.loads(line)["event"] for line in lines]
    first = kinds.index("action_engagement")
    assert kinds[first - 1] == "marking_changed" and "action_ended" in kinds[:first]


def test_batches_across_many_hand_overs_give_the_same_records() -> None:
    """A run long enough for the hub to hand the trace over in many batches (4,096 entries
    each): the same records as every step and as the hub's events, every action's."""
    long = ScriptedSource([EngagementSample(k / 20, ((k * 7) % 11) / 10 if k % 9 else None) for k in range(12_000)])
    plan, factory = ring(7), scripted_factory({"r3_1": 4, "r5_1": 2}, 1)
    by_events = records(plan, factory, False, steps=5000, source=long, history=100_000)
    long = ScriptedSource([EngagementSample(k / 20, ((k * 7) % 11) / 10 if k % 9 else None) for k in range(12_000)])
    batched = records(plan, factory, True, steps=5000, source=long, history=100_000)
    assert len(by_events) > 1500 and batched == by_events
    assert {r.count for r in by_events} >= {2, 4}  # one action's records take several samples


def test_a_record_read_during_a_step_is_the_same_batched_or_not() -> None:
    """Batched, `last` read in the middle of a step (where a learner's policy reads it) is the
    record of the latest action that ended in an earlier step, as when the trace is read
    every step; the hub meanwhile hands the trace over in batches."""
    from pnpy.core.executor import TransitionFired

    def seen(batched: bool) -> list[Any]:
        source = samples()
        monitor = EngagementMonitor(source, batches=batched)

        class Reader:  # an executor observer: called while the step fires
            wants = frozenset({TransitionFired})

            def on_event(self, ev: object) -> None:
                got.append((monitor.last, len(monitor.records), monitor.current("r2_1")))

        got: list[Any] = []
        factory = scripted_factory({"r2_1": 3}, 1)
        runner = Runner(ring(7), factory, VirtualClock(dt=0.1), [monitor], executor_observers=[Reader()])
        runner.run(max_steps=300)
        assert monitor.trace_every_step is not batched
        return got

    per_step, batched = seen(False), seen(True)
    assert len(per_step) > 200 and batched == per_step
    assert len({r for r, _, _ in batched}) > 50 and any(c is not None for _, _, c in batched)


def test_it_reads_every_step_when_someone_waits_for_a_record(tmp_path: Path) -> None:
    """Batches only while nobody waits for a record at its step: a listener, a sample tap or
    another sink to publish to make it read the trace each step; not publishing, it batches
    beside other sinks."""
    plan = load_plan(FIXTURES / "run" / "tour.pnml")

    def every_step(monitor: EngagementMonitor, *others: Any) -> bool:
        runner = Runner(plan, scripted_factory({}, 2), VirtualClock(dt=0.1), [monitor, *others])
        runner.run(max_steps=30)
        runner.monitors.close()
        assert monitor.records
        return monitor.trace_every_step

    assert not every_step(EngagementMonitor(samples()))
    listened = EngagementMonitor(samples())
    heard: list[EngagementRecord] = []
    listened.subscribe(heard.append)
    assert every_step(listened) and heard == list(listened.records)
    tapped = EngagementMonitor(samples())
    tapped.sample_taps.append(lambda s: None)
    assert every_step(tapped)
    assert every_step(EngagementMonitor(samples()), JsonlLog(tmp_path / "a.jsonl"))
    assert not every_step(EngagementMonitor(samples(), publish=False), JsonlLog(tmp_path / "b.jsonl"))
    assert every_step(EngagementMonitor(samples(), batches=False))

    class NotPrompt:  # a source that does not say it is prompt (a camera's)
        def poll(self, now: float) -> list[EngagementSample]:
            return []

        def close(self) -> None:
            pass

    monitor = EngagementMonitor(NotPrompt())
    runner = Runner(plan, scripted_factory({}, 2), VirtualClock(dt=0.1), [monitor])
    runner.run(max_steps=30)
    assert monitor.trace_every_step and [r.mean for r in monitor.records] == [None] * len(monitor.records) != []


@pytest.mark.parametrize("every", [0.001, 0.1], ids=["many samples a step", "one sample a step"])
def test_samples_stamped_after_the_last_step_read_do_not_pile_up(every: float) -> None:
    """On a clock that moves between the step's close and the hand-over (a wall clock does), some
    samples always wait for a later step: the ones given meanwhile are dropped as the run goes."""

    class Ticking(VirtualClock):
        def now(self) -> float:  # every reading a little later, as a wall clock's
            self.t = getattr(self, "t", 0.0) + 0.004
            return super().now() + self.t

    dense = ScriptedSource([EngagementSample(k * every, 0.5) for k in range(int(400 / every))])
    monitor = EngagementMonitor(dense)
    runner = Runner(ring(7), scripted_factory({}, 1), Ticking(dt=0.1), [monitor])
    runner.run(max_steps=3000)
    assert not monitor.trace_every_step and len(monitor.records) > 2000
    assert len(monitor._samples) < 3000  # not every sample of the run (300,000 or 3,000 were polled)
    runner.monitors.close()


def test_another_thread_gets_the_records_of_the_last_hand_over() -> None:
    """Only the run's thread reads the trace between hand-overs: a viewer's thread asking for
    the records mid-run gets those of the last batch, and the run's own records stay whole."""
    import threading

    from pnpy.core.executor import TransitionFired

    monitor = EngagementMonitor(samples())
    seen: list[tuple[int, int]] = []

    class Reader:
        wants = frozenset({TransitionFired})

        def on_event(self, ev: object) -> None:
            if ev.step == 150:  # type: ignore[attr-defined]
                out: list[int] = []
                other = threading.Thread(target=lambda: out.append(len(monitor.records)))
                other.start()
                other.join()
                seen.append((out[0], len(monitor.records)))

    runner = Runner(ring(7), scripted_factory({}, 1), VirtualClock(dt=0.1), [monitor], executor_observers=[Reader()])
    runner.run(max_steps=300)
    runner.monitors.close()
    assert seen and seen[0][0] == 0 and seen[0][1] > 100  # no batch handed over yet at step 150
    assert len(monitor.records) == len(records(ring(7), scripted_factory({}, 1), True, steps=300, batched=False))


def test_a_monitor_run_again_on_another_plan_of_the_same_name() -> None:
    """A monitor watching a second run, of another plan with the same name, reads that plan's
    calls, not the first one's."""
    from pnpy.core.plan import Location, PlanBuilder

    def single(action: str) -> Any:
        b, loc = PlanBuilder("same", "<test>"), Location("<test>")
        for name, label, tokens in (("init", "init", 1), ("p", f"{action}.exec", 0), ("done", "goal", 0)):
            b.add_place(name, label, tokens, loc)
        b.add_transition("t1", f"{action}.start", loc)
        b.add_transition("t2", f"{action}.end", loc)
        for src, dst in (("init", "t1"), ("t1", "p"), ("p", "t2"), ("t2", "done")):
            b.add_arc(src, dst, 1, loc)
        return b.build()

    monitor = EngagementMonitor(samples())
    got = []
    for action in ("first", "second"):
        runner = Runner(single(action), scripted_factory({}, 3), VirtualClock(dt=0.1), [monitor])
        runner.run(max_steps=20)
        got.append([r.action for r in monitor.records])
    assert got == [["first"], ["second"]]


def test_one_sample_a_step_with_later_ones_waiting_does_not_pile_up() -> None:
    """A monitor whose clock runs ahead of the run's polls samples that belong to later steps:
    each step takes its one sample, and the ones taken are dropped as the run goes."""
    run_clock = VirtualClock(dt=0.1)

    class Ahead:
        def now(self) -> float:
            return run_clock.now() + 0.55

    def every_step() -> ScriptedSource:
        return ScriptedSource([EngagementSample(k / 10, ((k * 7) % 11) / 10) for k in range(30_000)])

    monitor = EngagementMonitor(every_step(), clock=Ahead())  # type: ignore[arg-type]
    runner = Runner(ring(7), scripted_factory({}, 1), run_clock, [monitor])
    runner.run(max_steps=20_000)
    assert not monitor.trace_every_step and len(monitor._samples) < 2_000  # not the 20,000 polled
    same_clock = records(ring(7), scripted_factory({}, 1), True, steps=20_000, source=every_step())
    assert list(monitor.records) == same_clock[-10_000:]  # the history kept: what the run's clock gives
