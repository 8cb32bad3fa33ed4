"""Fixtures of the whole test suite: the hypothesis profile and the PNP compatibility corpus.
Helpers that tests import are in `tests.helpers`."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers import SHARED_PNP

try:  # tests never assert timings: no per-example deadline, even on a loaded machine
    from hypothesis import settings as _hypothesis_settings

    _hypothesis_settings.register_profile("pnpy", deadline=None)
    _hypothesis_settings.load_profile("pnpy")
except ImportError:  # hypothesis is a dev extra
    pass


@pytest.fixture
def shared_pnp() -> Path:
    if not SHARED_PNP.is_dir():
        pytest.skip("the PNP compatibility corpus (../shared/pnp) is not present")
    return SHARED_PNP
