"""Frame readers: a video file, a folder of images, a camera. Each yields timestamped frames.

A reader is an iterable of ``Frame(t, image)``, ``image`` a BGR ``uint8`` array straight from
OpenCV or ``None`` when a frame could not be had (a corrupt image, a camera gone). File readers
check their input when built and raise ``EngagementError`` naming the file; a camera never raises:
it yields ``None`` frames and keeps trying to reopen, because a robot must outlive a loose cable.
"""

from __future__ import annotations

import math
import re
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from pnpy.engagement.errors import EngagementError
from pnpy.engagement.pipeline import Frame

IMAGE_SUFFIXES = frozenset(
    {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".ppm", ".pgm", ".pnm"}
)
_opencv_log_lock = threading.Lock()


class FrameReader(Protocol):
    """An iterable of frames in increasing time that can be told to stop."""

    def __iter__(self) -> Iterator[Frame]:
        """Frames in time order."""
        ...

    def close(self) -> None:
        """Stop iterating and release the file or device."""
        ...


@contextmanager
def quiet_opencv() -> Iterator[None]:
    """Silence OpenCV's own log lines (e.g. a camera index that is not there) for a moment."""
    logging = getattr(getattr(cv2, "utils", None), "logging", None)
    if logging is None:
        yield
        return
    with _opencv_log_lock:
        previous = logging.getLogLevel()
        logging.setLogLevel(logging.LOG_LEVEL_SILENT)
        try:
            yield
        finally:
            logging.setLogLevel(previous)


class VideoFileReader:
    """Frames of a video file, stamped ``start + index / fps``.

    Raises ``EngagementError`` at construction for a missing, unreadable, corrupt or empty file.
    Stamps come from the frame index, not the container's clock, which some codecs get wrong.
    """

    def __init__(self, path: str | Path, start: float = 0.0) -> None:
        self.path = Path(path)
        self.start = float(start)
        if not self.path.exists():
            raise EngagementError(self.path, "no such video file")
        if self.path.is_dir():
            raise EngagementError(self.path, "is a folder, not a video file")
        with quiet_opencv():
            capture = cv2.VideoCapture(str(self.path))
        if not capture.isOpened():
            raise EngagementError(self.path, "cannot open video (corrupt or unsupported format)")
        ok, first = capture.read()
        if not ok or first is None:
            capture.release()
            raise EngagementError(self.path, "video has no frames (empty or corrupt)")
        fps = float(capture.get(cv2.CAP_PROP_FPS))
        if not math.isfinite(fps) or fps <= 0 or fps > 1000:
            capture.release()
            raise EngagementError(self.path, "video does not say its frame rate")
        self.fps = fps
        self.frame_count = max(int(capture.get(cv2.CAP_PROP_FRAME_COUNT)), 1)
        self._capture = capture
        self._first: np.ndarray | None = first
        self._closed = False

    @property
    def duration_s(self) -> float:
        """Duration from the container's frame count (an estimate for some formats)."""
        return self.frame_count / self.fps

    def __iter__(self) -> Iterator[Frame]:
        """Each frame once; a reader is iterated once."""
        index = 0
        image = self._first
        self._first = None
        try:
            while image is not None and not self._closed:
                yield Frame(self.start + index / self.fps, image)
                index += 1
                ok, image = self._capture.read()
                if not ok:
                    image = None
        finally:
            self.close()

    def close(self) -> None:
        """Release the file."""
        self._closed = True
        self._capture.release()


def _natural_key(path: Path) -> list[object]:
    """Sort ``img2`` before ``img10``."""
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", path.name)]


class ImageFolderReader:
    """The images of a folder in natural name order, stamped ``start + index / fps``.

    An image that cannot be decoded becomes a ``None`` frame (unknown engagement), not an error.
    """

    def __init__(self, path: str | Path, fps: float = 1.0, start: float = 0.0) -> None:
        self.path = Path(path)
        if fps <= 0:
            raise ValueError("fps must be positive")
        if not self.path.exists():
            raise EngagementError(self.path, "no such image folder")
        if not self.path.is_dir():
            raise EngagementError(self.path, "is not a folder")
        self.files = sorted(
            (p for p in self.path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()),
            key=_natural_key,
        )
        if not self.files:
            raise EngagementError(self.path, "folder holds no images")
        self.fps = float(fps)
        self.start = float(start)
        self.frame_count = len(self.files)
        self._closed = False

    def __iter__(self) -> Iterator[Frame]:
        """Each image once."""
        for index, file in enumerate(self.files):
            if self._closed:
                return
            image = cv2.imread(str(file), cv2.IMREAD_COLOR)
            yield Frame(self.start + index / self.fps, image)

    def close(self) -> None:
        """Stop early."""
        self._closed = True


class CameraReader:
    """A live camera (an index such as 0, or a device path / stream URL), stamped by ``clock``.

    Never raises: when the camera is missing or stops delivering, it yields ``None`` frames every
    ``retry_s`` and tries to reopen it every ``reopen_s`` (``None``: never). ``last_problem`` says
    what went wrong, for logs.
    """

    def __init__(
        self,
        device: int | str = 0,
        clock: Callable[[], float] = time.monotonic,
        reopen_s: float | None = 2.0,
        retry_s: float = 0.1,
    ) -> None:
        self.device = device
        self.clock = clock
        self.reopen_s = reopen_s
        self.retry_s = retry_s
        self.last_problem: str | None = None
        self._capture: cv2.VideoCapture | None = None
        self._last_open: float | None = None
        self._stop = threading.Event()

    def _open(self) -> None:
        now = time.monotonic()
        if self._last_open is not None and (
            self.reopen_s is None or now - self._last_open < self.reopen_s
        ):
            return
        self._last_open = now
        with quiet_opencv():
            capture = cv2.VideoCapture(self.device)
        if capture.isOpened():
            capture.set(cv2.CAP_PROP_BUFFERSIZE, 1)  # the newest frame, not a queue of old ones
            self._capture = capture
        else:
            capture.release()
            self.last_problem = f"camera {self.device}: cannot open"

    def __iter__(self) -> Iterator[Frame]:
        """Frames until ``close``; ``None`` frames while the camera is unavailable."""
        try:
            while not self._stop.is_set():
                if self._capture is None:
                    self._open()
                image = None
                if self._capture is not None:
                    ok, image = self._capture.read()
                    if not ok or image is None:
                        image = None
                        self.last_problem = f"camera {self.device}: stopped delivering frames"
                        self._release()
                yield Frame(self.clock(), image)
                if image is None:
                    self._stop.wait(self.retry_s)
        finally:
            self._release()

    def _release(self) -> None:
        if self._capture is not None:
            self._capture.release()
            self._capture = None

    def close(self) -> None:
        """Stop; the device is released by the iterating thread."""
        self._stop.set()


def open_frames(
    spec: str | Path, fps: float = 1.0, start: float = 0.0
) -> VideoFileReader | ImageFolderReader:
    """A video file or an image folder (``fps`` applies to folders) as a frame reader."""
    path = Path(spec)
    if path.is_dir():
        return ImageFolderReader(path, fps=fps, start=start)
    return VideoFileReader(path, start=start)
