"""Frame preprocessing shared by training and prediction, so both see identical inputs.

Two steps, split so that training can keep many frames in memory as small ``uint8`` images:

1. ``resize_frame``: an OpenCV BGR frame (H x W x 3, or gray H x W) -> ``image_size`` square,
   converted to the model's channel order (RGB by default), still ``uint8``. The frame is squashed
   to a square (no crop), so a face at the edge of the view stays in view.
2. ``normalise``: ``uint8`` (..., N, N, 3) -> float32 tensor (..., 3, N, N), scaled to [0, 1] and
   normalised by the configuration's per-channel mean and std.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np

from pnpy.engagement.config import ModelConfig

if TYPE_CHECKING:
    import torch


def resize_frame(frame: np.ndarray, config: ModelConfig) -> np.ndarray:
    """Resize one BGR (or gray) frame to the model's square input, in its channel order."""
    if frame.ndim == 2:
        frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
    elif frame.ndim == 3 and frame.shape[2] == 4:
        frame = cv2.cvtColor(frame, cv2.COLOR_BGRA2BGR)
    if frame.ndim != 3 or frame.shape[2] != 3:
        raise ValueError(f"expected an H x W x 3 BGR frame, got shape {frame.shape}")
    if frame.dtype != np.uint8:
        frame = np.clip(frame, 0, 255).astype(np.uint8)
    size = config.image_size
    small = cv2.resize(frame, (size, size), interpolation=cv2.INTER_AREA)
    if config.channel_order == "RGB":
        small = cv2.cvtColor(small, cv2.COLOR_BGR2RGB)
    return np.ascontiguousarray(small)


def normalise(images: np.ndarray, config: ModelConfig) -> torch.Tensor:
    """``uint8`` images (..., N, N, 3) -> normalised float32 tensor (..., 3, N, N)."""
    import torch

    x = torch.from_numpy(np.ascontiguousarray(images)).float().div_(255.0)
    mean = torch.tensor(config.mean, dtype=torch.float32)
    std = torch.tensor(config.std, dtype=torch.float32)
    x = (x - mean) / std
    return x.movedim(-1, -3).contiguous()
