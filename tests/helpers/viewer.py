"""Runs for the viewer's tests: a two-action plan stepped by hand, and its JSONL log.

`two_actions()` is ``init -> first.exec -> second.exec -> goal``; each action runs for a given
number of steps (`Steps`). `ScriptedRun` holds a `Runner` with the viewer's `LiveSink` (and any
other sinks) on a virtual clock and advances it one step at a time, as the run loop does, so a
test can look at the page between steps.
"""

from __future__ import annotations

from typing import Any

from pnpy.core.clock import VirtualClock
from pnpy.core.diagnostics import Location
from pnpy.core.plan import Plan, PlanBuilder
from pnpy.runtime.actions import Action, Bindings, Param
from pnpy.runtime.runner import Runner

__all__ = ["ScriptedRun", "Steps", "ring", "two_actions"]


class Steps(Action):
    """Finishes after ``n`` steps (``first_3``: 3)."""

    params = {"n": Param(int, default=1, doc="steps to run")}
    positional = ("n",)

    def on_start(self) -> None:
        self.count = 0

    def on_step(self) -> None:
        self.count += 1
        if self.count >= self.args.n:
            self.succeed()


def two_actions(first: str = "first_3", second: str = "second_3") -> Plan:
    """init -> first -> second -> goal (with fail places for their failures)."""
    b = PlanBuilder("two", "<viewer test>")
    loc = Location("<viewer test>")
    b.add_place("init", "init", 1, loc)
    b.add_place("a", f"{first}.exec", 0, loc)
    b.add_place("b", f"{second}.exec", 0, loc)
    b.add_place("ok", "goal", 0, loc)
    b.add_transition("t_a", f"{first}.start", loc)
    b.add_transition("t_b", f"{first}.end {second}.start", loc)
    b.add_transition("t_ok", f"{second}.end", loc)
    for src, dst in (("init", "t_a"), ("t_a", "a"), ("a", "t_b"), ("t_b", "b"), ("b", "t_ok"), ("t_ok", "ok")):
        b.add_arc(src, dst, 1, loc)
    return b.build()


class ScriptedRun:
    """A run advanced by hand (see the module docstring)."""

    def __init__(self, plan: Plan, sinks: list[Any], dt: float = 0.5) -> None:
        self.clock = VirtualClock(dt=dt)
        self.runner = Runner(plan, Bindings.of({"*": Steps}), self.clock, sinks)
        self.started = False

    def step(self, n: int = 1) -> str:
        """``n`` steps of the run loop; the executor's status after them."""
        ex, hub = self.runner.executor, self.runner.monitors
        if not self.started:
            hub.start()
            self.started = True
        for _ in range(n):
            if ex.status != "running":
                break
            ex.step()
            hub.end_step()
            self.clock.tick()
        return str(ex.status)

    def running(self) -> list[str]:
        """The names of the actions running now."""
        return sorted(getattr(inst, "name", "?") for inst in self.runner.executor.running.values())

    def close(self) -> None:
        self.runner.monitors.close()


def ring(n: int = 6) -> Plan:
    """init -> r0 -> r1 -> ... -> r(n-1) -> r0 ...: actions of one step each, in a ring (it never ends)."""
    b = PlanBuilder(f"ring{n}", "<viewer test>")
    loc = Location("<viewer test>")
    b.add_place("init", "init", 1, loc)
    for i in range(n):
        b.add_place(f"p{i}", f"r{i}_1.exec", 0, loc)
    b.add_transition("t_init", "r0_1.start", loc)
    b.add_arc("init", "t_init", 1, loc)
    b.add_arc("t_init", "p0", 1, loc)
    for i in range(n):
        j = (i + 1) % n
        b.add_transition(f"t{i}", f"r{i}_1.end r{j}_1.start", loc)
        b.add_arc(f"p{i}", f"t{i}", 1, loc)
        b.add_arc(f"t{i}", f"p{j}", 1, loc)
    return b.build()
