"""``--control``: the page's stop button goes through the runner's own stop (as a ROS stop
request); without it the server changes nothing; commands are JSON only."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path
from typing import Any

import pytest

from pnpy.viewer.control import NodeControls, RunControls
from pnpy.viewer.drawing import plan_info, plan_svg
from pnpy.viewer.live import LiveFeed, LiveSink
from pnpy.viewer.server import ViewerServer
from tests.helpers.browser import Chromium, chromium_path
from tests.helpers.viewer import ScriptedRun, ring

pytest.importorskip("aiohttp", reason="the viewer needs aiohttp (pip install -e '.[view]')")


async def post(url: str, body: Any, content_type: str = "application/json") -> tuple[int, str]:
    import aiohttp

    async with aiohttp.ClientSession() as session:
        data = body if isinstance(body, str) else json.dumps(body)
        async with session.post(url + "api/control", data=data, headers={"Content-Type": content_type}) as resp:
            return resp.status, await resp.text()


def test_without_control_the_server_changes_nothing() -> None:
    run = ScriptedRun(ring(), [sink := LiveSink()])
    run.step(2)
    with ViewerServer(LiveFeed(sink), plan_info(run.runner.plan), None, port=0) as server:
        status, _ = asyncio.run(post(server.url, {"command": "stop"}))
        info = json.loads(_get(server.url + "api/plan"))
    assert status == 404 and "control" not in info  # no such route at all
    assert not run.runner.stop_event.is_set() and run.step(3) == "running"
    run.close()


def test_the_stop_command_stops_the_run_through_the_runner() -> None:
    run = ScriptedRun(ring(), [sink := LiveSink()])
    run.step(2)
    controls = RunControls()
    controls.attach(run.runner)
    with ViewerServer(LiveFeed(sink), plan_info(run.runner.plan), None, port=0, controls=controls) as server:
        info = json.loads(_get(server.url + "api/plan"))
        assert info["control"] == {"policies": [], "start": False}
        status, text = asyncio.run(post(server.url, {"command": "start", "plan": "other.yaml"}))
        assert status == 200 and json.loads(text)["ok"] is False and "runs its one plan" in json.loads(text)["message"]
        assert asyncio.run(post(server.url, {"command": "stop"}, "text/plain"))[0] == 415  # a form of another site
        assert asyncio.run(post(server.url, "{not json"))[0] == 400
        assert asyncio.run(post(server.url, {"command": "reboot"}))[0] == 400
        status, text = asyncio.run(post(server.url, {"command": "policy", "policy": "ucbvi"}))
        assert status == 400 and "cannot switch" in json.loads(text)["message"]
        assert not run.runner.stop_event.is_set()
        status, text = asyncio.run(post(server.url, {"command": "stop"}))
        assert status == 200 and json.loads(text) == {"ok": True, "message": "stopping ring6"}
    result = run.runner.run(max_steps=100)  # the run loop applies the stop before its next step
    assert (result.stopped, result.outcome, result.steps) == ("stopped", "stopped", 2)
    assert controls.stop() == (False, "no run is going on")
    run.close()


def test_node_controls_use_the_nodes_stop_and_policy_request() -> None:
    calls: list[str] = []

    class Policy:
        def request(self, name: str) -> str | None:
            calls.append(name)
            return None if name == "greedy" else f"unknown policy {name!r}"

    controls = NodeControls(Policy(), ("static", "greedy"))
    assert controls.stop() == (False, "the node is not up yet") and controls.start("tour") == (False, "the node is not up yet")
    controls.attach(lambda why: (calls.append(why) or True, "stopping tour"), lambda spec: (calls.append(spec) or True, "queued"))
    assert controls.policies() == ("static", "greedy") and controls.can_start()
    assert controls.stop() == (True, "stopping tour") and controls.switch_policy("greedy") is None
    assert controls.start("art") == (True, "queued")
    assert controls.switch_policy("nope") == "unknown policy 'nope'"
    assert calls == ["stop requested from the viewer", "greedy", "art", "nope"]


@pytest.mark.skipif(chromium_path() is None, reason="no Chromium on PATH (apt-get install chromium)")
def test_the_pages_stop_button_stops_the_run(tmp_path: Path, shots: Path) -> None:
    run = ScriptedRun(ring(), [sink := LiveSink()])
    run.step(3)
    controls = RunControls()
    controls.attach(run.runner)
    plan = run.runner.plan

    async def scenario(server: ViewerServer) -> None:
        async with Chromium(tmp_path) as browser:
            page = await browser.open(server.url)
            await page.wait_for("window.pnpyView.frames > 0 && !document.getElementById('control').hidden")
            assert await page.evaluate("document.getElementById('policy-control').hidden") is True  # nothing to switch
            assert await page.evaluate("document.getElementById('start-control').hidden") is True  # nor to start
            await page.evaluate("document.getElementById('stop').click()")
            await page.wait_for("(window.pnpyView.lastCommand || {}).status === 200")
            assert await page.evaluate("document.getElementById('control-message').textContent") == "stopping ring6"
            await page.screenshot(shots / "control.png")

    with ViewerServer(LiveFeed(sink), plan_info(plan), plan_svg(plan), port=0, controls=controls) as server:
        asyncio.run(scenario(server))
    assert run.runner.stop_event.is_set()
    assert run.runner.run(max_steps=100).outcome == "stopped"
    run.close()


def _get(url: str) -> str:
    import urllib.request

    with urllib.request.urlopen(url, timeout=30) as resp:
        return str(resp.read().decode())
