"""PNPgen's net patterns (an action, a timed action), written once for any `NetSink`.

Text plans build into a mutable draft, rule weaving builds straight into a `PlanBuilder`;
both use these functions so a recovery action looks exactly like a plan action. Nodes are
created in PNPgen's order: document order is the order conflicts are resolved in, and keeping
it makes woven and generated nets behave step for step alike.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from pnpy.core.diagnostics import Location
from pnpy.core.plan import PlanBuilder


class NetSink(Protocol):
    """Where net parts go: fresh places and transitions (ids returned), and arcs."""

    def place(self, label: str | None, location: Location, prefix: str = "X") -> str:
        """A new place; label None = a fresh plain name `<prefix><n>`."""
        ...

    def transition(self, label: str, location: Location) -> str: ...

    def arc(self, source: str, target: str, location: Location, weight: int = 1) -> None: ...


@dataclass(frozen=True)
class ActionParts:
    """An action added to a net: its exec place and the place its end leads to."""

    exec_place: str
    end_place: str
    timer_place: str | None = None
    """The `wait_N.exec` place of a timed action."""


def wait_name(seconds: int) -> str:
    """The timer executable of a timed action (`wait_30`), as PNPgen names it."""
    return f"wait_{seconds}"


def add_action(sink: NetSink, name: str, before: str, location: Location, out: str | None = None) -> ActionParts:
    """before -> name.start -> name.exec -> name.end -> out (a fresh place unless given)."""
    start = sink.transition(f"{name}.start", location)
    run = sink.place(f"{name}.exec", location)
    end = sink.transition(f"{name}.end", location)
    after = out if out is not None else sink.place(None, location)
    sink.arc(before, start, location)
    sink.arc(start, run, location)
    sink.arc(run, end, location)
    sink.arc(end, after, location)
    return ActionParts(run, after)


def add_timed_action(
    sink: NetSink, name: str, seconds: int, before: str, location: Location, out: str | None = None
) -> ActionParts:
    """`name|seconds`: name in parallel with wait_<seconds>; whichever ends first interrupts
    the other, and both paths lead to one place.

        before -> [] -+-> X -> name.start -> name.exec -> name.end -> Xa --+
                      |                         |                          |
                      |                  name.interrupt [] <- Xw           +-> wait.interrupt [] -+
                      +-> X -> wait.start -> wait.exec -> wait.end -> Xw                         |
                                                |                                                 v
                                                +--------------------> wait.interrupt [] ------> out

    (`name.interrupt []` takes name.exec and Xw; `wait.interrupt []` takes wait.exec and Xa.)
    Two ends in the same step leave Xa and Xw marked and nothing enabled: PNPgen's structure,
    kept so that generated and pnpy nets agree (see docs/execution-rules.md).
    """
    fork = sink.transition("[]", location)
    sink.arc(before, fork, location)
    main_in = sink.place(None, location)
    sink.arc(fork, main_in, location)
    main = add_action(sink, name, main_in, location)
    wait_in = sink.place(None, location)
    sink.arc(fork, wait_in, location)
    timer = wait_name(seconds)
    wait = add_action(sink, timer, wait_in, location)
    stop_wait = sink.transition(f"{timer}.interrupt []", location)
    sink.arc(wait.exec_place, stop_wait, location)
    sink.arc(main.end_place, stop_wait, location)
    stop_main = sink.transition(f"{name}.interrupt []", location)
    sink.arc(main.exec_place, stop_main, location)
    sink.arc(wait.end_place, stop_main, location)
    after = out if out is not None else sink.place(None, location)
    sink.arc(stop_wait, after, location)
    sink.arc(stop_main, after, location)
    return ActionParts(main.exec_place, after, wait.exec_place)


class BuilderSink:
    """A `NetSink` writing into a PlanBuilder with fresh ids (`<tag><n>`), remembering the
    places it made."""

    def __init__(self, builder: PlanBuilder, tag: str = "r") -> None:
        self.builder = builder
        self.tag = tag
        self.made_places: list[str] = []
        self._taken = set(builder.net.place_ids) | set(builder.net.transition_ids)
        self._labels = {label for _, label, *_ in builder._places}
        self._n = len(self._taken)

    def _fresh(self, prefix: str, taken: set[str]) -> str:
        while True:
            self._n += 1
            name = f"{prefix}{self._n}"
            if name not in taken:
                return name

    def place(self, label: str | None, location: Location, prefix: str = "X", outcome: str | None = None) -> str:
        """A new place with a fresh id (and a fresh `<prefix>_<n>` label when None)."""
        pid = self._fresh(f"{self.tag}p", self._taken)
        self._taken.add(pid)
        if label is None:
            label = self._fresh(f"{prefix}_", self._labels | self._taken)
        self._labels.add(label)
        self.builder.add_place(pid, label, 0, location, outcome=outcome)
        self.made_places.append(pid)
        return pid

    def transition(self, label: str, location: Location) -> str:
        tid = self._fresh(f"{self.tag}t", self._taken)
        self._taken.add(tid)
        self.builder.add_transition(tid, label, location)
        return tid

    def arc(self, source: str, target: str, location: Location, weight: int = 1) -> None:
        self.builder.add_arc(source, target, weight, location)
