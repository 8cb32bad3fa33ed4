#!/usr/bin/env python3
"""Executor cost per step against py_trees' cost per tick, and the cost of watching a run.

Run `python benchmarks/bench_executor.py` (`--quick` for a smoke run). The model is a sequence
of 100 no-op actions built with `PlanBuilder` (a ring, so it runs as long as measured): each
step one action finishes and the next starts, as PNP's semantics say (an action started in
step k is stepped in k+1 and, being a no-op, finishes there; its `X.end` fires in that step).

Printed, side by side (best of N short runs, taking turns, in process CPU time so that other
load on the machine disturbs less; ratios, never asserts -- timings depend on the machine):

1. pnpy `Executor.step()` with the core's scripted executables, and with real bound actions
   (`pnpy.runtime.actions`: lifecycle state machine, timeout check, knowledge base, monitor hub and run
   loop on a virtual clock);
2. py_trees on the equivalent 100-behaviour memory `Sequence`: (a) one behaviour per tick
   (each is RUNNING for one tick, then SUCCESS: the same cadence as the plan), and (b) the whole
   sequence in one tick (100 `Success` behaviours), per tick and per behaviour;
3. the overhead of the JSONL event log (as `pnpy run --log` writes it: `TraceLog`, from the
   executor's step trace, formatted in a writer process whose CPU time is not counted: it is
   not the robot's loop) and of the engagement monitor (one sample per step, from the step
   trace: read in batches, the source being prompt, and read each step, as for a source not
   known to be prompt) on the bound-action run (goal: under 30%), beside the same two made from the hub's
   events (`JsonlLog`, `EngagementMonitor(from_trace=False)`), and of the live web viewer: its sink attached, its
   server running and one client (another process) reading its stream (goal: under 10%; the
   server's thread is in this process, so its CPU time is counted too; needs aiohttp). The viewer
   polls at 10 Hz, so its runs are long (20 times the steps, each run spanning many polls, fewer
   repeats) and compared with bare runs of the same length, taking turns with them; and the
   floor under every monitor: an observer that reads each event the executor makes and does
   nothing with it;
4. a table of every mode's cost per step, its ratio to py_trees' one-behaviour tick (goal: at
   most 1) and, for the runs with monitors, their overhead.
"""

from __future__ import annotations

import argparse
import gc
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pnpy.core.clock import VirtualClock  # noqa: E402
from pnpy.core.diagnostics import Location  # noqa: E402
from pnpy.core.executable import scripted_factory  # noqa: E402
from pnpy.core.executor import ActionEvent, Executor, PlanEnded, StepStarted, TransitionFired  # noqa: E402
from pnpy.core.plan import Plan, PlanBuilder  # noqa: E402
from pnpy.engagement.base import EngagementSample, ScriptedSource  # noqa: E402
from pnpy.runtime.actions import Action, Bindings  # noqa: E402
from pnpy.runtime.monitors import EngagementMonitor, JsonlLog  # noqa: E402
from pnpy.runtime.monitors.tracelog import TraceLog  # noqa: E402
from pnpy.runtime.runner import Runner  # noqa: E402

N_ACTIONS = 100


def sequence_plan(n: int = N_ACTIONS) -> Plan:
    """init -> a0 -> a1 -> ... -> a(n-1) -> a0 ...: n no-op actions in a ring."""
    b = PlanBuilder(f"seq{n}", "<bench>")
    loc = Location("<bench>")
    b.add_place("init", "init", 1, loc)
    for i in range(n):
        b.add_place(f"p{i}", f"a{i}.exec", 0, loc)
    b.add_transition("t_init", "a0.start", loc)
    b.add_arc("init", "t_init", 1, loc)
    b.add_arc("t_init", "p0", 1, loc)
    for i in range(n):
        j = (i + 1) % n
        b.add_transition(f"t{i}", f"a{i}.end a{j}.start", loc)
        b.add_arc(f"p{i}", f"t{i}", 1, loc)
        b.add_arc(f"t{i}", f"p{j}", 1, loc)
    return b.build()


class NoOp(Action):
    """Finishes at its first step."""

    def on_step(self) -> None:
        self.succeed()


class Hold(Action):
    """Runs until the plan ends it (a long action: the usual step, where nothing fires)."""

    timeout = float("inf")


def hold_plan() -> Plan:
    """init -> hold.start -> hold.exec -> hold.end -> goal, with hold never finishing."""
    b = PlanBuilder("hold", "<bench>")
    loc = Location("<bench>")
    b.add_place("init", "init", 1, loc)
    b.add_place("h", "hold.exec", 0, loc)
    b.add_place("ok", "goal", 0, loc)
    b.add_transition("t1", "hold.start", loc)
    b.add_transition("t2", "hold.end", loc)
    for src, dst in (("init", "t1"), ("t1", "h"), ("h", "t2"), ("t2", "ok")):
        b.add_arc(src, dst, 1, loc)
    return b.build()


# -- pnpy ---------------------------------------------------------------------------------------


def core_step(plan: Plan, steps: int, duration: int = 1) -> float:
    """Seconds per `Executor.step()` with the core's scripted executables."""
    ex = Executor(plan, scripted_factory({}, default=duration))
    t0 = time.process_time()
    for _ in range(steps):
        ex.step()
    return (time.process_time() - t0) / steps


class RawObserver:
    """Reads every event the executor makes and does nothing with it: what any monitor pays
    before it does anything (the floor under the monitors' overhead)."""

    wants = frozenset({ActionEvent, PlanEnded, StepStarted, TransitionFired})

    def on_event(self, event: object) -> None:
        pass


def bound_step(
    plan: Plan, steps: int, sinks: Callable[[], list[Any]] = list, impl: type = NoOp, raw: bool = False
) -> float:
    """Seconds per step of the full run loop with bound `Action`s, plus the given sinks (``raw``:
    and a `RawObserver` on the executor instead)."""
    made = sinks()
    runner = Runner(plan, Bindings.of({"*": impl}), VirtualClock(dt=0.1), made, executor_observers=[RawObserver()] if raw else ())
    t0 = time.process_time()
    result = runner.run(max_steps=steps)
    elapsed = time.process_time() - t0
    runner.monitors.close()
    if result.steps != steps:
        raise RuntimeError(f"run ended early: {result}")
    return elapsed / steps


# -- py_trees -------------------------------------------------------------------------------------


def py_trees_one_per_tick(steps: int) -> float:
    """Seconds per tick of a memory Sequence whose children each run for one tick."""
    import py_trees
    from py_trees.common import Status

    class OneTick(py_trees.behaviour.Behaviour):
        def initialise(self) -> None:
            self.ticked = False

        def update(self) -> Status:
            if self.ticked:
                return Status.SUCCESS
            self.ticked = True
            return Status.RUNNING

    root = py_trees.composites.Sequence(name="seq", memory=True, children=[OneTick(name=f"b{i}") for i in range(N_ACTIONS)])
    root.setup_with_descendants()
    t0 = time.process_time()
    for _ in range(steps):
        root.tick_once()
    return (time.process_time() - t0) / steps


def py_trees_whole_sequence(ticks: int) -> float:
    """Seconds per tick of a memory Sequence of 100 `Success` behaviours (all run each tick)."""
    import py_trees

    root = py_trees.composites.Sequence(
        name="seq", memory=True, children=[py_trees.behaviours.Success(name=f"b{i}") for i in range(N_ACTIONS)]
    )
    root.setup_with_descendants()
    t0 = time.process_time()
    for _ in range(ticks):
        root.tick_once()
    return (time.process_time() - t0) / ticks


def best_of(repeat: int, fn: Callable[[], float]) -> float:
    return min(fn() for _ in range(repeat))


# -- main ----------------------------------------------------------------------------------------


def interleaved(repeat: int, cases: dict[str, Callable[[], float]]) -> dict[str, float]:
    """Best of ``repeat`` for every case, the cases taking turns (machine drift hits all alike),
    each run starting from a collected heap (what one case left for the collector does not
    land on the next one's time)."""
    best = {name: float("inf") for name in cases}
    for _ in range(repeat):
        for name, fn in cases.items():
            gc.collect()
            best[name] = min(best[name], fn())
    return best


class LiveView:
    """The viewer's server with one stream reader in another process, fed a new sink per run."""

    READER = (
        "import sys, urllib.request\n"
        "r = urllib.request.urlopen(sys.argv[1])\n"
        "while r.read1(65536): pass\n"
    )

    def __init__(self) -> None:
        import subprocess

        from pnpy.viewer.drawing import plan_info
        from pnpy.viewer.live import LiveFeed, LiveSink
        from pnpy.viewer.server import ViewerServer

        self.sink_class = LiveSink
        self.unseen_steps = 0
        self.feed = LiveFeed(LiveSink())
        self.server = ViewerServer(self.feed, plan_info(None), None, port=0).start()
        self.reader = subprocess.Popen([sys.executable, "-c", self.READER, self.server.url + "api/stream"])
        deadline = time.monotonic() + 30
        while self.server.clients == 0 and time.monotonic() < deadline:
            time.sleep(0.01)

    def sinks(self) -> list[Any]:
        self.unseen_steps += self.feed.unseen_steps
        sink = self.sink_class()
        self.feed.watch(sink)
        return [sink]

    def close(self) -> tuple[int, int, int]:
        """Stop; (frames sent, frames dropped, steps whose events the feed did not name)."""
        self.unseen_steps += self.feed.unseen_steps
        sent, dropped = self.server.frames_sent, self.server.frames_dropped
        self.server.stop()
        self.reader.terminate()
        self.reader.wait(10)
        return sent, dropped, self.unseen_steps


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps and repeats (a smoke run)")
    ap.add_argument("--no-py-trees", action="store_true", help="skip py_trees")
    args = ap.parse_args(argv)
    steps = 2_000 if args.quick else 5_000
    repeat = 3 if args.quick else 25
    seq, hold = sequence_plan(), hold_plan()
    us = 1e6

    with tempfile.TemporaryDirectory() as tmp:
        log_path = Path(tmp) / "bench.jsonl"
        samples = [EngagementSample(k * 0.1, 0.5) for k in range(steps + 2)]

        def log() -> list[Any]:  # what `pnpy run --log` writes: from the step trace, in a writer process
            return [TraceLog(log_path)]

        def hub_log() -> list[Any]:
            return [JsonlLog(Path(tmp) / "hub.jsonl")]

        def engagement() -> list[Any]:  # from the step trace (the default), in batches: the source is prompt
            return [EngagementMonitor(ScriptedSource(samples))]

        def step_engagement() -> list[Any]:  # from the step trace, each step (as for a source not known to be prompt)
            return [EngagementMonitor(ScriptedSource(samples), batches=False)]

        def hub_engagement() -> list[Any]:
            return [EngagementMonitor(ScriptedSource(samples), from_trace=False)]

        def both() -> list[Any]:
            return log() + engagement()

        cases: dict[str, Callable[[], float]] = {
            "core": lambda: core_step(seq, steps),
            "bound": lambda: bound_step(seq, steps),
            "bound+log": lambda: bound_step(seq, steps, log),
            "bound+eng": lambda: bound_step(seq, steps, engagement),
            "bound+both": lambda: bound_step(seq, steps, both),
            "bound+step eng": lambda: bound_step(seq, steps, step_engagement),
            "bound+raw": lambda: bound_step(seq, steps, raw=True),
            "bound+hub log": lambda: bound_step(seq, steps, hub_log),
            "bound+hub eng": lambda: bound_step(seq, steps, hub_engagement),
            "hold core": lambda: core_step(hold, steps, duration=10**9),
            "hold": lambda: bound_step(hold, steps, impl=Hold),
            "hold+log": lambda: bound_step(hold, steps, log, Hold),
            "hold+eng": lambda: bound_step(hold, steps, engagement, Hold),
            "hold+both": lambda: bound_step(hold, steps, both, Hold),
            "hold+step eng": lambda: bound_step(hold, steps, step_engagement, Hold),
            "hold+raw": lambda: bound_step(hold, steps, impl=Hold, raw=True),
            "hold+hub log": lambda: bound_step(hold, steps, hub_log, Hold),
            "hold+hub eng": lambda: bound_step(hold, steps, hub_engagement, Hold),
        }
        view_cases: dict[str, Callable[[], float]] = {}
        try:
            import aiohttp  # noqa: F401  (only: is it installed?)
        except ImportError:
            print("aiohttp is not installed (pip install -e '.[view]'): the viewer's overhead is not measured")
            view = None
        else:
            view = LiveView()
            long = 20 * steps
            view_cases = {
                "bound": lambda: bound_step(seq, long),
                "bound+view": lambda: bound_step(seq, long, view.sinks),  # type: ignore[union-attr]
                "hold": lambda: bound_step(hold, long, impl=Hold),
                "hold+view": lambda: bound_step(hold, long, view.sinks, Hold),  # type: ignore[union-attr]
            }
        if not args.no_py_trees:
            try:
                import py_trees  # noqa: F401  (only: is it installed?)
            except ImportError:
                print("py_trees is not installed (pip install -e '.[bench]'): skipped")
            else:
                cases["py_trees one"] = lambda: py_trees_one_per_tick(steps)
                cases["py_trees whole"] = lambda: py_trees_whole_sequence(max(200, steps // 50))
        r = interleaved(repeat, cases)
        rv = interleaved(1 if args.quick else 9, view_cases) if view_cases else {}
        view_counts = view.close() if view is not None else None
        lines_seq = _lines_per_step(lambda: bound_step(seq, steps, log), log_path, steps)

    print(f"\nA sequence of {N_ACTIONS} no-op actions, one action per step ({steps:,} steps, best of {repeat})")
    print(f"{'pnpy Executor.step, scripted executables':56} {r['core'] * us:>9.2f} us/step")
    print(f"{'pnpy run loop with bound Actions (lifecycle, KB, hub)':56} {r['bound'] * us:>9.2f} us/step")
    if "py_trees one" in r:
        one, whole = r["py_trees one"], r["py_trees whole"]
        print(f"{'py_trees Sequence(100), one behaviour per tick':56} {one * us:>9.2f} us/tick")
        print(f"{'py_trees Sequence(100 Success), whole sequence per tick':56} {whole * us:>9.2f} us/tick"
              f"  ({whole / N_ACTIONS * us:.2f} us/behaviour)")
        print(f"{'ratio: py_trees one-per-tick / pnpy core step':56} {one / r['core']:>9.2f}x")
        print(f"{'ratio: py_trees per behaviour / pnpy core step':56} {whole / N_ACTIONS / r['core']:>9.2f}x")
        print(f"{'ratio: py_trees one-per-tick / pnpy bound-action step':56} {one / r['bound']:>9.2f}x")
    print("\nSteady step: one long action running, nothing fires (most steps of a tour)")
    print(f"{'pnpy Executor.step, scripted executable':56} {r['hold core'] * us:>9.2f} us/step")
    print(f"{'pnpy run loop with a bound Action':56} {r['hold'] * us:>9.2f} us/step")

    print("\nMonitor overhead on the run loop with bound Actions (goal < 30%)")
    for title, base in ((f"worst case: an action ends and one starts every step ({lines_seq:.1f} log lines/step)", "bound"),
                        ("steady: one action running, nothing fires (0 log lines/step)", "hold")):
        print(title)
        for label, key in (("JSONL event log (pnpy run --log: TraceLog)", "+log"),
                           ("engagement monitor, 1 sample/step (prompt source: batches)", "+eng"),
                           ("engagement monitor, read each step (batches=False)", "+step eng"),
                           ("both (the monitor then publishes: each step)", "+both"),
                           ("  for reference: the log from the hub's events (JsonlLog)", "+hub log"),
                           ("  for reference: engagement from the hub's events", "+hub eng"),
                           ("floor: a do-nothing observer of the executor's events", "+raw")):
            value = r[base + key]
            print(f"  {label:54} {value * us:>9.2f} us/step  {100 * (value / r[base] - 1):+6.1f}%")
        if base + "+view" in rv:
            value, bare = rv[base + "+view"], rv[base]
            print(f"  {'live viewer: sink, server, 1 client (goal < 10%)':54} {value * us:>9.2f} us/step"
                  f"  {100 * (value / bare - 1):+6.1f}%  (bare: {bare * us:.2f} us/step, {20 * steps:,} steps)")
    if view_counts is not None:
        sent, dropped, unseen = view_counts
        print(f"  the viewer's client got {sent:,} frames ({dropped:,} dropped for it); the page did not list the"
              f" events of {unseen:,} steps, too many to read (the marking is read from the executor)")

    if "py_trees one" in r:
        one = r["py_trees one"]
        print(f"\nEvery mode per step against py_trees' one-behaviour tick ({one * us:.2f} us; goal: pnpy/py_trees <= 1)")
        print(f"  {'mode':20} {'us/step':>9} {'pnpy/py_trees':>14} {'monitor overhead':>17}")
        modes = ("core", "bound", "bound+log", "bound+eng", "bound+step eng", "bound+both", "bound+raw",
                 "hold core", "hold", "hold+log", "hold+eng", "hold+step eng", "hold+both", "hold+raw")
        for key in modes:
            base = "bound" if key.startswith("bound+") else "hold" if key.startswith("hold+") else None
            extra = f"{100 * (r[key] / r[base] - 1):+16.1f}%" if base else f"{'':>17}"
            print(f"  {key:20} {r[key] * us:>9.2f} {r[key] / one:>13.2f}x {extra}")
        for key in ("bound+view", "hold+view"):
            if key in rv:
                base = key.split("+")[0]
                print(f"  {key:20} {rv[key] * us:>9.2f} {rv[key] / one:>13.2f}x {100 * (rv[key] / rv[base] - 1):+16.1f}%"
                      f"  (against {base} runs of {20 * steps:,} steps)")
    return 0


def _lines_per_step(run: Callable[[], float], path: Path, steps: int) -> float:
    run()
    with open(path) as f:
        return sum(1 for _ in f) / steps


if __name__ == "__main__":
    sys.exit(main())
