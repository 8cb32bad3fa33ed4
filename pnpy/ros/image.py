"""``sensor_msgs/Image`` to a BGR ``uint8`` numpy array, without cv_bridge.

pnpy's engagement estimators take BGR frames (OpenCV's order). The 8-bit encodings cameras
publish are handled: ``bgr8``, ``rgb8``, ``mono8`` (and ``8UC1``/``8UC3``), ``bgra8``, ``rgba8``.
Rows may be padded (``step`` larger than ``width * channels``). Anything else is a `ValueError`
naming the encoding, which the engagement source turns into an unknown sample.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["ENCODINGS", "image_to_bgr"]

ENCODINGS = {"bgr8": 3, "rgb8": 3, "mono8": 1, "8uc1": 1, "8uc3": 3, "bgra8": 4, "rgba8": 4}
"""Supported encodings (lower case) -> channels."""


def image_to_bgr(height: int, width: int, encoding: str, step: int, data: Any) -> np.ndarray:
    """The image as a contiguous ``(height, width, 3)`` BGR ``uint8`` array."""
    enc = str(encoding).strip().lower()
    channels = ENCODINGS.get(enc)
    if channels is None:
        raise ValueError(f"unsupported image encoding {encoding!r} (supported: bgr8, rgb8, mono8, bgra8, rgba8)")
    height, width, step = int(height), int(width), int(step)
    if height <= 0 or width <= 0:
        raise ValueError(f"empty image ({width}x{height})")
    row = width * channels
    if step == 0:
        step = row
    if step < row:
        raise ValueError(f"step {step} is shorter than a row of {width} {enc} pixels ({row} bytes)")
    try:
        buf = np.frombuffer(data, dtype=np.uint8)
    except TypeError:  # a plain list of byte values
        buf = np.asarray(data, dtype=np.uint8).ravel()
    if buf.size < height * step - (step - row):
        raise ValueError(f"image data has {buf.size} bytes, {height} rows of {step} need {height * step}")
    if buf.size < height * step:  # the last row may lack its padding
        buf = np.concatenate([buf, np.zeros(height * step - buf.size, dtype=np.uint8)])
    pixels = buf[: height * step].reshape(height, step)[:, :row].reshape(height, width, channels)
    if channels == 1:
        out = np.repeat(pixels, 3, axis=2)
    elif enc in ("rgb8", "rgba8"):
        out = pixels[:, :, 2::-1]
    else:
        out = pixels[:, :, :3]
    return np.ascontiguousarray(out)


def image_msg_to_bgr(msg: Any) -> np.ndarray:
    """`image_to_bgr` of a ``sensor_msgs/Image`` message."""
    return image_to_bgr(msg.height, msg.width, msg.encoding, msg.step, msg.data)


def compressed_to_bgr(msg: Any) -> np.ndarray:
    """A ``sensor_msgs/CompressedImage`` (JPEG, PNG) decoded with OpenCV (the vision extra)."""
    import cv2

    frame = cv2.imdecode(np.frombuffer(bytes(msg.data), dtype=np.uint8), cv2.IMREAD_COLOR)
    if frame is None:
        raise ValueError(f"cannot decode a {msg.format or 'compressed'} image")
    return frame
