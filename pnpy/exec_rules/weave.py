"""Weaving: execution rules become net structure in a `PlanBuilder`, before `build()`.

For each action place a rule matches (document order; the rules in their order), weaving adds

    during   X.exec --X.interrupt [COND]--> I -> recovery actions -> ENDING
    failure  X.exec --X.fail--------------> I -> ...             (default guard X.failed)
    before   before places --[G and COND]--> I -> ...; X's start gets [G and not COND]
    after    X.exec --X.end [F and COND]--> I -> ...; X's end gets [F and not COND]

(G: the start transition's guard, F: the end's guard, `X.finished` by default; for `require:`
and `ensure:` rules COND is the negated condition.) A timed action's timer place is consumed
together with the action (PNPgen's joint interrupt). Endings: skip_action, restart_action,
restart_plan, goal and GOTO end the recovery with an unlabelled transition into their place(s);
fail_plan and goal put the recovery's last output straight into the (shared) fail or goal
place, as PNPgen does, so woven and generated nets take the same number of steps.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

from pnpy.core.diagnostics import Location, PlanError
from pnpy.core.guards import TRUE, Guard, GuardSyntaxError, all_of, parse_guard
from pnpy.core.labels import parse_place_label, split_label
from pnpy.core.plan import Plan, PlanBuilder
from pnpy.exec_rules.model import Rule
from pnpy.exec_rules.netparts import BuilderSink, add_action, add_timed_action
from pnpy.exec_rules.sites import NetView, Site, find_site, find_sites

MAX_RULE_DEPTH = 8
"""How deep recovery actions marked `*` (rules apply to them too) may nest."""

_WOVEN: weakref.WeakKeyDictionary[PlanBuilder, set[str]] = weakref.WeakKeyDictionary()
"""Per builder, the places weaving made that rules must not guard (recovery actions)."""


def weave(builder: PlanBuilder, rules: list[Rule]) -> None:
    """Apply `rules` to every action place of `builder` they match (see the module doc)."""
    if not rules:
        return
    woven = _WOVEN.setdefault(builder, set())
    view = NetView.of(builder)
    sites = {view.place_id(s.place): s for s in find_sites(view, woven)}
    queue: list[tuple[str, int]] = [(pid, 0) for pid in sites]
    used: set[int] = set()
    while queue:
        pid, depth = queue.pop(0)
        site = sites.get(pid)
        if site is None:
            view = NetView.of(builder)
            site = find_site(view, view.builder.net.place(pid))
            if site is None:
                continue
        for i, rule in enumerate(rules):
            if not rule.action.matches(site.action):
                continue
            used.add(i)
            for ruled in weave_rule(builder, site, rule):
                if depth + 1 > MAX_RULE_DEPTH:
                    raise PlanError(
                        f"recovery actions marked '*' nest more than {MAX_RULE_DEPTH} deep "
                        f"(does rule '{rule.describe()}' recover with an action it guards?)",
                        rule.location,
                    )
                queue.append((ruled, depth + 1))
    for i, rule in enumerate(rules):
        if i not in used:
            builder.warn(f"rule '{rule.describe()}' matches no action of plan {builder.name!r}", rule.location)


def weave_at(builder: PlanBuilder, rule: Rule, place_id: str) -> None:
    """Apply one rule to one action place (inline rules of text plans), whatever its name."""
    _WOVEN.setdefault(builder, set())
    view = NetView.of(builder)
    site = find_site(view, builder.net.place(place_id))
    if site is None:
        raise PlanError(f"rule '{rule.describe()}': place {place_id!r} is the timer of a timed action", rule.location)
    weave_rule(builder, site, rule)


def apply_rules(plan: Plan, rules: list[Rule]) -> Plan:
    """A built plan with rules woven in (rebuilt from its nodes; sub-plans kept)."""
    builder = PlanBuilder(plan.name, plan.source, strict_calls=False, any_names=bool(plan.meta.get("any_names")))
    for p in plan.places:
        builder.add_place(p.id, p.label.text, plan.net.initial[p.index], p.location, p.outcome, p.position, p.params)
    for t in plan.transitions:
        builder.add_transition(t.id, t.label.text, t.location, t.position)
    net = plan.net
    for arc in net.arcs:
        place, trans = net.place_ids[arc.place], net.transition_ids[arc.transition]
        src, dst = (trans, place) if arc.output else (place, trans)
        builder.add_arc(src, dst, arc.weight, Location(plan.source), arc.inhibitor)
    builder.warnings.extend(plan.warnings)
    builder.comments.extend(plan.comments)
    builder.choice_points.extend(plan.choice_points)
    builder.meta.update(plan.meta)
    weave(builder, rules)
    woven = builder.build()
    woven.subplans.update(plan.subplans)
    return woven


# -- one rule at one site -------------------------------------------------------------------


@dataclass(frozen=True)
class _Target:
    """Where a recovery ends."""

    places: dict[str, int]
    """Place id -> weight the recovery ends in."""
    direct: bool
    """fail/goal: the last step outputs straight into the place (no extra transition)."""


def weave_rule(builder: PlanBuilder, site: Site, rule: Rule) -> list[str]:
    """Weave one rule at one site; returns the exec places of recovery actions marked `*`."""
    view = NetView.of(builder)
    target = _resolve_ending(builder, view, site, rule)
    sink = BuilderSink(builder)
    loc = rule.location
    direct_only = target.direct and not rule.recovery
    entry = None if direct_only else sink.place(None, loc, prefix="I")
    ruled: list[str] = []
    current = entry
    for i, action in enumerate(rule.recovery):
        last = i == len(rule.recovery) - 1
        out = next(iter(target.places)) if (last and target.direct) else None
        assert current is not None
        if action.timeout is not None:
            parts = add_timed_action(sink, action.name, action.timeout, current, loc, out)
        else:
            parts = add_action(sink, action.name, current, loc, out)
        if action.ruled:
            ruled.append(parts.exec_place)
        current = parts.end_place
    first = next(iter(target.places)) if direct_only else entry
    assert first is not None
    for label, inputs in _triggers(builder, view, site, rule):
        t = sink.transition(label, loc)
        for p, w in inputs.items():
            sink.arc(view.place_id(p), t, loc, w)
        sink.arc(t, first, loc)
    if not target.direct:
        assert current is not None
        t = sink.transition("", loc)
        sink.arc(current, t, loc)
        for pid, w in target.places.items():
            sink.arc(t, pid, loc, w)
    woven = _WOVEN.setdefault(builder, set())
    woven.update(p for p in sink.made_places if p not in ruled)
    return ruled


def _triggers(builder: PlanBuilder, view: NetView, site: Site, rule: Rule) -> list[tuple[str, dict[int, int]]]:
    """The transitions that enter the recovery (label, input places), relabelling the guarded
    start or end transitions of before/after rules."""
    x = site.action
    joint = {site.place: 1, **{w: 1 for w in site.companions}}
    if rule.kind == "during":
        return [(f"{x}.interrupt [{rule.trigger}]", joint)]
    if rule.kind == "failure":
        if rule.condition == TRUE:
            return [(f"{x}.fail", joint)]
        failed = parse_guard(f"{x}.failed", builder.any_names)
        return [(f"{x}.fail [{all_of([failed, rule.trigger])}]", joint)]
    if rule.kind == "before":
        if not site.starts:
            raise _problem(rule, site, "nothing starts it")
        out = []
        for t in site.starts:
            inputs = view.pre[t]
            busy = [p for p in inputs if view.action(p)]
            if busy:
                raise _problem(rule, site, f"its start transition also takes the token of {view.action(busy[0])}.exec")
            guard = _guard_of(builder, view, t)
            _set_guard(builder, t, all_of([guard, rule.passes]))
            out.append((f"[{all_of([guard, rule.trigger])}]", dict(inputs)))
        return out
    if not site.ends:
        raise _problem(rule, site, "nothing ends it")
    out = []
    stops = " ".join(f"{view.action(w)}.interrupt" for w in site.companions)
    for t in site.ends:
        others = [c for c in view.transitions[t].calls if not (c.kind == "end" and c.action in (x, None))]
        if others:
            raise _problem(rule, site, f"its end transition also calls {others[0]}")
        guard = _guard_of(builder, view, t)
        _set_guard(builder, t, all_of([guard, rule.passes]))
        inputs = {**view.pre[t], **{w: 1 for w in site.companions}}
        label = f"{x}.end {stops} [{all_of([guard, rule.trigger])}]".replace("  ", " ")
        out.append((label, inputs))
    return out


def _problem(rule: Rule, site: Site, why: str) -> PlanError:
    return PlanError(f"rule '{rule.describe()}' cannot guard {site.action}: {why}", rule.location)


def _guard_of(builder: PlanBuilder, view: NetView, t: int) -> Guard:
    """A transition's guard as PlanBuilder.build() will see it (explicit or the default)."""
    tid, text, loc, _ = builder._transitions[t]
    label = view.transitions[t]
    guard_text = label.guard
    if guard_text is None:
        for call in label.calls:
            if call.kind in ("end", "fail"):
                action = call.action
                if action is None:
                    action = next((view.action(p) for p in view.pre[t] if view.action(p)), None)
                if action is not None:
                    guard_text = f"{action}.{'finished' if call.kind == 'end' else 'failed'}"
                    break
    try:
        return parse_guard(guard_text or "", builder.any_names)
    except GuardSyntaxError as exc:
        raise PlanError(f"guard [{guard_text}] of {tid!r} does not parse: {exc}", loc) from None


def _set_guard(builder: PlanBuilder, t: int, guard: Guard) -> None:
    """Replace transition t's guard in its label (the calls and names are kept)."""
    kept = [tok for tok in split_label(builder.transition_label(t)) if not tok.startswith("[")]
    builder.set_transition_label(t, " ".join([*kept, f"[{guard}]"]))


# -- endings --------------------------------------------------------------------------------


def _resolve_ending(builder: PlanBuilder, view: NetView, site: Site, rule: Rule) -> _Target:
    """The place(s) the rule's ending leads to at this site."""
    ending = rule.ending
    if ending.kind == "skip_action":
        return _Target(_ids(view, _need(site.after, rule, site, "skip_action", "what follows it")), False)
    if ending.kind == "restart_action":
        before = _need(site.before, rule, site, "restart_action", "where it starts from")
        busy = [p for p in before if view.action(p)]
        if busy:
            raise _problem(rule, site, f"restart_action: its start also takes the token of {view.action(busy[0])}.exec")
        return _Target(_ids(view, before), False)
    if ending.kind == "restart_plan":
        initial = {pid: m for pid, m in zip(builder.net.place_ids, builder.net.initial) if m > 0}
        if not initial:
            raise PlanError(f"rule '{rule.describe()}': restart_plan, but no place is marked initially", rule.location)
        return _Target(initial, False)
    if ending.kind in ("fail_plan", "goal"):
        return _Target({_outcome_place(builder, ending.kind == "goal", ending.arg, rule.location): 1}, True)
    return _Target({_label_place(builder, view, ending.arg or "", rule): 1}, False)


def _need(places: dict[int, int] | None, rule: Rule, site: Site, ending: str, what: str) -> dict[int, int]:
    if places is None:
        raise _problem(rule, site, f"{ending} needs one place for {what}, and {site.action} has several or none")
    return places


def _ids(view: NetView, places: dict[int, int]) -> dict[str, int]:
    return {view.place_id(p): w for p, w in places.items()}


def _outcome_place(builder: PlanBuilder, goal: bool, outcome: str | None, loc: Location) -> str:
    """The shared goal/fail place of an outcome; made when the plan has none."""
    word = "goal" if goal else "fail"
    wanted = outcome or word
    candidates = []
    for pid, text, _, explicit, _ in builder._places:
        label = parse_place_label(text)
        if not (label.goal if goal else label.fail):
            continue
        name = explicit or (label.names[0] if label.names else word)
        if name == wanted:
            return pid
        candidates.append(pid)
    if goal and outcome is None and len(candidates) == 1:
        return candidates[0]
    sink = BuilderSink(builder, "o")
    pid = sink.place(word if outcome is None else f"{outcome} {word}", loc)
    _WOVEN.setdefault(builder, set()).add(pid)
    return pid


def _label_place(builder: PlanBuilder, view: NetView, label: str, rule: Rule) -> str:
    """The place of `GOTO_<label>`: a plain place named `LABEL_<label>`, else `<label>`."""
    for name in (f"LABEL_{label}", label):
        found = [
            view.place_id(p)
            for p in range(len(view.places))
            if view.is_plain(p) and name in view.places[p].names
        ]
        if len(found) > 1:
            raise PlanError(f"rule '{rule.describe()}': GOTO_{label}: {len(found)} places are labelled {name}", rule.location)
        if found:
            return found[0]
    raise PlanError(
        f"rule '{rule.describe()}': GOTO_{label}: no place is labelled LABEL_{label} or {label}", rule.location
    )
