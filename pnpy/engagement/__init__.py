"""Engagement from the robot's camera: sources, the learned model, and a weight-free baseline.

Importing this package needs neither torch nor OpenCV: it exposes only the interface the
engagement monitor consumes (``base``) and the error type. The vision path lives in submodules
that import torch / OpenCV themselves:

- ``pnpy.engagement.sources``: camera, video file, image folder and pushed-frame sources.
- ``pnpy.engagement.baseline``: OpenCV face-detection engagement, no weights needed.
- ``pnpy.engagement.model`` / ``predictor``: the CNN + LSTM model of Del Duchetto et al. 2020.
- ``pnpy.cli.engagement``: the ``pnpy engagement train|predict`` commands.
"""

from __future__ import annotations

from pnpy.engagement.base import (
    CallbackSource,
    EngagementSample,
    EngagementSource,
    ScriptedSource,
)
from pnpy.engagement.errors import EngagementError

__all__ = [
    "CallbackSource",
    "EngagementError",
    "EngagementSample",
    "EngagementSource",
    "ScriptedSource",
]
