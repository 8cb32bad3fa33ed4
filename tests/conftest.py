"""Fixtures of the whole test suite: the hypothesis profile, the PNP compatibility corpus, and
Ctrl-C for the processes tests start. Helpers that tests import are in `tests.helpers`."""

from __future__ import annotations

import signal
from pathlib import Path

import pytest

from tests.helpers import SHARED_PNP

try:  # tests never assert timings: no per-example deadline, even on a loaded machine
    from hypothesis import settings as _hypothesis_settings

    _hypothesis_settings.register_profile("pnpy", deadline=None)
    _hypothesis_settings.load_profile("pnpy")
except ImportError:  # hypothesis is a dev extra
    pass


# Several tests stop a child (`pnpy view`, `pnpy run --view`, a ROS node) with SIGINT, as a user
# presses Ctrl-C. A suite started with SIGINT ignored (a background job of a non-interactive
# shell, as some CI runners start it) passes that on to every child, and a Python child whose
# SIGINT is ignored never raises KeyboardInterrupt: it would run until the test times out. A
# handler of this process (unlike "ignored") is reset to the default in a child, so the
# children get Python's usual Ctrl-C whatever started the suite.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture
def shared_pnp() -> Path:
    if not SHARED_PNP.is_dir():
        pytest.skip("the PNP compatibility corpus (../shared/pnp) is not present")
    return SHARED_PNP
