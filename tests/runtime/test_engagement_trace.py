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
from tests.helpers import FIXTURES, SHARED_PNP

LOCAL_PLANS = sorted(FIXTURES.rglob("*.pnml"))
CASES = json.loads((SHARED_PNP / "traces" / "cases.json").read_text()) if SHARED_PNP.is_dir() else []


def samples() -> ScriptedSource:
    """A sample every 50 ms, some unknown (no face), values all over [0, 1]."""
    return ScriptedSource([EngagementSample(k / 20, ((k * 7) % 11) / 10 if k % 9 else None) for k in range(2000)])


def records(
    plan: Any, factory: Any, from_trace: bool, steps: int = 80, conditions: Any = None, **kw: Any
) -> list[EngagementRecord]:
    monitor = EngagementMonitor(samples(), from_trace=from_trace, **kw)
    runner = Runner(plan, factory, VirtualClock(dt=0.1), [monitor], conditions=conditions)
    runner.run(max_steps=steps)
    runner.monitors.close()
    return list(monitor.records)


def same_records(plan: Any, factory: Any, **kw: Any) -> list[EngagementRecord]:
    by_events = records(plan, factory, False, **kw)
    assert records(plan, factory, True, **kw) == by_events
    return by_events


@pytest.mark.parametrize("path", LOCAL_PLANS, ids=[str(p.relative_to(FIXTURES)) for p in LOCAL_PLANS])
def test_the_records_of_the_hubs_events_on_local_plans(path: Path) -> None:
    plan = load_plan(path)
    for each_step in (True, False):
        assert same_records(plan, scripted_factory({}, 2), poll_each_step=each_step)
    for name in sorted({p.action for p in plan.places if p.action and p.action not in plan.subplans})[:3]:
        same_records(plan, scripted_factory({}, 2, failures={name: 1}))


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
