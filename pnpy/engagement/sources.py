"""Engagement sources for the monitor: a camera, a video file, an image folder, pushed frames.

Each runs ``frames -> estimator -> samples`` on its own worker thread and hands samples over
through a small locked queue, so ``poll`` never blocks. Live sources never raise from ``poll``:
a missing or lost camera, an unreadable image or a failing estimator give ``None`` samples, and
``last_error`` says why. Opening a missing or corrupt *file* raises ``EngagementError`` at once,
because that is a configuration mistake, not a live failure.

Time stamps: a camera or a feed stamps frames with ``clock`` (pass the executor's clock); a file
or folder stamps them ``start + position in the video``, so a recording replays on any clock.
This module imports OpenCV / torch only when a source needs them.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from pnpy.engagement.base import EngagementSample
from pnpy.engagement.pipeline import Estimator, Frame, sample_stream


class FrameEngagementSource:
    """An ``EngagementSource`` fed by a frame reader and an estimator, on a worker thread.

    At most ``max_pending`` samples wait for ``poll``. A live source (``replay=False``) then drops
    the oldest, so it always holds the newest; a replay of a file (``replay=True``) makes its worker
    wait instead, so no sample of the recording is lost however slowly the clock advances.
    """

    def __init__(
        self,
        reader: Iterable[Frame],
        estimator: Estimator,
        rate_hz: float = 1.0,
        name: str = "engagement",
        replay: bool = False,
        max_pending: int = 10_000,
    ) -> None:
        if not rate_hz > 0:
            raise ValueError("rate_hz must be positive")
        if max_pending < 1:
            raise ValueError("max_pending must be at least 1")
        self.reader = reader
        self.estimator = estimator
        self.rate_hz = rate_hz
        self.name = name
        self.replay = replay
        self.max_pending = max_pending
        self.last_error: str | None = None
        self._pending: deque[EngagementSample] = deque()
        self._ready = threading.Condition()
        self._stop = threading.Event()
        self._done = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"pnpy-{name}", daemon=True)
        self._thread.start()

    def _note(self, exc: BaseException) -> None:
        self.last_error = f"{self.name}: {type(exc).__name__}: {exc}"

    def _push(self, sample: EngagementSample) -> None:
        with self._ready:
            while self.replay and len(self._pending) >= self.max_pending:
                if self._stop.is_set():
                    return
                self._ready.wait(0.1)
            if len(self._pending) >= self.max_pending:
                self._pending.popleft()
            self._pending.append(sample)

    def _run(self) -> None:
        try:
            for sample in sample_stream(self.reader, self.estimator, self.rate_hz, self._note):
                if self._stop.is_set():
                    break
                self._push(sample)
        except Exception as exc:  # a reader failing mid-stream ends the stream, not the caller
            self._note(exc)
        finally:
            self._done.set()

    @property
    def finished(self) -> bool:
        """Whether the frames ran out (end of a file) or the source was closed."""
        return self._done.is_set()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the frames run out; ``True`` if they did within ``timeout``.

        A replay longer than ``max_pending`` samples also needs polls to get to its end.
        """
        return self._done.wait(timeout)

    def poll(self, now: float) -> list[EngagementSample]:
        """Samples produced since the last call with ``t <= now``, oldest first; never blocks."""
        ready: list[EngagementSample] = []
        with self._ready:
            while self._pending and self._pending[0].t <= now:
                ready.append(self._pending.popleft())
            if ready:
                self._ready.notify_all()
        return ready

    def close(self) -> None:
        """Stop the worker and release the camera or file; later polls return ``[]``."""
        self._stop.set()
        close = getattr(self.reader, "close", None)
        if callable(close):
            close()
        self._thread.join(timeout=5.0)
        with self._ready:
            self._pending.clear()
            self._ready.notify_all()


def make_estimator(
    model: str | Path | None = None, device: str = "cpu", threads: int | None = 1
) -> Estimator:
    """A trained model's estimator (``MODEL.pt`` + ``MODEL.json``), or the face baseline if none.

    ``threads`` caps torch's CPU threads on the thread that runs the model.
    """
    if model is None:
        from pnpy.engagement.baseline import FaceBaseline

        return FaceBaseline()
    from pnpy.engagement.predictor import ModelEstimator

    return ModelEstimator.from_file(model, device=device, threads=threads)


def video_source(
    path: str | Path, estimator: Estimator | None = None, rate_hz: float = 1.0, start: float = 0.0
) -> FrameEngagementSource:
    """Replay a video file; raises ``EngagementError`` if it is missing, corrupt or empty."""
    from pnpy.engagement.frames import VideoFileReader

    reader = VideoFileReader(path, start=start)
    return FrameEngagementSource(
        reader, estimator or make_estimator(), rate_hz, Path(path).name, replay=True
    )


def image_folder_source(
    path: str | Path,
    fps: float = 1.0,
    estimator: Estimator | None = None,
    rate_hz: float = 1.0,
    start: float = 0.0,
) -> FrameEngagementSource:
    """Replay a folder of images, ``fps`` images per second; unreadable images are unknown."""
    from pnpy.engagement.frames import ImageFolderReader

    reader = ImageFolderReader(path, fps=fps, start=start)
    return FrameEngagementSource(
        reader, estimator or make_estimator(), rate_hz, Path(path).name, replay=True
    )


def camera_source(
    device: int | str = 0,
    estimator: Estimator | None = None,
    rate_hz: float = 1.0,
    clock: Callable[[], float] = time.monotonic,
    reopen_s: float | None = 2.0,
) -> FrameEngagementSource:
    """A live camera; gives ``None`` samples while it is missing and reopens it when it returns."""
    from pnpy.engagement.frames import CameraReader

    reader = CameraReader(device, clock=clock, reopen_s=reopen_s, retry_s=min(0.1, 0.5 / rate_hz))
    return FrameEngagementSource(reader, estimator or make_estimator(), rate_hz, f"camera {device}")


class FeedSource(FrameEngagementSource):
    """A source fed frame by frame from callbacks (e.g. a ROS ``sensor_msgs/Image`` subscriber)."""

    def __init__(
        self,
        estimator: Estimator | None = None,
        rate_hz: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
        stale_s: float = 1.0,
        name: str = "feed",
    ) -> None:
        from pnpy.engagement.feed import FrameFeed

        self.feed = FrameFeed(clock=clock, stale_s=stale_s)
        super().__init__(self.feed, estimator or make_estimator(), rate_hz, name)

    def push_frame(self, image: Any, t: float | None = None) -> None:
        """Hand over one BGR ``uint8`` frame stamped ``t`` (default: the clock); thread-safe."""
        self.feed.push(image, t)


def open_source(
    spec: str | Path,
    model: str | Path | None = None,
    rate_hz: float = 1.0,
    clock: Callable[[], float] = time.monotonic,
    fps: float = 1.0,
    device: str = "cpu",
) -> FrameEngagementSource:
    """A source from a spec: ``camera``, ``camera:N``, ``camera:/dev/video2``, a folder, a file."""
    estimator = make_estimator(model, device)
    text = str(spec)
    if text == "camera" or text.startswith("camera:"):
        target = text.partition(":")[2] or "0"
        camera: int | str = int(target) if target.isdigit() else target
        return camera_source(camera, estimator, rate_hz, clock)
    if Path(text).is_dir():
        return image_folder_source(text, fps, estimator, rate_hz)
    return video_source(text, estimator, rate_hz)
