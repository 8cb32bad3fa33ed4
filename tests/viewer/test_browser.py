"""The viewer's page in a real headless Chromium (over CDP): it follows a scripted live run,
replays a log, and watches a small museum study. Screenshots go to the test's folder (and $PNPY_VIEWER_SCREENSHOTS)."""

from __future__ import annotations

import asyncio
import json
import threading
from pathlib import Path

import pytest

from pnpy.museum.study import StudyConfig, run_study
from pnpy.runtime.monitors.jsonl import JsonlLog
from pnpy.viewer.drawing import plan_info, plan_svg
from pnpy.viewer.live import LiveFeed, LiveSink
from pnpy.viewer.replay import ReplayFeed, read_log
from pnpy.viewer.server import ViewerServer
from pnpy.viewer.study import StudyFeed, StudyWatch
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


def test_study_page_switches_plans_grows_the_weekly_figures_and_shows_choices(tmp_path: Path, shots: Path) -> None:
    watch = StudyWatch()
    cfg = StudyConfig(out=tmp_path / "study", static=160, learning=160, evaluation=0, verification=0, figures=False,
                      progress=False, reference=False)
    study = threading.Thread(target=run_study, args=(cfg,), kwargs={"echo": lambda _: None, "watch": watch})
    view = "window.pnpyView"

    async def scenario(server: ViewerServer) -> None:
        async with Chromium(tmp_path) as browser:
            page = await browser.open(server.url)
            await page.wait_for(f"{view}.frames > 0")
            study.start()  # the page watches from the first tour on
            await page.wait_for(f"{view}.frame.study && {view}.frame.study.weeks.length >= 2", timeout=120)
            await page.screenshot(shots / "study-live.png")
            await page.wait_for(f"{view}.frame.study.ended", timeout=120)
            study.join()
            await page.screenshot(shots / "study-end.png")
            drawn = await page.evaluate(f"{view}.plansDrawn")
            assert len(set(drawn)) >= 2, drawn  # the page switched drawings as tours of other plans ran
            assert set(drawn) <= set(watch.plans)
            assert await page.evaluate(f"{view}.info.plan") == await page.evaluate(f"{view}.frame.plan")
            assert await page.evaluate("document.querySelectorAll('#net g.node').length") > 0
            weeks = await page.evaluate(f"{view}.weeksSeen")
            assert weeks == sorted(weeks) and weeks[-1] == 4 and len(weeks) >= 3, weeks  # grew as tours finished
            bars = await page.evaluate(
                "JSON.stringify([...document.querySelectorAll('#weekly-exhibits rect.week')].map((r) => r.dataset.phase))")
            assert json.loads(bars) == ["static", "static", "learning", "learning"]
            rows = await page.evaluate(
                "JSON.stringify([...document.querySelectorAll('#phases tbody tr')].map((tr) => tr.dataset.phase))")
            assert json.loads(rows) == ["static", "learning"]
            assert "tour 320 of 320" in await page.evaluate("document.getElementById('study-status').textContent")
            assert await page.evaluate("document.querySelector('#engagement path.signal') !== null")
            # the choice panel: C_s with Q, bonus and count, the option taken marked
            assert await page.evaluate("document.getElementById('choices-panel').hidden") is False
            head = await page.evaluate("[...document.querySelectorAll('#choices li:first-child th')].map((th) => th.textContent)")
            assert head == ["C_s", "Q", "bonus", "N"]
            first = json.loads(await page.evaluate(
                "JSON.stringify([...document.querySelectorAll('#choices li:first-child tr[data-action]')]"
                ".map((tr) => [tr.className, ...[...tr.children].map((td) => td.textContent)]))"))
            assert sum(row[0] == "taken" for row in first) == 1
            for _, _action, q, bonus, count in first:
                float(q), float(count)  # numbers, as UCBVI weighed them
                assert bonus == "untried" or float(bonus) >= 0
            assert "ucbvi took" in await page.evaluate("document.querySelector('#choices li .choice-head').textContent")

    with ViewerServer(StudyFeed(watch), plan_info(None), None, port=0, plans=watch.plans) as server:
        asyncio.run(scenario(server))


def test_store_replay_page_steps_through_episodes(tmp_path: Path, shots: Path, study_store: Path) -> None:
    from tests.viewer.test_episodes import replay_of

    feed = replay_of(study_store)
    first = feed.episodes[0]
    other = next(i for i, ep in enumerate(feed.episodes) if ep.plan != first.plan)
    view = "window.pnpyView"
    slider = "document.getElementById('slider')"
    current = "(document.querySelector('#episode-steps tr.current') || {dataset: {}}).dataset.action || ''"

    async def scenario(server: ViewerServer) -> None:
        async with Chromium(tmp_path) as browser:
            page = await browser.open(server.url)
            await page.wait_for(f"{view}.frames > 0 && {view}.frame.episode !== undefined")
            assert int(await page.evaluate(f"{slider}.max")) == feed.positions - 1
            assert await page.evaluate(f"{view}.info.plan") == first.plan
            assert await page.evaluate(current) == first.steps[0].action
            assert await page.evaluate("document.getElementById('episode-panel').hidden") is False

            await page.evaluate(f"{slider}.value = '2'; {slider}.dispatchEvent(new Event('input'))")
            await page.wait_for(f"{view}.frame.position === 2")
            assert await page.evaluate(current) == first.steps[2].action
            await shows(page, ACTIVE, sorted(f"{r['place']} {r['action']}" for r in feed.frame_at(2)["running"]))
            await page.screenshot(shots / "store-step.png")

            for index in range(1, other + 1):  # episode by episode to one of another plan: its drawing replaces the first
                await page.evaluate("document.getElementById('episode-next').click()")
                await page.wait_for(f"{view}.frame.episode.index === {index} && {view}.frame.episode.current === 0")
            assert await page.evaluate(f"{view}.info.plan") == feed.episodes[other].plan
            assert await page.evaluate(current) == feed.episodes[other].steps[0].action
            await page.evaluate("document.getElementById('episode-prev').click()")
            await page.wait_for(f"{view}.frame.episode.index === {other - 1} && {view}.frame.episode.current === 0")

            end = feed.starts[other] - 2  # the last step of the episode before
            await page.evaluate(f"{slider}.value = '{end}'; {slider}.dispatchEvent(new Event('input'))")
            await page.wait_for(f"{view}.frame.position === {end}")
            await page.evaluate("document.getElementById('play').click()")
            await page.wait_for(f"{view}.frame.position >= {end + 2}")  # play went on into the next episode
            await page.evaluate("document.getElementById('play').click()")
            await page.screenshot(shots / "store-play.png")

    with ViewerServer(feed, plan_info(feed.plans[first.plan]), plan_svg(feed.plans[first.plan]), port=0,
                      plans=feed.plans) as server:
        asyncio.run(scenario(server))
