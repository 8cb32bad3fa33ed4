"""`pnpy study` (the simulated museum deployment) and `pnpy report` (tables and figures)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from pnpy.cli.common import UsageError
from pnpy.cli.view import port_number
from pnpy.settings import POLICIES
from pnpy.viewer import DEFAULT_HOST, DEFAULT_PORT


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from pnpy.museum.study import TOURS_PER_WEEK, StudyConfig

    d = StudyConfig(out=Path("."))
    p = sub.add_parser("study", help="simulate the museum deployment: static, learning, verification")
    p.add_argument("--out", required=True, help="folder for the episode store, summary.json and figures")
    p.add_argument("--static", type=int, default=d.static, help=f"static-policy tours (default {d.static}, 103 days)")
    p.add_argument(
        "--learning", type=int, default=d.learning, help=f"UCBVI tours (default {d.learning}: 8 weeks of {TOURS_PER_WEEK:.0f})"
    )
    p.add_argument("--evaluation", type=int, default=d.evaluation,
                   help=f"tours with the learned policy, no exploration, learning off (default {d.evaluation})")
    p.add_argument(
        "--verification", type=int, default=d.verification, help=f"static tours after learning (default {d.verification})"
    )
    p.add_argument("--schedule", metavar="FILE",
                   help="the phases in order, each with its length and visitors (YAML, docs/museum.md): "
                   "replaces --static, --learning, --evaluation and --verification")
    p.add_argument("--memory", type=float, default=d.memory, metavar="TOURS",
                   help="the learner's counts halve every TOURS tours, to follow visitors who change "
                   "(default: never; docs/learning.md)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--visitor-model", default=d.visitor_model, metavar="MODULE:CLASS")
    p.add_argument(
        "--plans", nargs="+", default=d.plans, metavar="PLAN", help="the deployment's plans (default: the museum tours)"
    )
    p.add_argument("--exhibits", help="exhibit map (default plans/museum/exhibits.data.yaml)")
    p.add_argument("--sigma", type=float, default=d.sigma, help="UCBVI bonus parameter (default 20, as the paper)")
    init = p.add_mutually_exclusive_group()
    init.add_argument("--optimistic", dest="optimistic", action="store_true", default=True,
                      help="untried pairs start at Q=H-h (default: explores beyond the static data)")
    init.add_argument("--paper-init", dest="optimistic", action="store_false",
                      help="untried pairs keep Q=0, as the paper's sparse update (see docs/learning.md)")
    p.add_argument("--paper", action="store_true",
                   help="the paper's learner: Q=0 for untried pairs, stage-dependent counts, every step's engagement "
                   "as reward, no condition features (see docs/learning.md)")
    p.add_argument("--policy", default="ucbvi", choices=POLICIES,
                   help="the policy of the learning phase (default ucbvi)")
    p.add_argument("--no-figures", action="store_true")
    p.add_argument("--no-reference", action="store_true", help="skip the best-fixed-policy reference row")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--view", nargs="?", const=DEFAULT_PORT, type=port_number, metavar="PORT",
                   help=f"watch the study live in a web page on 127.0.0.1:PORT (default {DEFAULT_PORT}; 0: any free port),"
                   " served until Ctrl-C after the study (docs/viewer.md)")
    p.set_defaults(func=cmd_study)

    r = sub.add_parser("report", help="table and figures from any episode store")
    r.add_argument("store")
    r.add_argument("--out", help="folder for the figures")
    r.add_argument("--plans", nargs="+", help="the deployment's plans, to count admissible pairs (default: the museum tours)")
    r.set_defaults(func=cmd_report)


def cmd_study(args: argparse.Namespace) -> int:
    from pnpy.museum.study import StudyConfig, run_study

    for name in ("static", "learning", "evaluation", "verification"):
        if getattr(args, name) < 0:
            raise UsageError(f"--{name} must not be negative")
    if not args.memory > 0:
        raise UsageError("--memory must be a number of tours > 0")
    schedule = None
    if args.schedule:
        from pnpy.museum.schedule import check_models, load_schedule

        schedule = load_schedule(args.schedule)
        check_models(schedule, args.exhibits)
    cfg = StudyConfig(
        out=Path(args.out),
        static=args.static,
        learning=args.learning,
        verification=args.verification,
        evaluation=args.evaluation,
        seed=args.seed,
        visitor_model=args.visitor_model,
        plans=list(args.plans),
        exhibits=args.exhibits,
        sigma=args.sigma,
        optimistic=args.optimistic,
        paper=args.paper,
        learned_policy=args.policy,
        figures=not args.no_figures,
        reference=not args.no_reference,
        progress=not args.quiet,
        schedule=schedule,
        memory=args.memory,
    )
    watch, server = _start_viewer(args.view) if args.view is not None else (None, None)
    try:
        result = run_study(cfg, watch=watch)
        print(result.table)
        s = result.summary
        tours = sum(p["tours"] for p in s["phases"].values())
        print(f"\n{tours} tours in {result.seconds:.1f} s ({s['tours_per_second']} tours/s)")
        print(f"wrote {result.store}, {Path(args.out) / 'summary.json'}")
        for f in result.figures:
            print(f"wrote {f}", flush=True)
        if server is not None:
            from pnpy.cli.view import wait_forever

            wait_forever(f"pnpy study: the study ended; the viewer shows its end at {server.url} until Ctrl-C")
    finally:
        if server is not None:
            server.stop()
    return 0


def _start_viewer(port: int) -> tuple[Any, Any]:
    """The study's watch and the live viewer's server, started (a port in use: a `UsageError`)."""
    from pnpy.cli.view import need_aiohttp, start_viewer

    need_aiohttp("--view")
    from pnpy.viewer.study import StudyFeed, StudyWatch

    watch = StudyWatch()
    server = start_viewer(StudyFeed(watch), None, DEFAULT_HOST, port, option="--view", plans=watch.plans)
    print(f"pnpy study: live viewer at {server.url}", file=sys.stderr, flush=True)
    return watch, server


def cmd_report(args: argparse.Namespace) -> int:
    from pnpy.learning.store import EpisodeStore
    from pnpy.museum.study import default_plan, summarise

    plans = args.plans or ([str(default_plan())] if default_plan().exists() else None)
    admissible = None
    if plans:
        from pnpy.learning.mdp import load_deployment

        admissible = load_deployment(plans).admissible_pairs()
    with EpisodeStore(args.store, read_only=True) as store:
        summary, table = summarise(store, admissible)
        print(table)
        if args.out:
            from pnpy.report.figures import write_figures

            for f in write_figures(store, args.out, admissible):
                print(f"wrote {f}")
    return 0
