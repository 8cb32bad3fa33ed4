"""The lifecycle of one action instance, as an explicit state machine (``transitions``).

```
            start            succeed
   idle ───────────▶ running ─────────▶ finished
     │             ▲   │   │ fail
     │       resume│   │   └──────────▶ failed   (reason: timeout, exception, plan, ...)
     │             │   │interrupt
     │             │   ▼                          end (from running or interrupted)
     │          interrupted ─────────────────────▶ ended   (cut short by the plan)
     └── fail ──▶ failed                          (could not even start)
```

``finished``, ``failed`` and ``ended`` are terminal. Calls that make no sense in a state are
explicit no-ops in the machine (``end`` on a finished action, ``interrupt`` on a failed one),
because the executor makes them as a matter of course (it ends whatever is still running when a
plan stops). Any other move raises `transitions.MachineError`: a bug in the caller.

One `Machine` is shared by every instance: each `Lifecycle` is a plain model with a ``state``
attribute, and triggers run through the shared machine's events, so making an instance is cheap.
"""

from __future__ import annotations

from transitions import Machine

__all__ = ["IDLE", "RUNNING", "INTERRUPTED", "FINISHED", "FAILED", "ENDED", "TERMINAL", "Lifecycle", "MACHINE"]

IDLE, RUNNING, INTERRUPTED, FINISHED, FAILED, ENDED = "idle", "running", "interrupted", "finished", "failed", "ended"
STATES = (IDLE, RUNNING, INTERRUPTED, FINISHED, FAILED, ENDED)
TERMINAL = frozenset({FINISHED, FAILED, ENDED})

_TRANSITIONS: list[dict[str, object]] = [
    {"trigger": "start", "source": IDLE, "dest": RUNNING},
    {"trigger": "succeed", "source": RUNNING, "dest": FINISHED},
    {"trigger": "fail", "source": [IDLE, RUNNING, INTERRUPTED], "dest": FAILED},
    {"trigger": "interrupt", "source": RUNNING, "dest": INTERRUPTED},
    {"trigger": "resume", "source": INTERRUPTED, "dest": RUNNING},
    {"trigger": "end", "source": [RUNNING, INTERRUPTED], "dest": ENDED},
    # The executor's routine calls on an action that is already done: accepted, nothing changes.
    {"trigger": "end", "source": [FINISHED, FAILED, ENDED], "dest": None},
    {"trigger": "fail", "source": [FINISHED, FAILED, ENDED], "dest": None},
    {"trigger": "interrupt", "source": [IDLE, INTERRUPTED, FINISHED, FAILED, ENDED], "dest": None},
    {"trigger": "resume", "source": [RUNNING, FINISHED, FAILED, ENDED], "dest": None},
    {"trigger": "succeed", "source": [FINISHED, FAILED, ENDED], "dest": None},
]

MACHINE = Machine(
    model=None,
    states=list(STATES),
    transitions=_TRANSITIONS,
    initial=IDLE,
    auto_transitions=False,
)
"""The one lifecycle machine; `Lifecycle` instances are its models."""

_EVENTS = MACHINE.events

_NO_OPS: frozenset[tuple[str, str]] = frozenset(
    (source, name)
    for name, event in _EVENTS.items()
    for source, moves in event.transitions.items()
    if moves and all(t.dest is None and not t.before and not t.after and not t.conditions for t in moves)
)
"""(state, event) pairs the machine declares as internal transitions without callbacks: they
cannot change anything, so `Lifecycle.trigger` answers them without running the machine (the
executor makes such calls on every action it ends, and a trigger costs microseconds)."""


class Lifecycle:
    """State and outcome of one action instance; moves only through `MACHINE`'s triggers."""

    __slots__ = ("state", "reason", "error")

    def __init__(self) -> None:
        self.state: str = IDLE
        self.reason: str | None = None
        """Why the action failed (``timeout``, ``exception``, ``plan``, or the action's own words)."""
        self.error: BaseException | None = None
        """The exception behind an ``exception`` failure."""

    def trigger(self, event: str) -> str:
        """Fire ``event`` (start, succeed, fail, interrupt, resume, end); returns the new state."""
        if (self.state, event) not in _NO_OPS:
            _EVENTS[event].trigger(self)
        return self.state

    def may(self, event: str) -> bool:
        """Whether ``event`` is accepted in the current state (possibly as a no-op)."""
        return bool(_EVENTS[event].transitions.get(self.state))

    def fail(self, reason: str, error: BaseException | None = None) -> bool:
        """Fail with ``reason`` if not already terminal; returns whether it did."""
        if self.state in TERMINAL:
            return False
        self.reason = reason
        self.error = error
        self.trigger("fail")
        return True

    @property
    def terminal(self) -> bool:
        return self.state in TERMINAL

    def __repr__(self) -> str:
        extra = f", reason={self.reason!r}" if self.reason else ""
        return f"Lifecycle({self.state}{extra})"
