"""A ResNeXt-50 (32x4d) trunk, the per-frame feature extractor of Del Duchetto et al. 2020.

Written here from the architecture of Xie et al. 2017 ("Aggregated Residual Transformations"):
a 7x7 stem, then four stages of [3, 4, 6, 3] bottleneck blocks whose 3x3 convolution is split
into 32 groups of width 4 (scaled with the stage), and global average pooling to 2048 features.
Module names follow the common layout (``conv1``, ``bn1``, ``layer1`` .. ``layer4``, each block
``conv1..3``/``bn1..3``/``downsample``), so a user's own state dict for this layout loads directly.
Too heavy to train on a CPU: it is here for users with a GPU and their own weights.
"""

from __future__ import annotations

import torch
from torch import nn

CARDINALITY = 32
BASE_WIDTH = 4
EXPANSION = 4
STAGE_BLOCKS: tuple[int, int, int, int] = (3, 4, 6, 3)


class Bottleneck(nn.Module):
    """1x1 reduce -> grouped 3x3 (stride here) -> 1x1 expand, plus the shortcut."""

    def __init__(self, in_ch: int, planes: int, stride: int) -> None:
        super().__init__()
        width = planes * BASE_WIDTH * CARDINALITY // 64
        out_ch = planes * EXPANSION
        self.conv1 = nn.Conv2d(in_ch, width, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(width)
        self.conv2 = nn.Conv2d(
            width, width, 3, stride=stride, padding=1, groups=CARDINALITY, bias=False
        )
        self.bn2 = nn.BatchNorm2d(width)
        self.conv3 = nn.Conv2d(width, out_ch, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(out_ch)
        self.relu = nn.ReLU(inplace=True)
        self.downsample: nn.Module | None = None
        if stride != 1 or in_ch != out_ch:
            self.downsample = nn.Sequential(
                nn.Conv2d(in_ch, out_ch, 1, stride=stride, bias=False), nn.BatchNorm2d(out_ch)
            )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """One residual block."""
        shortcut = x if self.downsample is None else self.downsample(x)
        y = self.relu(self.bn1(self.conv1(x)))
        y = self.relu(self.bn2(self.conv2(y)))
        y = self.bn3(self.conv3(y))
        out: torch.Tensor = self.relu(y + shortcut)  # calling a torch module is typed Any
        return out


class ResNeXt50Trunk(nn.Module):
    """Frames (N, 3, H, W) -> features (N, 2048); 224 x 224 input in the original."""

    out_features = 512 * EXPANSION

    def __init__(self) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(3, 64, 7, stride=2, padding=3, bias=False)
        self.bn1 = nn.BatchNorm2d(64)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, stride=2, padding=1)
        in_ch = 64
        stages: list[nn.Sequential] = []
        for index, (planes, blocks) in enumerate(zip((64, 128, 256, 512), STAGE_BLOCKS)):
            stride = 1 if index == 0 else 2
            layer: list[nn.Module] = []
            for block in range(blocks):
                layer.append(Bottleneck(in_ch, planes, stride if block == 0 else 1))
                in_ch = planes * EXPANSION
            stages.append(nn.Sequential(*layer))
        self.layer1, self.layer2, self.layer3, self.layer4 = stages
        self.avgpool = nn.AdaptiveAvgPool2d(1)
        for module in self.modules():
            if isinstance(module, nn.Conv2d):
                nn.init.kaiming_normal_(module.weight, mode="fan_out", nonlinearity="relu")
        for module in self.modules():
            if isinstance(module, Bottleneck):
                nn.init.zeros_(module.bn3.weight)  # each block starts as the identity

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Per-frame features."""
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        x = self.layer4(self.layer3(self.layer2(self.layer1(x))))
        return torch.flatten(self.avgpool(x), 1)
