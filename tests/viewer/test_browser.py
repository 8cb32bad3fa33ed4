"""The viewer's page in a real headless Chromium (over CDP): it follows a scripted live run and
replays a log. Screenshots go to the test's folder (and $PNPY_VIEWER_SCREENSHOTS)."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import pytest

from pnpy.runtime.monitors.jsonl import JsonlLog
from pnpy.viewer.drawing import plan_info, plan_svg
from pnpy.viewer.live import LiveFeed, LiveSink
from pnpy.viewer.replay import ReplayFeed, read_log
from pnpy.viewer.server import ViewerServer
from tests.helpers.browser import Chromium, Page, chromium_path
from tests.helpers.viewer import ScriptedRun, two_actions

pytestmark = pytest.mark.skipif(chromium_path() is None, reason="no Chromium on PATH (apt-get install chromium)")

MARKED = "JSON.stringify([...document.querySelectorAll('#net g.node.marked')].map((g) => g.dataset.id).sort())"
ACTIVE = (
    "JSON.stringify([...document.querySelectorAll('#net g.node.active')]"
    ".map((g) => g.dataset.id + ' ' + g.querySelector('text.active-label').textContent.split(' ')[0]).sort())"
)
RUNNING = "JSON.stringify([...document.querySelectorAll('#running li[data-action]')].map((li) => li.dataset.action))"
FIRST_EVENT = "(document.querySelector('#events li') || {}).textContent || ''"


async def shows(page: Page, expression: str, expected: object) -> None:
    """Wait until the page's ``expression`` (JSON text) is ``expected``."""
    want = json.dumps(expected, separators=(",", ":"))
    try:
        await page.wait_for(f"({expression}) === {json.dumps(want)}", timeout=30)
    except TimeoutError:
        raise AssertionError(f"{expression}: {await page.evaluate(expression)}, expected {want}") from None


def test_live_page_follows_a_scripted_run_in_two_browsers(tmp_path: Path, shots: Path) -> None:
    plan = two_actions()
    sink = LiveSink()
    run = ScriptedRun(plan, [sink])
    svg = plan_svg(plan)
    assert svg is not None, "Graphviz's dot draws the plan"

    async def scenario(server: ViewerServer) -> None:
        async with Chromium(tmp_path) as browser:
            pages = [await browser.open(server.url), await browser.open(server.url)]
            for page in pages:
                await page.wait_for("window.pnpyView.frames > 0")
                await shows(page, MARKED, [])  # no run yet
            run.step(0)  # the run starts: the initial marking
            for page in pages:
                await shows(page, MARKED, ["init"])

            assert run.step() == "running" and run.running() == ["first_3"]
            for page in pages:
                await shows(page, MARKED, ["a"])
                await shows(page, ACTIVE, ["a first_3"])
                await shows(page, RUNNING, ["first_3"])
            await pages[0].screenshot(shots / "live-first.png")

            run.step(3)
            assert run.running() == ["second_3"]
            for page in pages:
                await shows(page, MARKED, ["b"])
                await shows(page, ACTIVE, ["b second_3"])
                assert "second_3 started" in await page.evaluate(FIRST_EVENT)
            fired = await pages[0].evaluate("[...document.querySelectorAll('#net g.node.fired')].map((g) => g.dataset.id)")
            assert "t_b" in fired, fired
            await pages[0].screenshot(shots / "live-second.png")

            assert run.step(10) == "goal"
            for page in pages:
                await shows(page, MARKED, ["ok"])
                await shows(page, ACTIVE, [])
                await page.wait_for("document.getElementById('result').textContent === 'goal: goal'")
            await pages[1].screenshot(shots / "live-goal.png")

    with ViewerServer(LiveFeed(sink), plan_info(plan), svg, port=0) as server:
        asyncio.run(scenario(server))
    run.close()
    assert sorted(p.name for p in shots.glob("*.png")) == ["live-first.png", "live-goal.png", "live-second.png"]
    assert sink.dropped == 0


def test_replay_page_steps_through_a_log(tmp_path: Path, shots: Path) -> None:
    plan = two_actions()
    log = tmp_path / "run.jsonl"
    run = ScriptedRun(plan, [JsonlLog(log)])
    assert run.step(20) == "goal"
    run.close()
    feed = ReplayFeed(read_log(log))

    async def scenario(server: ViewerServer) -> None:
        async with Chromium(tmp_path) as browser:
            page = await browser.open(server.url)
            await page.wait_for("window.pnpyView.frames > 0")
            assert await page.evaluate("document.getElementById('replay').hidden") is False
            await shows(page, MARKED, ["init"])
            slider = "document.getElementById('slider')"
            assert int(await page.evaluate(f"{slider}.max")) == feed.positions - 1

            async def seek(position: int) -> None:
                await page.evaluate(f"{slider}.value = '{position}'; {slider}.dispatchEvent(new Event('input'))")
                await page.wait_for(f"window.pnpyView.frame.position === {position}")

            await seek(1)
            await shows(page, MARKED, ["a"])
            await shows(page, ACTIVE, ["a first_3"])
            await seek(2)
            await shows(page, MARKED, ["b"])
            await shows(page, ACTIVE, ["b second_3"])
            await page.screenshot(shots / "replay-second.png")
            await seek(0)
            await shows(page, MARKED, ["init"])
            await page.evaluate("document.getElementById('play').click()")
            await page.wait_for("document.getElementById('result').textContent === 'goal: goal'")
            await shows(page, MARKED, ["ok"])
            await page.wait_for("document.getElementById('play').textContent === 'Play'")  # it stops at the end

    with ViewerServer(feed, plan_info(plan), plan_svg(plan), port=0) as server:
        asyncio.run(scenario(server))
