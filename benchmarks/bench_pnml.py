"""Speed of the PNML reader: a 1 MB plan file parsed into a Plan (goal: under 0.2 s).

The file is generated: a long chain of actions with a guard and an interrupt per action,
written by pnpy's own PNML writer (so it carries graphics, names and inscriptions like an
editor's file), then read back with the full loader (XML, labels, guards, calls).

    python benchmarks/bench_pnml.py [--megabytes 1.0]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pnpy.core.diagnostics import Location  # noqa: E402
from pnpy.core.plan import PlanBuilder  # noqa: E402
from pnpy.formats.pnml import read_pnml, write_pnml  # noqa: E402

GOAL_SECONDS = 0.2


def chain_plan(n: int):
    b = PlanBuilder("big", "big.pnml")
    loc = Location("big.pnml")
    b.add_place("p0", "init", 1, loc)
    for i in range(n):
        b.add_place(f"a{i}", f"act_{i}.exec", 0, loc)
        b.add_place(f"p{i + 1}", f"after_{i}", 0, loc)
        b.add_transition(f"s{i}", f"[(and ok_{i} (not stop))] act_{i}.start", loc)
        b.add_transition(f"e{i}", f"act_{i}.end", loc)
        b.add_transition(f"x{i}", f"[obstacle_{i}] act_{i}.interrupt", loc)
        b.add_arc(f"p{i}", f"s{i}", 1, loc)
        b.add_arc(f"s{i}", f"a{i}", 1, loc)
        b.add_arc(f"a{i}", f"e{i}", 1, loc)
        b.add_arc(f"e{i}", f"p{i + 1}", 1, loc)
        b.add_arc(f"a{i}", f"x{i}", 1, loc)
        b.add_arc(f"x{i}", f"p{i}", 1, loc)
    b.add_place("g", "goal", 0, loc)
    b.add_transition("end", "[]", loc)
    b.add_arc(f"p{n}", "end", 1, loc)
    b.add_arc("end", "g", 1, loc)
    return b.build()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--megabytes", type=float, default=1.0)
    ap.add_argument("--quick", action="store_true", help="same as the default (kept for make bench)")
    args = ap.parse_args()
    n = 100
    data = write_pnml(chain_plan(n)).encode()
    n = max(1, int(n * args.megabytes * 1e6 / len(data)))
    data = write_pnml(chain_plan(n)).encode()
    best = float("inf")
    for _ in range(5):
        t = time.perf_counter()
        plan = read_pnml(data, "big.pnml")
        best = min(best, time.perf_counter() - t)
    print(f"{'file':>10} {'places':>7} {'transitions':>12} {'parse (s)':>10} {'goal (s)':>9} {'ratio':>7}")
    print(f"{len(data) / 1e6:>8.2f}MB {plan.net.n_places:>7} {plan.net.n_transitions:>12} {best:>10.3f}"
          f" {GOAL_SECONDS:>9.1f} {GOAL_SECONDS / best:>6.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
