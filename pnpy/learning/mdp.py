"""The MDP of a deployment: states, learnable actions, admissible sets C_s, horizon.

A deployment is a set of plans sharing a vocabulary of learnable actions (the museum: four
tours, eleven actions). A state is the paper's s = <v_1..v_F, n, a_p, e, t>:

- `flags`: the marking restricted to the places the plan declares as state features (for the
  museum: whether each exhibit was visited), padded to the longest list over the plans;
- `plan`: the plan's name (the tour);
- `previous`: the learnable action executed last;
- `level`: the engagement level recorded for it (LOW, MEDIUM, HIGH);
- `terminal`: `none`, or the outcome the run ended in (e.g. ended, stopped, abandoned).

States are numbered densely by a mixed radix, so the tabular agent sees integers; the full
space is never materialised.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

from pnpy.learning.space import ActionGraph, action_graph, horizon, successor_table
from pnpy.plan import Plan

LEVELS = ("LOW", "MEDIUM", "HIGH")
NO_TERMINAL = "none"


@dataclass(frozen=True)
class MdpState:
    plan: str
    flags: tuple[int, ...]
    previous: str
    level: str
    terminal: str = NO_TERMINAL

    def key(self) -> str:
        """A readable, stable text key (what the episode store keeps)."""
        bits = "".join(str(f) for f in self.flags)
        return f"{self.plan}|{bits}|{self.previous}|{self.level}|{self.terminal}"


def learnable_actions(plan: Plan) -> list[str]:
    """A of one plan: its declared learning actions, else its choice points' options."""
    declared = plan.meta.get("learning", {}).get("actions") if isinstance(plan.meta.get("learning"), dict) else None
    if declared:
        return [str(a) for a in declared]
    out: list[str] = []
    for cp in plan.choice_points:
        for option in cp.options:
            if option not in out:
                out.append(option)
    return out


def feature_places(plan: Plan) -> list[int]:
    """Indices of the places whose marking is a state feature, in declared order.

    Declared as `plan.meta["state"]["places"]` (ids or labels); by default the "done" places
    of at-most-once options, in option order (for a tour: one visited flag per exhibit).
    """
    learning = plan.meta.get("learning") if isinstance(plan.meta.get("learning"), dict) else {}
    if learning.get("features"):
        return [plan.place_named(str(n)).index for n in learning["features"]]
    state = plan.meta.get("state") if isinstance(plan.meta.get("state"), dict) else {}
    names = state.get("places") if state else None
    if names:
        ids = names.values() if isinstance(names, dict) else names
        return [plan.place_named(str(n)).index for n in ids]
    out: list[int] = []
    for cp in plan.choice_points:
        once = cp.meta.get("once_places", {}) if cp.meta else {}
        for option in cp.options:
            if option in once:
                done = once[option][1]
                idx = plan.place_named(str(done)).index
                if idx not in out:
                    out.append(idx)
    return out


def plan_outcomes(plan: Plan) -> list[str]:
    return list(dict.fromkeys(p.outcome for p in plan.places if p.outcome))


class Deployment:
    """Plans that learn together: the state encoding, C_s and the horizon."""

    def __init__(
        self,
        plans: Sequence[Plan],
        actions: Sequence[str] | None = None,
        horizon_override: int | None = None,
        initial_previous: str | None = None,
        initial_level: str = "MEDIUM",
    ) -> None:
        if not plans:
            raise ValueError("a deployment needs at least one plan")
        names = [p.name for p in plans]
        if len(set(names)) != len(names):
            raise ValueError(f"plans of a deployment need distinct names, got {names}")
        self.plans = {p.name: p for p in plans}
        self.plan_names = names
        if actions is None:
            merged: list[str] = []
            for p in plans:
                merged.extend(a for a in learnable_actions(p) if a not in merged)
            actions = merged
        if not actions:
            raise ValueError("no learnable actions: the plans declare no choice points")
        self.actions: list[str] = list(actions)
        self.action_id = {a: i for i, a in enumerate(self.actions)}
        self.features = {p.name: feature_places(p) for p in plans}
        self.n_flags = max(len(f) for f in self.features.values())
        outcomes: list[str] = []
        for p in plans:
            outcomes.extend(o for o in plan_outcomes(p) if o not in outcomes)
        self.terminals: list[str] = [NO_TERMINAL, *outcomes]
        self.graphs: dict[str, ActionGraph] = {p.name: action_graph(p, tuple(self.actions)) for p in plans}
        declared_h = [p.meta.get("learning", {}).get("horizon") for p in plans if isinstance(p.meta.get("learning"), dict)]
        declared_h = [h for h in declared_h if h]
        self.horizon = horizon_override or (max(declared_h) if declared_h else max(horizon(g) for g in self.graphs.values()))
        declared_init = [p.meta.get("learning", {}).get("initial") for p in plans if isinstance(p.meta.get("learning"), dict)]
        self.initial_previous = initial_previous or next((i for i in declared_init if i), None) or self.actions[0]
        self.initial_level = initial_level
        self._decision_cache: dict[tuple[str, tuple[int, ...], str], frozenset[str]] | None = None
        self._radix = (len(self.plan_names), 2**self.n_flags, len(self.actions), len(LEVELS), len(self.terminals))

    # -- encoding -------------------------------------------------------------------------

    @property
    def n_states(self) -> int:
        n = 1
        for r in self._radix:
            n *= r
        return n

    @property
    def n_actions(self) -> int:
        return len(self.actions)

    def encode(self, s: MdpState) -> int:
        bits = 0
        for i, f in enumerate(s.flags):
            if f:
                bits |= 1 << i
        digits = (
            self.plan_names.index(s.plan),
            bits,
            self.action_id[s.previous],
            LEVELS.index(s.level),
            self.terminals.index(s.terminal),
        )
        index = 0
        for d, r in zip(digits, self._radix):
            index = index * r + d
        return index

    def decode(self, index: int) -> MdpState:
        digits = []
        for r in reversed(self._radix):
            digits.append(index % r)
            index //= r
        plan, bits, prev, level, term = reversed(digits)
        flags = tuple((bits >> i) & 1 for i in range(self.n_flags))
        return MdpState(self.plan_names[plan], flags, self.actions[prev], LEVELS[level], self.terminals[term])

    # -- reading the plan -----------------------------------------------------------------

    def flags(self, plan: str, marking: Sequence[int]) -> tuple[int, ...]:
        """The state-feature bits of a marking, padded to the deployment's width."""
        places = self.features[plan]
        bits = [1 if marking[p] > 0 else 0 for p in places]
        return tuple(bits + [0] * (self.n_flags - len(bits)))

    def state(self, plan: str, marking: Sequence[int], previous: str, level: str | None, terminal: str = NO_TERMINAL) -> MdpState:
        return MdpState(plan, self.flags(plan, marking), previous, level or self.initial_level, terminal)

    def allowed(self, plan: str, marking: Sequence[int]) -> list[int]:
        """C_s: the learnable actions the net lets start next from this marking."""
        return sorted(self.action_id[a] for a in self.graphs[plan].next_from(marking))

    def successor_table(self):
        return successor_table(list(self.graphs.values()))

    def decision_states(self) -> dict[tuple[str, tuple[int, ...], str], frozenset[str]]:
        """(plan, flags, previous action) of every decision state the nets can reach, with
        its admissible actions; each stands for |LEVELS| states (any level can be seen)."""
        out: dict[tuple[str, tuple[int, ...], str], frozenset[str]] = {}
        for name, g in self.graphs.items():
            key = (name, self.flags(name, g.reach.markings[0]), self.initial_previous)
            out[key] = out.get(key, frozenset()) | g.next_actions[0]
            for j, acts in g.entered_by.items():
                for a in acts:
                    key = (name, self.flags(name, g.reach.markings[j]), a)
                    out[key] = out.get(key, frozenset()) | g.next_actions[j]
        return out

    def admissible(self, s: MdpState) -> list[int] | None:
        """C_s of a decision state, by its (plan, flags, previous action); None if the nets
        never reach it."""
        if self._decision_cache is None:
            self._decision_cache = self.decision_states()
        cache = self._decision_cache
        acts = cache.get((s.plan, s.flags, s.previous))
        return sorted(self.action_id[a] for a in acts) if acts else None

    def admissible_pairs(self) -> int:
        """How many (state, action) pairs the nets admit over all reachable decision states."""
        return sum(len(c) for c in self.decision_states().values()) * len(LEVELS)


def load_deployment(paths: Iterable[str], **kwargs) -> Deployment:
    """A deployment from plan files (a template file may give several plans)."""
    from pnpy.loader import load_plans

    plans: list[Plan] = []
    for path in paths:
        plans.extend(load_plans(path))
    return Deployment(plans, **kwargs)
