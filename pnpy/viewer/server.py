"""The viewer's web server: aiohttp on its own thread and event loop, read-only, loopback by default.

Routes (all GET, except ``POST /api/control``, there only with ``--control``:
`pnpy.viewer.control`): ``/`` the page, ``/static/<file>`` its script and style (package data),
``/api/plan`` what the page knows of the plan (`pnpy.viewer.drawing.plan_info`, the mode, the
replay's positions), ``/plan.svg`` the drawing, ``/api/frame?at=K`` one frame (a replay's
position K; a live run's latest), ``/api/stream`` the live frames as server-sent events, and
``/api/stats`` the counters (clients, frames sent and dropped, steps the live feed did not see).
A server given ``plans`` (a study: each tour runs one of the deployment's plans) also answers
``/api/plan?name=N`` and ``/plan.svg?name=N`` for each of them (drawn once, off the loop, then
kept); ``/api/plan`` lists their names (``plans``), so the page switches drawings when a frame's
plan is another.

Live: every ``interval`` seconds the server's loop polls the feed (`LiveFeed.poll`: draining the
sink, reading the executor's snapshot), serialises the frame once, and offers it to every
client's bounded queue; a client whose queue is full (a stalled or slow browser) loses its
oldest frame, counted in ``frames_dropped``. The executor never waits on a browser.
"""

from __future__ import annotations

import asyncio
import json
import logging
import threading
from collections.abc import Mapping
from importlib import resources
from typing import TYPE_CHECKING, Any

from pnpy.viewer import DEFAULT_HOST, DEFAULT_PORT
from pnpy.viewer.control import Controls

if TYPE_CHECKING:
    from aiohttp import web

    from pnpy.core.plan import Plan

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "ViewerServer"]

log = logging.getLogger("pnpy.viewer")

LOOPBACK = frozenset({"127.0.0.1", "::1", "localhost"})
"""Addresses (and the name) of this machine only: bound to one, the server checks the Host header."""

STATIC_FILES = {"index.html": "text/html", "viewer.js": "text/javascript", "viewer.css": "text/css"}
"""The files of pnpy/viewer/static the server hands out (nothing else is served)."""


def static_text(name: str) -> str:
    """A file of the page (pnpy/viewer/static), read from the installed package."""
    return resources.files("pnpy.viewer").joinpath("static").joinpath(name).read_text(encoding="utf-8")


def _dumps(frame: dict[str, Any]) -> str:
    return json.dumps(frame, separators=(",", ":"), default=str)


class ViewerServer:
    """Serves one feed (see the module docstring); ``start()`` binds (OSError: port in use), ``stop()`` ends."""

    def __init__(
        self,
        feed: Any,
        # a `pnpy.viewer.live.LiveFeed` (mode "live": poll()) or `pnpy.viewer.replay.ReplayFeed` ("replay": frame_at)
        info: dict[str, Any],
        svg: str | None,
        host: str = DEFAULT_HOST,
        port: int = DEFAULT_PORT,
        interval: float = 0.1,
        client_queue: int = 4,
        plans: Mapping[str, Plan] | None = None,
        controls: Controls | None = None,
    ) -> None:
        self.feed = feed
        self.controls = controls
        """With ``--control``: what ``POST /api/control`` may do (None: the server is read-only)."""
        self.plans = plans
        """More plans the page may ask for by name (read at each request: it may fill later)."""
        self._drawn: dict[str, tuple[dict[str, Any], str | None]] = {}
        self.info = {**info, "mode": feed.mode, "svg": svg is not None}
        if feed.mode == "replay":
            self.info.update(positions=feed.positions, steps=list(feed.steps))
        if controls is not None:
            self.info["control"] = {"policies": list(controls.policies()), "start": controls.can_start()}
        self.svg = svg
        self.host = host
        self.port = port
        self.interval = interval
        self.client_queue = client_queue
        self.frames_sent = 0
        self.frames_dropped = 0
        self.seq = 0
        self._clients: set[asyncio.Queue[str | None]] = set()
        self._last: str | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._runner: web.AppRunner | None = None
        self._ticker: asyncio.Task[None] | None = None
        self._warned = False
        self._statics = {name: static_text(name) for name in STATIC_FILES}

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    @property
    def clients(self) -> int:
        return len(self._clients)

    # -- life -------------------------------------------------------------------------------------

    def start(self) -> ViewerServer:
        """Bind and serve on a thread of its own; raises what binding raised (OSError: the port is taken)."""
        self._thread = threading.Thread(target=self._main, name="pnpy-viewer", daemon=True)
        self._thread.start()
        self._ready.wait()
        if self._error is not None:
            self._thread.join()
            raise self._error
        return self

    def stop(self, timeout: float = 5.0) -> None:
        """Close every stream and the server, and end its thread."""
        loop, thread = self._loop, self._thread
        if loop is None or thread is None or not thread.is_alive():
            return
        try:
            asyncio.run_coroutine_threadsafe(self._shutdown(), loop).result(timeout)
        finally:
            loop.call_soon_threadsafe(loop.stop)
            thread.join(timeout)

    def __enter__(self) -> ViewerServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _main(self) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        asyncio.set_event_loop(loop)
        try:
            loop.run_until_complete(self._serve())
        except BaseException as exc:  # reported to start(), which re-raises it on the caller's thread
            self._error = exc
            self._ready.set()
            loop.close()
            return
        self._ready.set()
        try:
            loop.run_forever()
        finally:
            loop.close()

    async def _serve(self) -> None:
        from aiohttp import web

        local = web.middleware(_only_local_names)
        app = web.Application(middlewares=[local] if self.host in LOOPBACK else [])
        app.router.add_get("/", self._page)
        app.router.add_get("/static/{name}", self._static)
        app.router.add_get("/api/plan", self._plan)
        app.router.add_get("/plan.svg", self._svg)
        app.router.add_get("/api/frame", self._frame)
        app.router.add_get("/api/stream", self._stream)
        app.router.add_get("/api/stats", self._stats)
        if self.controls is not None:  # --control: the one route that changes anything
            app.router.add_post("/api/control", self._control)
        runner = web.AppRunner(app, shutdown_timeout=0.5, access_log=None)
        await runner.setup()
        site = web.TCPSite(runner, self.host, self.port)
        try:
            await site.start()
        except BaseException:
            await runner.cleanup()
            raise
        self._runner = runner
        if self.port == 0 and runner.addresses:
            self.port = int(runner.addresses[0][1])  # the port the system picked
        if self.feed.mode == "live":
            self._ticker = asyncio.get_running_loop().create_task(self._tick())

    async def _shutdown(self) -> None:
        if self._ticker is not None:
            self._ticker.cancel()
        self.publish_now()
        for queue in list(self._clients):
            _offer(queue, None)
        if self._runner is not None:
            await self._runner.cleanup()

    # -- live frames ------------------------------------------------------------------------------

    async def _tick(self) -> None:
        while True:
            try:
                self.publish_now()
            except Exception:  # a frame that could not be made: the next tick tries again
                if not self._warned:
                    self._warned = True
                    log.exception("the viewer could not make a frame; it keeps trying")
            await asyncio.sleep(self.interval)

    def publish_now(self) -> None:
        """Poll the live feed once and offer the frame to every client (on the server's loop)."""
        if self.feed.mode != "live":
            return
        frame = self.feed.poll()
        frame["frames_dropped"] = self.frames_dropped
        text = _dumps(frame)
        if text == self._last:
            return
        self._last = text
        self.seq += 1
        for queue in self._clients:
            if _offer(queue, text):
                self.frames_dropped += 1

    # -- handlers ---------------------------------------------------------------------------------

    async def _page(self, request: web.Request) -> web.StreamResponse:
        return self._text("index.html")

    async def _static(self, request: web.Request) -> web.StreamResponse:
        from aiohttp import web

        name = request.match_info["name"]
        if name not in STATIC_FILES:
            raise web.HTTPNotFound()
        return self._text(name)

    def _text(self, name: str) -> web.Response:
        from aiohttp import web

        return web.Response(text=self._statics[name], content_type=STATIC_FILES[name], headers={"Cache-Control": "no-cache"})

    async def _drawing(self, request: web.Request) -> tuple[dict[str, Any], str | None]:
        """(info, svg) of the plan ``?name=`` names (404 for a name not among ``plans``), else the first."""
        from aiohttp import web

        names = sorted(self.plans or ())
        name = request.query.get("name")
        if name is None or (name == self.info.get("plan") and name not in self._drawn):
            return {**self.info, "plans": names}, self.svg
        plan = (self.plans or {}).get(name)
        if plan is None:
            raise web.HTTPNotFound(text=f"no plan {name!r}")
        if name not in self._drawn:
            from pnpy.viewer.drawing import plan_info, plan_svg

            svg = await asyncio.get_running_loop().run_in_executor(None, plan_svg, plan)  # dot: off the loop
            self._drawn[name] = ({**plan_info(plan), "mode": self.feed.mode, "svg": svg is not None}, svg)
        info, svg = self._drawn[name]
        return {**info, "plans": names}, svg

    async def _plan(self, request: web.Request) -> web.StreamResponse:
        from aiohttp import web

        info, _ = await self._drawing(request)
        return web.json_response(info)

    async def _svg(self, request: web.Request) -> web.StreamResponse:
        from aiohttp import web

        _, svg = await self._drawing(request)
        if svg is None:
            raise web.HTTPNotFound(text="no drawing: Graphviz (dot) is missing or the plan was not found")
        return web.Response(text=svg, content_type="image/svg+xml")

    async def _frame(self, request: web.Request) -> web.StreamResponse:
        from aiohttp import web

        if self.feed.mode == "replay":
            try:
                at = int(request.query.get("at", "0"))
            except ValueError:
                raise web.HTTPBadRequest(text="at must be an integer") from None
            return web.Response(text=_dumps(self.feed.frame_at(at)), content_type="application/json")
        self.publish_now()  # the latest state, not the last tick's
        return web.Response(text=self._last or "{}", content_type="application/json")

    async def _control(self, request: web.Request) -> web.StreamResponse:
        """``POST /api/control`` with ``{"command": "stop"}``, ``{"command": "start", "plan": SPEC}`` or
        ``{"command": "policy", "policy": NAME}``.

        Only JSON bodies are read: a page of another site cannot send one without the browser
        asking this server first (which it does not answer), so it cannot press the buttons."""
        from aiohttp import web

        controls = self.controls
        if controls is None:
            raise web.HTTPMethodNotAllowed("POST", ["GET"])
        if request.content_type != "application/json":
            raise web.HTTPUnsupportedMediaType(text="send the command as JSON (application/json)")
        try:
            body = await request.json()
        except ValueError:
            raise web.HTTPBadRequest(text="the command is not JSON") from None
        command = body.get("command") if isinstance(body, dict) else None
        if command == "stop":
            done, message = controls.stop()
            return web.json_response({"ok": done, "message": message})
        if command == "start" and isinstance(body.get("plan"), str) and body["plan"].strip():
            done, message = controls.start(body["plan"].strip())
            return web.json_response({"ok": done, "message": message})
        if command == "policy" and isinstance(body.get("policy"), str):
            error = controls.switch_policy(body["policy"])
            if error is not None:
                return web.json_response({"ok": False, "message": error}, status=400)
            return web.json_response({"ok": True, "message": f"policy {body['policy']} from the next step on"})
        raise web.HTTPBadRequest(
            text='commands: {"command": "stop"}, {"command": "start", "plan": SPEC}, {"command": "policy", "policy": NAME}'
        )

    async def _stats(self, request: web.Request) -> web.StreamResponse:
        from aiohttp import web

        return web.json_response(
            {"clients": self.clients, "frames_sent": self.frames_sent, "frames_dropped": self.frames_dropped,
             "unseen_steps": getattr(self.feed, "unseen_steps", 0), "seq": self.seq}
        )

    async def _stream(self, request: web.Request) -> web.StreamResponse:
        from aiohttp import web

        if self.feed.mode != "live":
            raise web.HTTPNotFound(text="a replay has no stream: GET /api/frame?at=K")
        response = web.StreamResponse(headers={"Content-Type": "text/event-stream", "Cache-Control": "no-cache"})
        await response.prepare(request)
        queue: asyncio.Queue[str | None] = asyncio.Queue(self.client_queue)
        if self._last is not None:
            queue.put_nowait(self._last)
        self._clients.add(queue)
        try:
            while True:
                text = await queue.get()
                if text is None:
                    break
                await response.write(f"data: {text}\n\n".encode())
                self.frames_sent += 1
        except (ConnectionResetError, ConnectionError):
            pass  # the browser went away
        finally:
            self._clients.discard(queue)
        return response


async def _only_local_names(request: web.Request, handler: Any) -> web.StreamResponse:
    """Bound to loopback, answer only requests addressed to a loopback name (no DNS rebinding)."""
    from aiohttp import web

    name = (request.url.host or "").strip("[]").lower()
    if name not in LOOPBACK:
        raise web.HTTPForbidden(text="this viewer answers requests for 127.0.0.1 or localhost only")
    return await handler(request)  # type: ignore[no-any-return]


def _offer(queue: asyncio.Queue[str | None], item: str | None) -> bool:
    """Put ``item``, dropping the oldest one if the queue is full; whether one was dropped."""
    dropped = False
    while True:
        try:
            queue.put_nowait(item)
            return dropped
        except asyncio.QueueFull:
            queue.get_nowait()
            dropped = True
