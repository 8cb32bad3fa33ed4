"""Streaming prediction with a trained model: an ``Estimator`` for sources and ``predict``.

Frames are taken into the window on a grid of ``1 / frame_rate_hz`` seconds (the rate training
used); each taken frame goes through the trunk once and its features are kept, so a prediction
costs one trunk pass per new frame plus an LSTM pass over the window. Until the window is full its
first frame is repeated, as in training. Features older than the window (plus ``max_gap_s``) are
dropped, so after a long gap in the frames the estimate is unknown rather than stale.

``threads`` caps torch's CPU threads for the thread that runs the estimator (OpenMP's setting is
per thread, so a source's worker thread does not slow the executor): one thread is the fastest
for the compact model, and by far the fastest on a busy machine, where threads wait on each other.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np
import torch

from pnpy.engagement.model import EngagementNet, load_model
from pnpy.engagement.preprocess import normalise, resize_frame


class ModelEstimator:
    """An ``Estimator`` backed by an ``EngagementNet``."""

    def __init__(self, net: EngagementNet, max_gap_s: float = 1.0, threads: int | None = 1) -> None:
        self.net = net.eval()
        self.threads = threads
        self.config = net.config
        self.max_gap_s = max_gap_s
        self.device = next(net.parameters()).device
        self._period = 1.0 / self.config.frame_rate_hz
        self._features: deque[tuple[float, torch.Tensor]] = deque(maxlen=self.config.window)
        self._next_take: float | None = None

    @classmethod
    def from_file(
        cls, model: str | Path, device: str = "cpu", threads: int | None = 1
    ) -> ModelEstimator:
        """Load ``MODEL.pt`` + ``MODEL.json``."""
        net, _ = load_model(model, device=device)
        return cls(net, threads=threads)

    def _limit_threads(self) -> None:
        if self.threads is not None and torch.get_num_threads() != self.threads:
            torch.set_num_threads(self.threads)

    def observe(self, t: float, image: np.ndarray | None) -> None:
        """Take the frame into the window when it is due on the frame-rate grid."""
        if image is None:
            return
        tolerance = 0.1 * self._period
        if self._next_take is not None and t < self._next_take - tolerance:
            return
        self._limit_threads()
        with torch.inference_mode():
            x = normalise(resize_frame(image, self.config)[None], self.config).to(self.device)
            self._features.append((t, self.net.features(x)[0]))
        if self._next_take is None:
            self._next_take = t
        while self._next_take <= t + tolerance:
            self._next_take += self._period

    def estimate(self, t: float) -> float | None:
        """Engagement from the window ending at the newest frame, ``None`` with no recent frame."""
        oldest = t - self.config.window_span_s - self.max_gap_s
        while self._features and self._features[0][0] < oldest:
            self._features.popleft()
        if not self._features or t - self._features[-1][0] > self.max_gap_s:
            return None
        feats = [f for _, f in self._features]
        feats = [feats[0]] * (self.config.window - len(feats)) + feats
        self._limit_threads()
        with torch.inference_mode():
            return float(self.net.temporal(torch.stack(feats)[None])[0])

    def reset(self) -> None:
        """Forget the window."""
        self._features.clear()
        self._next_take = None
