"""Speed and memory of `pnpy validate` on large valid YAML plans (goal: seconds, bounded memory).

Three generated plans: a sequence of N steps (`steps: [a0, ..., aN-1]`), and a guard of G
terms used through a YAML alias A times (`wait: *g`). Each is validated in a fresh process
(parse, compile, build, reachability, choice points) and timed with its peak memory.

    python benchmarks/bench_validate.py [--steps 10000] [--quick]
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def sequence_plan(n: int) -> str:
    return "plan: big\nsteps: [" + ", ".join(f"a{i}" for i in range(n)) + "]\n"


def aliased_guard_plan(terms: int, uses: int) -> str:
    guard = " or ".join(f"c{i}" for i in range(terms))
    return "plan: g\nsteps:\n  - wait: &g " + guard + "\n" + "  - wait: *g\n" * uses


def measure(path: Path) -> tuple[float, float, int]:
    """(seconds, peak MB of the children so far, exit status) of one `pnpy validate -q`."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pnpy.cli", "validate", "-q", str(path)], cwd=ROOT,
                          capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    peak = max(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, before) / 1024
    return seconds, peak, proc.returncode


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10_000)
    parser.add_argument("--quick", action="store_true", help="smaller plans (make bench)")
    args = parser.parse_args()
    steps = 2_000 if args.quick else args.steps
    cases = {
        f"sequence of {steps} steps": sequence_plan(steps),
        "guard of 800 terms x 1000 aliases": aliased_guard_plan(800, 100 if args.quick else 1000),
    }
    with tempfile.TemporaryDirectory() as tmp:
        print(f"{'plan':40} {'seconds':>8} {'max RSS MB':>10} {'exit':>5}")
        for name, text in cases.items():
            path = Path(tmp) / "plan.yaml"
            path.write_text(text)
            seconds, peak, code = measure(path)
            print(f"{name:40} {seconds:8.2f} {peak:10.0f} {code:5d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
