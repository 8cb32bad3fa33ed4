"""The declared hooks and the string enums (issue 12, item 3): what the executor, the monitor hub
and the knowledge base call is in a Protocol with no-op defaults, states and kinds are StrEnums
whose values are the strings the JSON output always had, and ``on_stop(status, reason)``."""

from __future__ import annotations

import dataclasses
import itertools
import json
from typing import Any, ClassVar

import pytest

from pnpy.core.clock import VirtualClock
from pnpy.core.executable import ExecutableBase, ExecutableFactoryBase, exit_status_of, scripted_factory
from pnpy.core.executor import ActionEvent, ConditionsBase, Executor, NoConditions
from pnpy.core.frozen import quick_init
from pnpy.core.states import ActionState, EventKind, Outcome, PlanStatus
from pnpy.formats.loader import load_plan
from pnpy.runtime.actions import Action, Bindings
from pnpy.runtime.actions.lifecycle import MACHINE, MOVES, STATES, Lifecycle
from pnpy.runtime.monitors import JsonlLog, Monitors, RunEnded, RunStarted, to_dict
from pnpy.runtime.monitors.events import HUB_EVENTS, ActionEnded, ActionStarted, MarkingChanged, StepDone
from pnpy.runtime.monitors.jsonl import encode_event
from pnpy.runtime.monitors.sink import SinkBase
from pnpy.runtime.runner import Runner, run_plan
from tests.helpers import FIXTURES

RUN = FIXTURES / "run"


def test_enum_members_are_their_strings():
    assert PlanStatus.GOAL == "goal" and f"{PlanStatus.GOAL}" == "goal" and str(Outcome.TIME_LIMIT) == "time-limit"
    assert json.dumps({"s": ActionState.FINISHED, "k": EventKind.RELEASE}) == '{"s": "finished", "k": "release"}'
    assert {k.value for k in EventKind} == {"start", "end", "interrupt", "resume", "fail", "release", "error"}
    assert [s.value for s in ActionState] == ["idle", "running", "interrupted", "finished", "failed", "ended"]


def test_jsonl_writes_enum_values_as_before():
    ev = ActionEnded(1.5, 3, "p", "a", "x", ActionState.FAILED, "timeout", 0.5, False)
    plain = dataclasses.replace(ev, status="failed")
    assert encode_event(ev) == encode_event(plain) == json.dumps(to_dict(plain), separators=(",", ":")) + "\n"
    ended = RunEnded(2.0, 4, "p", PlanStatus.FAIL, Outcome.DEADLOCK)
    assert encode_event(ended) == '{"event":"run_ended","t":2.0,"step":4,"plan":"p","result":"fail","outcome":"deadlock"}\n'


def test_lifecycle_table_is_the_machine():
    """MOVES (what a trigger looks up) agrees with the transitions machine on every pair."""
    for state, event in itertools.product(STATES, MACHINE.events):
        model = type("Model", (), {})()
        MACHINE.add_model(model, initial=state.value)
        try:
            try:
                getattr(model, event)()
                expected: ActionState | None = ActionState(model.state)
            except Exception:
                expected = None
        finally:
            MACHINE.remove_model(model)
        life = Lifecycle()
        life.state = state
        assert MOVES.get((state, event)) == expected, (state, event)
        assert life.may(event) is (expected is not None)


def test_executor_events_carry_kinds_and_statuses():
    seen: list[Any] = []

    class Seen:
        def on_event(self, ev: object) -> None:
            seen.append(ev)

    ex = Executor(load_plan(RUN / "one_action.pnml"), scripted_factory({}, default=1), observers=[Seen()])
    ex.run(20)
    kinds = [e.kind for e in seen if isinstance(e, ActionEvent)]
    assert kinds and all(type(k) is EventKind for k in kinds)
    assert type(ex.status) is PlanStatus and ex.status == "goal"


def test_base_classes_give_no_op_defaults():
    base = ExecutableBase()
    for call in ("start", "step", "end", "interrupt", "resume", "fail"):
        getattr(base, call)()
    base.mark_failed("exception", RuntimeError("x"))
    assert (base.finished, base.failed, base.reason, dict(base.params)) == (False, False, None, {})
    assert exit_status_of(base) == ("ended", None)
    assert isinstance(NoConditions(), ConditionsBase) and ConditionsBase().value("x") is None
    factory = ExecutableFactoryBase()
    assert factory.for_subplan("sub", None) is factory  # type: ignore[arg-type]
    sink = SinkBase()
    sink.bind(None)  # type: ignore[arg-type]
    sink.close()
    assert sink.wants is None


def test_plain_objects_without_the_optional_hooks_still_work():
    """Executables, conditions and sinks written before the base classes: the hooks are optional."""

    class Plain:
        def __init__(self, name: str) -> None:
            self.name = name

        def start(self) -> None:
            raise RuntimeError("no")

        step = end = interrupt = resume = fail = lambda self: None  # noqa: E731
        finished = False
        failed = False

    class Atoms:
        def value(self, atom: str) -> bool | None:
            return None

    events: list[Any] = []

    class Sink:
        def on_event(self, ev: object) -> None:
            events.append(ev)

    plan = load_plan(RUN / "one_action.pnml")
    ex = Executor(plan, lambda name, place: Plain(name), Atoms())
    hub = Monitors(VirtualClock(), [Sink()])
    hub.attach(ex)
    ex.run(3)
    hub.close()
    assert any(type(e).__name__ == "ActionError" for e in events)  # start() raised: an error, and a failure


class NewStyle(Action):
    calls: ClassVar[list[tuple[str, str | None]]] = []

    def on_step(self) -> None:
        self.succeed()

    def on_stop(self, status: str, reason: str | None) -> None:
        NewStyle.calls.append((status, reason))


class Legacy(Action):
    calls: ClassVar[list[str]] = []

    def on_step(self) -> None:
        self.fail("no path")

    def on_stop(self, reason: str) -> None:
        Legacy.calls.append(reason)


class Hang(Action):
    calls: ClassVar[list[tuple[str, str | None]]] = []

    def on_stop(self, status: str, reason: str | None) -> None:
        Hang.calls.append((status, reason))


@pytest.mark.parametrize(
    "impl, timeout, expected",
    [
        (NewStyle, None, [("finished", None)]),
        (Hang, 0.3, [("failed", "timeout")]),
    ],
)
def test_on_stop_gets_status_and_reason_apart(impl: Any, timeout: float | None, expected: list[Any]):
    impl.calls.clear()
    bindings = Bindings.of({"act": impl}, timeout=timeout)
    run_plan(load_plan(RUN / "one_action.pnml"), bindings, VirtualClock(dt=0.1), max_seconds=10)
    assert impl.calls == expected


def test_on_stop_of_earlier_releases_still_gets_one_string():
    Legacy.calls.clear()
    run_plan(load_plan(RUN / "one_action.pnml"), Bindings.of({"act": Legacy}), VirtualClock(dt=0.1), max_seconds=10)
    assert Legacy.calls == ["no path"]


def test_hub_makes_only_the_events_its_sinks_want():
    got: list[Any] = []

    class Ends(SinkBase):
        wants = frozenset({RunStarted, RunEnded})

        def on_event(self, ev: object) -> None:
            got.append(type(ev))

    runner = Runner(load_plan(RUN / "one_action.pnml"), Bindings.of({"act": NewStyle}), VirtualClock(dt=0.1), [Ends()])
    runner.run(max_seconds=10)
    assert got == [RunStarted, RunEnded]
    assert JsonlLog.__mro__[1] is SinkBase
    log = JsonlLog(__import__("io").StringIO())
    assert StepDone not in log.wants and {ActionStarted, ActionEnded, MarkingChanged} <= log.wants <= HUB_EVENTS


def test_quick_init_keeps_a_frozen_dataclass():
    @quick_init
    @dataclasses.dataclass(frozen=True)
    class Ev:
        a: int
        b: str = "x"
        c: dict = dataclasses.field(default_factory=dict)

    e = Ev(1)
    assert (e.a, e.b, e.c) == (1, "x", {}) and e == Ev(1, "x", {}) and hash(Ev(1, "y", None)) == hash(Ev(1, "y", None))  # type: ignore[arg-type]
    assert Ev(1).c is not Ev(1).c
    with pytest.raises(dataclasses.FrozenInstanceError):
        e.a = 2  # type: ignore[misc]
    assert dataclasses.replace(e, b="z").b == "z" and dataclasses.asdict(e) == {"a": 1, "b": "x", "c": {}}


def test_a_hub_without_sinks_reads_no_executor_events_and_a_new_sink_is_routed():
    from pnpy.core.executor import PlanEnded, StepStarted

    runner = Runner(load_plan(RUN / "one_action.pnml"), Bindings.of({"act": NewStyle}), VirtualClock(dt=0.1))
    hub, ex = runner.monitors, runner.executor
    assert hub.wants == frozenset() and hub in ex.observers
    assert hub.on_event not in ex._routed().step + ex._routed().action + ex._routed().ended
    got: list[Any] = []

    class Ends(SinkBase):
        wants = frozenset({RunEnded})

        def on_event(self, ev: object) -> None:
            got.append(type(ev))

    hub.add(Ends())
    assert {StepStarted, PlanEnded} <= hub.wants and ActionEvent not in hub.wants
    runner.run(max_seconds=10)
    assert got[-1] is RunEnded  # the hub now reads the plan's end for its new sink
