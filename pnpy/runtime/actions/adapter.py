"""From bound actions to the executor's `Executable` protocol.

`bind(plan, bindings)` resolves, once and before anything runs, the implementation, checked
parameters and timeout of every action place of a plan and its sub-plans (`ActionSpec`), and
returns an `ActionFactory` for the executor. The executor calls the factory once per ``X.start``
of an action place, so every token-holding place gets its own instance: two parallel branches
running ``goto_A`` never share one.

`BoundAction` is that instance as the executor sees it. It drives the action's `Lifecycle`,
calls the action's hooks, applies the outcomes the action reported, enforces the timeout on
the run's clock, and turns any exception into a failure (reason ``exception``, traceback in the
log) so that the executor never crashes because of an action and the plan sees ``X.failed``.
"""

from __future__ import annotations

import inspect
import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pnpy.core.clock import Clock, VirtualClock
from pnpy.core.diagnostics import Location
from pnpy.core.executable import ExecutableBase, ExecutableFactoryBase
from pnpy.core.plan import Plan, PlanPlace, action_name_parts
from pnpy.runtime.actions.api import Action, ActionContext, ActionFailed
from pnpy.runtime.actions.bindings import BindingEntry, BindingError, Bindings
from pnpy.runtime.actions.lifecycle import (
    ENDED,
    FAILED,
    FINISHED,
    IDLE,
    INTERRUPTED,
    RUNNING,
    ActionState,
    Lifecycle,
)
from pnpy.runtime.actions.params import Args, ParamError, check_args, param_specs
from pnpy.runtime.actions.registry import Registry, RegistryError, find_actions_dirs

__all__ = ["DEFAULT_TIMEOUT", "ActionFactory", "ActionSpec", "BoundAction", "bind"]

DEFAULT_TIMEOUT = 600.0
"""Seconds an action may run when nobody said otherwise: nothing waits forever by accident."""

log = logging.getLogger("pnpy.actions")

STOPPED = "stopped"
"""The reason given to ``on_stop(ENDED, reason)`` when the run stopped with the action paused."""

_LOGGERS: dict[str, logging.Logger] = {}


def _logger(name: str) -> logging.Logger:
    found = _LOGGERS.get(name)
    if found is None:
        found = _LOGGERS[name] = logging.getLogger(name)
    return found


def legacy_on_stop(cls: type[Action]) -> bool:
    """Whether ``cls.on_stop`` is the one-argument form ``on_stop(reason)`` of earlier releases
    (called with one string: ``finished``, ``ended``, ``stopped`` or the failure reason); read once
    per class, by `_hooks_of`."""
    try:
        params = list(inspect.signature(cls.on_stop).parameters.values())[1:]  # after self
    except (TypeError, ValueError):
        params = []
    positional = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    varargs = any(p.kind is p.VAR_POSITIONAL for p in params)
    return len(positional) == 1 and not varargs


@dataclass(frozen=True)
class _Hooks:
    """Which hooks an action class overrides (the base class's are no-ops: not called)."""

    on_start: bool
    on_stop: str | None
    """None: not overridden; "legacy": the one-argument form; "status": ``on_stop(status, reason)``."""


_HOOKS: dict[type[Action], _Hooks] = {}
_NO_HOOKS = _Hooks(False, None)


def _hooks_of(cls: type[Action]) -> _Hooks:
    """The hooks of ``cls`` worth calling (read once per class)."""
    found = _HOOKS.get(cls)
    if found is None:
        stop = None if cls.on_stop is Action.on_stop else ("legacy" if legacy_on_stop(cls) else "status")
        found = _HOOKS[cls] = _Hooks(cls.on_start is not Action.on_start, stop)
    return found


def _context_for(spec: ActionSpec, clock: Clock, kb: Any = None) -> ActionContext:
    """The context of the actions of ``spec``'s place (the factory makes it once per place)."""
    return ActionContext(
        name=spec.name, place=spec.place, plan=spec.plan, action=spec.action, robot=spec.robot, args=spec.args,
        clock=clock, kb=kb, log=_logger(f"pnpy.actions.{spec.action or spec.name}"),
    )


def legacy_stop_reason(status: str, reason: str | None) -> str:
    """The one string the one-argument ``on_stop(reason)`` was given for (status, reason)."""
    if status == FAILED or (status == ENDED and reason):
        return reason or "failed"
    return str(status)


@dataclass(frozen=True)
class ActionSpec:
    """Everything needed to make one action place's instances, checked at bind time."""

    name: str
    cls: type[Action]
    args: Args
    timeout: float | None
    plan: str = ""
    place: int = -1
    robot: str | None = None
    action: str = ""
    impl: str = ""
    location: Location | None = None


class BoundAction(ExecutableBase):
    """One action instance in one action place, as the executor drives it."""

    # Until set on the instance, these are read from the class: one instance is made per start
    # of every action, so its __init__ stores only what differs between instances.
    action: Action | None = None
    started_at: float | None = None
    """Clock time of the first start."""
    ended_at: float | None = None
    """Clock time the action stopped running for good."""
    _segment: float | None = None
    _run_time: float = 0.0
    _stopped: bool = False
    _hooks: _Hooks = _NO_HOOKS
    """The hooks of the action's class worth calling (set at start, from `_hooks_of`)."""

    def __init__(self, spec: ActionSpec, clock: Clock, kb: Any = None, context: ActionContext | None = None) -> None:
        self.spec = spec
        self.name = spec.name
        self.clock = clock
        self.kb = kb
        self.life = Lifecycle()
        if context is None:
            context = _context_for(spec, clock, kb)
        self._context = context
        """The context each start of this instance gets a copy of."""
        self.log = context.log

    # -- the Executable protocol --------------------------------------------------------------

    def start(self) -> None:
        """``X.start``: make the action object and run its ``on_start``."""
        life = self.life
        if life.state is not IDLE:
            return
        # A copy of the place's context, each start its own (the dataclass's __init__ with its
        # defaults costs four times this).
        ctx: ActionContext = object.__new__(ActionContext)
        ctx.__dict__.update(self._context.__dict__)
        now = self.clock.now()
        self.started_at = now
        self._segment = now
        life.state = RUNNING  # MOVES[(IDLE, "start")], set directly: once per start of every action
        try:
            action = self.action = self.spec.cls(ctx)
        except Exception as exc:
            self._fail_from(exc, "creating")
            return
        action.started_at = now
        hooks = self._hooks = _HOOKS.get(type(action)) or _hooks_of(type(action))
        if hooks.on_start:
            self._hook(action.on_start, "on_start")

    def step(self) -> None:
        """One plan step: apply reported outcomes, enforce the timeout, then ``on_step``."""
        if self.life.state is not RUNNING:
            return
        action = self.action
        if action is None:
            return
        if action._outcome is not None and self._apply_outcome():
            return
        timeout = self.spec.timeout
        # run_time(), inlined (running, so _segment is set): once per step of every running action
        if timeout is not None and self._run_time + (self.clock.now() - self._segment) >= timeout:  # type: ignore[operator]
            self.log.warning("%s timed out after %.3g s: interrupting it", self.name, self.run_time())
            self._fail("timeout")
            return
        try:  # _hook, inlined: once per step of every running action
            action.on_step()
        except ActionFailed as exc:
            self._fail(exc.reason)
            return
        except Exception as exc:
            self._fail_from(exc, "on_step")
            return
        if action._outcome is not None:
            self._apply_outcome()

    def end(self) -> None:
        """``X.end``: a finished action is done; a running or paused one is cut short."""
        state = self.life.state
        if state is FINISHED:
            return  # MOVES[(FINISHED, "end")]: nothing changes (the usual end of an action)
        if state is RUNNING or state is INTERRUPTED:
            self._pause_clock()
            self.life.trigger("end")
            self._stop(ENDED, None)
        else:
            self.life.trigger("end")

    def interrupt(self) -> None:
        """``X.interrupt``: pause a running action (it may be resumed)."""
        if self.life.state == RUNNING:
            self._pause_clock()
            self.life.trigger("interrupt")
            if self.action is not None:
                self._hook(self.action.on_interrupt, "on_interrupt")
        else:
            self.life.trigger("interrupt")

    def resume(self) -> None:
        """``X.resume``: run a paused action again; its timeout clock goes on where it stopped."""
        if self.life.state == INTERRUPTED:
            now = self.clock.now()
            self._segment = now
            self.life.trigger("resume")
            if self.action is not None:
                self.action.clear_outcome()
                self.action.started_at = now
                self._hook(self.action.on_resume, "on_resume")
        else:
            self.life.trigger("resume")

    def fail(self) -> None:
        """``X.fail``: acknowledges a failed action; fails a running one (reason ``plan``)."""
        if self.life.state in (RUNNING, INTERRUPTED):
            self._fail("plan")
        else:
            self.life.trigger("fail")

    def mark_failed(self, reason: str, exc: BaseException | None = None) -> None:
        """The executor caught an exception from this instance: fail with ``reason``."""
        if exc is not None:
            self.log.error("%s raised: failing it", self.name, exc_info=exc)
        self._fail(reason, exc)

    def dispose(self) -> None:
        """The run stopped and dropped this instance while it was paused: end it for good."""
        if self.life.state in (RUNNING, INTERRUPTED):
            self._pause_clock()
            self.life.trigger("end")
            self._stop(ENDED, STOPPED)

    @property
    def finished(self) -> bool:
        return self.life.state is FINISHED

    @property
    def failed(self) -> bool:
        return self.life.state is FAILED

    # -- for monitors ---------------------------------------------------------------------------

    @property
    def state(self) -> ActionState:
        return self.life.state

    @property
    def reason(self) -> str | None:  # type: ignore[override]
        return self.life.reason

    def exit_status(self) -> tuple[str, str | None]:
        """The lifecycle state and the failure reason."""
        return self.life.state, self.life.reason

    @property
    def params(self) -> Mapping[str, Any]:  # type: ignore[override]
        """The checked parameters of this place."""
        return self.spec.args

    @property
    def progress(self) -> float | None:
        return self.action.progress if self.action is not None else None

    @property
    def running_since(self) -> float | None:
        """Clock time of the latest start or resume while running (None: not running)."""
        return self._segment if self.life.state == RUNNING else None

    def run_time(self) -> float:
        """Seconds spent running (paused time not counted): what the timeout measures."""
        if self.life.state == RUNNING and self._segment is not None:
            return self._run_time + (self.clock.now() - self._segment)
        return self._run_time

    def __repr__(self) -> str:
        return f"<BoundAction {self.name}@{self.spec.place} {self.life!r}>"

    # -- internals ------------------------------------------------------------------------------

    def _pause_clock(self) -> None:
        if self._segment is not None:
            self._run_time += self.clock.now() - self._segment
            self._segment = None

    def _apply_outcome(self) -> bool:
        """Apply what the action reported; True when it is no longer running."""
        if self.action is None:
            return False
        outcome = self.action.take_outcome()
        if outcome is None:
            return False
        if outcome.finished:  # the usual end of an action: _pause_clock and _stop share one reading
            now = self.clock.now()
            if self._segment is not None:
                self._run_time += now - self._segment
                self._segment = None
            self.life.state = FINISHED  # MOVES[(RUNNING, "succeed")]: only a running action gets here
            self._stop(FINISHED, None, now)
        else:
            self._pause_clock()
            if outcome.error is not None:
                self.log.error("%s failed with an exception", self.name, exc_info=outcome.error)
            self._fail(outcome.reason or "failed", outcome.error)
        return True

    def _hook(self, hook: Callable[[], Any], name: str) -> bool:
        """Call an action hook; a raise fails the action. True when the hook returned."""
        try:
            hook()
            return True
        except ActionFailed as exc:
            self._fail(exc.reason)
        except Exception as exc:
            self._fail_from(exc, name)
        return False

    def _fail_from(self, exc: Exception, where: str) -> None:
        self.log.error("%s raised in %s: failing it", self.name, where, exc_info=exc)
        self._fail("exception", exc)

    def _fail(self, reason: str, exc: BaseException | None = None) -> None:
        if self.life.fail(reason, exc):
            self._pause_clock()
            self._stop(FAILED, reason)

    def _stop(self, status: ActionState, reason: str | None, now: float | None = None) -> None:
        """The action left ``running`` for good: record when (``now``: the clock, read by the
        caller), and let it clean up (once)."""
        if self._stopped:
            return
        self._stopped = True
        self.ended_at = self.clock.now() if now is None else now
        action = self.action
        if action is None:
            return
        form = self._hooks.on_stop
        if form is None:
            return
        try:
            if form == "legacy":
                action.on_stop(legacy_stop_reason(status, reason))  # type: ignore[call-arg]
            else:
                action.on_stop(status, reason)
        except Exception:
            self.log.error("%s raised in on_stop(%s, %r); ignored", self.name, status, reason, exc_info=True)


class ActionFactory(ExecutableFactoryBase):
    """The executor's factory: one fresh `BoundAction` per call, from the bound specs."""

    def __init__(
        self,
        plan: Plan,
        specs: Mapping[tuple[str, int], ActionSpec],
        clock: Clock,
        kb: Any = None,
        subplan_specs: Mapping[str, Mapping[tuple[str, int], ActionSpec]] | None = None,
        on_create: Callable[[BoundAction], None] | None = None,
    ) -> None:
        self.plan = plan
        self.specs = dict(specs)
        self.clock = clock
        self.kb = kb
        self.subplan_specs = dict(subplan_specs or {})
        self.on_create = on_create
        self._made: dict[tuple[str, int], tuple[ActionSpec, ActionContext]] = {}
        """Per (name, place) the executor asked for: its spec, and the context each of its
        instances gets a copy of at start (one lookup a start)."""
        # Sub-plans share the parent's factory (the executor passes only name and place), so
        # also know their places by (name, place); the root plan's own places come first.
        self._all = dict(self.specs)
        for table in self.subplan_specs.values():
            for key, spec in table.items():
                self._all.setdefault(key, spec)

    def __call__(self, name: str, place: int) -> BoundAction:
        made = self._made.get((name, place))
        if made is None:
            spec = self._all.get((name, place)) or self._by_name(name)
            if spec is None:
                raise LookupError(f"action {name!r} (place {place}) was not bound")
            made = self._made[(name, place)] = (spec, _context_for(spec, self.clock, self.kb))
        bound = BoundAction(made[0], self.clock, self.kb, made[1])
        if self.on_create is not None:
            self.on_create(bound)
        return bound

    def for_run(self, clock: Clock, kb: Any = None) -> ActionFactory:
        """A factory of the same checked specs for another run, with its own clock and
        knowledge base: a simulator running a plan thousands of times binds it once."""
        return ActionFactory(self.plan, self.specs, clock, kb, self.subplan_specs)

    def for_subplan(self, name: str, plan: Plan) -> ActionFactory:
        """The factory for sub-plan ``name`` (exact per-place specs), if the executor asks."""
        specs = self.subplan_specs.get(name, {})
        nested = {k[len(name) + 1 :]: v for k, v in self.subplan_specs.items() if k.startswith(name + "/")}
        return ActionFactory(plan, specs, self.clock, self.kb, nested, self.on_create)

    def _by_name(self, name: str) -> ActionSpec | None:
        for (n, _), spec in self._all.items():
            if n == name:
                return spec
        return None


# -- binding ----------------------------------------------------------------------------------


def bind(
    plan: Plan,
    bindings: Bindings,
    clock: Clock | None = None,
    kb: Any = None,
    registry: Registry | None = None,
) -> ActionFactory:
    """Check every action place of ``plan`` (and sub-plans) against ``bindings``; return the factory.

    Raises `BindingError` at the first problem, located in the bindings file where the bad
    value was written there, else at the plan's action place.
    """
    if registry is None:
        plan_dir = Path(plan.source).parent if plan.source and not plan.source.startswith("<") else None
        bind_dir = Path(bindings.source).parent if not bindings.source.startswith("<") else None
        registry = Registry(list(bindings.actions_dirs) or find_actions_dirs(bind_dir, plan_dir))
    root_specs = _bind_plan(plan, bindings, registry, plan.name)
    sub_specs: dict[str, dict[tuple[str, int], ActionSpec]] = {}
    _bind_subplans(plan, bindings, registry, "", sub_specs)
    return ActionFactory(plan, root_specs, clock or VirtualClock(), kb, sub_specs)


def _bind_subplans(
    plan: Plan, bindings: Bindings, registry: Registry, prefix: str, out: dict[str, dict[tuple[str, int], ActionSpec]]
) -> None:
    for name, sub in plan.subplans.items():
        path = f"{prefix}{name}"
        out[path] = _bind_plan(sub, bindings, registry, f"{plan.name}/{path}")
        _bind_subplans(sub, bindings, registry, path + "/", out)


def _bind_plan(plan: Plan, bindings: Bindings, registry: Registry, path: str) -> dict[tuple[str, int], ActionSpec]:
    specs: dict[tuple[str, int], ActionSpec] = {}
    for place in plan.places:
        name = place.action
        if not name or name in plan.subplans:
            continue
        specs[(name, place.index)] = resolve_spec(place, name, bindings, registry, path)
    return specs


def resolve_spec(place: PlanPlace, name: str, bindings: Bindings, registry: Registry, plan_path: str = "") -> ActionSpec:
    """The checked `ActionSpec` of one action place (see `bind`)."""
    entry = bindings.match(name)
    robot, part, name_params = action_name_parts(name)
    impl = entry.impl if entry is not None and entry.impl else part
    cls = _resolve_class(impl, entry, bindings, registry, place, name)
    specs = param_specs(cls.params)
    place_params = {k: v for k, v in place.params.items() if k != "timeout"}

    def at_place(_param: str) -> Location:
        return place.location

    # (values, from the name's text?, where each value was written), later layers win
    layers: list[tuple[Mapping[str, Any], bool, Callable[[str], Location]]] = []
    if entry is None or entry.is_glob:
        positional = list(cls.positional or ())
        for pname in positional:
            if pname not in specs:
                raise BindingError(f"{impl}: positional parameter {pname!r} is not declared in params", place.location)
        if positional and len(name_params) > len(positional):
            raise BindingError(
                f"action {name}: its name carries {len(name_params)} parameter(s) {name_params} but"
                f" {impl} takes {len(positional)} from the name ({', '.join(positional)})",
                place.location,
            )
        layers.append((dict(zip(positional, name_params)), True, at_place))
    if entry is not None:
        bound = entry

        def in_bindings(param: str) -> Location:
            return bound.param_locations.get(param, bound.location)

        layers.append((entry.params, False, in_bindings))
    layers.append((place_params, False, at_place))
    try:
        args = check_args(specs, [(values, from_text) for values, from_text, _ in layers])
    except ParamError as exc:
        where = entry.location if entry is not None else place.location
        if exc.param is not None:
            for values, _, locate in reversed(layers):
                if exc.param in values:
                    where = locate(exc.param)
                    break
        raise BindingError(f"action {name} ({impl}): {exc}", where) from None
    timeout = _timeout_for(place, entry, cls, bindings)
    return ActionSpec(
        name=name,
        cls=cls,
        args=Args(args),
        timeout=timeout,
        plan=plan_path,
        place=place.index,
        robot=robot,
        action=part,
        impl=impl,
        location=place.location,
    )


def _resolve_class(
    impl: str, entry: BindingEntry | None, bindings: Bindings, registry: Registry, place: PlanPlace, name: str
) -> type[Action]:
    if impl in bindings.classes:
        return bindings.classes[impl]
    try:
        return registry.resolve(impl)
    except RegistryError as exc:
        if exc.location is not None:
            where = exc.location
        elif entry is not None and entry.impl:
            where = entry.impl_location
        else:
            where = place.location
        hint = "" if entry is not None else " (no binding matches it; add one to the bindings file)"
        raise BindingError(f"action {name}: {exc.message}{hint}", where) from None


def _timeout_for(place: PlanPlace, entry: BindingEntry | None, cls: type[Action], bindings: Bindings) -> float | None:
    """place ``timeout`` > binding entry > action class > bindings file default > DEFAULT_TIMEOUT."""
    value: Any = place.params.get("timeout")
    if value is not None:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise BindingError(
                f"action {place.action}: timeout must be a positive number of seconds, got {value!r}", place.location
            )
    for candidate in (
        value,
        entry.timeout if entry is not None else None,
        cls.timeout,
        bindings.timeout,
        DEFAULT_TIMEOUT,
    ):
        if candidate is not None:
            t = float(candidate)
            return None if math.isinf(t) else t
    return None
