"""The default trunk: a compact CNN that trains on a CPU in minutes.

Each stage is conv 3x3 -> batch norm -> ReLU -> 2x2 max pool; global average pooling then gives
one feature vector per frame, of length ``compact_channels[-1]``.
"""

from __future__ import annotations

import torch
from torch import nn


class CompactTrunk(nn.Module):
    """Frames (N, 3, H, W) -> features (N, channels[-1])."""

    def __init__(self, channels: tuple[int, ...] = (16, 32, 64, 128)) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        previous = 3
        for width in channels:
            layers += [
                nn.Conv2d(previous, width, kernel_size=3, padding=1, bias=False),
                nn.BatchNorm2d(width),
                nn.ReLU(inplace=True),
                nn.MaxPool2d(2),
            ]
            previous = width
        self.body = nn.Sequential(*layers)
        self.pool = nn.AdaptiveAvgPool2d(1)
        self.out_features = previous

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Per-frame features."""
        return torch.flatten(self.pool(self.body(x)), 1)
