"""Plans change, the episode store stays: stored steps mapped onto the MDP of the plans of today.

A stored state (``plan|bits|previous|level|terminal``) numbers its flags by position, and the
positions depend on the plans that wrote it: remove an exhibit from a tour and every later
exhibit's flag moves. So a session that writes a store also records, per plan, what each flag
position meant (`bit_names`: the feature place, condition or `last:` action behind it) and from
which episode on (`record_layout`). `StepMapping` reads a step with the layout of its episode and
rewrites it for the deployment at hand, by meaning, not by position:

- a flag the new plans still have keeps its value; a new one (a new exhibit) is 0, as it was
  never visited (its options start unexplored: optimistic);
- a flag the new state does not hold (a condition or a place no longer declared a feature) is
  left out: the new learner sees less of the same step;
- a step is dropped when its plan, its action or its previous action is gone, when a place that
  is marked no longer exists in the plan (after a removed exhibit was shown, the tour is not
  one the new plan can be in), or when the new nets do not admit its action in its state.

Stores written before layouts were recorded are read with today's layout where the flag count
agrees (what `Deployment.encode` accepts), and dropped otherwise. docs/learning.md, "When the
plans change".
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

from pnpy.learning.mdp import NO_TERMINAL, Deployment, MdpState

LAYOUTS_SETTING = "mdp_layouts"
"""The store setting holding the recorded layouts: {plan: [[first episode id, [bit names]], ...]}."""

BitNames = tuple[str | None, ...]


def bit_names(deployment: Deployment, plan: str) -> BitNames:
    """What each flag position of `plan`'s states means: ``place:NAME`` (a feature place),
    ``condition:NAME``, ``last:ACTION`` (a `last:` group's member), None for padding."""
    dep = deployment
    p = dep.plans[plan]
    names: list[str | None] = [f"place:{p.places[i].name}" for i in dep.features[plan]]
    names += [None] * (dep.n_place_flags - len(names))
    names += [f"condition:{c}" for c in dep.conditions[plan]]
    names += [None] * (dep.n_place_flags + dep.n_condition_flags - len(names))
    names += [f"last:{a}" for group in dep.last_groups[plan] for a in group]
    names += [None] * (dep.n_flags - len(names))
    return tuple(names)


def recorded_layouts(store: Any) -> dict[str, list[tuple[int, BitNames]]]:
    """The layouts a store holds, per plan, oldest first: (first episode id, bit names)."""
    raw = store.get_setting(LAYOUTS_SETTING, {}) or {}
    out: dict[str, list[tuple[int, BitNames]]] = {}
    if not isinstance(raw, dict):
        return out
    for plan, entries in raw.items():
        if isinstance(entries, list):
            out[str(plan)] = sorted(
                (int(e[0]), tuple(e[1])) for e in entries if isinstance(e, list) and len(e) == 2
            )
    return out


def record_layout(store: Any, deployment: Deployment, plan: str, episode_id: int) -> bool:
    """Note in the store that `plan`'s steps from `episode_id` on use this deployment's layout,
    unless the last recorded layout is the same; returns whether it wrote."""
    names = bit_names(deployment, plan)
    layouts = recorded_layouts(store)
    entries = layouts.get(plan, [])
    if entries and entries[-1][1] == names:
        return False
    raw = {p: [[since, list(n)] for since, n in e] for p, e in layouts.items()}
    raw.setdefault(plan, []).append([int(episode_id), list(names)])
    store.set_setting(LAYOUTS_SETTING, raw)
    return True


@dataclass
class MigrationReport:
    """What a store's steps became on a deployment: kept, and dropped per reason."""

    kept: int = 0
    remapped: int = 0
    """Kept steps whose flags were written with another layout (moved by meaning)."""
    dropped: Counter[str] = field(default_factory=Counter)

    @property
    def total(self) -> int:
        return self.kept + sum(self.dropped.values())

    @property
    def changed(self) -> bool:
        """Whether the plans of today read the store differently from the plans that wrote it."""
        return bool(self.remapped or self.dropped)

    def describe(self) -> str:
        """One line: kept, moved by meaning, dropped per reason."""
        line = f"kept {self.kept:,} of {self.total:,} stored steps"
        if self.remapped:
            line += f" ({self.remapped:,} with their flags moved by meaning)"
        if self.dropped:
            reasons = ", ".join(f"{why} {n:,}" for why, n in self.dropped.most_common())
            line += f"; dropped {sum(self.dropped.values()):,}: {reasons}"
        return line


class StepMapping:
    """Maps stored steps onto a deployment by meaning (see the module docstring)."""

    def __init__(self, deployment: Deployment, layouts: dict[str, list[tuple[int, BitNames]]]) -> None:
        self.deployment = deployment
        self.layouts = layouts
        self.report = MigrationReport()
        self._current = {plan: bit_names(deployment, plan) for plan in deployment.plan_names}
        self._moves: dict[tuple[str, BitNames], tuple[tuple[int, ...], tuple[int, ...]]] = {}

    @classmethod
    def for_store(cls, deployment: Deployment, store: Any) -> StepMapping:
        return cls(deployment, recorded_layouts(store))

    def map(self, episode_id: int, state_key: str, action: str, next_key: str) -> tuple[MdpState, MdpState] | None:
        """The step as states of this deployment, or None (dropped; counted in `report`)."""
        reason, mapped = self._map(episode_id, state_key, action, next_key)
        if mapped is None:
            self.report.dropped[reason] += 1
        else:
            self.report.kept += 1
            if reason == "remapped":
                self.report.remapped += 1
        return mapped

    def _map(
        self, episode_id: int, state_key: str, action: str, next_key: str
    ) -> tuple[str, tuple[MdpState, MdpState] | None]:
        dep = self.deployment
        try:
            state, next_state = MdpState.from_key(state_key), MdpState.from_key(next_key)
        except ValueError:
            return "not a state", None
        if state.plan not in dep.plans:
            return "plan gone", None
        if action not in dep.action_id or state.previous not in dep.action_id or next_state.previous not in dep.action_id:
            return "action gone", None
        if next_state.terminal not in dep.terminals:
            return "outcome gone", None
        current = self._current[state.plan]
        old = self._layout_of(state.plan, episode_id) or current  # none recorded: today's
        if len(state.flags) != len(old) or len(next_state.flags) != len(old):
            return "unknown layout", None
        sources, lost = self._move(state.plan, old)
        flags, next_flags = self._flags(state.flags, sources, lost), self._flags(next_state.flags, sources, lost)
        if flags is None or next_flags is None:
            return "feature gone", None
        state = MdpState(state.plan, flags, state.previous, state.level, state.terminal)
        next_state = MdpState(next_state.plan, next_flags, next_state.previous, next_state.level, next_state.terminal)
        allowed = dep.admissible(state)
        if allowed is None or dep.action_id[action] not in allowed:
            return "not admissible", None
        if next_state.terminal == NO_TERMINAL and dep.admissible(next_state) is None:
            return "not admissible", None
        return ("remapped" if old != current else "same"), (state, next_state)

    def _layout_of(self, plan: str, episode_id: int) -> BitNames | None:
        """The layout recorded for `plan` at `episode_id` (the last one from before it)."""
        found: BitNames | None = None  # before any record: written before layouts were
        for since, names in self.layouts.get(plan, ()):
            if since > episode_id:
                break
            found = names
        return found

    def _move(self, plan: str, old: BitNames) -> tuple[tuple[int, ...], tuple[int, ...]]:
        """Per new position the old one with the same meaning (-1: new), and the old positions
        of places the plan no longer has (a state with one of them marked is dropped; a bit the
        new state merely does not hold, such as a condition, is left out)."""
        key = (plan, old)
        if key not in self._moves:
            where = {name: i for i, name in enumerate(old) if name is not None}
            current = self._current[plan]
            sources = tuple(where.get(name, -1) if name is not None else -1 for name in current)
            places = {f"place:{p.name}" for p in self.deployment.plans[plan].places}
            lost = tuple(i for i, name in enumerate(old) if name is not None and name.startswith("place:") and name not in places)
            self._moves[key] = (sources, lost)
        return self._moves[key]

    @staticmethod
    def _flags(old: tuple[int, ...], sources: tuple[int, ...], lost: tuple[int, ...]) -> tuple[int, ...] | None:
        if any(old[i] for i in lost):
            return None
        return tuple(old[i] if i >= 0 else 0 for i in sources)


def migration_summary(deployment: Deployment, store: Any) -> dict[str, Any]:
    """What warm start on `deployment` would make of `store`'s steps (`pnpy learn migrate`):
    steps kept and dropped per reason, admissible (decision state, action) pairs with data
    (levels and condition values aside), per plan the features the recorded layouts lack (a new
    exhibit's flag) and the actions the nets admit that no kept step took (they start
    unexplored)."""
    dep = deployment
    mapping = StepMapping.for_store(dep, store)
    known: set[tuple[str, tuple[int, ...], str, str]] = set()
    taken: dict[str, set[str]] = {plan: set() for plan in dep.plan_names}
    for step in store.steps():
        mapped = mapping.map(step.episode_id, step.state, step.action, step.next_state)
        if mapped is not None:
            s = mapped[0]
            known.add((s.plan, dep.place_flags(s), s.previous, step.action))
            taken[s.plan].add(step.action)
    decisions = dep.decision_states()
    admissible = sum(len(acts) for acts in decisions.values())
    offered: dict[str, set[str]] = {plan: set() for plan in dep.plan_names}
    for (plan, _, _), acts in decisions.items():
        offered[plan] |= acts
    layouts = mapping.layouts
    new_features = {
        plan: [
            name.split(":", 1)[1]
            for name in bit_names(dep, plan)
            if name is not None and layouts.get(plan) and all(name not in names for _, names in layouts[plan])
        ]
        for plan in dep.plan_names
    }
    rep = mapping.report
    return {
        "new_features": new_features,
        "steps": {"total": rep.total, "kept": rep.kept, "remapped": rep.remapped, "dropped": dict(rep.dropped)},
        "pairs": {"known": len(known), "admissible": admissible},
        "never_tried": {
            plan: sorted(offered[plan] - taken[plan], key=dep.action_id.__getitem__) for plan in dep.plan_names
        },
    }
