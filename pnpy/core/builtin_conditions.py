"""Built-in time conditions about running actions, on the run's clock.

Two atom forms, both plain guard atoms (``docs/guards.md``):

* ``timeout_<action>_<sec>`` (PNP's form): true when ``<action>`` is running and has been for
  at least ``sec`` seconds. ``timeout_goto_A_30``; ``sec`` may have decimals (``timeout_say_2.5``).
* ``<action>.elapsed>SEC`` and ``<action>.elapsed<SEC``: true when ``<action>`` is running and
  has been for more (less) than ``SEC`` seconds. Reads well in a guard:
  ``[goto_A.elapsed>30] goto_A.interrupt``. (``=`` is not an atom character, hence no ``>=``.)

``<action>`` is an executable's full name (``goto_A``) or, when no running executable has that
name, its action part (``goto`` matches ``goto_A`` and ``goto_B``). With several instances
running, the one running longest counts. An action that is not running makes both forms false.
"Running" counts from the latest ``start`` or ``resume``, as the executor's calls say: the
`ActionClock` learns them from the executor's ``ActionEvent``s.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

from pnpy.core.executor import ActionEvent
from pnpy.core.states import EventKind

__all__ = ["ActionClock", "Builtin", "parse_builtin"]

_TIMEOUT = re.compile(r"^timeout_(.+)_(\d+(?:\.\d+)?)$")
_ELAPSED = re.compile(r"^(.+)\.elapsed([<>])(\d+(?:\.\d+)?)$")


@dataclass(frozen=True)
class Builtin:
    """A parsed built-in atom: compare ``action``'s running time with ``seconds``."""

    action: str
    op: str  # ">=" (timeout_), ">" or "<" (elapsed)
    seconds: float

    def holds(self, elapsed: float | None) -> bool:
        if elapsed is None:
            return False
        if self.op == ">=":
            return elapsed >= self.seconds
        if self.op == ">":
            return elapsed > self.seconds
        return elapsed < self.seconds


def parse_builtin(atom: str) -> Builtin | None:
    """The built-in an atom names, or None for an ordinary atom."""
    m = _TIMEOUT.match(atom)
    if m:
        return Builtin(m.group(1), ">=", float(m.group(2)))
    m = _ELAPSED.match(atom)
    if m:
        return Builtin(m.group(1), m.group(2), float(m.group(3)))
    return None


_RUNS = frozenset({EventKind.START, EventKind.RESUME})
_STOPS = frozenset({EventKind.END, EventKind.INTERRUPT, EventKind.FAIL})


def _action_part(name: str) -> str:
    return name.rpartition("#")[2].split("_", 1)[0]


class ActionClock:
    """When each running action (re)started, learnt from the executor's action events."""

    def __init__(self, now: Callable[[], float]) -> None:
        self._now = now
        self._running: dict[tuple[str, int], tuple[str, float]] = {}

    def on_event(self, event: object) -> None:
        """Track ``start``/``resume`` (running from now) and ``end``/``interrupt``/``fail``
        (no longer running) from the executor's `ActionEvent`s; other events are ignored."""
        if not isinstance(event, ActionEvent):
            return
        kind = event.kind
        if kind in _RUNS:
            self._running[(event.plan, event.place)] = (event.action, self._now())
        elif kind in _STOPS:
            self._running.pop((event.plan, event.place), None)

    def clear(self) -> None:
        self._running.clear()

    def note_running(self, plan: str, place: int, action: str, since: float) -> None:
        """Record an action found running (not from an event): since ``since``, unless already known."""
        self._running.setdefault((plan, place), (action, since))

    def keep_only(self, places: set[tuple[str, int]]) -> None:
        """Forget the actions not at one of ``places`` (found no longer running)."""
        for key in [k for k in self._running if k not in places]:
            del self._running[key]

    def elapsed(self, action: str, now: float) -> float | None:
        """Seconds the longest-running instance of ``action`` has run, or None if none runs."""
        best: float | None = None
        for name, since in self._running.values():
            if name == action:
                best = since if best is None else min(best, since)
        if best is None:
            for name, since in self._running.values():
                if _action_part(name) == action:
                    best = since if best is None else min(best, since)
        return None if best is None else now - best

    def running(self) -> list[str]:
        return [name for name, _ in self._running.values()]
