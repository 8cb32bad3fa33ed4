"""The ROS 2 bridge end to end: real rclpy nodes over real DDS, each in its own process.

A module fixture starts the test servers (tests/helpers/ros/servers.py: Fibonacci action servers
that succeed, abort, reject or hang, Trigger services, a screen topic) on a domain of their own;
each test runs the pnpy node (``pnpy ros run`` or the node executable) against them, with a
publisher process for conditions and engagement where needed, and reads what happened from
the node's JSONL log, its exit status, the servers' record, and the node's latched topics.
Every process is started in a fixture or a ``with`` block that kills and reaps it, pass or fail.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from tests.helpers import ROOT

pytest.importorskip("rclpy", reason="the ROS 2 bridge needs rclpy (system ROS 2, or pip install 'pnpy[ros]')")

REPO = ROOT
HELPERS = REPO / "tests" / "helpers" / "ros"
PLANS = HELPERS / "plans"
PY = sys.executable
LIMIT = 90.0
"""Safety limit (seconds) for one pnpy run; a normal run takes a few seconds."""


@dataclass
class Ros:
    domain: int
    env: dict[str, str]
    tmp: Path
    prefix: str
    record: Path

    def bindings(self, name: str, text: str) -> Path:
        path = self.tmp / name
        path.write_text(text.replace("{P}", self.prefix), encoding="utf-8")
        return path

    def recorded(self) -> list[dict[str, Any]]:
        if not self.record.exists():
            return []
        return [json.loads(line) for line in self.record.read_text().splitlines() if line.strip()]


@contextmanager
def spawn(args: list[str], env: dict[str, str], log: Path, ready: bool = True) -> Iterator[subprocess.Popen]:
    """Start a helper process; always terminate and reap it. With ``ready``, wait for READY."""
    err = open(log, "w")
    out = subprocess.PIPE if ready else err
    proc = subprocess.Popen([str(a) for a in args], env=env, stdout=out, stderr=err, text=True, cwd=REPO)
    try:
        if ready:
            deadline = time.monotonic() + 30
            line = ""
            while time.monotonic() < deadline and "READY" not in line:
                if proc.poll() is not None:
                    raise AssertionError(f"{args[1]} exited with {proc.returncode}: {log.read_text()}")
                r, _, _ = select.select([proc.stdout], [], [], 0.5)
                if r:
                    line = proc.stdout.readline()  # type: ignore[union-attr]
            assert "READY" in line, f"{args[1]} did not start: {log.read_text()}"
        yield proc
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)
        if ready and proc.stdout is not None:
            proc.stdout.close()
        err.close()


@pytest.fixture(scope="module")
def ros(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Ros]:
    domain = 20 + os.getpid() % 200
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    env.pop("ROS_LOCALHOST_ONLY", None)
    tmp = tmp_path_factory.mktemp("ros")
    prefix = f"/pnpy_test_{os.getpid()}"
    record = tmp / "record.jsonl"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        mp.delenv("ROS_LOCALHOST_ONLY", raising=False)
        with spawn([PY, HELPERS / "servers.py", "--prefix", prefix, "--record", record], env, tmp / "servers.log"):
            yield Ros(domain, env, tmp, prefix, record)


def run_pnpy(ros: Ros, *args: Any) -> subprocess.CompletedProcess:
    """``pnpy ros run ...`` as a real process (killed if it outlives the safety limit)."""
    return subprocess.run(
        [PY, "-m", "pnpy.cli", "ros", "run", *map(str, args)],
        env=ros.env,
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=LIMIT,
    )


def plan_args(plan: Any, bindings: Path, log: Path, name: str, *more: Any) -> list[Any]:
    """The arguments of ``pnpy ros run`` for ``plan`` at 40 Hz, logging to ``log``, quiet, as node ``name``."""
    return [plan, "--bindings", bindings, "--rate", 40, "--log", log, "-q", "--name", name, *more]


def read_log(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def ended(log: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """action name -> its (last) action_ended event."""
    return {e["action"]: e for e in log if e["event"] == "action_ended"}


def chosen_by(log: list[dict[str, Any]]) -> list[str]:
    return [policy for e in log if e["event"] == "marking_changed" for policy in e["chosen_by"].values()]


# -- the museum-like tour ----------------------------------------------------------------------

TOUR_BINDINGS = """\
timeout: 30
ros:
  server_timeout: 20
  actions:
    gotoExhibit_*:                 # Nav2 on the robot; here a Fibonacci server
      type: test_msgs/action/Fibonacci
      name: {P}/fib_ok
      goal: {order: $exhibit}
    "*":
      type: test_msgs/action/Fibonacci
      name: {P}/fib_ok
      goal: {order: 1}
  conditions:                      # the touchscreen's stop button and the person tracker
    stopPressed: {P}/stop_pressed
    visitorLeft: {P}/visitor_left
  engagement: {P}/engagement
"""


def test_tour_runs_over_ros_to_its_goal(ros: Ros) -> None:
    bindings = ros.bindings("tour.ros.yaml", TOUR_BINDINGS)
    log = ros.tmp / "tour.jsonl"
    store = ros.tmp / "tour.sqlite"
    with spawn(
        [PY, HELPERS / "publisher.py", "--float", f"{ros.prefix}/engagement=0.8",
         "--bool", f"{ros.prefix}/stop_pressed=false", "--bool", f"{ros.prefix}/visitor_left=false"],
        ros.env,
        ros.tmp / "pub_tour.log",
    ):
        r = run_pnpy(ros, *plan_args("plans/museum/tour.yaml#death", bindings, log, "pnpy_tour", "--store", store))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "goal reached: ended" in r.stdout
    events = read_log(log)
    done = ended(events)
    assert done["describeTour"]["status"] == "finished" and done["endTour"]["status"] == "finished"
    assert [int(name.split("_")[1]) for name in done if name.startswith("gotoExhibit_")] == [1, 2, 3, 4, 5, 6]
    assert all(e["status"] == "finished" for e in done.values())
    goals = [e["goal"] for e in ros.recorded() if e.get("server") == "fib_ok"]
    assert {1, 2, 3, 4, 5, 6} <= set(goals)  # gotoExhibit_k sent order=k: the goal came from the plan's params
    levels = {e["level"] for e in events if e["event"] == "action_engagement" and e["count"]}
    assert levels <= {"HIGH"}  # 0.8 from the engagement topic, wherever samples came in time
    from pnpy.learning.store import EpisodeStore

    with EpisodeStore(store, read_only=True) as s:
        (episode,) = list(s.episodes())
        assert (episode.plan, episode.policy, episode.outcome) == ("death", "static", "ended")
        assert len(list(s.steps(episode.id))) >= 8  # one learning step per learnable action started


# -- how ROS actions fail ------------------------------------------------------------------------

FAILURE_BINDINGS = """\
ros:
  server_timeout: 20
  actions:
    fibAbort: {type: test_msgs/action/Fibonacci, name: {P}/fib_abort, goal: {order: 3}}
    fibReject: {type: test_msgs/action/Fibonacci, name: {P}/fib_reject, goal: {order: 3}}
    fibHang: {type: test_msgs/action/Fibonacci, name: {P}/fib_hang, goal: {order: 77}}
    screenOff: {type: std_srvs/srv/Trigger, name: {P}/trigger_fail}
    screenOn: {type: std_srvs/srv/Trigger, name: {P}/trigger_ok}
    show_*: {type: std_msgs/msg/String, name: {P}/screen, message: {data: "${text}!"}}
    fib_*:
      type: test_msgs/action/Fibonacci
      name: {P}/fib_ok
      goal: {order: $order}
      result: {longFib: "sequence[4] == 3"}
  engagement: null
"""


def test_aborted_rejected_timed_out_and_failed_calls_fail_with_their_reason(ros: Ros) -> None:
    bindings = ros.bindings("failures.ros.yaml", FAILURE_BINDINGS)
    log = ros.tmp / "failures.jsonl"
    r = run_pnpy(ros, *plan_args(PLANS / "failures.yaml", bindings, log, "pnpy_failures"))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "goal reached: long" in r.stdout  # the result fluent longFib was set from the result
    done = ended(read_log(log))
    assert (done["fibAbort"]["status"], done["fibAbort"]["reason"]) == ("failed", "aborted")
    assert (done["fibReject"]["status"], done["fibReject"]["reason"]) == ("failed", "rejected")
    assert (done["fibHang"]["status"], done["fibHang"]["reason"]) == ("failed", "timeout")
    assert (done["screenOff"]["status"], done["screenOff"]["reason"]) == ("failed", "failed: the screen is off")
    assert done["screenOn"]["status"] == "finished"
    assert done["show_hello"]["status"] == "finished"
    seen = ros.recorded()
    assert {"server": "fib_hang", "canceled": 77} in [{k: v for k, v in e.items() if k != "t"} for e in seen]
    assert {"server": "screen", "data": "hello!"} in [{k: v for k, v in e.items() if k != "t"} for e in seen]


def test_an_aborted_goal_nothing_handles_ends_the_run(ros: Ros) -> None:
    bindings = ros.bindings("unhandled.ros.yaml", FAILURE_BINDINGS)
    log = ros.tmp / "unhandled.jsonl"
    r = run_pnpy(ros, *plan_args(PLANS / "unhandled.yaml", bindings, log, "pnpy_unhandled"))
    assert r.returncode == 3, r.stdout + r.stderr
    assert "plan failed: outcome failed" in r.stdout
    events = read_log(log)
    assert ended(events)["fibAbort"]["reason"] == "aborted" and "screenOn" not in ended(events)
    assert events[-1]["event"] == "run_ended" and events[-1]["outcome"] == "failed"


DIE_BINDINGS = """\
ros:
  server_timeout: 20
  actions:
    fibDie: {type: test_msgs/action/Fibonacci, name: {P}/fib_die, goal: {order: 5}, result_timeout: 2}
  engagement: null
"""


def test_server_dying_in_the_middle_of_a_goal_fails_the_action(ros: Ros) -> None:
    bindings = ros.bindings("die.ros.yaml", DIE_BINDINGS)
    log = ros.tmp / "die.jsonl"
    with spawn(
        [PY, HELPERS / "dying_server.py", "--prefix", ros.prefix, "--record", ros.record], ros.env, ros.tmp / "die.log"
    ) as server:
        r = run_pnpy(ros, *plan_args(PLANS / "die.yaml", bindings, log, "pnpy_die"))
        assert server.wait(10) == 17  # it really died, in the middle of the goal
    assert r.returncode == 0, r.stdout + r.stderr
    assert "goal reached: recovered" in r.stdout
    died = ended(read_log(log))["fibDie"]
    assert died["status"] == "failed" and died["reason"] in ("timeout", "lost")
    assert any(e.get("server") == "fib_die" for e in ros.recorded())


FEEDBACK_BINDINGS = """\
ros:
  server_timeout: 20
  actions:
    fibWatch: {type: test_msgs/action/Fibonacci, name: {P}/fib_slow, goal: {order: 41}}
  engagement: null
"""


def test_guards_read_goal_feedback_and_ending_a_running_goal_cancels_it(ros: Ros) -> None:
    bindings = ros.bindings("feedback.ros.yaml", FEEDBACK_BINDINGS)
    log = ros.tmp / "feedback.jsonl"
    r = run_pnpy(ros, *plan_args(PLANS / "feedback.yaml", bindings, log, "pnpy_feedback"))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "goal reached: enough" in r.stdout  # fibWatch.feedback.sequence.5>3 held while the goal ran
    assert ended(read_log(log))["fibWatch"]["status"] == "ended"  # cut short by the plan
    deadline = time.monotonic() + 20
    while not any(e.get("canceled") == 41 for e in ros.recorded()) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert any(e.get("canceled") == 41 for e in ros.recorded())


# -- control -------------------------------------------------------------------------------------

HANG_BINDINGS = """\
ros:
  server_timeout: 20
  actions:
    fibHang: {type: test_msgs/action/Fibonacci, name: {P}/fib_hang, goal: {order: 101}}
  engagement: null
"""


def test_plans_start_by_name_and_a_stop_request_cancels_the_running_goal(ros: Ros) -> None:
    from tests.helpers.ros.observer import Observer

    bindings = ros.bindings("hang.ros.yaml", HANG_BINDINGS)
    observer = Observer(ros.domain, "pnpy_stop")

    def goals() -> int:
        return sum(1 for e in ros.recorded() if e.get("goal") == 101)

    def cancels() -> int:
        return sum(1 for e in ros.recorded() if e.get("canceled") == 101)

    try:
        node_args = [
            PY,
            "-m",
            "pnpy.ros.node",
            "--ros-args",
            "-r",
            "__node:=pnpy_stop",
            "-p",
            f"bindings:={bindings}",
            "-p",
            f"plan_folder:={PLANS}",
            "-p",
            "rate:=40",
        ]
        with spawn(node_args, ros.env, ros.tmp / "node_stop.log", ready=False) as node:
            observer.wait_for(lambda: any(s.get("state") == "idle" for s in observer.status), 40, "the node, idle")
            # by name, from the plan folder (repeated only if the request was lost to discovery)
            observer.publish_until("/pnpy_stop/start", "hang", lambda: goals() >= 1, 40, "the goal", every=2.0)
            status = observer.wait_for(
                lambda: [s for s in observer.status if s.get("running")], 20, "a status with the running goal"
            )[-1]
            assert status["plan"] == "hang" and status["running"][0]["action"] == "fibHang"
            assert "fibHang.exec" in status["active_places"]
            observer.wait_for(lambda: "fibHang.exec;" in observer.places, 20, "PNP's active places")
            answer = observer.call_stop()
            assert answer.success, answer.message
            observer.wait_for(lambda: cancels() == goals(), 20, "the server to see the cancel")
            outcome = observer.wait_for(lambda: observer.outcomes, 20, "the outcome")[-1]
            assert (outcome["plan"], outcome["result"], outcome["outcome"]) == ("hang", "fail", "stopped")
            observer.wait_for(
                observer.event("cancel_answered", action="fibHang", accepted=True), 20, "the cancel's answer"
            )
            observer.wait_for(lambda: "abort" in observer.places, 20, "PNP's abort")
            assert observer.call_stop().success is False  # nothing runs any more

            sent, ended = goals(), len(observer.outcomes)
            observer.publish_until("/pnp/planToExec", "hang", lambda: goals() > sent, 40, "a new goal", every=2.0)
            observer.publish_until("/pnp/planToExec", "stop", lambda: cancels() == goals(), 20, "its cancel", every=2.0)
            observer.wait_for(lambda: len(observer.outcomes) > ended, 20, "the second outcome")
            node.send_signal(signal.SIGINT)
            assert node.wait(20) == 0
    finally:
        observer.close()


def test_a_stop_request_ends_ros_run_with_exit_3(ros: Ros) -> None:
    """A stop request is a fail outcome (3), as the exit table says; 130 is for SIGINT only."""
    from tests.helpers.ros.observer import Observer

    bindings = ros.bindings("hang3.ros.yaml", HANG_BINDINGS)
    observer = Observer(ros.domain, "pnpy_stop3")
    log = ros.tmp / "stop3.jsonl"
    sent = sum(1 for e in ros.recorded() if e.get("goal") == 101)
    try:
        args = [PY, "-m", "pnpy.cli", "ros", "run", *plan_args(PLANS / "hang.yaml", bindings, log, "pnpy_stop3")]
        with spawn(args, ros.env, ros.tmp / "stop3.log", ready=False) as proc:
            observer.wait_for(lambda: sum(1 for e in ros.recorded() if e.get("goal") == 101) > sent, 40, "the goal")
            assert observer.call_stop().success
            assert proc.wait(30) == 3
        assert read_log(log)[-1]["outcome"] == "stopped"
    finally:
        observer.close()


def test_the_viewers_stop_button_stops_a_ros_run_through_the_node(ros: Ros) -> None:
    """``pnpy ros run --view 0 --control``: the page's stop command (POST /api/control) goes through
    the node's supervisor, as a ``~/stop`` request: the goal is cancelled, the outcome is ``stopped``."""
    pytest.importorskip("aiohttp", reason="the viewer needs aiohttp (pip install -e '.[view]')")
    import re
    import urllib.request

    bindings = ros.bindings("hangv.ros.yaml", HANG_BINDINGS)
    log, err = ros.tmp / "stopview.jsonl", ros.tmp / "stopview.log"
    sent = sum(1 for e in ros.recorded() if e.get("goal") == 101)
    args = [PY, "-m", "pnpy.cli", "ros", "run", *plan_args(PLANS / "hang.yaml", bindings, log, "pnpy_stopview"),
            "--view", 0, "--control"]
    with spawn(args, ros.env, err, ready=False) as proc:
        deadline = time.monotonic() + 40
        while time.monotonic() < deadline and sum(1 for e in ros.recorded() if e.get("goal") == 101) <= sent:
            time.sleep(0.2)
        found = re.search(r"live viewer at (http://127\.0\.0\.1:\d+/)", err.read_text())
        assert found, err.read_text()
        url = found.group(1)
        with urllib.request.urlopen(url + "api/plan", timeout=10) as resp:
            control = json.loads(resp.read())["control"]
        assert control["start"] is True and "greedy" in control["policies"]
        request = urllib.request.Request(url + "api/control", data=b'{"command": "stop"}', method="POST",
                                         headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(request, timeout=10) as resp:
            answer = json.loads(resp.read())
        assert answer["ok"] is True and answer["message"].startswith("stopping"), answer
        while time.monotonic() < deadline and "the node ended" not in err.read_text():
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)  # the page is served until Ctrl-C
        assert proc.wait(30) == 3, err.read_text()
    events = read_log(log)
    assert events[-1]["outcome"] == "stopped"
    assert any(e.get("event") == "action_ended" and e.get("action") == "fibHang" for e in events)


CHOICE_BINDINGS = """\
ros:
  server_timeout: 20
  actions:
    left: {type: test_msgs/action/Fibonacci, name: {P}/fib_ok, goal: {order: 11}}
    right: {type: test_msgs/action/Fibonacci, name: {P}/fib_ok, goal: {order: 12}}
    up: {type: test_msgs/action/Fibonacci, name: {P}/fib_ok, goal: {order: 2}}
    down: {type: test_msgs/action/Fibonacci, name: {P}/fib_ok, goal: {order: 3}}
  engagement: null
"""


def test_policy_switch_applies_from_the_next_choice_point(ros: Ros) -> None:
    from tests.helpers.ros.observer import Observer

    bindings = ros.bindings("choices.ros.yaml", CHOICE_BINDINGS)
    log = ros.tmp / "choices.jsonl"
    observer = Observer(ros.domain, "pnpy_policy")
    try:
        args = [PY, "-m", "pnpy.cli", "ros", "run", *plan_args(PLANS / "choices.yaml", bindings, log, "pnpy_policy")]
        with spawn(args, ros.env, ros.tmp / "node_policy.log", ready=False) as node:
            observer.wait_for(
                lambda: any(e.get("goal") in (11, 12) for e in ros.recorded()), 40, "the first choice's goal"
            )
            observer.publish_until(
                "/pnpy_policy/policy", "random", observer.event("policy_requested"), 30, "the switch"
            )
            observer.publish_until("/pnp/conditionEvent", "goOn", lambda: observer.outcomes, 40, "the outcome")  # PNP's
            outcome = observer.outcomes[-1]
            assert (outcome["result"], outcome["outcome"]) == ("goal", "done")
            assert node.wait(20) == 0
    finally:
        observer.close()
    events = read_log(log)
    assert chosen_by(events) == ["static", "random"]  # the first choice stays static, the next is the new policy's
    assert events[0]["event"] == "run_started" and events[0]["policy"] == "static"


# -- conditions and engagement ---------------------------------------------------------------------

SENSING_BINDINGS = """\
ros:
  server_timeout: 20
  actions:
    fib_*: {type: test_msgs/action/Fibonacci, name: {P}/fib_ok, goal: {order: $order}}
  conditions:
    personHere: {P}/person
    batteryLow: {expr: "{P}/battery.percentage < 0.2", type: sensor_msgs/msg/BatteryState, stale: 5}
    engaged: {expr: "{P}/engagement.data > 0.5", type: std_msgs/msg/Float32}
  engagement: {P}/engagement
"""


def test_guards_read_topics_and_engagement_comes_from_the_detector_topic(ros: Ros) -> None:
    bindings = ros.bindings("sensing.ros.yaml", SENSING_BINDINGS)
    log = ros.tmp / "sensing.jsonl"
    topics = [
        "--bool",
        f"{ros.prefix}/person=true",
        "--battery",
        f"{ros.prefix}/battery=0.1",
        "--float",
        f"{ros.prefix}/engagement=0.9",
    ]
    with spawn([PY, HELPERS / "publisher.py", *topics], ros.env, ros.tmp / "pub_sensing.log"):
        r = run_pnpy(ros, *plan_args(PLANS / "sensing.yaml", bindings, log, "pnpy_sensing"))
    assert r.returncode == 0, r.stdout + r.stderr
    events = read_log(log)
    started = [e["action"] for e in events if e["event"] == "action_started"]
    assert started == ["fib_low", "fib_engage"]  # personHere waited for, batteryLow true (0.1 < 0.2)
    engaged = next(e for e in events if e["event"] == "action_engagement" and e["action"] == "fib_engage")
    assert engaged["count"] >= 1 and engaged["level"] == "HIGH"
    assert engaged["mean"] == pytest.approx(0.9, abs=1e-6)


IMAGE_BINDINGS = """\
ros:
  server_timeout: 20
  actions:
    fib_*: {type: test_msgs/action/Fibonacci, name: {P}/fib_slow, goal: {order: $order}}
  conditions:
    cameraOn: {expr: "{P}/camera.width > 0", type: sensor_msgs/msg/Image}
  engagement: {topic: {P}/camera, type: sensor_msgs/msg/Image, rate: 10}
"""


def test_engagement_from_camera_images_goes_through_pnpys_estimator(ros: Ros) -> None:
    pytest.importorskip("cv2", reason="needs OpenCV (pip install 'pnpy[vision]')")
    bindings = ros.bindings("image.ros.yaml", IMAGE_BINDINGS)
    plan = ros.tmp / "watch.yaml"
    # fib_slow: a feedback every 100 ms, so the action runs 3 s: some 30 frames at 10 Hz, whatever
    # the load (with fib_ok's 0.9 s, a loaded machine's estimator thread could lag past its end)
    plan.write_text("plan: watch\nsteps:\n  - wait: cameraOn\n  - {action: fib, name: fib_watch, params: {order: 30}}\n")
    log = ros.tmp / "image.jsonl"
    with spawn(
        [PY, HELPERS / "publisher.py", "--image", f"{ros.prefix}/camera=rgb8"], ros.env, ros.tmp / "pub_image.log"
    ):
        r = run_pnpy(ros, *plan_args(plan, bindings, log, "pnpy_image"))
    assert r.returncode == 0, r.stdout + r.stderr
    record = next(e for e in read_log(log) if e["event"] == "action_engagement" and e["action"] == "fib_watch")
    assert record["count"] + record["unknown"] >= 3  # frames became samples at 10 Hz (no face in them: unknown)


# -- start-up errors ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "line", "column", "words"),
    [
        (
            "ros:\n  actions:\n    fibHang:\n      type: nav3_msgs/action/Drive\n      name: /x\n",
            4,
            13,
            "unknown interface type",
        ),
        (
            "ros:\n  actions:\n    fibHang:\n      type: test_msgs/action/Fibonacci\n      name: /x\n      goal: {ordr: 3}\n",
            6,
            14,
            "no field 'ordr'",
        ),
    ],
)
def test_bad_bindings_are_a_located_startup_error(ros: Ros, text: str, line: int, column: int, words: str) -> None:
    bindings = ros.bindings(f"bad{line}.ros.yaml", text)
    r = run_pnpy(ros, PLANS / "hang.yaml", "--bindings", bindings)
    assert r.returncode == 1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith(f"{bindings}:{line}:{column}: ") and words in lines[0], lines[0]


def test_node_executable_reports_bad_bindings_the_same_way(ros: Ros) -> None:
    bindings = ros.bindings("bad_node.ros.yaml", 'ros:\n  conditions:\n    door: {expr: "/door.open"}\n')
    r = subprocess.run(
        [PY, "-m", "pnpy.ros.node", "--ros-args", "-p", f"bindings:={bindings}"],
        env=ros.env,
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=LIMIT,
    )
    assert r.returncode == 1
    assert "Traceback" not in r.stderr
    assert f"{bindings}:3:18: " in r.stderr and "no field 'open'" in r.stderr, r.stderr
