"""A weight-free engagement estimate from OpenCV's Haar face detectors.

So the pipeline runs on a robot before any model is trained. Over the last ``history_s`` seconds
of frames it looks for a frontal face (someone facing the robot) and, failing that, a profile face
(someone there but looking away). For the frames with a frontal face (the largest one counts):

- size: face width over ``close_face_width`` of the frame width, capped at 1 (nearer: more engaged);
- centring: 1 at the centre of the view, 0 in a corner;
- stability: the fraction of recent frames with a frontal face, discounted by how far the face
  centre jumps between them (in face widths).

``value = stability * (floor + (1 - floor) * mean(w * size + (1 - w) * centring))``,
with ``w = size_weight``.
Nobody seen at all (no frontal nor profile face in the history) is unknown (``None``) by default.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from pnpy.engagement.errors import EngagementError


@dataclass(frozen=True)
class BaselineConfig:
    """Tuning of the face baseline; the defaults suit a head camera at conversation distance."""

    history_s: float = 2.0
    detect_width: int = 320
    close_face_width: float = 0.3
    size_weight: float = 0.5
    floor: float = 0.25
    motion_scale: float = 0.5
    use_profile: bool = True
    nobody_value: float | None = None
    scale_factor: float = 1.1
    min_neighbors: int = 5


@dataclass(frozen=True)
class FaceObservation:
    """What one frame showed: ``kind`` is frontal, profile or none; geometry in [0, 1]."""

    t: float
    kind: str
    cx: float = 0.0
    cy: float = 0.0
    width: float = 0.0


def load_cascade(name: str) -> cv2.CascadeClassifier:
    """One of OpenCV's bundled Haar cascades, e.g. ``haarcascade_frontalface_default.xml``."""
    path = Path(cv2.data.haarcascades) / name  # type: ignore[attr-defined]
    cascade = cv2.CascadeClassifier(str(path))
    if cascade.empty():
        raise EngagementError(path, "cannot load OpenCV Haar cascade")
    return cascade


class FaceBaseline:
    """An ``Estimator`` from face detection; one instance per stream (it keeps a history)."""

    def __init__(self, config: BaselineConfig | None = None) -> None:
        self.config = config or BaselineConfig()
        self._frontal = load_cascade("haarcascade_frontalface_default.xml")
        self._profile = (
            load_cascade("haarcascade_profileface.xml") if self.config.use_profile else None
        )
        self._history: deque[FaceObservation] = deque()

    def detect(self, image: np.ndarray, t: float = 0.0) -> FaceObservation:
        """Find the largest frontal face (else a profile) in one BGR or gray frame."""
        gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        height, width = gray.shape[:2]
        scale = min(1.0, self.config.detect_width / max(width, 1))
        if scale < 1.0:
            size = (round(width * scale), round(height * scale))
            gray = cv2.resize(gray, size, interpolation=cv2.INTER_AREA)
        small_h, small_w = gray.shape[:2]
        min_size = (max(12, small_w // 20),) * 2
        faces = self._frontal.detectMultiScale(
            gray, self.config.scale_factor, self.config.min_neighbors, minSize=min_size
        )
        if len(faces):
            x, y, w, h = max(faces, key=lambda f: int(f[2]) * int(f[3]))
            return FaceObservation(
                t,
                "frontal",
                float((x + w / 2) / small_w),
                float((y + h / 2) / small_h),
                float(w / small_w),
            )
        if self._profile is not None:
            for view in (gray, cv2.flip(gray, 1)):  # the cascade knows one side; flip for the other
                found = self._profile.detectMultiScale(
                    view, self.config.scale_factor, self.config.min_neighbors, minSize=min_size
                )
                if len(found):
                    return FaceObservation(t, "profile")
        return FaceObservation(t, "none")

    def observe(self, t: float, image: np.ndarray | None) -> None:
        """Detect in one frame and remember it; a missing frame is not remembered."""
        if image is None:
            return
        self._history.append(self.detect(image, t))
        while self._history and self._history[0].t < t - self.config.history_s:
            self._history.popleft()

    def estimate(self, t: float) -> float | None:
        """Engagement from the recent history, ``nobody_value`` when nobody was seen."""
        recent = [o for o in self._history if t - self.config.history_s <= o.t <= t]
        if not recent or all(o.kind == "none" for o in recent):
            return self.config.nobody_value
        frontal = [o for o in recent if o.kind == "frontal"]
        if not frontal:
            return 0.0
        presence = len(frontal) / len(recent)
        jumps = [
            math.hypot(b.cx - a.cx, b.cy - a.cy) / max(a.width, b.width, 1e-6)
            for a, b in zip(frontal, frontal[1:])
        ]
        motion = sum(jumps) / len(jumps) if jumps else 0.0
        stability = presence / (1.0 + motion / self.config.motion_scale)
        half_diagonal = math.hypot(0.5, 0.5)
        scores = []
        for o in frontal:
            size = min(1.0, o.width / self.config.close_face_width)
            centring = 1.0 - min(1.0, math.hypot(o.cx - 0.5, o.cy - 0.5) / half_diagonal)
            scores.append(self.config.size_weight * size + (1 - self.config.size_weight) * centring)
        floor = self.config.floor
        return stability * (floor + (1 - floor) * sum(scores) / len(scores))

    def reset(self) -> None:
        """Forget the history."""
        self._history.clear()
