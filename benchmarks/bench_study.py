"""Speed of the simulated museum study: tours per second with the full executor in the loop.

Goal (issue: the museum deployment): a 10,000-tour study (static and learning) in under two
minutes on a 2-core machine, with the executor, execution rules, engagement monitor, episode
recorder and UCBVI updates all running (no shortcut MDP).

    python benchmarks/bench_study.py            # 2,300 static + 7,700 learning tours
    python benchmarks/bench_study.py --quick    # 500 + 500
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

GOAL_SECONDS_PER_10K = 120.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="a 1,000-tour study")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    from pnpy.museum.study import StudyConfig, run_study

    static, learning = (500, 500) if args.quick else (2300, 7700)
    with tempfile.TemporaryDirectory() as tmp:
        cfg = StudyConfig(
            out=Path(tmp), static=static, learning=learning, evaluation=0, verification=0, seed=args.seed,
            figures=False, progress=False, reference=False,
        )
        t = time.perf_counter()
        result = run_study(cfg, echo=lambda _msg: None)
        seconds = time.perf_counter() - t
    tours = static + learning
    rate = tours / seconds
    projected = 10_000 / rate
    print(f"{'tours':>8} {'seconds':>9} {'tours/s':>9} {'10k tours (s)':>14} {'goal (s)':>9} {'ratio':>7}")
    print(f"{tours:>8} {seconds:>9.1f} {rate:>9.1f} {projected:>14.1f}"
          f" {GOAL_SECONDS_PER_10K:>9.0f} {GOAL_SECONDS_PER_10K / projected:>6.2f}x")
    print(json.dumps({k: result.summary["phases"][k]["completion_rate"] for k in result.summary["phases"]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
