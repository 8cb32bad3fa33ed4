"""The JSONL event log written from the executor's step trace, formatted in another process.

``TraceLog(path)`` writes the lines `JsonlLog` writes (pnpy.runtime.monitors.jsonl: the same
events, fields and order), at a fraction of its cost to the run loop: it reads the executor's
step trace (`Executor.trace`: plain facts, no call per fact) instead of the hub's events and
sends it, pickled a batch at a time, to a writer process that replays it into the events and
their JSON lines (`pnpy.runtime.monitors.trace.TraceTranslator`), so naming, event objects and
formatting leave the robot's loop. `pnpy run --log` writes its log this way.

Differences from `JsonlLog`: every event of a step carries the clock time at the step's end (on
a virtual clock, the time the hub gives too); lines reach the file a batch at a time and at the
run's end (use `JsonlLog(..., flush_every=1)` for a log tailed live); ``step_done`` lines cannot
be asked for. ``process=False`` formats in the run's process (the same lines, at about the
hub's cost). If the writer process dies, the log goes on in the run's process (a warning says
so), from the run as it was when the writer was last sent a batch: the lines it had been sent
and not written yet are missing, and an action running then reports its duration from then.
Something a pickle cannot carry (an action parameter, a value in a run's meta) is written as its
JSON text, made in the run's process.

The writer is ``python -m pnpy.runtime.monitors.tracewriter [--taken]``: batches on standard
input (an 8-byte length, then the pickle), lines on standard output.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import pickle
import struct
import subprocess
import sys
import time
from collections.abc import Iterable
from pathlib import Path
from typing import IO, Any, BinaryIO

from pnpy.core.executor import SubPlanExecutable, running_executors
from pnpy.runtime.monitors.events import (
    ActionEnded,
    ActionError,
    ActionInterrupted,
    ActionResumed,
    ActionStarted,
    MarkingChanged,
    RunEnded,
    RunEvent,
    RunStarted,
    StepDone,
    TransitionTaken,
)
from pnpy.runtime.monitors.jsonl import RawJson, encode_event, json_value
from pnpy.runtime.monitors.sink import SinkBase
from pnpy.runtime.monitors.trace import TraceTranslator, plan_order, plan_shapes

__all__ = ["TraceLog"]

log = logging.getLogger("pnpy.monitors")

TRACED: frozenset[type] = frozenset(
    {ActionStarted, ActionEnded, ActionInterrupted, ActionResumed, ActionError, MarkingChanged, TransitionTaken, StepDone}
)
"""The hub's events a trace log makes from the trace itself (it ignores the hub's copies)."""

HEAD = struct.Struct("<Q")
"""A batch's length, before the batch."""
BATCH_ITEMS = 8192
"""Trace entries sent to the writer at a time (and at each run's end)."""
SEND_SECONDS = 1.0
"""And at least this often (wall-clock seconds) while a run goes on: a log of a slow run keeps up."""


class TraceLog(SinkBase):
    """Writes a run's events as JSONL from the step trace (see the module docstring)."""

    reads_trace = True
    wants = frozenset({RunStarted, RunEnded})

    def __init__(
        self, target: str | Path, exclude: Iterable[type] = (StepDone, TransitionTaken), process: bool = True
    ) -> None:
        self.exclude = tuple(exclude)
        if not any(issubclass(StepDone, e) for e in self.exclude):
            raise ValueError("a trace log cannot write step_done lines (JsonlLog can)")
        path = Path(target)
        if path.parent and not path.parent.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._file: IO[str] = open(path, "w", encoding="utf-8")
        self._taken = not any(issubclass(TransitionTaken, e) for e in self.exclude)
        self._hub: Any = None
        self._batch: list[object] = []
        self._context: list[object] = []
        """The last run's shapes and start: what a writer started afresh must know."""
        self._writer = self._start_writer(process)
        self._sent_at = time.monotonic()
        self._told: tuple[float, list[tuple[str, int, list[int], list[tuple[int, str, bool]]]]] | None = None
        """The run as it was when the writer was last sent a batch of it (None: nothing yet)."""
        self._closed = False

    def _start_writer(self, process: bool) -> _Writer:
        if process:
            try:
                return _ProcessWriter(self._file, self._taken)
            except OSError as exc:  # no interpreter to start: format here
                log.warning("the trace log's writer process did not start (%s); %s is written in this process", exc, self.path)
        return _InlineWriter(self._file, self._taken)

    def bind(self, hub: Any) -> None:
        self._hub = hub

    def on_event(self, ev: object) -> None:
        kind = type(ev)
        if kind in TRACED or not isinstance(ev, RunEvent) or isinstance(ev, self.exclude) or self._closed:
            return
        if kind is RunStarted:
            executor = self._hub.executor if self._hub is not None else None
            if executor is None:
                return
            self._context = [plan_shapes(executor.plan), ev]
            self._batch.extend(self._context)
            self._told = None
            return
        trace = self._hub.trace if kind is not RunEnded and self._hub is not None else None
        if trace is not None:
            trace.append(ev)  # in its place among the step's facts
            return
        self._batch.append(ev)
        if kind is RunEnded:
            self._send()

    def on_trace(self, entries: list[object]) -> None:
        if self._closed:
            return
        self._batch.extend(entries)
        if len(self._batch) >= BATCH_ITEMS or time.monotonic() - self._sent_at >= SEND_SECONDS:
            self._send()

    def flush(self) -> None:
        """Send what the run did so far to the writer."""
        if self._hub is not None:
            self._hub.hand_trace()
        self._send()

    def _send(self) -> None:
        batch, self._batch = self._batch, []
        self._sent_at = time.monotonic()
        if not batch:
            return
        try:
            self._writer.write(batch)
        except OSError as exc:  # the writer process is gone: go on in this process
            writer = _InlineWriter(self._file, self._taken)
            writer.prime(self._context)
            self._writer = writer
            if self._told is None:  # it had been told nothing of this run: nothing is lost
                log.warning("the trace log's writer for %s stopped (%s); the log goes on in this process", self.path, exc)
            else:  # from the run as it was when the last batch went: what the writer had not written is lost
                log.warning(
                    "the trace log's writer for %s stopped (%s); lines it had not written yet are missing;"
                    " the log goes on in this process", self.path, exc,
                )
                writer.resync(*self._told)
            writer.write(batch)
            return
        if isinstance(self._writer, _ProcessWriter):
            self._told = self._state_now()

    def _state_now(self) -> tuple[float, list[tuple[str, int, list[int], list[tuple[int, str, bool]]]]] | None:
        """The run's executors as they are now (their markings and running actions), for a
        writer started afresh to go on from (`TraceTranslator.resync`)."""
        root = self._hub.executor if self._hub is not None else None
        if root is None:
            return None
        index = {id(p): i for i, p in enumerate(plan_order(root.plan))}
        plans = []
        for ex in running_executors(root):
            if id(ex.plan) in index:
                running = [(place, str(inst.name), isinstance(inst, SubPlanExecutable)) for place, inst in ex.running.items()]
                plans.append((ex.path, index[id(ex.plan)], list(ex.marking), running))
        return float(self._hub.clock.now()), plans

    def close(self) -> None:
        if self._closed:
            return
        self._send()
        self._closed = True
        self._writer.close()
        self._file.close()


class _Writer:
    def write(self, batch: list[object]) -> None:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError


class _InlineWriter(_Writer):
    """Formats in this process."""

    def __init__(self, out: IO[str], taken: bool) -> None:
        self._out = out
        self._translator = TraceTranslator(taken)

    def prime(self, items: list[object]) -> None:
        """Learn the shapes and the run's start without writing them again."""
        for _ in self._translator.feed(items):
            pass

    def write(self, batch: list[object]) -> None:
        self._out.write(lines(self._translator.feed(batch)))
        self._out.flush()

    def resync(self, now: float, plans: list[tuple[str, int, list[int], list[tuple[int, str, bool]]]]) -> None:
        """Go on from the executors as they were (`TraceTranslator.resync`)."""
        self._translator.resync(now, plans)

    def close(self) -> None:
        self._out.write(lines(self._translator.end()))
        self._out.flush()


class _ProcessWriter(_Writer):
    """Formats in a writer process (``python -m pnpy.runtime.monitors.tracewriter``)."""

    def __init__(self, out: IO[str], taken: bool) -> None:
        out.flush()
        args = [sys.executable, "-m", "pnpy.runtime.monitors.tracewriter"] + (["--taken"] if taken else [])
        env = dict(os.environ)  # the writer imports the same pnpy as this process
        home = str(Path(__file__).resolve().parents[3])
        env["PYTHONPATH"] = os.pathsep.join(p for p in (home, env.get("PYTHONPATH", "")) if p)
        self._proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=out, env=env)
        self._pipe: BinaryIO = self._proc.stdin  # type: ignore[assignment]

    def write(self, batch: list[object]) -> None:
        try:
            data = pickle.dumps(batch, pickle.HIGHEST_PROTOCOL)
        except Exception:  # something a pickle cannot carry: as its JSON text
            data = pickle.dumps([_picklable(e) for e in batch], pickle.HIGHEST_PROTOCOL)
        try:
            self._pipe.write(HEAD.pack(len(data)))
            self._pipe.write(data)
            self._pipe.flush()
        except (BrokenPipeError, ValueError) as exc:
            raise OSError(str(exc)) from exc

    def close(self) -> None:
        try:
            self._pipe.close()
        except OSError:
            pass
        try:
            self._proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            log.warning("the trace log's writer did not finish in 30 s; it was stopped")


def _picklable(item: object) -> object:
    """``item``, or what stands for it when a pickle cannot carry it: an event with each value
    that would not pickle as its JSON text (the same line), parameters as their JSON text."""
    if _pickles(item):
        return item
    if isinstance(item, RunEvent):
        changes: dict[str, Any] = {}
        for f in dataclasses.fields(item):
            value = getattr(item, f.name)
            if not _pickles(value):
                if type(value) is dict:
                    value = {k: v if _pickles(v) else RawJson(json_value(v)) for k, v in value.items()}
                changes[f.name] = value if _pickles(value) else RawJson(json_value(value))
        return dataclasses.replace(item, **changes)
    try:
        return RawJson(json_value(dict(item)))  # type: ignore[call-overload]  # an action's parameters
    except Exception:
        return RawJson(json_value(repr(item)))


def _pickles(value: object) -> bool:
    try:
        pickle.dumps(value, pickle.HIGHEST_PROTOCOL)
        return True
    except Exception:
        return False


def lines(events: Iterable[object]) -> str:
    """The JSON lines of ``events``, as one text."""
    return "".join([encode_event(e) for e in events])  # type: ignore[arg-type]
