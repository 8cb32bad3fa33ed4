"""Condition sources: where the knowledge base asks about atoms it does not know itself.

A source has ``value(atom) -> True | False | None`` (None: unknown, ask the next source).

* `DictSource` -- a mapping (a test, a fixed world);
* `PushSource` -- a thread-safe mailbox: producers (a ROS topic callback) ``push(atom, value)``
  from any thread, the executor reads the latest value;
* `CallableSource` -- any function ``atom -> bool | None``, called in a worker thread with a time
  budget, so a function that blocks or raises makes the atom unknown instead of stopping the plan.

`guard_source` wraps anything else the same way as `CallableSource`, except sources marked
``nonblocking = True`` (the first two), which are only protected against exceptions.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable, Mapping
from typing import Any, Protocol

__all__ = ["CallableSource", "DictSource", "PushSource", "Source", "guard_source"]

log = logging.getLogger("pnpy.knowledge")


class Source(Protocol):
    """Anything that may know an atom's value."""

    def value(self, atom: str) -> bool | None: ...


class DictSource:
    """Atoms from a mapping; atoms not in it are unknown."""

    nonblocking = True

    def __init__(self, values: Mapping[str, bool | None] | None = None) -> None:
        self.values: dict[str, bool | None] = dict(values or {})

    def value(self, atom: str) -> bool | None:
        return self.values.get(atom)


class PushSource:
    """Latest pushed value per atom, safe to push from any thread."""

    nonblocking = True

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._values: dict[str, bool | None] = {}

    def push(self, atom: str, value: bool | None) -> None:
        """Set the atom's latest value (None: unknown again)."""
        with self._lock:
            self._values[atom] = value

    def value(self, atom: str) -> bool | None:
        with self._lock:
            return self._values.get(atom)


class _Call:
    __slots__ = ("atom", "done", "result")

    def __init__(self, atom: str) -> None:
        self.atom = atom
        self.done = threading.Event()
        self.result: bool | None = None


class CallableSource:
    """Calls ``fn(atom)`` in a daemon worker thread, waiting at most ``timeout`` real seconds.

    A call that raises or returns something other than True/False/None gives None (logged);
    one that does not return in time gives None, and while it is still stuck every further
    atom is unknown at once (no pile-up of waiting threads). The time budget is real time, not
    the run's clock: it is about a source that hangs, not about the plan's time.
    """

    def __init__(self, fn: Callable[[str], Any], timeout: float = 0.05, name: str | None = None) -> None:
        self.fn = fn
        self.timeout = timeout
        self.name = name or getattr(fn, "__qualname__", repr(fn))
        self._requests: queue.SimpleQueue[_Call] = queue.SimpleQueue()
        self._busy: _Call | None = None
        self._warned: set[str] = set()
        self._thread = threading.Thread(target=self._worker, name=f"pnpy-condition-{self.name}", daemon=True)
        self._thread.start()

    def value(self, atom: str) -> bool | None:
        if self._busy is not None:
            if not self._busy.done.is_set():
                return None
            self._busy = None
        call = _Call(atom)
        self._requests.put(call)
        if not call.done.wait(self.timeout):
            self._busy = call
            self._warn("blocked", f"condition source {self.name} did not answer {atom!r} within {self.timeout}s: unknown")
            return None
        return call.result

    def _worker(self) -> None:
        while True:
            call = self._requests.get()
            try:
                result = self.fn(call.atom)
                if result is not None and not isinstance(result, bool):
                    self._warn("type:" + call.atom, f"condition source {self.name} gave {result!r} for {call.atom!r}: unknown")
                    result = None
                call.result = result
            except Exception:
                self._warn("raise:" + call.atom, f"condition source {self.name} raised on {call.atom!r}: unknown", True)
                call.result = None
            call.done.set()

    def _warn(self, key: str, message: str, exc_info: bool = False) -> None:
        if key not in self._warned:  # once per problem, not once per step
            self._warned.add(key)
            log.warning(message, exc_info=exc_info)


class _Protected:
    """A non-blocking source whose exceptions become unknown."""

    nonblocking = True

    def __init__(self, source: Source) -> None:
        self.source = source
        self._warned: set[str] = set()

    def value(self, atom: str) -> bool | None:
        try:
            result = self.source.value(atom)
        except Exception:
            if atom not in self._warned:
                self._warned.add(atom)
                log.warning("condition source %r raised on %r: unknown", self.source, atom, exc_info=True)
            return None
        return result if result is None or isinstance(result, bool) else None


def guard_source(source: Any, timeout: float = 0.05) -> Source:
    """Make ``source`` (an object with ``value``, a mapping, or a function) safe to ask."""
    if isinstance(source, (_Protected, CallableSource)):
        return source
    if isinstance(source, Mapping):
        return _Protected(DictSource(source))
    if getattr(source, "nonblocking", False):
        return _Protected(source)
    if hasattr(source, "value"):
        return CallableSource(source.value, timeout, name=type(source).__name__)
    if callable(source):
        return CallableSource(source, timeout)
    raise TypeError(f"not a condition source: {source!r} (needs value(atom), or be a mapping or a function)")
