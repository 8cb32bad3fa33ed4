"""The static policy: a choice point's default, the same in every entry point.

A conflict among a choice point's options goes to the plan's default for it: its conditional
defaults in order (`default: {if: visitorAsked, then: describeMoreExhibit}`: the first whose
guard holds on the executor's conditions and whose option is a candidate), then its
unconditional default, then document order. Conflicts that are not a choice point's (an
action's end racing its interrupt) keep document order, upstream's. The executor uses this
policy unless it is given another, so `pnpy run`, dry runs, the study's static phases and the
ROS node all decide alike.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from pnpy.core.plan import ChoicePointSpec

if TYPE_CHECKING:
    from pnpy.core.executor import Choice

__all__ = ["PlanDefaults", "StaticChoice", "choice_point_of", "static_default"]

_POINT_OF: dict[int, tuple[object, dict[int, ChoicePointSpec]]] = {}


def choice_point_of(choice: Choice) -> ChoicePointSpec | None:
    """The plan's choice point whose options the conflict's candidates are (None: no such point)."""
    plan = choice.executor.plan
    cached = _POINT_OF.get(id(plan))
    if cached is None or cached[0] is not plan:  # a new plan (or a recycled id): index it once
        index = {t: cp for cp in plan.choice_points for ts in cp.options.values() for t in ts}
        cached = _POINT_OF[id(plan)] = (plan, index)
    index = cached[1]
    for t in choice.candidates:
        cp = index.get(t)
        if cp is not None:
            return cp
    return None


def static_default(choice: Choice) -> int | None:
    """The plan's default candidate for a conflict among a choice point's options, if any
    (None: document order)."""
    cp = choice_point_of(choice)
    if cp is None:
        return None
    option_of = {t: name for name, ts in cp.options.items() for t in ts}
    value = choice.executor.conditions.value
    wanted = [rule.option for rule in cp.meta.default_rules if rule.holds(value)]
    if cp.default is not None:
        wanted.append(cp.default)
    for option in wanted:
        for t in choice.candidates:
            if option_of.get(t) == option:
                return t
    return None


class StaticChoice:
    """The static policy: `default_of(choice)` (default: the plan's defaults), else document order."""

    name = "static"

    def __init__(self, default_of: Callable[[Choice], int | None] | None = None) -> None:
        self._default_of = default_of or static_default

    def choose(self, choice: Choice) -> int:
        pick = self._default_of(choice)
        return pick if pick is not None else choice.candidates[0]


PlanDefaults = StaticChoice
"""The executor's default policy (an alias that says what it does)."""
