"""Helpers shared by the tests: where the repository, the fixtures and the PNP compatibility
corpus are, and running the `pnpy` command. Submodules: `yamlplan` (compiling and dry-running
YAML plan texts), `petri_strategies` (nets for property tests), `ros` (ROS test servers,
publishers, an observer, and their plans)."""

from __future__ import annotations

import io
import subprocess
import sys
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
"""The repository."""
FIXTURES = ROOT / "tests" / "fixtures"
SHARED_PNP = ROOT.parent / "shared" / "pnp"
"""The PNP compatibility corpus beside the repository (tests that need it skip without it)."""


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
