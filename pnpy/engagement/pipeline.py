"""Frames -> estimator -> engagement samples at a fixed rate. Pure Python.

The one loop shared by the live sources (on their worker thread) and the ``predict`` command, so
both turn a video into the same samples. An estimator sees every frame (``observe``) and is asked
for a value (``estimate``) only at sample times, ``rate_hz`` per second of frame time.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

from pnpy.engagement.base import EngagementSample

if TYPE_CHECKING:
    import numpy as np


@dataclass(frozen=True)
class Frame:
    """One frame at time ``t`` (seconds); ``image`` is BGR uint8, or ``None`` when unreadable."""

    t: float
    image: np.ndarray | None


class Estimator(Protocol):
    """Turns a stream of frames into engagement values."""

    def observe(self, t: float, image: Any) -> None:
        """Take in one frame (BGR uint8); ``None`` means no frame could be had at ``t``."""
        ...

    def estimate(self, t: float) -> float | None:
        """Engagement in [0, 1] from the frames seen up to ``t``, or ``None`` when unknown."""
        ...

    def reset(self) -> None:
        """Forget the frames seen so far (a new video, a new person)."""
        ...


def clamp_value(value: float | None) -> float | None:
    """Clamp into [0, 1]; ``None`` and NaN stay unknown."""
    if value is None:
        return None
    value = float(value)
    if math.isnan(value):
        return None
    return min(1.0, max(0.0, value))


def sample_stream(
    frames: Iterable[Frame],
    estimator: Estimator,
    rate_hz: float = 1.0,
    on_error: Callable[[Exception], None] | None = None,
) -> Iterator[EngagementSample]:
    """One sample every ``1 / rate_hz`` seconds of frame time, stamped with the frame's time.

    The first frame gives the first sample. A ``None`` frame gives an unknown sample when one is
    due. With ``on_error`` given, an estimator failure is reported there and the sample is unknown;
    otherwise it propagates.
    """
    if not rate_hz > 0:
        raise ValueError("rate_hz must be positive")
    period = 1.0 / rate_hz
    tolerance = period * 1e-6
    next_t: float | None = None
    last_t = float("-inf")
    for frame in frames:
        value: float | None = None
        try:
            estimator.observe(frame.t, frame.image)
        except Exception as exc:
            if on_error is None:
                raise
            on_error(exc)
        if next_t is None:
            next_t = frame.t
        if frame.t + tolerance < next_t or frame.t <= last_t:
            continue
        if frame.image is not None:
            try:
                value = clamp_value(estimator.estimate(frame.t))
            except Exception as exc:
                if on_error is None:
                    raise
                on_error(exc)
        yield EngagementSample(frame.t, value)
        last_t = frame.t
        missed = math.floor((frame.t + tolerance - next_t) / period)
        next_t += (missed + 1) * period
