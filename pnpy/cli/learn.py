"""`pnpy learn ...`: inspect a deployment's MDP and its episode store."""

from __future__ import annotations

import argparse
import json


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("learn", help="the learning layer: state space, episode store")
    verbs = p.add_subparsers(dest="learn_command", metavar="VERB")

    s = verbs.add_parser("space", help="state space size, reachable states, admissible successors (C_s)")
    s.add_argument("plans", nargs="+", metavar="PLAN")
    s.add_argument("--horizon", type=int, help="override the horizon derived from the plans")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_space)

    e = verbs.add_parser("export", help="export an episode store to CSV files")
    e.add_argument("store")
    e.add_argument("--out", required=True)
    e.set_defaults(func=cmd_export)

    m = verbs.add_parser(
        "migrate",
        help="what an episode store's steps become under changed plans: kept, dropped, never tried",
        description="Map every stored step onto the MDP of PLANS by meaning (feature places, conditions and "
        "actions by name; docs/learning.md, 'When the plans change') and report what warm start would keep. "
        "The store is only read.",
    )
    m.add_argument("store")
    m.add_argument("--plans", nargs="+", required=True, metavar="PLAN", help="the plans of today")
    m.add_argument("--json", action="store_true")
    m.set_defaults(func=cmd_migrate)

    def usage(args: argparse.Namespace) -> int:
        p.print_help()
        return 2

    p.set_defaults(func=usage)


def cmd_space(args: argparse.Namespace) -> int:
    from pnpy.core.levels import LEVELS
    from pnpy.learning.mdp import load_deployment

    dep = load_deployment(args.plans, horizon_override=args.horizon)
    table = dep.successor_table()
    reachable = dep.decision_states()
    pairs = dep.admissible_pairs()
    if args.json:
        print(
            json.dumps(
                {
                    "plans": dep.plan_names,
                    "actions": dep.actions,
                    "flags": dep.n_flags,
                    "terminals": dep.terminals,
                    "states": dep.n_states,
                    "reachable_decision_states": len(reachable) * len(LEVELS),
                    "admissible_pairs": pairs,
                    "horizon": dep.horizon,
                    "successors": {
                        a: {"always": sorted(r.always, key=dep.action_id.__getitem__),
                            "conditional": sorted(r.conditional, key=dep.action_id.__getitem__),
                            "plans": {b: sorted(ps) for b, ps in r.plans.items()}}
                        for a, r in table.items()
                    },
                },
                indent=2,
            )
        )
        return 0
    print(f"plans: {', '.join(dep.plan_names)}")
    print(f"learnable actions A ({dep.n_actions}): " + ", ".join(f"{i}={a}" for i, a in enumerate(dep.actions)))
    print(
        f"state space: {len(dep.plan_names)} plans x 2^{dep.n_flags} flags x {dep.n_actions} previous actions"
        f" x {len(LEVELS)} levels x {len(dep.terminals)} terminal values = {dep.n_states} states"
    )
    per = len(LEVELS) * 2**dep.n_condition_flags
    conds = f" x 2^{dep.n_condition_flags} condition values" if dep.n_condition_flags else ""
    print(f"reachable decision states: {len(reachable) * per} ({len(reachable)} x {len(LEVELS)} levels{conds})")
    if dep.n_condition_flags:
        print(f"condition features: {', '.join(dict.fromkeys(c for cs in dep.conditions.values() for c in cs))}")
    if not dep.level_in_state:
        print("the engagement level is recorded and rewarded, but not part of the learner's state (learning: level: false)")
    paid = "every step" if dep.paid == frozenset(dep.actions) else ", ".join(a for a in dep.actions if a in dep.paid)
    print(f"rewarded steps: {paid}")
    print(f"admissible state-action pairs: {pairs}")
    print(f"horizon H: {dep.horizon}")
    print()
    print("admissible successors (* only while not yet done, + not in every plan):")
    width = max(len(a) for a in dep.actions)
    all_plans = set(dep.plan_names)
    for a in dep.actions:
        row = table.get(a)
        if row is None:
            print(f"  {dep.action_id[a]:>2} {a:<{width}}  (never executed)")
            continue
        cells = []
        for b in sorted(row.all, key=dep.action_id.__getitem__):
            mark = ("*" if b in row.conditional else "") + ("+" if row.plans.get(b, set()) != all_plans else "")
            cells.append(f"{dep.action_id[b]}{mark}")
        print(f"  {dep.action_id[a]:>2} {a:<{width}}  {', '.join(cells)}")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from pnpy.learning.store import EpisodeStore

    with EpisodeStore(args.store, read_only=True) as store:
        for path in store.export_csv(args.out):
            print(f"wrote {path}")
    return 0


def cmd_migrate(args: argparse.Namespace) -> int:
    from pnpy.learning.mdp import load_deployment
    from pnpy.learning.migration import migration_summary
    from pnpy.learning.store import EpisodeStore

    dep = load_deployment(args.plans)
    with EpisodeStore(args.store, read_only=True) as store:
        summary = migration_summary(dep, store)
    if args.json:
        print(json.dumps(summary, indent=1, sort_keys=True))
        return 0
    rep = summary["steps"]
    print(f"{args.store}: {rep['total']:,} steps")
    print(f"  kept     {rep['kept']:,} (flags moved by meaning: {rep['remapped']:,})")
    dropped = ", ".join(f"{why}: {n:,}" for why, n in sorted(rep["dropped"].items(), key=lambda kv: -kv[1]))
    print(f"  dropped  {sum(rep['dropped'].values()):,}" + (f" ({dropped})" if dropped else ""))
    pairs = summary["pairs"]
    print(f"  pairs    {pairs['known']:,} of {pairs['admissible']:,} admissible (state, action) pairs have data")
    for plan, features in summary["new_features"].items():
        if features:
            print(f"  {plan}: new since the store was written: {', '.join(features)}")
    for plan, options in summary["never_tried"].items():
        if options:
            print(f"  {plan}: never tried, start unexplored: {', '.join(options)}")
    return 0
