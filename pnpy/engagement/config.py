"""The configuration of an engagement model, saved as JSON beside its weights.

Pure Python, so a model file can be inspected (``MODEL.json``) without torch. The configuration
fixes everything a prediction depends on: the trunk, the input size, the channel order and the
normalisation, the window length and the rate its frames are taken at.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from pnpy.engagement.errors import EngagementError

#: ImageNet statistics (RGB), the usual normalisation for trunks such as ResNeXt.
IMAGENET_MEAN: tuple[float, float, float] = (0.485, 0.456, 0.406)
IMAGENET_STD: tuple[float, float, float] = (0.229, 0.224, 0.225)

TRUNKS: tuple[str, ...] = ("compact", "resnext50")
FORMAT = "pnpy-engagement-model"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class ModelConfig:
    """What the model is and how frames are prepared for it.

    Frames arrive BGR from OpenCV, are converted to ``channel_order`` (RGB), resized to
    ``image_size`` x ``image_size``, scaled to [0, 1] and normalised per channel by ``mean``,
    ``std``.
    The LSTM sees the last ``window`` frames taken at ``frame_rate_hz``.
    """

    trunk: str = "compact"
    image_size: int = 64
    window: int = 10
    frame_rate_hz: float = 5.0
    hidden: int = 64
    compact_channels: tuple[int, ...] = (16, 32, 64, 128)
    dropout: float = 0.2
    channel_order: str = "RGB"
    mean: tuple[float, float, float] = IMAGENET_MEAN
    std: tuple[float, float, float] = IMAGENET_STD
    extra: dict[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if self.trunk not in TRUNKS:
            raise ValueError(f"trunk must be one of {', '.join(TRUNKS)}, got {self.trunk!r}")
        if self.image_size < 16:
            raise ValueError("image_size must be at least 16 pixels")
        if self.window < 1 or self.hidden < 1:
            raise ValueError("window and hidden must be positive")
        if self.frame_rate_hz <= 0:
            raise ValueError("frame_rate_hz must be positive")
        if self.channel_order not in ("RGB", "BGR"):
            raise ValueError("channel_order must be RGB or BGR")
        if len(self.mean) != 3 or len(self.std) != 3 or min(self.std) <= 0:
            raise ValueError("mean and std need three values, std positive")
        if not self.compact_channels or min(self.compact_channels) < 1:
            raise ValueError("compact_channels must be positive")

    @classmethod
    def original(cls) -> ModelConfig:
        """The original-size model: ResNeXt-50 (32x4d) trunk, 224 px input, LSTM of 2048."""
        return cls(trunk="resnext50", image_size=224, hidden=2048, dropout=0.0)

    @property
    def feature_size(self) -> int:
        """Length of the per-frame feature vector the trunk gives the LSTM."""
        return 2048 if self.trunk == "resnext50" else self.compact_channels[-1]

    @property
    def window_span_s(self) -> float:
        """Seconds of video one window covers."""
        return (self.window - 1) / self.frame_rate_hz

    def with_(self, **changes: Any) -> ModelConfig:
        """A copy with some fields changed."""
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary."""
        data = asdict(self)
        data["compact_channels"] = list(self.compact_channels)
        data["mean"] = list(self.mean)
        data["std"] = list(self.std)
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ModelConfig:
        """Build from ``to_dict`` output; unknown keys are an error, missing ones take defaults."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown model configuration keys: {', '.join(unknown)}")
        values = dict(data)
        for key in ("compact_channels", "mean", "std"):
            if key in values:
                values[key] = tuple(values[key])
        return cls(**values)


def model_paths(model: str | Path) -> tuple[Path, Path]:
    """The weight and configuration files of a model: ``M`` or ``M.pt`` -> ``M.pt``, ``M.json``."""
    path = Path(model)
    if path.suffix in (".pt", ".json"):
        path = path.with_suffix("")
    return path.with_name(path.name + ".pt"), path.with_name(path.name + ".json")


def write_model_json(path: Path, config: ModelConfig, info: dict[str, Any]) -> None:
    """Write the configuration (and training information such as metrics) beside the weights."""
    doc = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "config": config.to_dict(),
        "training": info,
    }
    path.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8")


def read_model_json(path: Path) -> tuple[ModelConfig, dict[str, Any]]:
    """Read a model's configuration file; any problem is one ``EngagementError`` naming it."""
    if not path.is_file():
        raise EngagementError(path, "model configuration not found (expected beside the weights)")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        if doc.get("format") != FORMAT:
            raise ValueError("not a pnpy engagement model configuration")
        if int(doc.get("format_version", 0)) > FORMAT_VERSION:
            raise ValueError(f"written by a newer pnpy (format {doc['format_version']})")
        config = ModelConfig.from_dict(doc["config"])
    except (ValueError, KeyError, TypeError, AttributeError, UnicodeDecodeError) as exc:
        raise EngagementError(path, f"bad model configuration: {exc}") from None
    return config, dict(doc.get("training") or {})
