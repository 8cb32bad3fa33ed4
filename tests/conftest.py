"""Shared test helpers: where the PNP compatibility corpus is, and running the CLI."""

from __future__ import annotations

import io
import subprocess
import sys
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path

import pytest

try:  # tests never assert timings: no per-example deadline, even on a loaded machine
    from hypothesis import settings as _hypothesis_settings

    _hypothesis_settings.register_profile("pnpy", deadline=None)
    _hypothesis_settings.load_profile("pnpy")
except ImportError:  # hypothesis is a dev extra
    pass

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = Path(__file__).resolve().parent / "fixtures"
SHARED_PNP = ROOT.parent / "shared" / "pnp"


@dataclass
class CliResult:
    code: int
    out: str
    err: str


def run_cli(*args: str) -> CliResult:
    """Run `pnpy` in-process and capture its output and exit code."""
    from pnpy.cli import main

    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as exc:  # argparse usage errors
            code = int(exc.code or 0)
    return CliResult(code, out.getvalue(), err.getvalue())


def run_pnpy_process(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    """Run `python -m pnpy.cli` as a real process."""
    return subprocess.run(
        [sys.executable, "-m", "pnpy.cli", *args], capture_output=True, text=True, timeout=timeout
    )


@pytest.fixture
def shared_pnp() -> Path:
    if not SHARED_PNP.is_dir():
        pytest.skip("the PNP compatibility corpus (../shared/pnp) is not present")
    return SHARED_PNP
