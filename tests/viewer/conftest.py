"""The viewer's tests need aiohttp (the ``view`` extra); the browser tests also need Chromium."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

pytest.importorskip("aiohttp", reason="the viewer needs aiohttp: pip install -e '.[view]'")


@pytest.fixture
def shots(tmp_path: Path) -> Path:
    """Where a test saves its screenshots (also copied to $PNPY_VIEWER_SCREENSHOTS when set)."""
    folder = tmp_path / "screenshots"
    folder.mkdir()
    yield folder
    keep = os.environ.get("PNPY_VIEWER_SCREENSHOTS")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        for png in folder.glob("*.png"):
            shutil.copy(png, Path(keep) / png.name)
