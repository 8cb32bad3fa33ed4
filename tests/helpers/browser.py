"""A headless Chromium driven over the DevTools protocol (CDP), with aiohttp's websocket client.

``async with Chromium(tmp_path) as browser: page = await browser.open(url)`` starts
``chromium --headless --remote-debugging-port=0`` with a fresh profile, reads the port it chose
from the profile's ``DevToolsActivePort`` file, opens a page target and speaks CDP to it:
``await page.evaluate(js)``, ``await page.wait_for(js)`` (until the expression is truthy),
``await page.screenshot(path)``. `chromium_path()` is None where no Chromium is installed (the
viewer's browser tests skip then: apt-get install chromium).
"""

from __future__ import annotations

import asyncio
import base64
import itertools
import json
import os
import shutil
import subprocess
from pathlib import Path
from typing import Any

__all__ = ["Chromium", "Page", "chromium_path"]


def chromium_path() -> str | None:
    """The Chromium (or Chrome) binary on PATH, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        found = shutil.which(name)
        if found:
            return found
    return None


class Page:
    """One page target, spoken to over its own websocket."""

    def __init__(self, ws: Any) -> None:
        self.ws = ws
        self._ids = itertools.count(1)

    async def send(self, method: str, params: dict[str, Any] | None = None) -> dict[str, Any]:
        """One CDP command; its result (events that arrive before it are skipped)."""
        msg_id = next(self._ids)
        await self.ws.send_str(json.dumps({"id": msg_id, "method": method, "params": params or {}}))
        while True:
            reply = json.loads((await self.ws.receive()).data)
            if reply.get("id") == msg_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return dict(reply.get("result", {}))

    async def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page (promises awaited)."""
        result = await self.send(
            "Runtime.evaluate", {"expression": expression, "returnByValue": True, "awaitPromise": True}
        )
        if "exceptionDetails" in result:
            raise RuntimeError(f"{expression}: {result['exceptionDetails']}")
        return result["result"].get("value")

    async def wait_for(self, expression: str, timeout: float = 30.0) -> Any:
        """Evaluate ``expression`` until it is truthy; its value (TimeoutError after ``timeout`` s).

        An expression that throws (the page is still loading) counts as falsy."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        while True:
            try:
                value = await self.evaluate(expression)
            except RuntimeError as exc:
                value = exc
            if value and not isinstance(value, RuntimeError):
                return value
            if loop.time() > deadline:
                raise TimeoutError(f"still falsy after {timeout} s: {expression} (last: {value!r})")
            await asyncio.sleep(0.05)

    async def screenshot(self, path: Path) -> Path:
        """A PNG of the page as it is."""
        result = await self.send("Page.captureScreenshot", {"format": "png"})
        path.write_bytes(base64.b64decode(result["data"]))
        return path


class Chromium:
    """A headless Chromium for one test (see the module docstring)."""

    def __init__(self, workdir: Path, width: int = 1400, height: int = 900) -> None:
        self.workdir = workdir
        self.size = (width, height)
        self.proc: subprocess.Popen[bytes] | None = None
        self.port = 0
        self._session: Any = None
        self._pages: list[Any] = []

    async def __aenter__(self) -> Chromium:
        import aiohttp

        binary = chromium_path()
        if binary is None:
            raise RuntimeError("no Chromium on PATH")
        profile = self.workdir / "chromium-profile"
        profile.mkdir(parents=True, exist_ok=True)
        args = [
            binary, "--headless", "--remote-debugging-port=0", f"--user-data-dir={profile}",
            "--no-first-run", "--no-default-browser-check", "--disable-gpu", "--disable-extensions",
            f"--window-size={self.size[0]},{self.size[1]}", "about:blank",
        ]
        if hasattr(os, "geteuid") and os.geteuid() == 0:
            args.insert(1, "--no-sandbox")  # Chromium refuses to run as root with its sandbox
        log = open(self.workdir / "chromium.log", "wb")
        self.proc = subprocess.Popen(args, stdout=log, stderr=log)
        log.close()
        active = profile / "DevToolsActivePort"
        loop = asyncio.get_running_loop()
        deadline = loop.time() + 60
        while not (active.exists() and active.read_text().strip()):
            if self.proc.poll() is not None or loop.time() > deadline:
                raise RuntimeError(f"Chromium did not start: see {self.workdir / 'chromium.log'}")
            await asyncio.sleep(0.05)
        self.port = int(active.read_text().split()[0])
        self._session = aiohttp.ClientSession()
        return self

    async def open(self, url: str) -> Page:
        """A new page target showing ``url``."""
        async with self._session.put(f"http://127.0.0.1:{self.port}/json/new?{url}") as resp:
            target = await resp.json(content_type=None)
        ws = await self._session.ws_connect(target["webSocketDebuggerUrl"], max_msg_size=0)
        self._pages.append(ws)
        page = Page(ws)
        await page.send("Emulation.setDeviceMetricsOverride",
                        {"width": self.size[0], "height": self.size[1], "deviceScaleFactor": 1, "mobile": False})
        return page

    async def __aexit__(self, *exc: object) -> None:
        for ws in self._pages:
            await ws.close()
        if self._session is not None:
            await self._session.close()
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)
