"""`pnpy museum best-fixed`: the best fixed policy per tour in the stand-in, against static."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from pnpy.cli.common import UsageError
from pnpy.museum.visitor import DEFAULT_MODEL

if TYPE_CHECKING:  # imported where used, so that the command line loads only what it runs
    from pnpy.museum.reference import PolicyStats, Reference


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add `pnpy museum best-fixed` to the command line."""
    museum = sub.add_parser("museum", help="museum study helpers: best-fixed")
    verbs = museum.add_subparsers(dest="museum_command", metavar="COMMAND")
    museum.set_defaults(func=lambda args: _usage(museum))
    p = verbs.add_parser("best-fixed", help="search the best fixed policy per tour (a reference for learners)")
    p.add_argument("--visitor-model", default=DEFAULT_MODEL, metavar="MODULE:CLASS")
    p.add_argument("--exhibits", metavar="MAP", help="exhibit map (default plans/museum/exhibits.data.yaml)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--confirm-tours", type=int, default=3000, metavar="N",
                   help="fresh visitors per finalist and tour in the confirmation (default 3000)")
    p.add_argument("--first-tours", type=int, default=30, metavar="N",
                   help="visitors per candidate in the first round (default 30)")
    p.add_argument("--json", metavar="OUT", help="also write the reference as JSON")
    p.add_argument("--no-cache", action="store_true", help="search again, neither read nor write the cache")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_best_fixed)


def _usage(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 2


def cmd_best_fixed(args: argparse.Namespace) -> int:
    from pnpy.core.diagnostics import PlanError
    from pnpy.museum.reference import reference_for
    from pnpy.museum.visitor import VisitorModelError

    if args.confirm_tours < 2:
        raise UsageError("--confirm-tours must be at least 2")
    if args.first_tours < 1:
        raise UsageError("--first-tours must be at least 1")
    try:
        ref = reference_for(
            args.visitor_model,
            args.exhibits,
            use_cache=not args.no_cache,
            progress=not args.quiet,
            seed=args.seed,
            confirm_tours=args.confirm_tours,
            first_tours=args.first_tours,
        )
    except (VisitorModelError, PlanError) as exc:
        print(f"pnpy museum best-fixed: {exc}", file=sys.stderr)
        return 1
    print(format_reference(ref))
    if args.json:
        Path(args.json).write_text(ref.to_json(), encoding="utf-8")
        print(f"wrote {args.json}")
    return 0


def _ci(value: float, ci: tuple[float, float], pct: bool = False) -> str:
    if pct:
        return f"{100 * value:5.1f}% [{100 * ci[0]:4.1f}, {100 * ci[1]:4.1f}]"
    return f"{value:5.2f} [{ci[0]:.2f}, {ci[1]:.2f}]"


def _change(a: float, b: float) -> str:
    return "-" if not b else f"{100 * (a - b) / b:+.1f}%"


def format_reference(ref: Reference) -> str:
    """The reference as a table: per tour and pooled, the winner, static, and the change."""
    head = f"{'tour':<10}{'':<8}{'policy (order / more)':<30}{'exhibits [95% CI]':<20}{'completed [95% CI]':<22}"
    head += f"{'ended [95% CI]':<22}engagement"
    lines = [
        f"best fixed policy per tour: model {ref.model}, map {ref.exhibits}",
        f"confirmation: {ref.settings.confirm_tours} fresh visitors per policy and tour (seed {ref.settings.seed})",
        "",
        head,
    ]

    def rows(name: str, label: str, best: PolicyStats, static: PolicyStats, static_label: str) -> None:
        for tag, pol, st in (("best", label, best), ("static", static_label, static)):
            lines.append(
                f"{name if tag == 'best' else '':<10}{tag:<8}{pol:<30}{_ci(st.exhibits_mean, st.exhibits_ci):<20}"
                f"{_ci(st.completion_rate, st.completion_ci, True):<22}{_ci(st.ended_rate, st.ended_ci, True):<22}"
                f"{st.engagement_mean:.3f}"
            )
        lines.append(
            f"{'':<10}{'change':<8}{'':<30}{_change(best.exhibits_mean, static.exhibits_mean):<20}"
            f"{_change(best.completion_rate, static.completion_rate):<22}{_change(best.ended_rate, static.ended_rate):<22}"
            f"{_change(best.engagement_mean, static.engagement_mean)}"
        )

    for name, t in ref.tours.items():
        static = "-".join(str(k) for k in sorted(t.best.order)) + " / asked"
        rows(name, t.best.label(), t.stats, t.static, static)
    rows("pooled", "per-tour best", ref.pooled, ref.static, "static")
    counts = " + ".join(str(t.candidates) for t in ref.tours.values())
    rounds = "; ".join(f"{n} x {k}" for n, k in next(iter(ref.tours.values())).rounds) if ref.tours else ""
    lines += ["", f"searched {counts} candidates (first tour's rounds, candidates x visitors: {rounds}) in {ref.seconds:.1f} s"]
    lines[-1] += f" ({ref.cpu_seconds:.0f} s of CPU)" if ref.cpu_seconds else ""
    if ref.key:
        lines.append(f"cache key {ref.key}")
    return "\n".join(lines)
