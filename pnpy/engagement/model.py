"""The engagement model of Del Duchetto et al. 2020, in torch.

Per-frame CNN features (the trunk) are fed, as a window of ``config.window`` frames, to a
single-layer LSTM; a linear layer with a sigmoid on its last output gives engagement in [0, 1].
Weights live in ``MODEL.pt`` (a plain state dict, loaded with ``weights_only=True``) and the
configuration in ``MODEL.json`` beside it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from torch import nn

from pnpy.engagement.compact import CompactTrunk
from pnpy.engagement.config import ModelConfig, model_paths, read_model_json, write_model_json
from pnpy.engagement.errors import EngagementError
from pnpy.engagement.resnext import ResNeXt50Trunk


def build_trunk(config: ModelConfig) -> nn.Module:
    """The per-frame feature extractor the configuration names."""
    if config.trunk == "resnext50":
        return ResNeXt50Trunk()
    return CompactTrunk(config.compact_channels)


class EngagementNet(nn.Module):
    """Windows of frames (B, W, 3, N, N) -> engagement (B,) in [0, 1]."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        self.trunk = build_trunk(config)
        self.dropout = nn.Dropout(config.dropout)
        self.lstm = nn.LSTM(config.feature_size, config.hidden, num_layers=1, batch_first=True)
        self.head = nn.Linear(config.hidden, 1)

    def features(self, frames: torch.Tensor) -> torch.Tensor:
        """Frames (N, 3, H, W) -> per-frame features (N, F); cached by streaming prediction."""
        features: torch.Tensor = self.trunk(frames)  # calling a torch module is typed Any
        return features

    def temporal(self, features: torch.Tensor) -> torch.Tensor:
        """Feature windows (B, W, F) -> engagement (B,)."""
        out, _ = self.lstm(self.dropout(features))
        return torch.sigmoid(self.head(out[:, -1])).squeeze(-1)

    def forward(self, windows: torch.Tensor) -> torch.Tensor:
        """Whole windows of frames -> engagement."""
        batch, length = windows.shape[:2]
        feats = self.features(windows.flatten(0, 1)).view(batch, length, -1)
        return self.temporal(feats)


def pick_device(name: str = "auto") -> torch.device:
    """``auto`` gives CUDA when available, else the CPU."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        device = torch.device(name)
    except RuntimeError as exc:
        raise EngagementError(name, f"unknown torch device: {exc}") from None
    if device.type == "cuda" and not torch.cuda.is_available():
        raise EngagementError(name, "CUDA requested but no GPU is available to torch")
    return device


def save_model(model: EngagementNet, out: str | Path, info: dict[str, Any]) -> tuple[Path, Path]:
    """Write ``OUT.pt`` (weights) and ``OUT.json`` (configuration and ``info``)."""
    pt_path, json_path = model_paths(out)
    try:
        pt_path.parent.mkdir(parents=True, exist_ok=True)
        state = {k: v.detach().cpu() for k, v in model.state_dict().items()}
        torch.save(state, pt_path)
        write_model_json(json_path, model.config, info)
    except OSError as exc:
        raise EngagementError(pt_path, f"cannot write model: {exc.strerror or exc}") from None
    return pt_path, json_path


def load_model(model: str | Path, device: str = "cpu") -> tuple[EngagementNet, dict[str, Any]]:
    """Load a saved model in eval mode; any problem is one ``EngagementError`` naming the file."""
    pt_path, json_path = model_paths(model)
    if not pt_path.is_file():
        raise EngagementError(pt_path, "model weights not found")
    config, info = read_model_json(json_path)
    net = EngagementNet(config)
    try:
        state = torch.load(pt_path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for a damaged file
        raise EngagementError(
            pt_path, f"cannot read model weights ({type(exc).__name__})"
        ) from None
    if not isinstance(state, dict):
        raise EngagementError(pt_path, "model weights are not a state dict")
    try:
        net.load_state_dict(state)
    except RuntimeError:
        raise EngagementError(
            pt_path, f"weights do not match the configuration in {json_path.name}"
        ) from None
    net.to(pick_device(device)).eval()
    return net, info


def load_trunk_weights(net: EngagementNet, path: str | Path) -> None:
    """Initialise the trunk from a user's state dict (a classifier's ``fc.*`` keys are ignored)."""
    file = Path(path)
    if not file.is_file():
        raise EngagementError(file, "trunk weights not found")
    try:
        state = torch.load(file, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise EngagementError(file, f"cannot read trunk weights ({type(exc).__name__})") from None
    if not isinstance(state, dict):
        raise EngagementError(file, "trunk weights are not a state dict")
    state = {k.removeprefix("trunk."): v for k, v in state.items() if not k.startswith("fc.")}
    try:
        net.trunk.load_state_dict(state)
    except RuntimeError:
        raise EngagementError(file, f"weights do not fit the {net.config.trunk} trunk") from None
