"""Engagement from the robot, as an `EngagementSource` for pnpy's engagement monitor.

* A number topic (default: ``std_msgs/Float32`` on ``/engagement_detector/value``, the interface
  of the LCAS engagement detector): each message is one sample, stamped on arrival with the
  run's clock; values are clamped into [0, 1] and NaN is unknown.
* Camera images (``sensor_msgs/Image``, or ``CompressedImage``): each frame is converted to BGR
  (`pnpy.ros.image`, no cv_bridge) and pushed into pnpy's own estimator (`FeedSource`: the
  trained model given as ``model:``, else the face baseline), which needs the vision extra.

The source lives as long as the node; each run's engagement monitor gets a `borrowed` view
whose ``close`` leaves it open for the next run.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any

from pnpy.core.diagnostics import Location
from pnpy.engagement.base import CallbackSource, EngagementSample, EngagementSource
from pnpy.ros.config import EngagementConfig
from pnpy.ros.expr import read_path

__all__ = ["RosEngagement", "borrowed"]

log = logging.getLogger("pnpy.ros.engagement")


class EngagementSetupError(RuntimeError):
    """The image path cannot start: the vision extra is missing, or the model does not load."""

    def __init__(self, message: str, location: Location | None) -> None:
        super().__init__(message)
        self.location = location


class RosEngagement:
    """The node's engagement source, fed by one subscription (see the module docstring)."""

    def __init__(self, config: EngagementConfig, now: Callable[[], float]) -> None:
        self.config = config
        self._now = now
        self._warned: set[str] = set()
        self.received = 0
        self._subscription: Any = None
        if config.image:
            self.source: Any = _feed_source(config, now)
        else:
            self.source = CallbackSource()

    def attach(self, node: Any, callback_group: Any = None) -> None:
        if not self.config.topic or self.config.msg_cls is None:
            return
        from pnpy.ros.qos import qos_profile

        self._subscription = node.create_subscription(
            self.config.msg_cls,
            self.config.topic,
            self.receive,
            qos_profile(self.config.qos),
            callback_group=callback_group,
        )

    def receive(self, msg: Any) -> None:
        """One message from the topic: a sample, or a frame for the estimator."""
        self.received += 1
        t = self._now()
        if self.config.image:
            self.source.push_frame(self._frame(msg), t)
            return
        try:
            value = float(read_path(msg, self.config.path))
        except (AttributeError, IndexError, TypeError, ValueError):
            self._warn("field", f"engagement message has no number at {'.'.join(map(str, self.config.path))}: unknown")
            value = math.nan
        self.source.push(EngagementSample(t, None if math.isnan(value) else min(1.0, max(0.0, value))))

    def _frame(self, msg: Any) -> Any:
        from pnpy.ros.image import compressed_to_bgr, image_msg_to_bgr

        try:
            return compressed_to_bgr(msg) if self.config.compressed else image_msg_to_bgr(msg)
        except ValueError as exc:
            self._warn(str(exc), f"engagement image dropped: {exc}")
            return None

    def _warn(self, key: str, message: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            log.warning(message)

    def close(self) -> None:
        self.source.close()


def _feed_source(config: EngagementConfig, now: Callable[[], float]) -> Any:
    try:
        from pnpy.engagement.sources import FeedSource, make_estimator

        estimator = make_estimator(config.model, device=config.device)
    except ImportError as exc:
        raise EngagementSetupError(
            f"engagement from {config.type_name} needs pnpy's vision extra (pip install 'pnpy[vision]'): {exc}",
            config.location,
        ) from None
    except Exception as exc:  # EngagementError: a missing or broken model file
        raise EngagementSetupError(f"engagement model {config.model}: {exc}", config.location) from None
    return FeedSource(estimator, rate_hz=config.rate, clock=now, stale_s=config.stale, name=f"ros {config.topic}")


class _Borrowed:
    """One run's view of a long-lived source: polls pass through, ``close`` does not."""

    def __init__(self, source: EngagementSource) -> None:
        self._source = source

    def poll(self, now: float) -> list[EngagementSample]:
        return self._source.poll(now)

    def close(self) -> None:
        """The run is over; the node's source stays open."""


def borrowed(source: EngagementSource) -> _Borrowed:
    """A view of ``source`` for one engagement monitor."""
    return _Borrowed(source)
