"""Plan-level analysis: reachability read in plan terms, choice points, and PNP traps.

The Petri-net reachability graph ignores guards (any token-enabled transition may fire), so
what it calls unreachable is unreachable for every condition history; that is what
`validate` warns about and `analyze` summarises.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field

from pnpy.core.diagnostics import Diagnostic, Location
from pnpy.core.guards import Guard
from pnpy.core.plan import Plan
from pnpy.petri.reachability import Reachability, explore

_TRAP_NAME = re.compile(r"^(goal|fail)\w+|^\w+(goal|fail)$", re.IGNORECASE)


@dataclass(frozen=True)
class ChoicePoint:
    """Transitions that can be enabled together on shared tokens with guards that do not
    exclude each other: the executor's choice policy decides between them."""

    places: tuple[int, ...]
    candidates: tuple[int, ...]
    markings: int


@dataclass
class PlanAnalysis:
    plan: Plan
    reach: Reachability
    unreached_places: list[int] = field(default_factory=list)
    dead_transitions: list[int] = field(default_factory=list)
    choice_points: list[ChoicePoint] = field(default_factory=list)
    goal_reachable: bool = False
    fail_reachable: bool = False
    deadlocks: list[int] = field(default_factory=list)
    """Dead markings (no transition enabled) that are neither goal nor fail: the plan is stuck."""
    terminals: list[int] = field(default_factory=list)
    """Dead markings where a goal or fail place is marked: the plan has ended there."""


def analyse(plan: Plan, max_markings: int = 100_000) -> PlanAnalysis:
    """Explore the plan's net and read the result in plan terms."""
    reach = explore(plan.net, max_markings=max_markings)
    result = PlanAnalysis(plan, reach)
    result.unreached_places = [i for i, bound in enumerate(reach.bounds) if not bound]
    result.dead_transitions = sorted(reach.dead_transitions)
    n = len(reach)
    result.goal_reachable = any(_holds(reach, i, plan.goal_places) for i in range(n))
    result.fail_reachable = any(_holds(reach, i, plan.fail_places) for i in range(n))
    result.choice_points = find_choice_points(plan, reach)
    ends = plan.goal_places + plan.fail_places
    for i in reach.deadlocks:
        (result.terminals if _holds(reach, i, ends) else result.deadlocks).append(i)
    return result


def _holds(reach: Reachability, i: int, targets: list[tuple[int, int]]) -> bool:
    """Whether marking `i` holds at least its count in one of the (place, count) targets."""
    if not targets:
        return False
    counts = dict(reach.sparse(i))
    return any(counts.get(p, 0) >= n for p, n in targets)


def find_choice_points(plan: Plan, reach: Reachability) -> list[ChoicePoint]:
    """Groups of co-enabled transitions sharing an input place, not separated by guards."""
    net = plan.net
    inputs = [frozenset(p for p, _ in net.inputs(t)) for t in range(net.n_transitions)]
    found: dict[tuple[int, ...], tuple[set[int], int]] = {}
    exclusive_cache: dict[tuple[int, int], bool] = {}
    for i in range(reach.n_expanded):
        enabled = reach.enabled(i)
        if len(enabled) < 2:
            continue
        for a, b in itertools.combinations(enabled, 2):
            shared = inputs[a] & inputs[b]
            if not shared:
                continue
            key = (a, b)
            if key not in exclusive_cache:
                exclusive_cache[key] = guards_exclusive(plan.transitions[a].guard, plan.transitions[b].guard)
            if exclusive_cache[key]:
                continue
            places = tuple(sorted(shared))
            cands, count = found.get(places, (set(), 0))
            cands.update((a, b))
            found[places] = (cands, count + 1)
    return [ChoicePoint(places, tuple(sorted(c)), n) for places, (c, n) in sorted(found.items())]


def guards_exclusive(a: Guard, b: Guard, max_atoms: int = 12) -> bool:
    """True when no assignment of the atoms makes both guards hold (checked exhaustively
    up to `max_atoms` atoms; beyond that, guards are assumed not to exclude each other)."""
    atoms = sorted(a.atoms() | b.atoms())
    if len(atoms) > max_atoms:
        return False
    for values in itertools.product((False, True), repeat=len(atoms)):
        env = dict(zip(atoms, values))
        if a.evaluate(env.get) and b.evaluate(env.get):
            return False
    return True


def trap_warnings(plan: Plan, vocabulary: set[str] | None = None) -> list[Diagnostic]:
    """Warnings that need no reachability: PNP naming traps, several goal/fail places,
    guards over atoms no one sets."""
    out: list[Diagnostic] = []
    for place in plan.places:
        for token in place.label.names:
            if _TRAP_NAME.match(token):
                out.append(
                    Diagnostic(
                        "warning",
                        f"place {token!r} looks like a goal or fail place but is a plain place"
                        " (only whole `goal`, `goal(n)`, `fail`, `fail(n)` tokens count)",
                        place.location,
                    )
                )
    for kind, targets in (("goal", plan.goal_places), ("fail", plan.fail_places)):
        outcomes = [plan.places[p].outcome for p, _ in targets]
        named_apart = len(set(outcomes)) == len(outcomes) and kind not in outcomes
        if len(targets) > 1 and not named_apart:
            first = plan.places[targets[1][0]]
            out.append(
                Diagnostic(
                    "warning",
                    f"{len(targets)} {kind} places: pnpy ends the plan when any of them is marked,"
                    f" upstream PNP only when all are (see docs/semantics.md §3)",
                    first.location,
                )
            )
    if vocabulary is not None:
        from pnpy.core.builtin_conditions import parse_builtin

        for tr in plan.transitions:
            unknown = sorted(
                a
                for a in tr.guard.atoms()
                if a not in tr.internal and a not in vocabulary and parse_builtin(a) is None
            )
            if unknown:
                out.append(
                    Diagnostic(
                        "warning",
                        f"guard [{tr.guard_text}] reads {', '.join(unknown)}, which no condition source declares",
                        tr.location,
                    )
                )
    return out


def is_action_exit(plan: Plan, cp: ChoicePoint) -> bool:
    """Whether a conflict is only the ways a running action stops: its shared places are
    action places and every candidate ends, interrupts or fails an action it consumes (an
    action's end against `[c] X.interrupt`). The executor settles these; no user chooses."""
    if not all(plan.places[p].action for p in cp.places):
        return False
    net = plan.net
    for t in cp.candidates:
        inputs = {p for p, _ in net.inputs(t)}
        stops = any(c.kind in ("end", "interrupt", "fail") and inputs.intersection(c.places) for c in plan.transitions[t].calls)
        if not stops:
            return False
    return True


def is_declared(plan: Plan, cp: ChoicePoint) -> bool:
    """Whether a conflict is among the options of one choice point the plan declares."""
    return any(set(cp.candidates) <= {t for ts in spec.options.values() for t in ts} for spec in plan.choice_points)


def reachability_warnings(analysis: PlanAnalysis, verbose: bool = False) -> list[Diagnostic]:
    """Unreached places, dead transitions, unreachable goal, undecided conflicts (only those a
    user did not choose: not an action's own end against its interrupts, not a declared choice
    point, unless `verbose`)."""
    plan = analysis.plan
    out: list[Diagnostic] = []
    reach = analysis.reach
    if not reach.complete:
        out.append(Diagnostic("warning", reach.message, plan.places[0].location if plan.places else _loc(plan)))
        return out
    for i in analysis.unreached_places:
        p = plan.places[i]
        out.append(Diagnostic("warning", f"place {describe_place(plan, i)} is never marked", p.location))
    for t in analysis.dead_transitions:
        tr = plan.transitions[t]
        out.append(Diagnostic("warning", f"transition {describe_transition(plan, t)} can never fire", tr.location))
    for i in analysis.deadlocks[:3]:
        location = plan.places[0].location if plan.places else _loc(plan)
        out.append(
            Diagnostic(
                "warning",
                f"the plan can get stuck in {describe_marking(plan, reach.markings[i])}:"
                " no transition has the tokens to fire and neither goal nor fail is marked",
                location,
            )
        )
    if plan.goal_places and not analysis.goal_reachable:
        goal = plan.places[plan.goal_places[0][0]]
        out.append(Diagnostic("warning", "no reachable marking reaches the goal", goal.location))
    declared = {t: cp.name for cp in plan.choice_points for ts in cp.options.values() for t in ts}
    for cp in analysis.choice_points:
        if not verbose and (is_action_exit(plan, cp) or is_declared(plan, cp)):
            continue
        first = plan.transitions[cp.candidates[0]]
        names = ", ".join(describe_transition(plan, t) for t in cp.candidates)
        where = ", ".join(describe_place(plan, p) for p in cp.places)
        if cp.candidates[0] in declared:
            where = f"{where} (choice point {declared[cp.candidates[0]]!r})"
        out.append(
            Diagnostic(
                "note",
                f"choice point at {where}: no guard decides between {names};"
                " the choice policy picks (document order by default)",
                first.location,
            )
        )
    return out


def _loc(plan: Plan) -> Location:
    return Location(plan.source)


def describe_place(plan: Plan, index: int) -> str:
    p = plan.places[index]
    return f"{p.id} ({p.name})" if p.name and p.name != p.id else p.id


def describe_transition(plan: Plan, index: int) -> str:
    t = plan.transitions[index]
    return f"{t.id} [{t.name.strip()}]" if t.name.strip() else t.id


def describe_marking(plan: Plan, marking: tuple[int, ...]) -> str:
    parts = []
    for i, v in enumerate(marking):
        if v:
            label = plan.places[i].name.strip() or plan.places[i].id
            parts.append(label if v == 1 else f"{label}×{v}")
    return "{" + ", ".join(parts) + "}"
