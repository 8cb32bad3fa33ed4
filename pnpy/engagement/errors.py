"""The one error type of the engagement package.

Commands turn it into a one-line message and a non-zero exit; live sources never raise it from
``poll`` (they report unknown engagement instead). Pure Python, so the core can catch it without
importing torch or OpenCV.
"""

from __future__ import annotations


class EngagementError(Exception):
    """A problem with engagement input (a file, a camera, a model) worth one clear line.

    ``path`` names the file or device at fault, so every message says which one it was.
    """

    def __init__(self, path: object, problem: str) -> None:
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


def require_vision() -> None:
    """Fail with one clear line when the ``vision`` extra (torch, OpenCV) is not installed."""
    missing = []
    for name in ("cv2", "torch"):
        try:
            __import__(name)
        except ImportError:
            missing.append(name)
    if missing:
        raise EngagementError(
            ", ".join(missing),
            "not installed; engagement from the camera needs the vision extra: "
            "pip install 'pnpy[vision]'",
        )
