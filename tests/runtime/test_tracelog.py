"""The trace log: the JSONL log's lines, made from the executor's step trace (in a writer process)."""

from __future__ import annotations

import json
import logging
import pickle
import threading
from pathlib import Path
from typing import Any

import pytest

from pnpy.core.clock import VirtualClock
from pnpy.core.executable import scripted_factory
from pnpy.engagement.base import EngagementSample, ScriptedSource
from pnpy.formats.loader import load_plan
from pnpy.runtime.actions import Action, load_bindings
from pnpy.runtime.actions.params import Args
from pnpy.runtime.monitors import EngagementMonitor, JsonlLog, read_jsonl
from pnpy.runtime.monitors.tracelog import TraceLog
from pnpy.runtime.runner import Runner
from pnpy.tools.dryrun import WindowConditions, parse_window
from tests.helpers import FIXTURES, SHARED_PNP, restarted_plan

LOCAL_PLANS = sorted(p for p in FIXTURES.rglob("*.pnml"))
CASES = json.loads((SHARED_PNP / "traces" / "cases.json").read_text()) if SHARED_PNP.is_dir() else []


def both_logs(
    tmp_path: Path,
    plan: Any,
    factory: Any,
    steps: int = 80,
    conditions: Any = None,
    strict: bool = False,
    process: bool = False,
    sinks: tuple[Any, ...] = (),
    meta: dict[str, Any] | None = None,
) -> tuple[list[str], list[str], Runner]:
    """One run with the hub's JSONL log and a trace log side by side: their lines."""
    hub_log, trace_log = tmp_path / "hub.jsonl", tmp_path / "trace.jsonl"
    runner = Runner(
        plan, factory, VirtualClock(dt=0.1), [JsonlLog(hub_log), TraceLog(trace_log, process=process), *sinks],
        conditions=conditions, strict=strict, meta=meta,
    )
    runner.run(max_steps=steps)
    runner.monitors.close()
    return hub_log.read_text().splitlines(), trace_log.read_text().splitlines(), runner


def test_a_start_that_replaces_a_running_action(tmp_path: Path) -> None:
    hub, trace, _ = both_logs(tmp_path, restarted_plan(), scripted_factory({"a": 6, "b": 2}, 1), steps=30)
    assert trace == hub and sum('"action_ended"' in line and '"ended"' in line for line in hub) == 1


def action_names(plan: Any) -> list[str]:
    return sorted({p.action for p in plan.places if p.action and p.action not in plan.subplans})


@pytest.mark.parametrize("path", LOCAL_PLANS, ids=[str(p.relative_to(FIXTURES)) for p in LOCAL_PLANS])
def test_the_trace_log_writes_the_hub_logs_lines(tmp_path: Path, path: Path) -> None:
    plan = load_plan(path)
    hub, trace, _ = both_logs(tmp_path, plan, scripted_factory({}, 2))
    assert hub == trace and any('"action_started"' in line for line in hub)
    for name in action_names(plan)[:3]:  # an action that fails: failure transitions, unhandled failures
        hub, trace, _ = both_logs(tmp_path, plan, scripted_factory({}, 2, failures={name: 1}))
        assert hub == trace


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_the_trace_log_on_the_pnp_corpus(tmp_path: Path, case: dict, shared_pnp: Path) -> None:
    """Sub-plans, interrupts, sensing, forks, strict mode: the corpus's plans and conditions."""
    plan = load_plan(shared_pnp / case["plan"])
    windows = {atom: [parse_window(w)] for atom, w in case["conditions"].items()}
    for strict in (False, True):
        hub, trace, _ = both_logs(
            tmp_path, plan, scripted_factory(case["durations"], 2), case["steps"] + 5, WindowConditions(windows), strict
        )
        assert hub == trace and hub[-1].startswith('{"event":"run_ended"')


class Talk(Action):
    """Succeeds after a second (or after `seconds`)."""

    params = {"seconds": 1.0}

    def on_step(self) -> None:
        if self.elapsed >= self.args.seconds:
            self.succeed()


def test_in_a_writer_process_with_engagement_and_a_stop(tmp_path: Path) -> None:
    """Bound actions with parameters, the engagement monitor's events in their place, a run
    stopped at its step limit, formatted by the writer process."""
    plan = load_plan(FIXTURES / "run" / "tour.pnml")
    samples = [EngagementSample(k / 10, (k % 7) / 7) for k in range(200)]
    monitor = EngagementMonitor(ScriptedSource(samples))
    bindings = load_bindings(FIXTURES / "run" / "tour_bindings.yaml")
    hub, trace, runner = both_logs(tmp_path, plan, bindings, steps=40, process=True, sinks=(monitor,))
    assert hub == trace
    kinds = [json.loads(line)["event"] for line in trace]
    assert "action_engagement" in kinds and kinds[-1] == "run_ended"
    assert json.loads(trace[-1])["outcome"] == "step-limit"


def test_what_a_pickle_cannot_carry_is_written_as_its_json(tmp_path: Path) -> None:
    plan = load_plan(FIXTURES / "run" / "one_action.pnml")
    meta = {"operator": threading.Lock(), "shift": 2}  # a lock does not pickle
    hub, trace, _ = both_logs(tmp_path, plan, scripted_factory({}, 2), process=True, meta=meta)
    assert hub == trace and '"shift":2' in trace[0]


def test_a_writer_that_dies_leaves_the_log_to_this_process(tmp_path: Path, caplog: Any) -> None:
    plan = load_plan(FIXTURES / "run" / "tour.pnml")
    bindings = load_bindings(FIXTURES / "run" / "tour_bindings.yaml")
    path = tmp_path / "trace.jsonl"
    log = TraceLog(path)
    runner = Runner(plan, bindings, VirtualClock(dt=0.1), [log])
    log._writer._proc.kill()  # type: ignore[attr-defined]
    log._writer._proc.wait()  # type: ignore[attr-defined]
    with caplog.at_level(logging.WARNING, logger="pnpy.monitors"):
        runner.run(max_steps=200)
        runner.monitors.close()
    assert "goes on in this process" in caplog.text
    events = read_jsonl(path)
    assert events[-1]["event"] == "run_ended" and any(e["event"] == "action_ended" for e in events)


def test_step_done_lines_are_refused() -> None:
    with pytest.raises(ValueError, match="step_done"):
        TraceLog("never.jsonl", exclude=())
    assert not Path("never.jsonl").exists()


def test_action_parameters_travel_in_a_pickle() -> None:
    args = Args({"exhibit": 3, "words": ("a", "b")})
    again = pickle.loads(pickle.dumps(args))
    assert dict(again) == {"exhibit": 3, "words": ("a", "b")} and again.exhibit == 3


def test_the_writer_process_says_nothing_on_a_good_run(tmp_path: Path) -> None:
    """A run in a process of its own: its log complete, nothing on standard error (the writer
    inherits it)."""
    import subprocess
    import sys

    from tests.helpers import ROOT

    log = tmp_path / "run.jsonl"
    program = (
        "from pnpy.core.clock import VirtualClock\n"
        "from pnpy.core.executable import scripted_factory\n"
        "from pnpy.formats.loader import load_plan\n"
        "from pnpy.runtime.monitors import TraceLog\n"
        "from pnpy.runtime.runner import Runner\n"
        f"r = Runner(load_plan({str(FIXTURES / 'run' / 'tour.pnml')!r}), scripted_factory({{}}, 2), VirtualClock(dt=0.1),"
        f" [TraceLog({str(log)!r})])\n"
        "r.run(max_steps=200)\n"
        "r.monitors.close()\n"
    )
    done = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 0 and done.stderr == ""
    assert read_jsonl(log)[-1]["event"] == "run_ended"


def test_a_writer_that_dies_mid_run_leaves_a_log_that_goes_on_right(tmp_path: Path, caplog: Any) -> None:
    """Killed after it was told part of the run: what it had not written is lost (a warning
    says so), and from then on the lines are the hub's again (the marking taken as it is)."""
    import time

    from pnpy.runtime.monitors.events import StepDone
    from pnpy.runtime.monitors.sink import SinkBase

    plan = load_plan(FIXTURES / "run" / "tour.pnml")
    bindings = load_bindings(FIXTURES / "run" / "tour_bindings.yaml")
    hub_path, path = tmp_path / "hub.jsonl", tmp_path / "trace.jsonl"
    log = TraceLog(path)

    class KillAt(SinkBase):
        wants = frozenset({StepDone})

        def on_event(self, ev: object) -> None:
            if isinstance(ev, StepDone) and ev.step == 30:
                log.flush()
                deadline = time.monotonic() + 10
                while path.stat().st_size == 0 and time.monotonic() < deadline:
                    time.sleep(0.01)
                log._writer._proc.kill()  # type: ignore[attr-defined]
                log._writer._proc.wait()  # type: ignore[attr-defined]

    runner = Runner(plan, bindings, VirtualClock(dt=0.1), [JsonlLog(hub_path), log, KillAt()])
    with caplog.at_level(logging.WARNING, logger="pnpy.monitors"):
        runner.run(max_steps=400)
        runner.monitors.close()
    assert "had not written yet are missing" in caplog.text
    hub, trace = read_jsonl(hub_path), read_jsonl(path)
    assert trace[-1] == hub[-1] and trace[-1]["event"] == "run_ended"
    later = [e for e in hub if e["event"] == "marking_changed" and e["step"] > 30]
    assert later and [e for e in trace if e["event"] == "marking_changed" and e["step"] > 30] == later
