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
from typing import Any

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


def restarted_plan() -> Any:
    """a and b start; when b ends, a starts again while it still runs (a start that replaces a
    running action: its status comes first in the step trace); a's end takes both tokens."""
    from pnpy.core.plan import Location, PlanBuilder

    b, loc = PlanBuilder("restart", "<test>"), Location("<test>")
    for name, label, tokens in (("init", "init", 1), ("p", "a.exec", 0), ("q", "b.exec", 0), ("done", "goal", 0)):
        b.add_place(name, label, tokens, loc)
    b.add_transition("t1", "a.start b.start", loc)
    b.add_transition("t2", "b.end a.start", loc)
    b.add_transition("t3", "a.end", loc)
    arcs = (("init", "t1", 1), ("t1", "p", 1), ("t1", "q", 1), ("q", "t2", 1), ("t2", "p", 1), ("p", "t3", 2), ("t3", "done", 1))
    for src, dst, weight in arcs:
        b.add_arc(src, dst, weight, loc)
    return b.build()
