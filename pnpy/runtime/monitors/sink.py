"""What the monitor hub calls on a sink, declared: `Sink`, with no-op defaults in `SinkBase`.

A sink is anything with ``on_event(event)``. The hub also calls, where a sink has them,
``bind(hub)`` once when the sink is added (a sink that publishes events of its own keeps the
hub), ``close()`` when the run's monitors are closed, and reads ``wants``: the hub-made event
types the sink reads (None: all of them). The hub makes no event that no sink wants, so a sink
that says what it reads makes watching a run cheaper. A sink with ``reads_trace`` true gets the
executor's step trace too (`Executor.trace`): ``on_trace(entries)``, in bulk, with the hub's
``(step, clock time)`` after each step that did something, every few thousand entries (at the
end of every step while a sink's ``trace_every_step`` is true), at the run's end and on close
(`pnpy.runtime.monitors.trace`).
Deriving from `SinkBase` declares all of them; a plain object with ``on_event`` alone still
works (it receives every event).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from pnpy.runtime.monitors.hub import Monitors

__all__ = ["Sink", "SinkBase"]


class Sink(Protocol):
    """A monitor sink (see the module docstring)."""

    @property
    def wants(self) -> frozenset[type] | None:
        """Read only: a class attribute, an instance attribute or a property does."""
        ...

    @property
    def reads_trace(self) -> bool:
        """Read only: whether the sink reads the step trace (`on_trace`)."""
        ...

    @property
    def trace_every_step(self) -> bool:
        """Read only: whether it needs the trace at the end of every step, even one that did
        nothing (the engagement monitor: a record is complete when its step ends)."""
        ...

    def on_event(self, event: Any) -> None: ...

    def on_trace(self, entries: list[object]) -> None: ...

    def bind(self, hub: Monitors) -> None: ...

    def close(self) -> None: ...


class SinkBase:
    """No-op defaults for `Sink`: reads every event, needs no hub, holds nothing to close."""

    wants: frozenset[type] | None = None
    reads_trace: bool = False
    trace_every_step: bool = False

    def on_event(self, event: Any) -> None:
        pass

    def on_trace(self, entries: list[object]) -> None:
        pass

    def bind(self, hub: Monitors) -> None:
        pass

    def close(self) -> None:
        pass
