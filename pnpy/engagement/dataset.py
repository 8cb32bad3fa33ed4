"""Training windows from annotated videos.

For an annotation at time ``t`` the window is the ``config.window`` frames at
``t - k / frame_rate_hz`` (k = window-1 .. 0), each the nearest frame of the video (clamped to
its start, so early windows repeat the first frame, as streaming prediction does). Frames are
decoded once, preprocessed to small ``uint8`` images and shared between windows; only the frames
some window needs are kept.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pnpy.engagement.config import ModelConfig
from pnpy.engagement.errors import EngagementError
from pnpy.engagement.frames import VideoFileReader
from pnpy.engagement.preprocess import resize_frame

#: How far past a video's last frame an annotation may lie (annotation tools round up).
END_TOLERANCE_S = 1.0


@dataclass
class WindowSet:
    """Windows as indices into one bank of preprocessed frames."""

    frames: np.ndarray  # (F, N, N, 3) uint8, in the config's channel order
    windows: np.ndarray  # (S, W) int64 indices into frames
    targets: np.ndarray  # (S,) float32 annotated engagement
    times: np.ndarray  # (S,) float64 annotation time in its video
    groups: np.ndarray  # (S,) int64 index of the video in ``videos``
    videos: list[str]

    def __len__(self) -> int:
        return int(self.targets.size)


def build_windows(
    video_dir: str | Path,
    annotations: dict[str, list[tuple[float, float]]],
    config: ModelConfig,
    on_video: Callable[[str], None] | None = None,
) -> WindowSet:
    """Decode the annotated videos of ``video_dir`` into training windows."""
    folder = Path(video_dir)
    if not folder.is_dir():
        raise EngagementError(folder, "no such video folder")
    bank: list[np.ndarray] = []
    windows: list[np.ndarray] = []
    targets: list[float] = []
    times: list[float] = []
    groups: list[int] = []
    videos = sorted(annotations)
    offsets = np.arange(config.window - 1, -1, -1, dtype=np.float64) / config.frame_rate_hz
    for group, name in enumerate(videos):
        if on_video is not None:
            on_video(name)
        rows = annotations[name]
        reader = VideoFileReader(folder / name)
        t = np.array([r[0] for r in rows], dtype=np.float64)
        wanted = np.maximum(np.rint((t[:, None] - offsets[None, :]) * reader.fps), 0).astype(
            np.int64
        )
        needed = set(np.unique(wanted).tolist())
        kept: dict[int, int] = {}
        last_index = -1
        last_image: np.ndarray | None = None
        for index, frame in enumerate(reader):
            last_index, last_image = index, frame.image
            if index in needed and frame.image is not None:
                kept[index] = len(bank)
                bank.append(resize_frame(frame.image, config))
        if last_image is None:
            raise EngagementError(folder / name, "video has no frames (empty or corrupt)")
        duration = (last_index + 1) / reader.fps
        late = t > duration + END_TOLERANCE_S
        if late.any():
            raise EngagementError(
                folder / name,
                f"annotation at {t[late][0]:g} s is past the end of the video ({duration:.1f} s)",
            )
        if last_index not in kept:
            kept[last_index] = len(bank)
            bank.append(resize_frame(last_image, config))
        wanted = np.minimum(wanted, last_index)
        lookup = np.vectorize(kept.__getitem__, otypes=[np.int64])
        windows.append(lookup(wanted))
        targets.extend(r[1] for r in rows)
        times.extend(t.tolist())
        groups.extend([group] * len(rows))
    return WindowSet(
        frames=np.stack(bank),
        windows=np.concatenate(windows),
        targets=np.asarray(targets, dtype=np.float32),
        times=np.asarray(times, dtype=np.float64),
        groups=np.asarray(groups, dtype=np.int64),
        videos=videos,
    )


def validation_split(
    data: WindowSet, fraction: float, block_s: float, gap_s: float, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Train and validation indices, holding out whole contiguous blocks of time.

    Neighbouring windows are near copies of each other, so a random split of windows would leak;
    instead each video's timeline is cut into ``block_s`` blocks and a ``fraction`` of the blocks
    (at least one) is held out. Training windows within ``gap_s`` of a held-out block are dropped,
    since their frames overlap it.
    """
    if not 0.0 < fraction < 1.0:
        raise ValueError("validation fraction must be between 0 and 1")
    block = np.floor(data.times / block_s).astype(np.int64)
    keys = sorted(set(zip(data.groups.tolist(), block.tolist())))
    if len(keys) < 2:
        raise EngagementError(
            "annotations", f"too little data to hold out validation (one {block_s:g} s block)"
        )
    rng = np.random.default_rng(seed)
    n_val = min(len(keys) - 1, max(1, round(fraction * len(keys))))
    chosen = {keys[i] for i in rng.choice(len(keys), size=n_val, replace=False)}
    is_val = np.array([(g, b) in chosen for g, b in zip(data.groups.tolist(), block.tolist())])
    near = np.zeros(len(data), dtype=bool)
    for g, b in chosen:
        lo, hi = b * block_s - gap_s, (b + 1) * block_s + gap_s
        near |= (data.groups == g) & (data.times >= lo) & (data.times < hi)
    train = np.flatnonzero(~is_val & ~near)
    val = np.flatnonzero(is_val)
    if train.size == 0:
        raise EngagementError("annotations", "too little data left for training after the split")
    return train, val
