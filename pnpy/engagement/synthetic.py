"""A labelled synthetic video: a bright disc whose size and brightness follow an engagement curve.

For tests, demos and benchmarks of the training pipeline without real recordings. The curve is
smooth and random (a few slow sinusoids), the disc wanders a little and every pixel gets noise, so
the model has to read the cue from the image rather than memorise frames.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np


def engagement_curve(times: np.ndarray, seed: int = 0) -> np.ndarray:
    """A smooth random curve in [0.05, 0.95] sampled at ``times`` (seconds)."""
    rng = np.random.default_rng(seed)
    freq = rng.uniform(0.02, 0.12, size=4)
    phase = rng.uniform(0, 2 * np.pi, size=4)
    amp = rng.uniform(0.5, 1.0, size=4)
    raw: np.ndarray = (amp[:, None] * np.sin(2 * np.pi * freq[:, None] * times[None, :] + phase[:, None])).sum(0)
    raw = raw / amp.sum()  # in [-1, 1]
    return 0.5 + 0.45 * raw


def disc_frame(
    value: float, size: int, rng: np.random.Generator, noise: float = 12.0
) -> np.ndarray:
    """One BGR frame showing engagement ``value`` as a disc's radius and brightness."""
    frame = np.full((size, size, 3), 40, dtype=np.float32)
    frame += rng.normal(0.0, noise, size=frame.shape).astype(np.float32)
    centre = (
        int(size / 2 + rng.normal(0, size * 0.05)),
        int(size / 2 + rng.normal(0, size * 0.05)),
    )
    radius = max(1, int(round(size * (0.08 + 0.30 * value))))
    level = 90 + 165 * value
    cv2.circle(frame, centre, radius, (level * 0.8, level * 0.95, level), thickness=-1)
    return np.clip(frame, 0, 255).astype(np.uint8)


@dataclass(frozen=True)
class LabelledVideo:
    """Where a generated video and its annotations went, and the true curve."""

    video: Path
    times: np.ndarray
    engagement: np.ndarray


def write_labelled_video(
    path: str | Path,
    duration_s: float = 60.0,
    fps: float = 10.0,
    size: int = 48,
    seed: int = 0,
    noise: float = 12.0,
) -> LabelledVideo:
    """Write an MJPEG ``.avi`` of the disc cue following ``engagement_curve(seed)``."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    n = int(round(duration_s * fps))
    times = np.arange(n) / fps
    curve = engagement_curve(times, seed)
    rng = np.random.default_rng(seed + 1)
    writer = cv2.VideoWriter(str(out), cv2.VideoWriter.fourcc(*"MJPG"), fps, (size, size))
    if not writer.isOpened():
        raise RuntimeError(f"{out}: OpenCV cannot write MJPEG video here")
    try:
        for value in curve:
            writer.write(disc_frame(float(value), size, rng, noise))
    finally:
        writer.release()
    return LabelledVideo(out, times, curve)


def write_dataset(
    folder: str | Path,
    n_videos: int = 2,
    duration_s: float = 60.0,
    fps: float = 10.0,
    size: int = 48,
    annotation_hz: float = 2.0,
    seed: int = 0,
) -> tuple[Path, Path]:
    """Videos ``clip0.avi`` .. in ``folder/videos`` and ``folder/annotations.csv``; returns both."""
    root = Path(folder)
    video_dir = root / "videos"
    csv_path = root / "annotations.csv"
    rows: list[tuple[str, float, float]] = []
    for k in range(n_videos):
        clip = write_labelled_video(
            video_dir / f"clip{k}.avi", duration_s, fps, size, seed + 17 * k
        )
        step = max(1, int(round(fps / annotation_hz)))
        for t, value in zip(clip.times[::step], clip.engagement[::step]):
            rows.append((clip.video.name, float(t), float(value)))
    with csv_path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["video", "time_s", "engagement"])
        for name, t, value in rows:
            writer.writerow([name, f"{t:.3f}", f"{value:.4f}"])
    return video_dir, csv_path
