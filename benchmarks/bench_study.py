"""Speed of the simulated museum study: tours per second with the full executor in the loop.

Goal (issue: the museum deployment): a 10,000-tour study (static and learning) in under two
minutes on a 2-core machine, with the executor, execution rules, engagement monitor, episode
recorder and UCBVI updates all running (no shortcut MDP).

    python benchmarks/bench_study.py            # 2,300 static + 7,700 learning tours
    python benchmarks/bench_study.py --quick    # 500 + 500
    python benchmarks/bench_study.py --view [--quick] [--repeat N]
        # the same study with and without the live viewer (`pnpy study --view`: the watch, the
        # server and one client reading its stream, in another process), taking turns; prints
        # the ratio of their times (goal: the viewer within 10% of the study's speed)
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
    ap.add_argument("--view", action="store_true", help="compare with and without the live viewer")
    ap.add_argument("--repeat", type=int, default=3, help="--view: runs of each, taking turns (best of)")
    args = ap.parse_args()
    if args.view:
        return compare_view(*((500, 500) if args.quick else (2300, 7700)), args.seed, args.repeat)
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


def timed_study(static: int, learning: int, seed: int, watch: object = None) -> tuple[float, float]:
    """(wall seconds, process CPU seconds: every thread, the viewer's server included) of one study."""
    from pnpy.museum.study import StudyConfig, run_study

    with tempfile.TemporaryDirectory() as tmp:
        cfg = StudyConfig(
            out=Path(tmp), static=static, learning=learning, evaluation=0, verification=0, seed=seed,
            figures=False, progress=False, reference=False,
        )
        wall, cpu = time.perf_counter(), time.process_time()
        run_study(cfg, echo=lambda _msg: None, watch=watch)  # type: ignore[arg-type]
        return time.perf_counter() - wall, time.process_time() - cpu


READER = "import sys, urllib.request\nr = urllib.request.urlopen(sys.argv[1])\nwhile r.read1(65536): pass\n"
"""The page's stand-in: reads the stream as fast as the server sends it (another process)."""


def watched_study(static: int, learning: int, seed: int) -> tuple[float, float, dict[str, int]]:
    """One study with the live viewer: its times, and the server's counters."""
    import subprocess

    from pnpy.viewer.drawing import plan_info
    from pnpy.viewer.server import ViewerServer
    from pnpy.viewer.study import StudyFeed, StudyWatch

    watch = StudyWatch()
    feed = StudyFeed(watch)
    server = ViewerServer(feed, plan_info(None), None, port=0, plans=watch.plans).start()
    reader = subprocess.Popen([sys.executable, "-c", READER, server.url + "api/stream"])
    try:
        deadline = time.monotonic() + 30
        while server.clients == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        wall, cpu = timed_study(static, learning, seed, watch)
        time.sleep(0.3)  # the last frames
        counters = {"frames_sent": server.frames_sent, "frames_dropped": server.frames_dropped,
                    "tours_not_drawn": feed.unseen_runs, "steps_not_shown": feed.unseen_steps}
    finally:
        server.stop()
        reader.terminate()
        reader.wait(10)
    return wall, cpu, counters


def compare_view(static: int, learning: int, seed: int, repeat: int) -> int:
    """Best of ``repeat`` studies without and with the viewer, taking turns; prints their ratio."""
    bare_wall = bare_cpu = view_wall = view_cpu = float("inf")
    counters: dict[str, int] = {}
    for _ in range(repeat):
        wall, cpu = timed_study(static, learning, seed)
        bare_wall, bare_cpu = min(bare_wall, wall), min(bare_cpu, cpu)
        wall, cpu, counters = watched_study(static, learning, seed)
        view_wall, view_cpu = min(view_wall, wall), min(view_cpu, cpu)
    tours = static + learning
    print(f"{tours} tours ({static} static, {learning} learning), best of {repeat}, taking turns")
    print(f"{'':28} {'wall s':>8} {'tours/s':>8} {'CPU s':>8}")
    print(f"{'study':28} {bare_wall:>8.2f} {tours / bare_wall:>8.1f} {bare_cpu:>8.2f}")
    print(f"{'study --view (1 client)':28} {view_wall:>8.2f} {tours / view_wall:>8.1f} {view_cpu:>8.2f}")
    print(f"ratio with/without the viewer: wall {view_wall / bare_wall:.3f}, CPU {view_cpu / bare_cpu:.3f} (goal: < 1.10)")
    print("last watched run: " + ", ".join(f"{k} {v:,}" for k, v in counters.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
