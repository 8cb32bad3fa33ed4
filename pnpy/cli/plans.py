"""`pnpy validate`, `analyze`, `render`, `convert` and `dry-run`: the commands over plan files.

Every plan problem is printed as one `file:line:col: message` line with a non-zero exit
(1 for a bad plan, 2 for bad usage); a traceback is shown only with PNPY_DEBUG=1.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pnpy.cli.common import EXIT_ERROR, EXIT_OK, UsageError, key_values, non_negative_int
from pnpy.core.diagnostics import Diagnostic, Location, PlanError, display_path

if TYPE_CHECKING:  # imported where used, so that a command loads only what it runs
    from pnpy.core.plan import Plan
    from pnpy.tools.analysis import PlanAnalysis
    from pnpy.tools.dryrun import DryRunRecord

# -- validate -----------------------------------------------------------------------------


def plan_files(paths: Sequence[str]) -> list[Path]:
    """Plan files named on the command line, directories expanded file by file."""
    from pnpy.formats.files import PLAN_EXTENSIONS

    files: list[Path] = []
    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            found = sorted(f for f in p.rglob("*") if f.is_file() and f.suffix.lower() in PLAN_EXTENSIONS)
            skip = (".bindings.yaml", ".rules.yaml", ".rules.yml", ".data.yaml", ".data.yml")
            found = [f for f in found if not f.name.endswith(skip) and f.parent.name != "fixtures"]
            files.extend(found)
        else:
            files.append(p)
    return files


def plan_specs(path: Path) -> list[str]:
    """What to validate in one file: the file, or each instance of a YAML template."""
    if path.suffix.lower() in (".yaml", ".yml") and "#" not in str(path):
        try:
            from pnpy.formats.files import read_plan_bytes
            from pnpy.formats.yamlplan import yaml_plan_instances

            names = yaml_plan_instances(read_plan_bytes(path), display_path(path))
        except PlanError:
            names = []
        if names:
            return [f"{path}#{n}" for n in names]
    return [str(path)]


def validate_file(
    path: Path | str, vocabulary: set[str] | None, max_markings: int, verbose: bool = False
) -> list[Diagnostic]:
    """All diagnostics of one plan (load errors included); `verbose` adds the notes on every
    conflict, action exits and declared choice points included."""
    from pnpy.formats.loader import load_plan
    from pnpy.tools.analysis import analyse, reachability_warnings, trap_warnings

    try:
        plan = load_plan(path)
    except PlanError as exc:
        return [exc.diagnostic]
    if vocabulary is None and plan.meta.conditions:
        vocabulary = set(plan.meta.conditions)
    found = list(plan.warnings)
    for sub in plan.subplans.values():
        found.extend(sub.warnings)
    found.extend(trap_warnings(plan, vocabulary))
    found.extend(reachability_warnings(analyse(plan, max_markings), verbose))
    found.extend(learning_errors(plan))
    return list(dict.fromkeys(found))  # woven rules can repeat one finding at one place


def learning_errors(plan: Any) -> list[Diagnostic]:
    """A plan with choice points must make a learning set-up (what `--policy ucbvi`, `--store`
    and the ROS node build): if it cannot, that is a located error now, not a crash at run time."""
    if not plan.choice_points:
        return []
    from pnpy.learning.mdp import Deployment

    try:
        Deployment([plan])
    except ValueError as exc:
        cp = plan.choice_points[0]
        where = cp.location or Location(plan.source)
        return [Diagnostic("error", f"the learning layer cannot use this plan's choice points: {exc}", where)]
    return []


def cmd_validate(args: argparse.Namespace) -> int:
    vocabulary = None
    if args.conditions:
        vocabulary = {a.strip() for a in args.conditions.split(",") if a.strip()}
    files = plan_files(args.plans)
    if not files:
        raise UsageError("no plan files found in " + ", ".join(args.plans))
    errors = 0
    shown: set[Diagnostic] = set()  # a template's instances can share one finding
    for path in [spec for f in files for spec in plan_specs(f)]:
        diags = validate_file(path, vocabulary, args.max_markings, args.verbose)
        for d in diags:
            if (d.severity == "error" or not args.quiet) and d not in shown:
                shown.add(d)
                print(d)
        bad = sum(1 for d in diags if d.severity == "error")
        errors += bad
        if args.verbose and not bad:
            print(f"{display_path(path)}: ok ({sum(1 for d in diags if d.severity == 'warning')} warnings)")
    return EXIT_ERROR if errors else EXIT_OK


# -- analyze ------------------------------------------------------------------------------


def cmd_analyze(args: argparse.Namespace) -> int:
    from pnpy.formats.loader import load_plan
    from pnpy.tools.analysis import (
        analyse,
        describe_marking,
        describe_place,
        describe_transition,
        is_action_exit,
        is_declared,
    )

    plan = load_plan(args.plan)
    a = analyse(plan, args.max_markings)
    reach = a.reach
    if args.json:
        print(json.dumps(analysis_json(a), indent=2))
        return EXIT_OK
    print(f"plan {plan.name} ({display_path(args.plan)}): {plan.net.n_places} places, {plan.net.n_transitions} transitions")
    state = "complete" if reach.complete else f"INCOMPLETE: {reach.message}"
    print(f"reachable markings: {len(reach.markings)} ({state})")
    bound = max(reach.bounds) if reach.bounds else 0
    print(f"bound: {bound}-bounded" + (" (safe)" if bound <= 1 else ""))
    print(f"goal reachable: {'yes' if a.goal_reachable else 'no'}; fail reachable: {'yes' if a.fail_reachable else 'no'}")
    print(f"final markings (goal or fail reached): {len(a.terminals)}")
    for i in a.terminals[: args.limit]:
        print(f"  {describe_marking(plan, reach.markings[i])}")
    print(f"deadlocks (stuck, neither goal nor fail): {len(a.deadlocks)}")
    for i in a.deadlocks[: args.limit]:
        print(f"  {describe_marking(plan, reach.markings[i])}")
    if a.dead_transitions:
        print("dead transitions: " + ", ".join(describe_transition(plan, t) for t in a.dead_transitions))
    if a.unreached_places:
        print("never marked: " + ", ".join(describe_place(plan, p) for p in a.unreached_places))
    print(f"choice points: {len(a.choice_points)}")
    for cp in a.choice_points:
        where = ", ".join(describe_place(plan, p) for p in cp.places)
        kind = " action exit" if is_action_exit(plan, cp) else " declared" if is_declared(plan, cp) else ""
        print(f"  at {where} (in {cp.markings} markings){kind}:")
        for t in cp.candidates:
            tr = plan.transitions[t]
            guard = f" guard [{tr.guard_text}]" if tr.guard_text else ""
            print(f"    {describe_transition(plan, t)}{guard}")
    return EXIT_OK


def analysis_json(a: PlanAnalysis) -> dict[str, Any]:
    plan, reach = a.plan, a.reach
    return {
        "plan": plan.name,
        "places": plan.net.n_places,
        "transitions": plan.net.n_transitions,
        "markings": len(reach.markings),
        "complete": reach.complete,
        "message": reach.message,
        "bound": max(reach.bounds) if reach.bounds else 0,
        "deadlocks": len(a.deadlocks),
        "final_markings": len(a.terminals),
        "dead_transitions": [plan.transitions[t].id for t in a.dead_transitions],
        "never_marked": [plan.places[p].id for p in a.unreached_places],
        "goal_reachable": a.goal_reachable,
        "fail_reachable": a.fail_reachable,
        "choice_points": [
            {"places": [plan.places[p].id for p in cp.places], "candidates": [plan.transitions[t].id for t in cp.candidates]}
            for cp in a.choice_points
        ],
    }


# -- render / convert ---------------------------------------------------------------------


def cmd_render(args: argparse.Namespace) -> int:
    from pnpy.formats.loader import load_plan
    from pnpy.tools.render import render_plan

    plan = load_plan(args.plan)
    marking = None
    if args.marking:
        marking = list(plan.net.initial) if args.marking == "initial" else parse_marking(plan, args.marking)
    render_plan(plan, args.output, marking=marking)
    print(f"wrote {args.output}")
    return EXIT_OK


def parse_marking(plan: Plan, text: str) -> list[int]:
    """`P1=1,goal=2` (place ids or labels) -> a full marking."""
    marking = [0] * plan.net.n_places
    for item in text.split(","):
        name, _, count = item.partition("=")
        try:
            place = plan.place_named(name.strip())
        except KeyError:
            raise UsageError(f"--marking: no place {name.strip()!r}") from None
        try:
            marking[place.index] = int(count or "1")
        except ValueError:
            raise UsageError(f"--marking: {item!r} is not PLACE=N") from None
    return marking


def cmd_convert(args: argparse.Namespace) -> int:
    from pnpy.formats.loader import load_plan
    from pnpy.formats.pnml import write_pnml

    plan = load_plan(args.plan)
    if not args.output.endswith(".pnml"):
        raise UsageError("convert writes PNML: the output must end with .pnml")
    Path(args.output).write_text(write_pnml(plan), encoding="utf-8")
    for name, sub in plan.subplans.items():
        target = Path(args.output).parent / f"{name}.pnml"
        if not target.exists():
            target.write_text(write_pnml(sub), encoding="utf-8")
    print(f"wrote {args.output}")
    return EXIT_OK


# -- dry-run ------------------------------------------------------------------------------


def cmd_dry_run(args: argparse.Namespace) -> int:
    from pnpy.formats.loader import load_plan
    from pnpy.tools.dryrun import dry_run, parse_window, write_jsonl

    durations = {k: v[-1] for k, v in key_values(args.duration, "--duration", non_negative_int).items()}
    failures = {k: v[-1] for k, v in key_values(args.fail, "--fail", non_negative_int).items()}
    windows = key_values(args.condition, "--condition", parse_window)
    plan = load_plan(args.plan)
    record = dry_run(plan, args.steps, durations, windows, strict=args.strict, failures=failures)
    if args.trace == "jsonl":
        write_jsonl(record, sys.stdout)
    else:
        print_dry_run(plan, record)
    return EXIT_OK


def print_dry_run(plan: Plan, record: DryRunRecord) -> None:
    """A readable account: one line per step that did something, then the result."""
    by_step: dict[int, list[str]] = {}
    for step, kind, action in record.events:
        by_step.setdefault(step, []).append(f"{kind} {action}")
    width = len(str(max(record.last_step, 1)))
    for step in sorted(by_step):
        print(f"step {step:>{width}}: " + ", ".join(by_step[step]))
    if record.result == "running":
        print(f"still running after {record.last_step} steps")
    else:
        extra = f" (outcome {record.outcome})" if record.outcome and record.outcome != record.result else ""
        if record.failure is not None:
            action, reason = record.failure
            extra += f": {action} failed" + (f" ({reason})" if reason else "") + " and nothing handles it"
        print(f"{record.result} at step {record.last_step}{extra}")


# -- parser -------------------------------------------------------------------------------


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """validate, analyze, render, convert and dry-run."""
    p = sub.add_parser("validate", help="check plans; errors and warnings as file:line:col")
    p.add_argument("plans", nargs="+", metavar="PLAN|DIR")
    p.add_argument("--conditions", help="comma-separated condition vocabulary: warn on guards over other atoms")
    p.add_argument("--max-markings", type=int, default=100_000, help="reachability bound (default 100000)")
    p.add_argument("-q", "--quiet", action="store_true", help="print errors only")
    p.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        help="also list the files that are fine, and note every conflict (an action's end against its"
        " interrupts, declared choice points)",
    )
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("analyze", aliases=["analyse"], help="reachability summary and choice points")
    p.add_argument("plan")
    p.add_argument("--max-markings", type=int, default=100_000)
    p.add_argument("--limit", type=int, default=10, help="deadlock markings to list")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=cmd_analyze)

    p = sub.add_parser("render", help="draw a plan as .svg, .png or .dot")
    p.add_argument("plan")
    p.add_argument("-o", "--output", required=True, help="FILE.svg, FILE.png or FILE.dot")
    p.add_argument("--marking", help="'initial' or PLACE=N,... to draw tokens")
    p.set_defaults(func=cmd_render)

    p = sub.add_parser("convert", help="write a plan (YAML, .plan, PNML) as PNP PNML")
    p.add_argument("plan")
    p.add_argument("-o", "--output", required=True)
    p.set_defaults(func=cmd_convert)

    p = sub.add_parser("dry-run", help="run with scripted durations and conditions")
    p.add_argument("plan")
    p.add_argument("--steps", type=int, default=50)
    p.add_argument("--duration", action="append", default=[], metavar="NAME=N", help="steps executable NAME takes (default 2)")
    p.add_argument("--fail", action="append", default=[], metavar="NAME=N", help="executable NAME fails after N steps")
    p.add_argument("--condition", action="append", default=[], metavar="ATOM=FROM-TO", help="atom true in steps FROM..TO")
    p.add_argument("--trace", choices=["jsonl", "text"], default="text", help="jsonl: one JSON object per call")
    p.add_argument(
        "--strict",
        action="store_true",
        help="upstream PNP: goal/fail rule (all goal places exactly marked), an interrupt before the"
        " action's own end, actions left at the end not reported",
    )
    p.set_defaults(func=cmd_dry_run)
