"""Warnings that need the built net: a choice point whose `once` options can all be used up
before the token gets there (and that has no `otherwise:`) would wait forever.

The check explores the reachable markings (guards ignored, so it may warn about a history
no condition sequence produces) only for choices made of `once` options alone.
"""

from __future__ import annotations

from pnpy.core.diagnostics import Diagnostic
from pnpy.core.plan import Plan
from pnpy.petri.reachability import Reachability, explore

MAX_MARKINGS = 50_000


def choice_runout_warnings(plan: Plan) -> list[Diagnostic]:
    """One warning per choice point that some reachable marking leaves with no option."""
    risky = [
        cp
        for cp in plan.choice_points
        if not cp.meta.otherwise and set(cp.meta.once_places) == set(cp.options)
    ]
    if not risky:
        return []
    net = plan.net
    reach = explore(net, max_markings=MAX_MARKINGS)
    out: list[Diagnostic] = []
    for cp in risky:
        where = cp.location or plan.places[0].location
        assert cp.meta.place is not None  # the YAML compiler's choice points name their place
        place = net.place(cp.meta.place)
        options = [t for ts in cp.options.values() for t in ts]
        stuck = any(_runs_out(reach, i, place, options) for i in range(len(reach)))
        if stuck:
            out.append(
                Diagnostic(
                    "warning",
                    f"choice point {cp.name!r}: the plan can get here with every `once` option used"
                    " up and then waits forever; add `otherwise:`",
                    where,
                )
            )
        elif not reach.complete:
            out.append(
                Diagnostic(
                    "warning",
                    f"choice point {cp.name!r} has only `once` options and no `otherwise:`; too many"
                    " markings to check that it never runs out",
                    where,
                )
            )
    return out


def _runs_out(reach: Reachability, i: int, place: int, options: list[int]) -> bool:
    """Marking `i` has the choice's token and enables none of its options."""
    counts = dict(reach.sparse(i))
    if not counts.get(place):
        return False
    net = reach.net
    return not any(
        all(counts.get(p, 0) >= w for p, w in net.inputs(t))
        and all(counts.get(p, 0) < w for p, w in net.inhibitors(t))
        for t in options
    )
