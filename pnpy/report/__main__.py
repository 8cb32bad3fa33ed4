"""`python -m pnpy.report STORE [--out DIR] [--admissible N | --plans FILE ...]`: table and figures."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from pnpy.core.diagnostics import PlanError
from pnpy.learning.store import EpisodeStore, StoreError
from pnpy.report.figures import format_table, write_figures
from pnpy.report.metrics import ReportError, exploration, load_tours, phase_table


def main(argv: Sequence[str] | None = None) -> int:
    """Print the per-phase table of a store and, with --out, write the figures."""
    ap = argparse.ArgumentParser(prog="python -m pnpy.report", description=__doc__)
    ap.add_argument("store", help="episode store (SQLite file)")
    ap.add_argument("--out", help="folder for the figures (PNG)")
    group = ap.add_mutually_exclusive_group()
    group.add_argument("--admissible", type=int, help="number of admissible state-action pairs")
    group.add_argument("--plans", nargs="+", help="plan files of the deployment, to count the admissible pairs")
    args = ap.parse_args(argv)
    try:
        admissible = args.admissible
        if args.plans:
            from pnpy.learning.mdp import load_deployment

            admissible = load_deployment(args.plans).admissible_pairs()
        with EpisodeStore(args.store, read_only=True) as store:
            tours = load_tours(store)
        print(format_table(phase_table(tours), exploration(tours, admissible)))
        if tours.aborted or tours.running:
            print(f"left out: {tours.aborted} aborted, {tours.running} running episodes")
        if args.out:
            for path in write_figures(tours, args.out, admissible):
                print(f"wrote {path}")
    except (StoreError, ReportError, PlanError, OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
