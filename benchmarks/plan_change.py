"""A tour changes mid-deployment: does the learner keep what it learned? (docs/museum.md)

Per seed: the static phase (2,300 tours) and the learning phase (1,250 tours) on the museum
plans, then the art tour changes (exhibit 3 goes on loan, a new exhibit 6 opens: the copy
`tests/learning/test_migration.py` builds) and learning goes on with the new plans for 600
tours, warm-started from the same store by meaning (pnpy.learning.migration). Beside it, on the
same visitors: the static tour of the new plans, and a learner of the new plans that starts
over from the store's static tours only (what a robot without migration could do at best:
forget what it learned, keep the fixed tour's data). Printed: exhibits described and completion
(ended after every exhibit) per 100 tours after the change, for the art tour and for all tours.

    python benchmarks/plan_change.py --seeds 0 1 2
"""

from __future__ import annotations

import argparse
import random
import shutil
import statistics
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

BLOCK = 100


def _session(plans: Path, store, seed: int, policy: str = "static"):
    from pnpy.learning.mdp import load_deployment
    from pnpy.learning.session import LearningSession
    from pnpy.settings import LearnerConfig

    cfg = LearnerConfig()
    dep = load_deployment([str(plans)], **cfg.deployment_options())
    return LearningSession(dep, policy=policy, seed=seed, store=store, learner=cfg)


def _run(session, plans: Path, store, n: int, phase: str, seed: int) -> list[tuple[str, int, bool]]:
    """n tours (plan drawn per tour); per tour (plan, exhibits described, completed)."""
    from pnpy.museum.exhibits import load_exhibits
    from pnpy.museum.sim import TourSimulator
    from pnpy.museum.visitor import visitor_model_for_map

    data = plans.parent / "exhibits.data.yaml"
    exhibits = load_exhibits(data)
    sim = TourSimulator(session, exhibits, visitor_model_for_map(exhibits=str(data)), seed=seed, store=store)
    rng = random.Random(seed)
    out = []
    for i in range(n):
        plan = rng.choice(session.deployment.plan_names)
        r = sim.run_tour(plan, i * 600.0, meta={"phase": phase, "week": 0})
        out.append((plan, r.exhibits, r.outcome == "ended" and r.exhibits == exhibits.tours[plan].n_exhibits))
    return out


def one_seed(seed: int, static: int, learning: int, after: int) -> dict[str, list[tuple[str, int, bool]]]:
    from pnpy.learning.store import EpisodeStore
    from tests.learning.test_migration import changed_museum

    old_plans = ROOT / "plans" / "museum" / "tour.yaml"
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        new_plans = changed_museum(folder / "museum-new")
        db = folder / "episodes.db"
        with EpisodeStore(db, power_safe=False) as store:
            session = _session(old_plans, store, seed)
            session.learn = False
            _run(session, old_plans, store, static, "static", seed)
        shutil.copy(db, folder / "static-only.db")
        with EpisodeStore(db, power_safe=False) as store:
            session = _session(old_plans, store, seed, "ucbvi")
            session.warm_start_from_store(store)
            _run(session, old_plans, store, learning, "learning", seed + 1)
        results = {}
        with EpisodeStore(db, power_safe=False) as store:
            session = _session(new_plans, store, seed, "ucbvi")
            session.warm_start_from_store(store)
            results["migrated"] = _run(session, new_plans, store, after, "learning", seed + 2)
        with EpisodeStore(folder / "static-only.db", power_safe=False) as store:
            session = _session(new_plans, store, seed, "ucbvi")
            session.warm_start_from_store(store)
            results["start over"] = _run(session, new_plans, store, after, "learning", seed + 2)
        session = _session(new_plans, None, seed)
        results["static"] = _run(session, new_plans, None, after, "static", seed + 2)
    return results


def _mean(rows: list[tuple[str, int, bool]], plan: str | None) -> tuple[float, float]:
    picked = [r for r in rows if plan is None or r[0] == plan]
    if not picked:
        return float("nan"), float("nan")
    return statistics.mean(r[1] for r in picked), 100.0 * statistics.mean(r[2] for r in picked)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--static", type=int, default=2300)
    ap.add_argument("--learning", type=int, default=1250)
    ap.add_argument("--after", type=int, default=600, help="tours after the change")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    with ProcessPoolExecutor(args.jobs) as pool:
        runs = list(pool.map(one_seed, args.seeds, *zip(*[(args.static, args.learning, args.after)] * len(args.seeds))))
    print(f"after the art tour changed (exhibit 3 out, exhibit 6 in); seeds {' '.join(map(str, args.seeds))}, mean over seeds")
    for scope in ("art", None):
        print(f"\n{'art tour' if scope else 'all tours'}: exhibits described / completed %, per {BLOCK} tours after the change")
        header = "| learner | " + " | ".join(f"tours {b * BLOCK + 1}-{(b + 1) * BLOCK}" for b in range(args.after // BLOCK))
        print(header + " | all |")
        print("|---" * (args.after // BLOCK + 2) + "|")
        for name in ("static", "start over", "migrated"):
            cells = []
            for b in range(args.after // BLOCK + 1):
                sl = slice(b * BLOCK, (b + 1) * BLOCK) if b < args.after // BLOCK else slice(None)
                ex = [_mean(run[name][sl], scope) for run in runs]
                cells.append(f"{statistics.mean(e for e, _ in ex):.2f} / {statistics.mean(c for _, c in ex):.0f}%")
            print(f"| {name} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
