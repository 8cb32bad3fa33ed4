"""What a plan file declares beyond its net, typed: the record a format's compiler fills in and
the other layers (executor, static policy, learning, CLI) read.

`Plan.meta` is a `PlanMeta`; each choice point's `ChoicePointSpec.meta` is a `ChoiceMeta`. Only
the YAML compiler (pnpy/formats/yamlplan) fills in more than the defaults; PNML and text plans
leave them empty (PNML sets `any_names`). Everything here is checked, located and resolved to
place ids when the plan is loaded: nothing is re-parsed at run time (a default rule's guard is
a parsed `Guard`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from pnpy.core.guards import Guard

__all__ = ["ChoiceMeta", "DefaultRule", "LearningSpec", "PlanMeta", "StateSpec"]


@dataclass(frozen=True)
class DefaultRule:
    """One conditional default of a choice point: `option` when `guard` holds
    (`default: {if: visitorAsked, then: describeMoreExhibit}`)."""

    guard: Guard
    option: str

    def holds(self, value: Any) -> bool:
        """Whether the guard holds on a condition reader (the executor's `conditions.value`)."""
        return bool(self.guard.evaluate(value))


@dataclass
class ChoiceMeta:
    """What the YAML compiler knows of a choice point besides its options and default."""

    place: str | None = None
    """The id of the place the choice is made at."""
    default_rules: tuple[DefaultRule, ...] = ()
    """Conditional defaults, in document order (the first that holds and is a candidate wins)."""
    once_places: dict[str, tuple[str, str]] = field(default_factory=dict)
    """Per at-most-once option: (available place id, done place id)."""
    otherwise: bool = False
    """Whether the choice point has an `otherwise:` option."""
    option_actions: dict[str, str | None] = field(default_factory=dict)
    """Per option: the action it starts (None: it starts none of its own)."""


@dataclass
class StateSpec:
    """`state:` of a YAML plan: places and conditions named as state, and the visited flags."""

    places: dict[str, str] = field(default_factory=dict)
    """Declared name (label or id) -> place id."""
    conditions: list[str] = field(default_factory=list)
    visited: dict[str, str] = field(default_factory=dict)
    """Per `once` option: its done place id (empty with `visited: false`)."""


@dataclass(frozen=True)
class LearningSpec:
    """`learning:` of a YAML plan: the MDP vocabulary the learning layer reads (pnpy.learning.mdp)."""

    actions: tuple[str, ...] | None = None
    """The learnable actions (None: the choice points' options)."""
    features: tuple[str, ...] | None = None
    """Place ids whose marking is a state bit (None: not declared, `state:` or the visited flags)."""
    feature_conditions: tuple[str, ...] = ()
    """Declared conditions that are state bits."""
    feature_last: tuple[tuple[str, ...], ...] = ()
    """`{last: GLOB}` groups: which of their actions started last."""
    level: bool = True
    """Whether the engagement level is part of the state."""
    initial: str | None = None
    """The `previous` action of an episode's first state."""
    choices: tuple[str, ...] | None = None
    """The choice points the learner decides (None: all of them)."""
    reward: tuple[str, ...] | None = None
    """The actions whose engagement is a step's reward (None: every step pays)."""
    horizon: int | None = None


@dataclass
class PlanMeta:
    """A plan's declarations besides its net (see the module docstring)."""

    format: str | None = None
    """`yaml` for YAML plans, None otherwise."""
    labels: dict[str, str] = field(default_factory=dict)
    """Label -> place id."""
    description: str | None = None
    actions: dict[str, list[str] | None] | None = None
    """`actions:`: action -> parameter names (None: any); None: not declared."""
    conditions: list[str] | None = None
    """`conditions:`; None: not declared."""
    outcomes: dict[str, list[str]] | None = None
    """`outcomes:` (goal/fail -> outcome words); None: not declared."""
    instance: str | None = None
    """The template instance this plan is."""
    parameters: dict[str, Any] = field(default_factory=dict)
    """The instance's parameter values."""
    subplan_files: dict[str, str] = field(default_factory=dict)
    """Sub-plan name -> file (relative to the plan) named by `call:`."""
    unhandled_failure: str | None = None
    """`unhandled_failure: fail | wait` (None: the executor's default)."""
    state: StateSpec | None = None
    learning: LearningSpec | None = None
    any_names: bool = False
    """PNML input: guard atoms may be any name without blanks or operators."""
