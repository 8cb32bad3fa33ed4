"""What the executor needs from the thing running in an action place.

The executor drives executables through PNP's calls (start, step, end, interrupt, resume,
fail) and reads two internal conditions from them (`finished`, `failed`). Richer action
classes (with parameters, timeouts and a lifecycle state machine) adapt to this protocol.

Every hook the executor and the monitor hub call is declared in `Executable` and has a no-op
default in `ExecutableBase`: derive from it and write only what the executable needs. The
optional ones are ``mark_failed`` (the executor caught an exception from the executable),
``reason`` (why it failed), ``exit_status()`` (how it left its place, for monitors) and
``params`` (its parameters, for monitors). A factory may derive from `ExecutableFactoryBase`,
whose ``for_subplan`` the executor calls to make the factory of a sub-plan.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from pnpy.core.states import ActionState

if TYPE_CHECKING:
    from pnpy.core.plan import Plan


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

    @property
    def reason(self) -> str | None:
        """Why it failed, when it says (None otherwise)."""
        ...

    def mark_failed(self, reason: str, exc: BaseException | None = None) -> None:
        """The executor caught ``exc`` from this executable: fail with ``reason``."""
        ...

    def exit_status(self) -> tuple[str, str | None]:
        """(status, reason) as it leaves its place: finished | failed | ended, and why."""
        ...

    @property
    def params(self) -> Mapping[str, Any]:
        """Its parameters, as monitors report them."""
        ...


class _NoParams(Mapping[str, Any]):
    """The parameters of an executable that has none: empty, read-only, and pickled as the one
    instance (the executor's step trace carries parameters to other processes)."""

    __slots__ = ()

    def __getitem__(self, key: str) -> Any:
        raise KeyError(key)

    def __iter__(self) -> Iterator[str]:
        return iter(())

    def __len__(self) -> int:
        return 0

    def __repr__(self) -> str:
        return "{}"

    def __reduce__(self) -> str:
        return "NO_PARAMS"


NO_PARAMS: Mapping[str, Any] = _NoParams()
"""The parameters of an executable that has none."""


class ExecutableBase:
    """No-op defaults for every hook of `Executable`: an executable that does nothing, never
    finishes and never fails. Subclasses override what they need.

    ``finished`` and ``failed`` are read-only here, as in `Executable`: a subclass overrides them
    with a property, or with a class attribute (``finished = False``) that its instances may then
    set."""

    name: str = "?"
    reason: str | None = None
    params: Mapping[str, Any] = NO_PARAMS

    @property
    def finished(self) -> bool:
        return False

    @property
    def failed(self) -> bool:
        return False

    def start(self) -> None:
        pass

    def step(self) -> None:
        pass

    def end(self) -> None:
        pass

    def interrupt(self) -> None:
        pass

    def resume(self) -> None:
        pass

    def fail(self) -> None:
        pass

    def mark_failed(self, reason: str, exc: BaseException | None = None) -> None:
        """Nothing to record by default (the executor reports the exception as an `error` event)."""

    def exit_status(self) -> tuple[str, str | None]:
        """From ``finished``/``failed``; ``ended`` when neither (no reason: monitors of plain
        executables never said why; `BoundAction` and sub-plans say)."""
        if self.finished:
            return ActionState.FINISHED, None
        if self.failed:
            return ActionState.FAILED, None
        return ActionState.ENDED, None


def exit_status_of(ex: Any) -> tuple[str, str | None]:
    """(status, reason) of any executable as it leaves its place: `ExecutableBase.exit_status`,
    or, for a plain object that only has ``finished``/``failed``, read from those."""
    if isinstance(ex, ExecutableBase):
        return ex.exit_status()
    try:
        if ex.finished:
            return ActionState.FINISHED, None
        if ex.failed:
            return ActionState.FAILED, None
    except Exception:
        pass
    return ActionState.ENDED, None


ExecutableFactory = Callable[[str, int], Executable]
"""Makes the executable for (action name, action place index)."""


@runtime_checkable
class SubplanFactory(Protocol):
    """A factory that makes its own factory for a sub-plan's action places."""

    def __call__(self, name: str, place: int) -> Executable: ...

    def for_subplan(self, name: str, plan: Plan) -> ExecutableFactory: ...


class ExecutableFactoryBase:
    """A factory class: ``__call__(name, place)``, and ``for_subplan`` (default: itself)."""

    def __call__(self, name: str, place: int) -> Executable:
        raise NotImplementedError

    def for_subplan(self, name: str, plan: Plan) -> ExecutableFactory:
        """The factory for sub-plan ``name``'s places; the same factory by default."""
        return self


def subplan_factory(factory: ExecutableFactory, name: str, plan: Plan) -> ExecutableFactory:
    """``factory.for_subplan(name, plan)`` where the factory declares it, else ``factory``."""
    if isinstance(factory, ExecutableFactoryBase) or isinstance(factory, SubplanFactory):
        return factory.for_subplan(name, plan)
    return factory


class ScriptedExecutable(ExecutableBase):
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
    return ScriptedFactory(durations, default, failures)


class ScriptedFactory(ExecutableFactoryBase):
    """See `scripted_factory`."""

    def __init__(self, durations: dict[str, int], default: int = 2, failures: dict[str, int] | None = None) -> None:
        self.durations = durations
        self.default = default
        self.failures = failures or {}

    def __call__(self, name: str, place: int) -> Executable:
        if name in self.failures:
            return ScriptedExecutable(name, self.failures[name], fails=True)
        return ScriptedExecutable(name, self.durations.get(name, self.default))
