"""``pnpy ros run --view`` without ROS: the node is a stand-in that runs two plans with the sinks
the command gives each run; the page follows the latest run and is served until Ctrl-C."""

from __future__ import annotations

import json
import urllib.request
from collections.abc import Callable, Sequence
from typing import Any

import pytest

import pnpy.cli.ros as ros_cli
import pnpy.cli.view as view_cli
import pnpy.ros.node as node
from pnpy.cli import main
from tests.helpers.viewer import ScriptedRun, two_actions


class _Prepared:
    def __init__(self) -> None:
        self.first = two_actions()
        self.closed = False

    def close(self) -> None:
        self.closed = True


def test_ros_run_view_follows_every_run_of_the_node(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    prepared = _Prepared()
    runs: list[list[Any]] = []

    def serve(
        options: Any, ros_args: Sequence[str], ready: Any, sinks: Callable[[], list[Any]], node_name: str, on_node: Any = None
    ) -> int:
        for first, second in (("a_2", "b_2"), ("c_3", "d_3")):  # two start requests
            extra = sinks()
            runs.append(extra)
            run = ScriptedRun(two_actions(first, second), extra)
            assert run.step(50) == "goal"
            run.runner.monitors.close()
        return 0

    seen: list[dict[str, Any]] = []

    def wait_forever(notice: str | None = None) -> None:  # the page while the command waits for Ctrl-C
        url = capsys.readouterr().err.split("live viewer at ")[1].split()[0]
        with urllib.request.urlopen(url + "api/frame", timeout=30) as resp:
            seen.append(json.loads(resp.read()))

    monkeypatch.setattr(ros_cli, "_need_rclpy", lambda: None)
    monkeypatch.setattr(node, "prepare", lambda options: prepared)
    monkeypatch.setattr(node, "serve", serve)
    monkeypatch.setattr(view_cli, "wait_forever", wait_forever)
    code = main(["ros", "run", "plan.yaml", "--bindings", "robot.yaml", "-q", "--view", "0"])
    assert code == 0
    live = [s for s in runs[0] if type(s).__name__ == "LiveSink"]
    assert len(live) == 1 and all(live[0] in extra for extra in runs)  # one sink, in every run's sinks
    assert live[0].runs == 2
    [frame] = seen
    assert frame["result"] == {"result": "goal", "outcome": "goal"} and frame["marking"] == {"ok": 1}
    assert [e["action"] for e in frame["events"] if e["kind"] == "start"] == ["d_3", "c_3"]  # the latest run only
