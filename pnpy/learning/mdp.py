"""The MDP of a deployment: states, learnable actions, admissible sets C_s, horizon.

A deployment is a set of plans sharing a vocabulary of learnable actions (the museum: four
tours, eleven actions). A state is the paper's s = <v_1..v_F, n, a_p, e, t>:

- `flags`: the marking restricted to the places the plan declares as state features (for the
  museum: whether each exhibit was visited), padded to the longest list over the plans, then
  the values of the conditions the plan declares as features (the museum: whether the visitor
  asked for more), padded likewise;
- `plan`: the plan's name (the tour);
- `previous`: the learnable action executed last;
- `level`: the engagement level recorded for it (LOW, MEDIUM, HIGH);
- `terminal`: `none`, or the outcome the run ended in (e.g. ended, stopped, abandoned).

States are numbered densely by a mixed radix, so the tabular agent sees integers; the full
space is never materialised.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any

from pnpy.core.levels import LEVELS
from pnpy.core.plan import Plan
from pnpy.core.plan_meta import LearningSpec
from pnpy.learning.space import (
    ActionGraph,
    Successors,
    action_graph,
    horizon,
    option_starts,
    return_bounds,
    successor_table,
)

NO_TERMINAL = "none"

ConditionValue = Callable[[str], "bool | None"]
"""How a state reads a condition: the executor's `conditions.value` (None: unknown, read as 0)."""


@dataclass(frozen=True)
class MdpState:
    """One state s = <v_1..v_F, n, a_p, e, t> (see the module docstring).

    Its one string form, what the episode store keeps (`key()`, read back by `from_key`):
    ``plan|bits|previous|level|terminal``, e.g. ``art|0110000|describeExhibit|HIGH|none``:
    the plan's name, the flags as one digit each, the previous action, the level, the terminal
    outcome (`none` while running). Plan and action names never hold ``|``.
    """

    plan: str
    flags: tuple[int, ...]
    previous: str
    level: str
    terminal: str = NO_TERMINAL

    def key(self) -> str:
        """The stored form ``plan|bits|previous|level|terminal`` (stable: stores written before
        keep loading)."""
        bits = "".join(str(f) for f in self.flags)
        return f"{self.plan}|{bits}|{self.previous}|{self.level}|{self.terminal}"

    @classmethod
    def from_key(cls, key: str) -> MdpState:
        """The state of a stored form (inverse of `key()`); ValueError if it is not one."""
        parts = key.split("|")
        if len(parts) != 5:
            raise ValueError(f"not a stored MDP state (plan|bits|previous|level|terminal): {key!r}")
        plan, bits, prev, level, term = parts
        return cls(plan, tuple(int(b) for b in bits), prev, level, term)

    def ended(self, terminal: str) -> MdpState:
        """This state with the run's terminal outcome."""
        return replace(self, terminal=terminal)


def learnable_actions(plan: Plan) -> list[str]:
    """A of one plan: its declared learning actions, else its choice points' options."""
    declared = _learning(plan).actions
    if declared:
        return list(declared)
    out: list[str] = []
    for cp in plan.choice_points:
        for option in cp.options:
            if option not in out:
                out.append(option)
    return out


_NO_LEARNING = LearningSpec()


def _learning(plan: Plan) -> LearningSpec:
    """The plan's `learning:` block (the defaults when it has none)."""
    return plan.meta.learning or _NO_LEARNING


def feature_conditions(plan: Plan) -> list[str]:
    """The conditions a plan's `learning: features:` names: state bits read when a step ends."""
    return list(_learning(plan).feature_conditions)


def last_features(plan: Plan) -> list[tuple[str, ...]]:
    """The `{last: GLOB}` groups of a plan's `learning: features:`: per group, one-hot bits of
    which of its actions started last in the episode (the museum: where the robot stands)."""
    return list(_learning(plan).feature_last)


def level_in_state(plan: Plan) -> bool:
    """Whether the engagement level is part of the learner's state (`learning: level:`)."""
    return _learning(plan).level


def paid_actions(plan: Plan) -> list[str] | None:
    """The learnable actions whose measured engagement is a step's reward (`learning: reward:`);
    None when the plan does not say (every step pays, as the paper)."""
    paid = _learning(plan).reward
    return None if paid is None else list(paid)


def learned_choices(plan: Plan) -> frozenset[str] | None:
    """The choice points a plan's `learning: choices:` gives the learner; None: all of them."""
    owned = _learning(plan).choices
    return None if owned is None else frozenset(owned)


def feature_places(plan: Plan) -> list[int]:
    """Indices of the places whose marking is a state feature, in declared order.

    Declared as `learning: features:` or `state: places:` (ids or labels); by default the
    "done" places of at-most-once options, in option order (for a tour: one visited flag per
    exhibit).
    """
    learning = _learning(plan)
    if learning.features is not None:
        return [plan.place_named(n).index for n in learning.features]
    state = plan.meta.state
    if state is not None and state.places:
        return [plan.place_named(n).index for n in state.places.values()]
    out: list[int] = []
    for cp in plan.choice_points:
        once = cp.meta.once_places
        for option in cp.options:
            if option in once:
                done = once[option][1]
                idx = plan.place_named(done).index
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
        condition_features: bool = True,
        reward_all_steps: bool = False,
    ) -> None:
        """`condition_features=False` keeps the paper's state (visited flags, plan, previous
        action, level, terminal): the plans' condition and `last:` features and `learning:
        level: false` are ignored; `reward_all_steps=True` pays every step's engagement,
        whatever `learning: reward:` says (both: the paper's configuration)."""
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
        self.n_place_flags = max(len(f) for f in self.features.values())
        self.conditions = {p.name: feature_conditions(p) if condition_features else [] for p in plans}
        self.n_condition_flags = max(len(c) for c in self.conditions.values())
        self.last_groups = {p.name: last_features(p) if condition_features else [] for p in plans}
        self.n_last_flags = max(sum(len(g) for g in groups) for groups in self.last_groups.values())
        self.n_flags = self.n_place_flags + self.n_condition_flags + self.n_last_flags
        self.level_in_state = not condition_features or all(level_in_state(p) for p in plans)
        """Whether the learner's state id holds the engagement level (it is recorded either way)."""
        declared_paid = [a for p in plans for a in (paid_actions(p) or ())]
        any_declared = any(paid_actions(p) is not None for p in plans)
        self.paid: frozenset[str] = (
            frozenset(self.actions) if reward_all_steps or not any_declared else frozenset(declared_paid)
        )
        """The learnable actions whose step's engagement is the reward; the others pay 0."""
        outcomes: list[str] = []
        for p in plans:
            outcomes.extend(o for o in plan_outcomes(p) if o not in outcomes)
        self.terminals: list[str] = [NO_TERMINAL, *outcomes]
        self.learned_choices = {p.name: learned_choices(p) for p in plans}
        """Per plan: the choice points the learner decides (None: all); others follow the defaults."""
        self.graphs: dict[str, ActionGraph] = {p.name: action_graph(p, tuple(self.actions)) for p in plans}
        self.option_steps = {p.name: option_starts(p, set(self.actions)) for p in plans}
        """Per plan: option transitions that are MDP steps themselves (options with no action of their name)."""
        declared_h = [h for h in (_learning(p).horizon for p in plans) if h]
        self.horizon = horizon_override or (max(declared_h) if declared_h else max(horizon(g) for g in self.graphs.values()))
        if self.horizon < 1:
            raise ValueError(
                f"no learnable action ({', '.join(self.actions)}) can start in any run of the plans: "
                "name the choice points' options, or actions their options start, in `learning: actions:`"
            )
        declared_init = [_learning(p).initial for p in plans]
        self.initial_previous = initial_previous or next((i for i in declared_init if i), None) or self.actions[0]
        self.initial_level = initial_level
        self._decision_cache: dict[tuple[str, tuple[int, ...], str], frozenset[str]] | None = None
        self._bound_cache: dict[tuple[str, tuple[int, ...], str], list[float]] | None = None
        self._admissible_cache: dict[tuple[str, tuple[int, ...], str], list[int]] = {}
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
        """The state's dense id; ValueError for a state of another layout (a store written by
        plans with other features), so it is never mistaken for one of this deployment."""
        if len(s.flags) != self.n_flags:
            raise ValueError(f"state {s.key()!r} has {len(s.flags)} flags, this deployment {self.n_flags}")
        bits = 0
        for i, f in enumerate(s.flags):
            if f:
                bits |= 1 << i
        digits = (
            self.plan_names.index(s.plan),
            bits,
            self.action_id[s.previous],
            LEVELS.index(s.level) if self.level_in_state else 0,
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

    def flags(
        self,
        plan: str,
        marking: Sequence[int],
        conditions: ConditionValue | None = None,
        last: Sequence[str | None] = (),
    ) -> tuple[int, ...]:
        """The state-feature bits: the marking's feature places, the feature conditions (read
        with `conditions`; unknown or no reader: 0), then one-hot bits of the `last:` groups
        (`last[i]`: the action of group i started last, None: none yet); each part padded."""
        places = self.features[plan]
        bits = [1 if marking[p] > 0 else 0 for p in places]
        bits += [0] * (self.n_place_flags - len(bits))
        atoms = self.conditions[plan]
        bits += [1 if conditions is not None and conditions(a) else 0 for a in atoms]
        bits += [0] * (self.n_place_flags + self.n_condition_flags - len(bits))
        for i, group in enumerate(self.last_groups[plan]):
            latest = last[i] if i < len(last) else None
            bits += [1 if a == latest else 0 for a in group]
        return tuple(bits + [0] * (self.n_flags - len(bits)))

    def place_flags(self, s: MdpState) -> tuple[int, ...]:
        """The part of a state's flags that comes from the marking (what C_s depends on)."""
        return s.flags[: self.n_place_flags]

    def state(
        self,
        plan: str,
        marking: Sequence[int],
        previous: str,
        level: str | None,
        terminal: str = NO_TERMINAL,
        conditions: ConditionValue | None = None,
    ) -> MdpState:
        return MdpState(plan, self.flags(plan, marking, conditions), previous, level or self.initial_level, terminal)

    def reward_counts(self, action: str) -> bool:
        """Whether a step of `action` is rewarded with its engagement (else its reward is 0)."""
        return action in self.paid

    def allowed(self, plan: str, marking: Sequence[int]) -> list[int]:
        """C_s: the learnable actions the net lets start next from this marking."""
        return sorted(self.action_id[a] for a in self.graphs[plan].next_from(marking))

    def successor_table(self) -> dict[str, Successors]:
        return successor_table(list(self.graphs.values()))

    def decision_states(self) -> dict[tuple[str, tuple[int, ...], str], frozenset[str]]:
        """(plan, place flags, previous action) of every decision state the nets can reach, with
        its admissible actions; each stands for |LEVELS| x 2^(condition flags) states (any level
        and any value of the feature conditions can be seen)."""
        out: dict[tuple[str, tuple[int, ...], str], frozenset[str]] = {}
        n = self.n_place_flags
        for name, g in self.graphs.items():
            key = (name, self.flags(name, g.reach.markings[0])[:n], self.initial_previous)
            out[key] = out.get(key, frozenset()) | g.next_actions[0]
            for j, acts in g.entered_by.items():
                for a in acts:
                    key = (name, self.flags(name, g.reach.markings[j])[:n], a)
                    out[key] = out.get(key, frozenset()) | g.next_actions[j]
        return out

    def admissible(self, s: MdpState) -> list[int] | None:
        """C_s of a decision state, by its (plan, flags, previous action); None if the nets
        never reach it."""
        if self._decision_cache is None:
            self._decision_cache = self.decision_states()
        key = (s.plan, self.place_flags(s), s.previous)
        ids = self._admissible_cache.get(key)
        if ids is None:
            acts = self._decision_cache.get(key)
            ids = self._admissible_cache[key] = sorted(self.action_id[a] for a in acts) if acts else []
        return list(ids) if ids else None

    def return_bounds(self, s: MdpState) -> list[float] | None:
        """For each action of `admissible(s)`, in that order: the most rewarded steps the nets
        still allow after choosing it (its own included; inf inside a rewarded loop), the
        upper bound of its return that UCBVI's optimism uses. None where `admissible` is None."""
        if self._bound_cache is None:
            self._bound_cache = {
                key: [row[a] for a in sorted(row, key=self.action_id.__getitem__)]
                for key, row in self._decision_bounds().items()
            }
        bounds = self._bound_cache.get((s.plan, self.place_flags(s), s.previous))
        return None if bounds is None else list(bounds)

    def _decision_bounds(self) -> dict[tuple[str, tuple[int, ...], str], dict[str, float]]:
        """`return_bounds` of every decision state, by the keys of `decision_states`."""
        out: dict[tuple[str, tuple[int, ...], str], dict[str, float]] = {}
        n = self.n_place_flags

        def merge(key: tuple[str, tuple[int, ...], str], values: dict[str, float]) -> None:
            row = out.setdefault(key, {})
            for a, v in values.items():
                row[a] = max(row.get(a, 0.0), v)

        for name, g in self.graphs.items():
            bounds = return_bounds(g, self.paid)
            merge((name, self.flags(name, g.reach.markings[0])[:n], self.initial_previous), bounds[0])
            for j, acts in g.entered_by.items():
                for a in acts:
                    merge((name, self.flags(name, g.reach.markings[j])[:n], a), bounds[j])
        return out

    def admissible_pairs(self) -> int:
        """How many (state, action) pairs the nets admit over all reachable decision states."""
        per_state: int = len(LEVELS) * 2**self.n_condition_flags  # int ** int is typed Any; the count is >= 0
        return sum(len(c) for c in self.decision_states().values()) * per_state


def load_deployment(paths: Iterable[str], **kwargs: Any) -> Deployment:
    """A deployment from plan files (a template file may give several plans); `kwargs` are
    `Deployment`'s options."""
    from pnpy.formats.loader import load_plans

    plans: list[Plan] = []
    for path in paths:
        plans.extend(load_plans(path))
    return Deployment(plans, **kwargs)
