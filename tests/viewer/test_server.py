"""The viewer's aiohttp server, spoken to by aiohttp's client: frames as server-sent events to
several clients, a stalled client that costs the run nothing, the replay's frames, read-only routes."""

from __future__ import annotations

import asyncio
import json
import socket
from pathlib import Path
from typing import Any

import pytest

from pnpy.runtime.monitors.jsonl import JsonlLog
from pnpy.viewer.drawing import plan_info, plan_svg
from pnpy.viewer.live import LiveFeed, LiveSink
from pnpy.viewer.replay import ReplayFeed, read_log
from pnpy.viewer.server import ViewerServer
from tests.helpers.viewer import ScriptedRun, ring, two_actions


async def frames(response: Any) -> Any:
    """The frames of a server-sent event stream, one by one."""
    async for line in response.content:
        if line.startswith(b"data: "):
            yield json.loads(line[6:])


async def until(stream: Any, test: Any) -> dict[str, Any]:
    """The first frame of ``stream`` that passes ``test``."""
    async def first() -> dict[str, Any]:
        async for frame in stream:
            if test(frame):
                return dict(frame)
        raise AssertionError("the stream ended")

    return await asyncio.wait_for(first(), 30)


def test_every_client_gets_the_frames_of_the_run() -> None:
    import aiohttp

    plan = two_actions()
    sink = LiveSink()
    run = ScriptedRun(plan, [sink])

    async def scenario(url: str) -> None:
        async with aiohttp.ClientSession() as session:
            a = await session.get(url + "api/stream")
            b = await session.get(url + "api/stream")
            assert a.headers["Content-Type"] == "text/event-stream"
            streams = [frames(a), frames(b)]
            run.step(0)
            for s in streams:
                assert (await until(s, lambda f: f["marking"]))["marking"] == {"init": 1}
            run.step(1)
            for s in streams:
                frame = await until(s, lambda f: f["running"])
                assert frame["marking"] == {"a": 1}
                assert [(r["action"], r["place"]) for r in frame["running"]] == [("first_3", "a")]
                assert frame["events"][0]["kind"] == "start" and frame["events"][0]["action"] == "first_3"
            run.step(10)
            for s in streams:
                frame = await until(s, lambda f: f["result"] is not None)
                assert frame["marking"] == {"ok": 1} and frame["result"] == {"result": "goal", "outcome": "goal"}
                assert [e["kind"] for e in frame["events"][:4]] == ["outcome", "end", "start", "end"]
                assert ["t_ok", 7] in frame["fired"]
            a.close()
            b.close()

    with ViewerServer(LiveFeed(sink), plan_info(plan), plan_svg(plan), port=0) as server:
        asyncio.run(scenario(server.url))
        assert server.frames_dropped == 0
    run.close()


def test_a_stalled_client_loses_old_frames_and_the_run_goes_on() -> None:
    import aiohttp

    plan = ring()
    sink = LiveSink()
    run = ScriptedRun(plan, [sink], dt=0.01)

    async def scenario(server: ViewerServer) -> None:
        stalled = socket.socket()  # connects, asks for the stream, never reads a byte
        stalled.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1024)
        stalled.connect(("127.0.0.1", server.port))
        stalled.sendall(b"GET /api/stream HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")
        async with aiohttp.ClientSession() as session:
            reader = frames(await session.get(server.url + "api/stream"))
            loop = asyncio.get_running_loop()
            deadline = loop.time() + 60
            while server.frames_dropped == 0:
                assert loop.time() < deadline, "the stalled client never filled its queue"
                run.step()
                await asyncio.sleep(0.001)
                await until(reader, lambda f: True)  # the reading client keeps up
            steps = run.runner.executor.step_count
            run.step(20)
            assert run.runner.executor.step_count == steps + 20  # the run did not wait for the stalled client
            frame = await until(reader, lambda f: f["step"] >= steps + 20)
            assert frame["frames_dropped"] >= 1
        stats = json.loads(await asyncio.to_thread(_get, server.url + "api/stats"))
        assert stats["frames_dropped"] >= 1 and stats["unseen_steps"] == 0
        stalled.close()

    with ViewerServer(LiveFeed(sink), plan_info(plan), None, port=0, interval=0.001, client_queue=2) as server:
        asyncio.run(scenario(server))
    run.close()


def _get(url: str) -> str:
    import urllib.request

    with urllib.request.urlopen(url, timeout=30) as resp:
        return str(resp.read().decode())


def test_the_feed_counts_the_steps_whose_events_the_deque_dropped() -> None:
    sink = LiveSink(maxlen=8)
    run = ScriptedRun(ring(), [sink])
    run.step(50)  # nothing drains the deque; each step fires one transition: one bare event (its calls are named from it)
    assert len(sink.queue) == 8 and [type(e).__name__ for e in sink.notes] == ["RunStarted"]  # kept apart
    first = sink.queue[0].step  # type: ignore[attr-defined]
    assert first == 50 - 8 + 1
    feed = LiveFeed(sink)
    frame = feed.poll()
    assert frame["unseen_steps"] == first - 1 and frame["dropped"] == 0 and frame["plan"] == "ring6"
    assert frame["step"] == 50 and sum(frame["marking"].values()) == 1  # the marking comes from the executor
    run.close()


def test_replay_frames_and_read_only_routes(tmp_path: Path) -> None:
    import aiohttp

    plan = two_actions()
    log = tmp_path / "run.jsonl"
    run = ScriptedRun(plan, [JsonlLog(log)])
    run.step(20)
    run.close()
    feed = ReplayFeed(read_log(log))

    async def scenario(url: str) -> None:
        async with aiohttp.ClientSession() as session:
            info = await (await session.get(url + "api/plan")).json()
            assert info["mode"] == "replay" and info["positions"] == feed.positions and info["svg"] is True
            assert {p["id"] for p in info["places"]} == {"init", "a", "b", "ok"}
            svg = await (await session.get(url + "plan.svg")).text()
            assert svg.startswith("<svg") and "<title>p1</title>" in svg
            last = await (await session.get(url + "api/frame", params={"at": "999"})).json()
            assert last["position"] == feed.positions - 1 and last["marking"] == {"ok": 1}
            first = await (await session.get(url + "api/frame", params={"at": "0"})).json()
            assert first["marking"] == {"init": 1} and first["result"] is None
            assert (await session.get(url + "api/frame", params={"at": "x"})).status == 400
            assert (await session.get(url + "api/stream")).status == 404
            page = await session.get(url)
            assert page.status == 200 and "viewer.js" in await page.text()
            for name in ("viewer.js", "viewer.css"):
                assert (await session.get(url + "static/" + name)).status == 200
            for path in ("static/__init__.py", "static/..%2Fserver.py", "static/nope.js", "nope"):
                assert (await session.get(url + path)).status == 404, path
            for method in ("POST", "PUT", "DELETE"):
                assert (await session.request(method, url + "api/frame")).status == 405, method
            elsewhere = await session.get(url + "api/plan", headers={"Host": "attacker.example:80"})
            assert elsewhere.status == 403  # a page of another site that rebinds its name to 127.0.0.1
            assert (await session.get(url.replace("127.0.0.1", "localhost") + "api/plan")).status == 200

    with ViewerServer(feed, plan_info(plan), plan_svg(plan), port=0) as server:
        assert server.host == "127.0.0.1"
        asyncio.run(scenario(server.url))


def test_a_port_in_use_is_an_os_error() -> None:
    feed = ReplayFeed([{"event": "run_started", "t": 0.0, "plan": "p", "source": "x", "policy": "static", "marking": {}}])
    with ViewerServer(feed, plan_info(None), None, port=0) as server:
        with pytest.raises(OSError):
            ViewerServer(feed, plan_info(None), None, port=server.port).start()
