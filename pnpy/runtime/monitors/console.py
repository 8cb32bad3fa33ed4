"""A readable live console: one line per thing that happened, and a status line kept up to date.

Permanent lines: the run's start, every action start and end (with why it ended and how long it
took), interruptions, errors, engagement per action, the result. On a terminal a last line shows
the current step, the clock and what is running, rewritten in place (at most ``refresh`` times a
second of real time, so a fast virtual-clock run is not slowed down by the terminal).
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from pnpy.runtime.monitors.events import (
    ActionEnded,
    ActionEngagement,
    ActionError,
    ActionInterrupted,
    ActionResumed,
    ActionStarted,
    RunEnded,
    RunStarted,
    StepDone,
    TransitionTaken,
)
from pnpy.runtime.monitors.sink import SinkBase

__all__ = ["ConsoleMonitor"]


class ConsoleMonitor(SinkBase):
    """Writes the run to ``stream`` (stdout by default) as it happens."""

    def __init__(
        self,
        stream: TextIO | None = None,
        live: bool | None = None,
        transitions: bool = False,
        refresh: float = 10.0,
    ) -> None:
        self.stream = stream or sys.stdout
        isatty = getattr(self.stream, "isatty", None)
        self.live = bool(isatty and isatty()) if live is None else live
        self.transitions = transitions
        self._min_gap = 1.0 / refresh if refresh > 0 else 0.0
        self._t0 = 0.0
        self._status = ""
        self._last_draw = 0.0

    def on_event(self, ev: object) -> None:
        if isinstance(ev, StepDone):
            if self.live:
                self._draw_status(ev)
            return
        line = self._line(ev)
        if line is not None:
            self._print(line)

    def _line(self, ev: object) -> str | None:
        if isinstance(ev, RunStarted):
            self._t0 = ev.t
            return f"run {ev.plan} (policy {ev.policy})"
        if isinstance(ev, ActionStarted):
            args = ", ".join(f"{k}={v!r}" for k, v in ev.params.items())
            return f"{self._at(ev.t)} start {ev.action}" + (f" ({args})" if args else "")
        if isinstance(ev, ActionEnded):
            why = f" ({ev.reason})" if ev.reason else ""
            took = f" after {ev.duration:.2f} s" if ev.duration is not None else ""
            return f"{self._at(ev.t)} end   {ev.action}: {ev.status}{why}{took}"
        if isinstance(ev, ActionInterrupted):
            return f"{self._at(ev.t)} interrupt {ev.action}"
        if isinstance(ev, ActionResumed):
            return f"{self._at(ev.t)} resume {ev.action}"
        if isinstance(ev, ActionError):
            return f"{self._at(ev.t)} error {ev.action}: {ev.reason}"
        if isinstance(ev, ActionEngagement):
            if ev.level is None:
                return f"{self._at(ev.t)} engagement {ev.action}: no samples"
            return f"{self._at(ev.t)} engagement {ev.action}: {ev.mean:.2f} {ev.level} ({ev.count} samples)"
        if isinstance(ev, TransitionTaken) and self.transitions:
            by = f" (chosen by {ev.chosen_by})" if ev.chosen_by else ""
            return f"{self._at(ev.t)} fire {ev.transition} {ev.label}{by}"
        if isinstance(ev, RunEnded):
            extra = f", outcome {ev.outcome}" if ev.outcome and ev.outcome != ev.result else ""
            return f"{self._at(ev.t)} {ev.result} at step {ev.step}{extra}"
        return None

    def _at(self, t: float) -> str:
        return f"[{t - self._t0:8.2f}s]"

    def _print(self, line: str) -> None:
        out = self.stream
        if self._status:
            out.write("\r" + " " * len(self._status) + "\r")
            self._status = ""
        out.write(line + "\n")
        out.flush()

    def _draw_status(self, ev: StepDone) -> None:
        now = time.monotonic()
        if now - self._last_draw < self._min_gap:
            return
        self._last_draw = now
        running = ", ".join(ev.running) or "-"
        text = f"step {ev.step}  {ev.t - self._t0:.1f} s  running: {running}"
        text = text[:119]
        pad = max(0, len(self._status) - len(text))
        self.stream.write("\r" + text + " " * pad)
        self.stream.flush()
        self._status = text

    def close(self) -> None:
        if self._status:
            self.stream.write("\r" + " " * len(self._status) + "\r")
            self.stream.flush()
            self._status = ""
