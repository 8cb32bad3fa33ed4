"""Compare learner configurations on the same visitors: the tool behind docs/museum.md's tables.

Per seed, one static phase (2,300 tours by default) is simulated once and shared by every
configuration; each configuration then learns on the same stream of visitors (1,250 tours) and
its greedy policy is evaluated on a fixed set of fresh visitors, on which the static tour is
also run (1,000 tours), so the evaluation is a paired comparison. The static tour also runs on
the learning phase's visitors: a visitor model draws each visitor from the stream with a fixed
number of draws (then gives it a generator of its own), so tour i meets the same visitor
whatever the robot did before, and the learning phase can be compared with static on the same
people as well as with the static phase (other people: a single seed's figure then moves by
about 3 points from the visitors drawn alone). Printed per configuration: the learning phase
against the static phase and against static on the same visitors ("paired"), and the
evaluation against static on the same visitors, exhibits described and completion (ended after
every exhibit), mean ± spread over seeds.

    python benchmarks/compare_learners.py --configs '{}' '{"optimism": "path", "greedy_pessimism": 0}'
    python benchmarks/compare_learners.py --model tests/fixtures/visitors/groups.py:GroupVisitorModel --seeds 0 1 2

A configuration is a JSON object of `pnpy.settings.LearnerConfig` fields over its defaults.
"""

from __future__ import annotations

import argparse
import json
import random
import shutil
import statistics
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _tours(session, exhibits, model, store, n: int, phase: str, seed: int) -> None:
    from pnpy.museum.sim import TourSimulator
    from pnpy.museum.study import TOURS

    sim = TourSimulator(session, exhibits, model, seed=seed, store=store)
    rng = random.Random(seed)
    for i in range(n):
        plan = rng.choice(TOURS)
        sim.run_tour(plan, i * 600.0, meta={"phase": phase, "week": 0, "exhibits": exhibits.tours[plan].n_exhibits})


def _session(args: argparse.Namespace, config: dict, store, seed: int):
    from pnpy.learning.mdp import load_deployment
    from pnpy.learning.session import LearningSession
    from pnpy.museum.study import default_plan
    from pnpy.settings import LearnerConfig

    cfg = replace(LearnerConfig(), **config)
    dep = load_deployment([args.plan or str(default_plan())], **cfg.deployment_options())
    return LearningSession(dep, policy="static", seed=seed, store=store, learner=cfg)


def _phase(store, name: str) -> tuple[float, float]:
    from pnpy.report.metrics import phase_table

    p = phase_table(store)[name]
    return p.exhibits_mean, p.completion_rate


def baseline(args: argparse.Namespace, seed: int, folder: Path) -> dict:
    """The static phase (kept as a store to copy), and static on the learning phase's visitors and
    on the evaluation visitors (the paired baselines)."""
    from pnpy.learning.store import EpisodeStore
    from pnpy.museum.exhibits import load_exhibits
    from pnpy.museum.visitor import visitor_model_for_map

    exhibits, model = load_exhibits(args.exhibits), visitor_model_for_map(args.model, args.exhibits)
    with EpisodeStore(folder / f"static-{seed}.db", power_safe=False) as store:
        session = _session(args, {}, store, seed)
        session.learn = False
        _tours(session, exhibits, model, store, args.static, "static", seed)
        static = _phase(store, "static")
    with EpisodeStore(folder / f"static-eval-{seed}.db", power_safe=False) as store:
        session = _session(args, {}, store, seed)
        session.learn = False
        _tours(session, exhibits, model, store, args.evaluation, "evaluation", seed + 99)
        static_eval = _phase(store, "evaluation")
    with EpisodeStore(folder / f"static-learning-{seed}.db", power_safe=False) as store:
        session = _session(args, {}, store, seed)
        session.learn = False
        _tours(session, exhibits, model, store, args.learning, "learning", seed + 1)
        static_learning = _phase(store, "learning")
    return {"static": static, "static_eval": static_eval, "static_learning": static_learning}


def learner(args: argparse.Namespace, config: dict, seed: int, folder: Path, base: dict) -> dict:
    """One configuration on one seed: learning after the shared static phase, then evaluation."""
    from pnpy.learning.store import EpisodeStore
    from pnpy.museum.exhibits import load_exhibits
    from pnpy.museum.visitor import visitor_model_for_map

    exhibits, model = load_exhibits(args.exhibits), visitor_model_for_map(args.model, args.exhibits)
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        db = Path(tmp) / "episodes.db"
        shutil.copy(folder / f"static-{seed}.db", db)
        with EpisodeStore(db, power_safe=False) as store:
            session = _session(args, config, store, seed)
            session.learn = False
            session.warm_start_from_store(store)
            session.learn, session.policy_name = True, "ucbvi"
            _tours(session, exhibits, model, store, args.learning, "learning", seed + 1)
            session.learn, session.policy_name = False, "greedy"
            _tours(session, exhibits, model, store, args.evaluation, "evaluation", seed + 99)
            learning, evaluation = _phase(store, "learning"), _phase(store, "evaluation")
    (sx, sc), (ex, ec), (lx, lc) = base["static"], base["static_eval"], base["static_learning"]
    return {
        "learning_exhibits": _pct(learning[0], sx), "learning_completion": _pct(learning[1], sc),
        "paired_learning_exhibits": _pct(learning[0], lx), "paired_learning_completion": _pct(learning[1], lc),
        "evaluation_exhibits": _pct(evaluation[0], ex), "evaluation_completion": _pct(evaluation[1], ec),
    }


def _pct(a: float, b: float) -> float:
    return 100.0 * (a / b - 1.0) if b else float("nan")


def _spread(values: list[float]) -> str:
    if len(values) == 1:
        return f"{values[0]:+.1f}%"
    return f"{statistics.mean(values):+.1f}% ± {statistics.pstdev(values):.1f}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--configs", nargs="+", default=["{}"], help="JSON objects of LearnerConfig fields ('{}': the defaults)")
    ap.add_argument("--model", default="pnpy.museum.visitor:DefaultVisitorModel",
                    help="visitor model 'module:Class' or 'file.py:Class'")
    ap.add_argument("--exhibits", help="exhibit map (default: the museum's)")
    ap.add_argument("--plan", help="tour plan (default: plans/museum/tour.yaml)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    ap.add_argument("--static", type=int, default=2300)
    ap.add_argument("--learning", type=int, default=1250)
    ap.add_argument("--evaluation", type=int, default=1000)
    ap.add_argument("--jobs", type=int, default=2, help="processes (default 2)")
    ap.add_argument("--json", help="write every number here")
    args = ap.parse_args()
    try:
        configs = [json.loads(c) for c in args.configs]
    except json.JSONDecodeError as exc:
        print(f"error: --configs: not JSON: {exc}", file=sys.stderr)
        return 2
    from pnpy.settings import LearnerConfig

    for c in configs:
        try:
            cfg = replace(LearnerConfig(), **c)
        except TypeError as exc:
            print(f"error: --configs {json.dumps(c)}: {exc}", file=sys.stderr)
            return 2
        if cfg.deployment_options() != LearnerConfig().deployment_options():
            print(f"error: --configs {json.dumps(c)}: changes the MDP (condition_features, reward_all_steps); "
                  "the shared static phase needs the default MDP", file=sys.stderr)
            return 2
    with tempfile.TemporaryDirectory() as tmp, ProcessPoolExecutor(args.jobs) as pool:
        folder = Path(tmp)
        bases = dict(zip(args.seeds, pool.map(baseline, *zip(*[(args, s, folder) for s in args.seeds]))))
        jobs = [(args, c, s, folder, bases[s]) for c in configs for s in args.seeds]
        results = list(pool.map(learner, *zip(*jobs)))
    rows: dict[str, list[dict]] = {}
    for (_, c, s, _, _), r in zip(jobs, results):
        rows.setdefault(json.dumps(c, sort_keys=True), []).append({"seed": s, **r})
    keys = ("learning_exhibits", "learning_completion", "paired_learning_exhibits", "paired_learning_completion",
            "evaluation_exhibits", "evaluation_completion")
    print(f"model {args.model}, seeds {' '.join(map(str, args.seeds))}; change against static")
    print("| configuration | learning: exhibits | learning: completed | learning, paired: exhibits "
          "| learning, paired: completed | evaluation: exhibits | evaluation: completed |")
    print("|---|---|---|---|---|---|---|")
    for config, rs in rows.items():
        print(f"| `{config}` | " + " | ".join(_spread([r[k] for r in rs]) for k in keys) + " |")
    if args.json:
        Path(args.json).write_text(json.dumps({"model": args.model, "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
