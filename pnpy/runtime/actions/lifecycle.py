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

The table is written once, for the ``transitions`` library (`MACHINE`, which checks it and can
draw it); `MOVES` is compiled from it at import: (state, event) -> next state. A trigger is one
lookup in that dict, not a run of the machine (the executor makes several per step, and a run of
the machine costs microseconds). The machine has no callbacks or conditions, so the two agree
by construction; tests check that they do for every pair.
"""

from __future__ import annotations

from transitions import Machine, MachineError

from pnpy.core.states import ActionState

__all__ = [
    "ActionState",
    "IDLE",
    "RUNNING",
    "INTERRUPTED",
    "FINISHED",
    "FAILED",
    "ENDED",
    "TERMINAL",
    "Lifecycle",
    "MACHINE",
    "MOVES",
]

IDLE, RUNNING, INTERRUPTED = ActionState.IDLE, ActionState.RUNNING, ActionState.INTERRUPTED
FINISHED, FAILED, ENDED = ActionState.FINISHED, ActionState.FAILED, ActionState.ENDED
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

def _plain(value: object) -> object:
    """The machine's states as plain strings (``transitions`` would name enum states by name)."""
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value.value if isinstance(value, ActionState) else value


MACHINE = Machine(
    model=None,
    states=[s.value for s in STATES],
    transitions=[{k: _plain(v) for k, v in t.items()} for t in _TRANSITIONS],
    initial=IDLE.value,
    auto_transitions=False,
)
"""The one lifecycle machine; `Lifecycle` instances are its models."""

_EVENTS = MACHINE.events


def _compile() -> dict[tuple[str, str], ActionState]:
    moves: dict[tuple[str, str], ActionState] = {}
    for name, event in _EVENTS.items():
        for source, found in event.transitions.items():
            if not found:
                continue
            first = found[0]
            if any(t.before or t.after or t.conditions or t.prepare for t in found):
                raise RuntimeError(f"lifecycle: {source} --{name}--> has callbacks; MOVES cannot stand in for it")
            moves[(source, name)] = ActionState(first.dest if first.dest is not None else source)
    return moves


MOVES: dict[tuple[str, str], ActionState] = _compile()
"""(state, event) -> next state, compiled from `MACHINE` (internal moves: the same state)."""


class Lifecycle:
    """State and outcome of one action instance; moves only through `MACHINE`'s triggers."""

    __slots__ = ("state", "reason", "error")

    def __init__(self) -> None:
        self.state: ActionState = IDLE
        self.reason: str | None = None
        """Why the action failed (``timeout``, ``exception``, ``plan``, or the action's own words)."""
        self.error: BaseException | None = None
        """The exception behind an ``exception`` failure."""

    def trigger(self, event: str) -> ActionState:
        """Fire ``event`` (start, succeed, fail, interrupt, resume, end); returns the new state.

        A move the table does not have raises `transitions.MachineError`, as the machine would."""
        dest = MOVES.get((self.state, event))
        if dest is None:
            if event not in _EVENTS:
                raise KeyError(event)
            raise MachineError(f"Can't trigger event {event} from state {self.state}!")
        self.state = dest
        return dest

    def may(self, event: str) -> bool:
        """Whether ``event`` is accepted in the current state (possibly as a no-op)."""
        return (self.state, event) in MOVES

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
