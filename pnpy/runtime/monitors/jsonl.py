"""The JSONL event log: one JSON object per event, one event per line.

```
{"event":"run_started","t":0.0,"plan":"tour","source":"plans/tour.pnml","policy":"static","marking":{"init":1},"meta":{}}
{"event":"action_started","t":0.0,"step":1,"plan":"tour","action":"goto_A","place":"p2","params":{"target":"A"},"subplan":false}
{"event":"marking_changed","t":0.0,"step":1,"plan":"tour","changes":{"init":0,"p2":1},"fired":["t1"],"chosen_by":{}}
{"event":"action_ended","t":2.0,"step":21,"plan":"tour","action":"goto_A","place":"p2","status":"finished","reason":null,"duration":2.0,"subplan":false}
{"event":"run_ended","t":4.0,"step":41,"plan":"tour","result":"goal","outcome":"goal"}
```

The marking is logged as changes (``marking_changed``: the transitions a step fired, and the
new counts of the places that changed), never as snapshots; ``step_done`` and
``transition_taken`` (the same firings, one line each) are left out unless asked for. Lines
are buffered (256 at a time) and flushed at the end of a run and on close, so logging costs
little; ``flush_every=N`` writes and flushes every N lines, for a log tailed live.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable
from json.encoder import encode_basestring
from pathlib import Path
from typing import Any, TextIO

from pnpy.runtime.monitors.events import HUB_EVENTS, RunEnded, RunEvent, StepDone, TransitionTaken, event_name, to_dict
from pnpy.runtime.monitors.sink import SinkBase

__all__ = ["JsonlLog", "RawJson", "encode_event", "json_value", "read_jsonl"]


class RawJson(str):
    """JSON text that `encode_event` writes as it is (an action's parameters, encoded once
    where the live objects are: `pnpy.runtime.monitors.trace`)."""

    __slots__ = ()


class JsonlLog(SinkBase):
    """Writes every event to a JSONL file (or open text stream)."""

    def __init__(
        self,
        target: str | Path | TextIO,
        exclude: Iterable[type] = (StepDone, TransitionTaken),
        flush_every: int = 0,
    ) -> None:
        if isinstance(target, (str, Path)):
            path = Path(target)
            if path.parent and not path.parent.exists():
                path.parent.mkdir(parents=True, exist_ok=True)
            self._stream: TextIO = open(path, "w", encoding="utf-8")
            self._owned = True
        else:
            self._stream = target
            self._owned = False
        self.exclude = tuple(exclude)
        self.wants = frozenset(t for t in HUB_EVENTS if not issubclass(t, self.exclude))
        self.flush_every = flush_every
        self.lines = 0
        self._wanted: dict[type, bool] = {}
        self._buffer: list[str] = []
        self._batch = flush_every if flush_every > 0 else 256

    def on_event(self, ev: object) -> None:
        kind = type(ev)
        wanted = self._wanted.get(kind)
        if wanted is None:
            wanted = self._wanted[kind] = isinstance(ev, RunEvent) and not isinstance(ev, self.exclude)
        if not wanted:
            return
        buf = self._buffer
        buf.append(encode_event(ev))  # type: ignore[arg-type]
        self.lines += 1
        if kind is RunEnded or len(buf) >= self._batch:
            self.flush()

    def flush(self) -> None:
        """Write the buffered lines and flush the stream."""
        if self._buffer:
            self._stream.write("".join(self._buffer))
            self._buffer.clear()
        self._stream.flush()

    def close(self) -> None:
        if self._stream.closed:
            return
        self.flush()
        if self._owned:
            self._stream.close()


_ENCODE = json.JSONEncoder(separators=(",", ":"), default=lambda o: _fallback(o), allow_nan=False).encode
_ENCODERS: dict[type, Callable[[Any], str]] = {}


def encode_event(ev: RunEvent) -> str:
    """One event as one JSON line (with its newline), ``event`` first.

    Same result as ``json.dumps(to_dict(ev))``, several times as fast: each event class gets
    its own encoder, made once, that writes the scalars most fields are (strings, None, ints,
    finite floats) inline and hands anything else (dicts, lists, enums, bools) to `_value`. A
    non-finite float (which JSON cannot hold) is written as null.
    """
    encoder = _ENCODERS.get(type(ev))
    if encoder is None:
        encoder = _ENCODERS[type(ev)] = _make_encoder(ev)
    return encoder(ev)


def _make_encoder(ev: RunEvent) -> Callable[[Any], str]:
    names = tuple(to_dict(ev))[1:]
    env: dict[str, Any] = {"_s": encode_basestring, "_v": _value, "_ir": int.__repr__, "_fr": float.__repr__}
    head = '{"event":"' + event_name(ev) + '"'
    parts = []
    for i, name in enumerate(names):
        if not name.isidentifier():
            raise ValueError(f"event field {name!r} is not an identifier")
        env[f"_k{i}"] = ',"' + name + '":'
        v = f"ev.{name}"
        parts.append(
            f"_k{i}, (_s(v{i}) if (t{i} := type(v{i} := {v})) is str else 'null' if v{i} is None"
            f" else _ir(v{i}) if t{i} is int else _fr(v{i}) if t{i} is float and v{i} - v{i} == 0.0 else _v(v{i})),"
        )
    env["_head"] = head
    src = "def encode(ev):\n    return ''.join((_head, " + " ".join(parts) + " '}\\n'))\n"
    namespace: dict[str, Any] = {}
    exec(src, env, namespace)  # noqa: S102 - built from the event class's own field names
    return namespace["encode"]  # type: ignore[no-any-return]


def _value(v: Any) -> str:
    """JSON text of one value (see `encode_event`)."""
    tv = type(v)
    if tv is RawJson:
        return str.__str__(v)
    if tv is str or isinstance(v, str):  # a StrEnum member (a status, a kind): its string
        return encode_basestring(v)
    if v is None:
        return "null"
    if tv is bool:
        return "true" if v else "false"
    if tv is int:
        return int.__repr__(v)
    if tv is float:
        return float.__repr__(v) if math.isfinite(v) else "null"
    if tv is dict:
        if not v:
            return "{}"
        items = []  # ints (marking counts) and strings inline; one pass, no key check apart
        for k, x in v.items():
            if type(k) is not str:
                break
            tx = type(x)
            items.append(
                encode_basestring(k) + ":" + (int.__repr__(x) if tx is int else encode_basestring(x) if tx is str else _value(x))
            )
        else:
            return "{" + ",".join(items) + "}"
    elif tv is tuple or tv is list:
        return "[" + ",".join([encode_basestring(x) if type(x) is str else _value(x) for x in v]) + "]"
    try:
        return _ENCODE(v)
    except ValueError:  # NaN/inf inside something exotic
        return encode_basestring(repr(v))


json_value = _value
"""JSON text of one value, as the log writes it (dicts of strings and numbers inline)."""


def _fallback(obj: Any) -> Any:
    if isinstance(obj, (set, frozenset, tuple)):
        return list(obj)
    return repr(obj)


def read_jsonl(path: str | Path) -> list[dict[str, Any]]:
    """The events of a JSONL log, in order (for tests and reports)."""
    with open(path, encoding="utf-8") as f:
        return [json.loads(line) for line in f if line.strip()]
