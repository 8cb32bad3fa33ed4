"""The action API: what an action implementation writes, and what it is given.

An action is a subclass of `Action` with a few hooks (all optional)::

    class Say(Action):
        params = {"text": str, "seconds": Param(float, default=1.0)}
        timeout = 30.0

        def on_start(self) -> None:
            self.log.info("saying %s", self.args.text)

        def on_step(self) -> None:          # synchronous progress, once per plan step
            if self.elapsed >= self.args.seconds:
                self.succeed()

An asynchronous action (a ROS goal) does its work elsewhere and reports from a callback, on
any thread: ``self.succeed()``, ``self.fail("no path")``, ``self.feedback(progress=0.4)``.
Reports are picked up at the action's next step, on the executor's thread, so a plan step
always sees one consistent state. An action whose work blocks subclasses `ThreadedAction` and
writes ``run()``. Raising `ActionFailed` in a hook fails the action with that reason; any other
exception fails it with reason ``exception`` (traceback in the log). Hooks never see the
executor: the adapter in `pnpy.runtime.actions.adapter` turns PNP's calls into this lifecycle.
"""

from __future__ import annotations

import logging
import re
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from pnpy.core.clock import Clock, VirtualClock
from pnpy.runtime.actions.params import Args

__all__ = ["Action", "ActionContext", "ActionFailed", "Outcome", "ThreadedAction", "default_action_name"]


class ActionFailed(Exception):
    """Raise from a hook (or ``run()``) to fail the action with ``reason``, without a traceback."""

    def __init__(self, reason: str = "failed") -> None:
        super().__init__(reason)
        self.reason = reason


@dataclass
class ActionContext:
    """What one action instance is given: who it is, its checked parameters, clock and knowledge."""

    name: str
    """The executable's full name in the plan (``goto_A``, ``robot1#say_hello``)."""
    place: int = -1
    """Index of the action place the instance runs in (one instance per place)."""
    plan: str = ""
    action: str = ""
    """The action part of the name (``goto``), PNP's convention."""
    robot: str | None = None
    args: Args = field(default_factory=Args)
    clock: Clock = field(default_factory=VirtualClock)
    kb: Any = None
    """The run's knowledge base (`pnpy.runtime.knowledge.KnowledgeBase`), so sensing actions can set fluents."""
    log: logging.Logger = field(default_factory=lambda: logging.getLogger("pnpy.actions"))


@dataclass(frozen=True)
class Outcome:
    """A reported outcome waiting to be applied: finished, or failed with a reason."""

    finished: bool
    reason: str | None = None
    error: BaseException | None = None


_FINISHED = Outcome(True)
"""The one "finished" outcome (immutable, so every report of it can share it)."""

_CAMEL = re.compile(r"(?<!^)(?=[A-Z])")


def default_action_name(cls: type) -> str:
    """Registry name of an action class: ``action_name``, else its class name without a
    trailing ``Action``, first letter lower-cased (``GotoAction`` -> ``goto``,
    ``DescribeExhibit`` -> ``describeExhibit``, PNP's camel case)."""
    explicit = getattr(cls, "action_name", None)
    if explicit:
        return str(explicit)
    name = cls.__name__
    if name.endswith("Action") and len(name) > len("Action"):
        name = name[: -len("Action")]
    return name[:1].lower() + name[1:]


class Action:
    """Base class of action implementations (see the module docstring)."""

    params: ClassVar[Mapping[str, Any]] = {}
    """Declared parameters: name -> type or `Param`; checked when a plan is bound."""
    positional: ClassVar[tuple[str, ...]] = ()
    """Parameters filled, in order, from the name's ``_`` parts (``goto_A`` -> ``("target",)``).
    Empty: the name's parts are not parameters of this action (they are ignored)."""
    timeout: ClassVar[float | None] = None
    """Default timeout in seconds (bindings and the plan place may override)."""
    action_name: ClassVar[str | None] = None
    """Name in the registry; by default derived from the class name."""

    started_at: float | None = None
    """Clock time of the latest start or resume."""
    progress: float | None = None
    message: str | None = None
    _outcome: Outcome | None = None
    """(These four are read from the class until set: an action is made at every start.)"""

    def __init__(self, ctx: ActionContext) -> None:
        self.ctx = ctx
        self.name = ctx.name
        self.args = ctx.args
        self.clock = ctx.clock
        self.log = ctx.log

    _lock: ClassVar[threading.Lock] = threading.Lock()
    """Guards the outcome and feedback of every action (one lock for all: each hold is a few
    attribute reads, and an action made per start then costs no lock of its own)."""

    # -- hooks: override what you need ------------------------------------------------------

    def on_start(self) -> None:
        """The plan started the action (``X.start``)."""

    def on_step(self) -> None:
        """Once per plan step while running: do a bit of work, or check on the work."""

    def on_interrupt(self) -> None:
        """The plan paused the action (``X.interrupt``); it may be resumed later."""

    def on_resume(self) -> None:
        """The plan resumed the action (``X.resume``)."""

    def on_stop(self, status: str, reason: str | None) -> None:
        """The action stopped for good, with its final lifecycle state as ``status``:

        * ``finished`` (it said so; ``reason`` None);
        * ``ended``: the plan cut it short (``reason`` None), or the run was stopped while it
          was paused (``reason`` ``stopped``);
        * ``failed``, with ``reason`` ``timeout``, ``exception``, ``plan`` (an explicit
          ``X.fail``) or the reason it gave itself.

        Cancel goals and release things here. Called once per instance. (The one-argument form
        ``on_stop(self, reason)`` of earlier releases is still called, with one string:
        ``finished``, ``ended``, ``stopped`` or the failure reason.)"""

    # -- outcomes: callable from any thread ------------------------------------------------

    def succeed(self) -> None:
        """Report that the action finished; applied at its next step."""
        self._report(_FINISHED)

    def fail(self, reason: str = "failed") -> None:
        """Report that the action failed, with a short reason; applied at its next step."""
        self._report(Outcome(False, reason))

    def feedback(self, progress: float | None = None, message: str | None = None) -> None:
        """Report progress (0..1) and/or a message, e.g. from a goal's feedback callback."""
        with self._lock:
            if progress is not None:
                self.progress = float(progress)
            if message is not None:
                self.message = message

    def report_exception(self, exc: BaseException) -> None:
        """Report that the work raised (``ActionFailed`` keeps its reason; others: ``exception``)."""
        if isinstance(exc, ActionFailed):
            self._report(Outcome(False, exc.reason))
        else:
            self._report(Outcome(False, "exception", exc))

    def _report(self, outcome: Outcome) -> None:
        with self._lock:
            if self._outcome is None:  # the first report wins
                self._outcome = outcome

    def take_outcome(self) -> Outcome | None:
        """The pending outcome, cleared (the adapter calls this on the executor's thread)."""
        if self._outcome is None:  # nothing reported: no need to take the lock to say so
            return None
        with self._lock:
            outcome, self._outcome = self._outcome, None
            return outcome

    def clear_outcome(self) -> None:
        """Forget a pending report (done on resume: a report made while paused is stale)."""
        with self._lock:
            self._outcome = None

    # -- conveniences ------------------------------------------------------------------------

    @property
    def kb(self) -> Any:
        """The run's knowledge base (None when the run has none)."""
        return self.ctx.kb

    @property
    def elapsed(self) -> float:
        """Seconds on the clock since the latest start or resume (0 before start)."""
        if self.started_at is None:
            return 0.0
        return self.clock.now() - self.started_at

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name} args={dict(self.args)}>"


class ThreadedAction(Action):
    """An action whose work blocks: write ``run()``; it runs in a worker thread.

    ``run()`` returning means finished; raising `ActionFailed` fails with its reason; any other
    exception fails with ``exception``. It should return soon after ``self.cancelled`` is set
    (on interrupt, timeout or end); if it does not, the thread is abandoned (daemon) and its
    late result ignored, so a hung call never blocks the plan. Resume runs ``run()`` again.
    """

    def __init__(self, ctx: ActionContext) -> None:
        super().__init__(ctx)
        self.cancelled = threading.Event()
        self._generation = 0
        self._thread: threading.Thread | None = None

    def run(self) -> None:
        """The blocking work. Check ``self.cancelled`` where you can."""
        raise NotImplementedError

    def on_start(self) -> None:
        self._launch()

    def on_resume(self) -> None:
        self._launch()

    def on_interrupt(self) -> None:
        self.cancelled.set()

    def on_stop(self, status: str, reason: str | None) -> None:
        self.cancelled.set()

    def _launch(self) -> None:
        self._generation += 1
        self.cancelled = threading.Event()
        gen, cancelled = self._generation, self.cancelled
        self._thread = threading.Thread(
            target=self._main, args=(gen, cancelled), name=f"pnpy-action-{self.name}", daemon=True
        )
        self._thread.start()

    def _main(self, gen: int, cancelled: threading.Event) -> None:
        try:
            self.run()
        except BaseException as exc:  # noqa: BLE001 - reported, never lost in the thread
            if gen == self._generation and not cancelled.is_set():
                self.report_exception(exc)
            return
        if gen == self._generation and not cancelled.is_set():
            self.succeed()
