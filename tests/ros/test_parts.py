"""The ROS bridge's parts, in process: bindings files and their errors, interface fields, goal
building, condition sources, the status sink and the policy switch.

They use the real generated ROS 2 message classes (std_msgs, test_msgs, sensor_msgs), so they
need the ROS wheels; nothing here starts a node or touches the network (the end-to-end tests
over DDS are in test_ros_bridge.py).
"""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="the ROS 2 bridge needs rclpy (system ROS 2, or pip install 'pnpy[ros]')")

from pnpy.core.clock import VirtualClock  # noqa: E402
from pnpy.core.executable import scripted_factory  # noqa: E402
from pnpy.core.executor import Executor  # noqa: E402
from pnpy.formats.loader import load_plan  # noqa: E402
from pnpy.ros.bindings import parse_ros_bindings  # noqa: E402
from pnpy.ros.conditions import EventTopic, FeedbackBoard, TopicConditions  # noqa: E402
from pnpy.ros.config import EventsConfig  # noqa: E402
from pnpy.ros.interfaces import (  # noqa: E402
    FieldInfo,
    InterfaceError,
    convert,
    import_interface,
    resolve_field,
)
from pnpy.ros.learning import PolicyControl, PolicySwitcher  # noqa: E402
from pnpy.ros.plans import PlanFolder  # noqa: E402
from pnpy.ros.status import StatusSink, active_places_text  # noqa: E402
from pnpy.ros.supervisor import check_binding  # noqa: E402
from pnpy.runtime.actions.bindings import BindingError  # noqa: E402
from pnpy.runtime.knowledge.kb import KnowledgeBase  # noqa: E402
from pnpy.runtime.runner import Runner  # noqa: E402
from tests.helpers import ROOT  # noqa: E402

PLANS = ROOT / "tests" / "helpers" / "ros" / "plans"
REPO = ROOT


def parse(text: str):
    return parse_ros_bindings(text, "b.yaml")


# -- interface types and fields ----------------------------------------------------------------


def test_interface_types_are_imported_by_name() -> None:
    from test_msgs.action import Fibonacci

    assert import_interface("test_msgs/action/Fibonacci") == ("action", Fibonacci)
    assert import_interface("test_msgs.action.Fibonacci") == ("action", Fibonacci)
    assert import_interface("std_srvs/srv/Trigger")[0] == "srv"
    assert import_interface("std_msgs/msg/Bool")[0] == "msg"


@pytest.mark.parametrize(
    ("name", "words"),
    [
        ("nav3_msgs/action/Drive", "no Python module 'nav3_msgs'"),
        ("test_msgs/action/Fibonaci", "has no 'Fibonaci' (it has: Fibonacci"),
        ("std_msgs/Bool", "not a ROS 2 interface type name"),
        ("std_msgs/msg/Bool; import os", "not a ROS 2 interface type name"),
    ],
)
def test_unknown_interface_types_say_what_is_there(name: str, words: str) -> None:
    with pytest.raises(InterfaceError, match=words.replace("(", r"\(")):
        import_interface(name)


def test_field_paths_resolve_through_nested_messages_and_sequences() -> None:
    from sensor_msgs.msg import BatteryState

    assert resolve_field(BatteryState, ("percentage",)).ros_type == "float"
    assert resolve_field(BatteryState, ("header", "stamp", "sec")).ros_type == "int32"
    assert resolve_field(BatteryState, ("cell_voltage", 0)).ros_type == "float"
    with pytest.raises(InterfaceError, match="no field 'percent' in the message"):
        resolve_field(BatteryState, ("percent",))
    with pytest.raises(InterfaceError, match="it has no field 'x'"):
        resolve_field(BatteryState, ("percentage", "x"))


@pytest.mark.parametrize(
    ("value", "ros_type", "expected"),
    [
        ("10", "int32", 10),
        (3.0, "int64", 3),
        ("0.5", "double", 0.5),
        ("true", "boolean", True),
        (7, "string", "7"),
        ([1, "2"], "sequence<int32>", [1, 2]),
        ([1, 2, 3], "int32[3]", [1, 2, 3]),
        (b"\x01\x02", "sequence<uint8>", [1, 2]),
    ],
)
def test_values_convert_to_their_field_type(value: object, ros_type: str, expected: object) -> None:
    assert convert(value, FieldInfo(ros_type)) == expected


@pytest.mark.parametrize(
    ("value", "ros_type", "words"),
    [
        (300, "uint8", "out of range"),
        ("ten", "int32", "expected an integer"),
        (True, "double", "expected a number"),
        (True, "string", "quote it"),
        ("abcdef", "string<=3", "at most 3 characters"),
        ([1, 2], "int32[3]", "exactly 3 items"),
        ([1, 2, 3, 4], "sequence<int32, 3>", "at most 3 items"),
        ("10", "boolean", "true or false"),
    ],
)
def test_values_that_do_not_fit_say_why(value: object, ros_type: str, words: str) -> None:
    with pytest.raises(InterfaceError, match=words):
        convert(value, FieldInfo(ros_type))


# -- bindings files ---------------------------------------------------------------------------------

GOOD = """\
timeout: 20
actions:
  wait_*: demo.wait
ros:
  actions:
    goto_*:
      type: test_msgs/action/Fibonacci
      name: navigate
      positional: [target]
      goal: {order: $target.n}
      tables:
        target: {A: {n: 3}, B: {n: 4}}
    show_*:
      type: std_msgs/msg/String
      name: /screen
      positional: [text]
      message: {data: "Welcome to ${text}, $$5"}
    ask:
      type: std_srvs/srv/Trigger
      name: /screen/ask
      result: {visitorSaidYes: success}
  conditions:
    personHere: /person
    batteryLow: {expr: "/battery.percentage < 0.2", type: sensor_msgs/msg/BatteryState, stale: 5}
conditions:
  fluents: {ready: true}
"""


def test_ros_entries_join_the_ordinary_bindings_in_file_order() -> None:
    rb = parse(GOOD)
    entries = [(e.pattern, e.impl) for e in rb.bindings.entries]
    assert entries == [("wait_*", "demo.wait"), ("goto_*", "ros:goto_*"), ("show_*", "ros:show_*"), ("ask", "ros:ask")]
    assert rb.bindings.timeout == 20.0 and rb.bindings.conditions.fluents == {"ready": True}
    goto, show, ask = rb.ros.actions
    assert goto.kind == "action" and goto.positional == ("target",)
    assert goto.build({"target": "B"}).order == 4
    assert show.build({"text": "the museum"}).data == "Welcome to the museum, $5"
    assert ask.kind == "srv" and ask.success == ("success",)
    assert [c.atom for c in rb.ros.conditions] == ["personHere", "batteryLow"]
    assert rb.ros.events.topic == "pnp/conditionEvent" and rb.ros.engagement.topic == "/engagement_detector/value"
    with pytest.raises(InterfaceError, match="not a row of table 'target'"):
        goto.build({"target": "Z"})


@pytest.mark.parametrize(
    ("text", "line", "column", "words"),
    [
        ("ros:\n  actions:\n    a: {name: /x}\n", 3, 5, "needs type:"),
        ("ros:\n  actions:\n    a: {type: std_srvs/srv/Trigger}\n", 3, 5, "needs name:"),
        ("ros:\n  actions:\n    a: {type: std_srvs/srv/Trigger, name: 'not a name'}\n", 3, 43, "must be a ROS name"),
        (
            "ros:\n  actions:\n    a:\n      type: test_msgs/action/Fibonacci\n      name: /f\n      request: {}\n",
            6,
            7,
            "goal:",
        ),
        (
            "ros:\n  actions:\n    a:\n      type: test_msgs/action/Fibonacci\n      name: /f\n      goal: {order: abc}\n",
            6,
            21,
            "expected an integer",
        ),
        (
            "ros:\n  actions:\n    a:\n      type: test_msgs/action/Fibonacci\n      name: /f\n      color: red\n",
            6,
            7,
            "unknown key 'color'",
        ),
        (
            "ros:\n  actions:\n    a_*:\n      type: test_msgs/action/Fibonacci\n      name: /f\n      positional: [n]\n",
            6,
            20,
            "positional parameter 'n'",
        ),
        (
            "ros:\n  actions:\n    a:\n      type: test_msgs/action/Fibonacci\n      name: /f\n      goal: {order: $t.n}\n",
            6,
            21,
            "there is no table 't'",
        ),
        (
            "ros:\n  actions:\n    a:\n      type: test_msgs/action/Fibonacci\n      name: /f\n      goal: {order: $t.n}\n"
            "      tables: {t: {A: {m: 1}}}\n",
            7,
            23,
            "row 'A' of table 't' has no column 'n'",
        ),
        (
            "ros:\n  actions:\n    a:\n      type: std_msgs/msg/String\n      name: /s\n      result: {x: data}\n",
            6,
            7,
            "a topic has no result",
        ),
        (
            "ros:\n  actions:\n    a:\n      type: test_msgs/action/Fibonacci\n      name: /f\n      result: {x: 'sequence'}\n",
            6,
            19,
            "not a boolean",
        ),
        ("ros:\n  conditions:\n    low: {expr: '/battery.percentage < 0.2'}\n", 3, 17, "no field 'percentage'"),
        (
            "ros:\n  conditions:\n    low: {expr: '/battery.percentage <', type: sensor_msgs/msg/BatteryState}\n",
            3,
            17,
            "expected a number",
        ),
        ("ros:\n  conditions:\n    x.finished: /x\n", 3, 5, "not an external guard atom"),
        (
            "ros:\n  conditions:\n    m: {expr: \"/mode.data < 'a'\", type: std_msgs/msg/Float32}\n",
            3,
            15,
            "cannot be compared",
        ),
        ("ros:\n  engagement: {topic: /e, type: std_msgs/msg/String}\n", 2, 15, "not a number"),
        ("ros:\n  engagement: {topic: /e, field: data, model: m.pt}\n", 2, 40, "model: is for image topics"),
        ("ros:\n  events: {topic: /e, ttl: -1}\n", 2, 28, "number of seconds"),
        ("ros:\n  actions: [a, b]\n", 2, 12, "must map action names"),
        ("{ros: {actions: {}}, actions: {}}\n", 1, 2, "as a block"),
        (
            "actions:\n  a: demo.a\nros:\n  actions:\n    a: {type: std_srvs/srv/Trigger, name: /t}\n",
            5,
            5,
            "bound under actions: too",
        ),
    ],
)
def test_mistakes_are_located_in_the_bindings_file(text: str, line: int, column: int, words: str) -> None:
    with pytest.raises(BindingError) as err:
        parse(text)
    assert words in err.value.message
    assert (err.value.location.line, err.value.location.column) == (line, column), str(err.value)


def test_lines_after_the_ros_block_keep_their_numbers() -> None:
    text = "ros:\n  actions: {}\n  stale: 1\n\nactions:\n  a: {impl: x, timeout: -3}\n"
    with pytest.raises(BindingError) as err:
        parse(text)
    assert err.value.location.line == 6 and "timeout" in err.value.message


def test_plan_parameters_are_checked_against_the_goal_fields_at_start_up(tmp_path: Path) -> None:
    plan_file = tmp_path / "p.yaml"
    plan_file.write_text("plan: p\nsteps:\n  - {action: fibo, params: {order: many}}\n")
    rb = parse("ros:\n  actions:\n    fibo_*: {type: test_msgs/action/Fibonacci, name: /f, goal: {order: $order}}\n")
    with pytest.raises(BindingError) as err:
        check_binding(load_plan(plan_file), rb)
    assert "expected an integer" in err.value.message and err.value.location.file.endswith("p.yaml")
    rb = parse("ros:\n  actions:\n    other: {type: test_msgs/action/Fibonacci, name: /f}\n")
    with pytest.raises(BindingError, match="fibo_many"):
        check_binding(load_plan(plan_file), rb)


# -- condition sources ------------------------------------------------------------------------------


class Clock:
    """A hand-moved clock for staleness."""

    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_topic_conditions_are_unknown_until_a_message_and_after_it_goes_stale() -> None:
    from sensor_msgs.msg import BatteryState

    rb = parse(
        "ros:\n  conditions:\n"
        "    low: {expr: '/battery.percentage < 0.2', type: sensor_msgs/msg/BatteryState, stale: 2}\n"
        "    full: {expr: '/battery.percentage >= 0.99', type: sensor_msgs/msg/BatteryState}\n"
    )
    clock = Clock()
    source = TopicConditions(rb.ros.conditions, clock)
    assert source.value("low") is None and source.value("other") is None
    source.receive(rb.ros.conditions, BatteryState(percentage=0.1))
    assert (source.value("low"), source.value("full")) == (True, False)
    clock.t += 1.5
    assert source.value("low") is True
    clock.t += 1.0
    assert source.value("low") is None  # older than 2 s: unknown
    assert source.value("full") is False  # no staleness limit
    source.receive(rb.ros.conditions, BatteryState(percentage=0.5))
    assert source.value("low") is False


def test_feedback_atoms_read_the_latest_feedback_by_name_or_action_part() -> None:
    from test_msgs.action import Fibonacci

    board = FeedbackBoard()
    assert board.value("goto_A.feedback.sequence.1>0") is None
    board.update("goto_A", "goto", Fibonacci.Feedback(sequence=[0, 1, 1]))
    assert board.value("goto_A.feedback.sequence.1>0") is True
    assert board.value("goto.feedback.sequence.2<1") is False
    assert board.value("goto_A.feedback.sequence.9>0") is None
    assert board.value("goto_A.feedback.bogus field") is None
    board.clear("goto_A")
    assert board.value("goto_A.feedback.sequence.1>0") is None


def test_events_from_the_string_topic_are_posted_once_to_the_running_plan() -> None:
    from std_msgs.msg import String

    clock = VirtualClock(dt=0.1)
    kb = KnowledgeBase(clock)
    current = {"kb": None}
    topic = EventTopic(EventsConfig(), lambda: current["kb"])
    topic.receive(String(data="personHere"))  # no plan runs: dropped
    current["kb"] = kb
    topic.receive(String(data="  personHere \n"))
    kb.begin_step(1)
    assert kb.value("personHere") is True
    kb.begin_step(2)
    assert kb.value("personHere") is False  # consumed by the step that read it


# -- status and PNP's active places ---------------------------------------------------------------------


def test_status_sink_publishes_pnp_active_places_and_json_status() -> None:
    import json

    plan = load_plan(PLANS / "choices.yaml")
    published: dict[str, list[str]] = {"events": [], "status": [], "places": []}
    sink = StatusSink(published["events"].append, published["status"].append, published["places"].append)
    clock = VirtualClock(dt=0.1)
    kb = KnowledgeBase(clock)
    kb.set("goOn", True)
    runner = Runner(plan, scripted_factory({}, 2), clock, [sink], kb)
    result = runner.run(max_steps=50)
    assert result.result == "goal"
    places = published["places"]
    assert places[0] == "init" and places[-1] == "goal"
    assert "left.exec;" in places
    assert all(p.endswith(";") for p in places[1:-1])
    status = [json.loads(s) for s in published["status"]]
    assert status[-1]["state"] == "goal" and status[-1]["outcome"] == "done"
    assert any(s["running"] and s["running"][0]["action"] == "left" for s in status)
    kinds = {json.loads(e)["event"] for e in published["events"]}
    assert {"run_started", "action_started", "action_ended", "marking_changed", "run_ended"} <= kinds
    assert "step_done" not in kinds
    assert active_places_text(runner.executor) == "done goal;"


# -- the choice policy ------------------------------------------------------------------------------------


def test_a_policy_switch_applies_from_the_next_choice_point_on() -> None:
    plan = load_plan(PLANS / "choices.yaml")
    control = PolicyControl([plan], "static", seed=3)
    assert control.request("bogus") is not None
    kb = KnowledgeBase(VirtualClock())
    chosen: list[str | None] = []

    class Watch:
        def on_event(self, ev: object) -> None:
            by = getattr(ev, "chosen_by", None)
            if by is not None:
                chosen.append(by)
            if getattr(ev, "kind", None) == "end" and getattr(ev, "action", "") in ("left", "right"):
                assert control.request("random") is None  # while waiting for goOn

    ex = Executor(plan, scripted_factory({}, 2), kb, observers=[kb, PolicySwitcher(control), Watch()])
    from pnpy.engagement.base import ScriptedSource
    from pnpy.runtime.monitors.engagement import EngagementMonitor

    control.begin(ex, EngagementMonitor(ScriptedSource([])), lambda: 0.0)
    for _ in range(6):
        ex.step()
    kb.set("goOn", True)
    ex.run(50)
    assert ex.status == "goal"
    assert chosen == ["static", "random"]
    assert control.name == "random"


def test_static_is_the_only_policy_without_choice_points() -> None:
    control = PolicyControl([load_plan(PLANS / "hang.yaml")])
    assert control.session is None
    assert "only the static policy" in (control.request("ucbvi") or "")
    assert control.request("static") is None


# -- finding plans ----------------------------------------------------------------------------------------------


def test_plans_are_found_by_name_file_or_instance() -> None:
    folder = PlanFolder(REPO / "plans" / "examples")
    assert folder.find("death").name == "death"
    assert folder.find("tour.yaml#tools").name == "tools"
    assert folder.find(str(PLANS / "hang.yaml")).name == "hang"
    from pnpy.core.diagnostics import PlanError

    with pytest.raises(PlanError, match="no plan named 'nowhere'.*death"):
        folder.find("nowhere")
    with pytest.raises(PlanError, match="defines 4 plans"):
        folder.find("tour.yaml")


def test_pnpy_ros_check_loads_bindings_and_binds_plans(tmp_path: Path) -> None:
    from tests.helpers import run_cli

    good = tmp_path / "good.yaml"
    good.write_text("ros:\n  actions:\n    fibHang: {type: test_msgs/action/Fibonacci, name: /f, goal: {order: 1}}\n")
    r = run_cli("ros", "check", str(good), str(PLANS / "hang.yaml"))
    assert r.code == 0 and "hang.yaml#hang: ok" in r.out, r.err
    bad = tmp_path / "bad.yaml"
    bad.write_text("ros:\n  actions:\n    fibHang: {type: test_msgs/action/Fibonaci, name: /f}\n")
    r = run_cli("ros", "check", str(bad))
    assert r.code == 1 and r.err.startswith(f"{bad}:3:21: ")


def test_pnpy_ros_run_without_rclpy_is_a_usage_error(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import sys

    from tests.helpers import run_cli

    monkeypatch.setitem(sys.modules, "rclpy", None)  # as on a machine without ROS
    r = run_cli("ros", "run", str(PLANS / "hang.yaml"), "--bindings", str(tmp_path / "b.yaml"))
    assert r.code == 2 and "rclpy is not importable" in r.err


def test_museum_robot_bindings_check_up_to_the_robots_own_interfaces() -> None:
    """plans/museum/robot.bindings.yaml is well formed and binds every action of the tours; on
    a machine without Nav2 the only complaint is the missing nav2_msgs package."""
    import subprocess
    import sys

    from tests.helpers import ROOT

    proc = subprocess.run(
        [sys.executable, "-m", "pnpy.cli", "ros", "check", str(ROOT / "plans/museum/robot.bindings.yaml"),
         str(ROOT / "plans/museum/tour.yaml") + "#death"],
        capture_output=True, text=True, timeout=120, cwd=ROOT,
    )
    try:
        import nav2_msgs  # noqa: F401
    except ImportError:
        assert proc.returncode == 1
        assert proc.stderr.strip().count("\n") == 0
        assert "robot.bindings.yaml:15:13: unknown interface type 'nav2_msgs/action/NavigateToPose'" in proc.stderr
    else:
        assert proc.returncode == 0, proc.stderr


def test_museum_robot_bindings_are_valid_apart_from_navigation(tmp_path: Path) -> None:
    """The same file with navigation bound to an interface this machine has checks clean: every
    other binding (speech, touchscreen, tracker, engagement) resolves, fields included."""
    import subprocess
    import sys

    from tests.helpers import ROOT

    text = (ROOT / "plans/museum/robot.bindings.yaml").read_text()
    start = text.index("    gotoExhibit_*:")
    end = text.index("      result_timeout: 240\n") + len("      result_timeout: 240\n")
    nav = (
        "    gotoExhibit_*:\n      type: test_msgs/action/Fibonacci\n"
        "      name: navigate_to_pose\n      goal: {order: $exhibit}\n"
    )
    (tmp_path / "robot.bindings.yaml").write_text(text[:start] + nav + text[end:])
    proc = subprocess.run(
        [sys.executable, "-m", "pnpy.cli", "ros", "check", str(tmp_path / "robot.bindings.yaml"),
         str(ROOT / "plans/museum/tour.yaml") + "#death"],
        capture_output=True, text=True, timeout=120, cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
