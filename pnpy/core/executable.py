"""What the executor needs from the thing running in an action place.

The executor drives executables through PNP's calls (start, step, end, interrupt, resume,
fail) and reads two internal conditions from them (`finished`, `failed`). Richer action
classes (with parameters, timeouts and a lifecycle state machine) adapt to this protocol.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable


@runtime_checkable
class Executable(Protocol):
    """An action instance, bound to one action place."""

    name: str

    def start(self) -> None: ...

    def step(self) -> None: ...

    def end(self) -> None: ...

    def interrupt(self) -> None: ...

    def resume(self) -> None: ...

    def fail(self) -> None: ...

    @property
    def finished(self) -> bool: ...

    @property
    def failed(self) -> bool: ...


ExecutableFactory = Callable[[str, int], Executable]
"""Makes the executable for (action name, action place index)."""


class ScriptedExecutable:
    """A fake action that finishes after a fixed number of steps (the dry-run model), or
    fails after them when `fails` (reason `scripted`)."""

    def __init__(self, name: str, duration: int = 2, fails: bool = False) -> None:
        self.name = name
        self.duration = duration
        self.fails = fails
        self.reason = "scripted" if fails else None
        self.steps = 0
        self._done = False

    def start(self) -> None:
        self.steps = 0
        self._done = False

    def step(self) -> None:
        if not self._done:
            self.steps += 1

    def end(self) -> None:
        self._done = True

    def interrupt(self) -> None:
        self._done = True

    def resume(self) -> None:
        self._done = False

    def fail(self) -> None:
        self._done = True

    @property
    def finished(self) -> bool:
        return not self.fails and self.steps >= self.duration

    @property
    def failed(self) -> bool:
        return self.fails and self.steps >= self.duration


def scripted_factory(
    durations: dict[str, int], default: int = 2, failures: dict[str, int] | None = None
) -> ExecutableFactory:
    """A factory of ScriptedExecutables with per-name durations; a name in `failures` fails
    after that many steps instead of finishing."""
    failing = failures or {}

    def make(name: str, place: int) -> Executable:
        if name in failing:
            return ScriptedExecutable(name, failing[name], fails=True)
        return ScriptedExecutable(name, durations.get(name, default))

    return make
