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


@pytest.fixture(scope="session")
def study_store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The episode store of a small museum study (20 static tours, 20 UCBVI tours)."""
    from pnpy.museum.study import StudyConfig, run_study

    out = tmp_path_factory.mktemp("study")
    cfg = StudyConfig(out=out, static=20, learning=20, evaluation=0, verification=0, figures=False, progress=False,
                      reference=False)
    return run_study(cfg, echo=lambda _: None).store
