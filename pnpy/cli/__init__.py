"""The `pnpy` command. `main(argv)` builds the parser from one module per command family:

- `pnpy.cli.plans`: validate, analyze, render, convert, dry-run (plan files, no robot);
- `pnpy.cli.run`: run (a plan with bound actions, on a wall or virtual clock);
- `pnpy.cli.view`: view (a JSONL log replayed in a local web page; ``run --view`` for a live run);
- `pnpy.cli.learn`: learn space|export (the learning layer's state space, the episode store);
- `pnpy.cli.study`: study, report (the simulated museum deployment, tables and figures);
- `pnpy.cli.museum`: museum best-fixed (the best fixed policy per tour in the stand-in);
- `pnpy.cli.engagement`: engagement train|predict (the camera engagement model);
- `pnpy.cli.ros`: ros run|check (plans on a ROS 2 robot).

Each has `register(subparsers)` and imports what its commands need only when they run, so
`pnpy --help` loads no optional extra. Shared pieces are in `pnpy.cli.common`.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from pnpy.cli.common import EXIT_ERROR, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE, UsageError
from pnpy.core.diagnostics import PlanError

__all__ = ["COMMAND_MODULES", "build_parser", "main"]

COMMAND_MODULES = (
    "pnpy.cli.plans",
    "pnpy.cli.run",
    "pnpy.cli.view",
    "pnpy.cli.learn",
    "pnpy.cli.study",
    "pnpy.cli.museum",
    "pnpy.cli.engagement",
    "pnpy.cli.ros",
)
"""The modules that add sub-commands, in the order `pnpy --help` lists them."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pnpy",
        description="Petri Net Plans for robots: validate, analyse, render, dry-run and run plans.",
    )
    parser.add_argument("--version", action="version", version=f"pnpy {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMAND_MODULES:
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name and (exc.name == module or module.startswith(exc.name + ".")):
                continue
            raise
        mod.register(sub)
    return parser


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("pnpy")
    except Exception:
        return "unknown"


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    try:
        return int(args.func(args) or 0)
    except PlanError as exc:
        print(f"{exc}", file=sys.stderr)
        return EXIT_ERROR
    except UsageError as exc:
        print(f"pnpy {args.command}: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("pnpy: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return EXIT_OK
    except Exception as exc:  # last resort: one line, traceback only when asked
        if os.environ.get("PNPY_DEBUG"):
            raise
        print(f"pnpy {args.command}: error: {exc} (set PNPY_DEBUG=1 for the traceback)", file=sys.stderr)
        return EXIT_ERROR
