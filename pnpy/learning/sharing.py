"""Evidence sharing: one observed step also teaches the learner about the same step in similar states.

A tabular learner knows a pair (s, a) only from the steps taken in s itself. In a tour the state
holds which exhibits were shown, so "walk to exhibit 4 after two exhibits" is a different pair for
each pair of exhibits shown before, and every one of them must be tried before its bonus settles:
1,250 tours cannot do that for hundreds of states (docs/learning.md, "Evidence sharing").

Siblings of a step (s, a, r, s') are the decision states s2 that differ from s only in which
feature places are marked (the same plan, previous action, level, condition and `last:` bits),
with as many of them marked (the same stage of the tour), where the
nets admit a too. Each gets the step (s2, a, r, s2') at a fractional weight w, where s2' is s2
changed as s changed into s' (the same feature places set and cleared, the same previous action,
level and terminal outcome). With w small, a sibling's own steps soon outweigh what it borrowed,
so a pair whose outcome does depend on the exhibits shown before is still learned as itself.

With `across_conditions`, the states that differ in the condition bits (`learning: features:`
conditions such as `visitorAsked`) are siblings too, of the state itself and of each sibling
above: a condition in the state then costs the learner less, since the steps of one value
teach the other at weight w until its own steps outweigh them. The successor keeps the
condition bits observed (what the visitor did next is not changed by what they did before).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from dataclasses import replace

from pnpy.learning.mdp import NO_TERMINAL, Deployment, MdpState

FlagKey = tuple[str, tuple[int, ...], str]


class EvidenceSharing:
    """The siblings of a deployment's steps (see the module docstring); `weight` in (0, 1]."""

    def __init__(self, deployment: Deployment, weight: float, across_conditions: bool = False) -> None:
        if not 0.0 < weight <= 1.0:
            raise ValueError(f"the weight of shared evidence must be in (0, 1], got {weight!r}")
        self.deployment = deployment
        self.weight = float(weight)
        self.across_conditions = bool(across_conditions and deployment.n_condition_flags)
        self._condition_values = list(itertools.product((0, 1), repeat=deployment.n_condition_flags))
        self._decisions = deployment.decision_states()
        by_stage: dict[tuple[str, str, int], list[tuple[int, ...]]] = {}
        for plan, flags, previous in self._decisions:
            by_stage.setdefault((plan, previous, sum(flags)), []).append(flags)
        self._by_stage = by_stage
        self._cache: dict[tuple[FlagKey, str, tuple[int, ...], str, bool], list[tuple[tuple[int, ...], tuple[int, ...]]]] = {}

    def siblings(self, state: MdpState, action: str, next_state: MdpState) -> Iterator[tuple[MdpState, MdpState]]:
        """(s2, s2') for every sibling of the step state -> next_state under `action`."""
        dep = self.deployment
        n = dep.n_place_flags
        flags, next_flags = state.flags[:n], next_state.flags[:n]
        ended = next_state.terminal != NO_TERMINAL
        key = ((state.plan, flags, state.previous), action, next_flags, next_state.previous, ended)
        pairs = self._cache.get(key)
        if pairs is None:
            pairs = self._cache[key] = self._sibling_flags(key)
        rest, next_rest = state.flags[n:], next_state.flags[n:]
        after = MdpState(next_state.plan, (), next_state.previous, next_state.level, next_state.terminal)
        for sibling, sibling_next in pairs:
            yield (
                MdpState(state.plan, sibling + rest, state.previous, state.level, state.terminal),
                replace(after, flags=sibling_next + next_rest),
            )
        if not self.across_conditions or not self._admits(key):
            return
        c = dep.n_condition_flags
        conditions, last = rest[:c], rest[c:]
        for sibling, sibling_next in [(flags, next_flags), *pairs]:
            for values in self._condition_values:
                if values == conditions:
                    continue
                yield (
                    MdpState(state.plan, sibling + values + last, state.previous, state.level, state.terminal),
                    replace(after, flags=sibling_next + next_rest),
                )

    def _admits(self, key: tuple[FlagKey, str, tuple[int, ...], str, bool]) -> bool:
        (plan, flags, previous), action = key[0], key[1]
        return action in self._decisions.get((plan, flags, previous), ())

    def _sibling_flags(
        self, key: tuple[FlagKey, str, tuple[int, ...], str, bool]
    ) -> list[tuple[tuple[int, ...], tuple[int, ...]]]:
        (plan, flags, previous), action, next_flags, next_previous, ended = key
        if not self._admits(key):
            return []  # not a decision the nets admit: nothing to generalise from
        set_bits = tuple(b and not f for f, b in zip(flags, next_flags))
        cleared = tuple(f and not b for f, b in zip(flags, next_flags))
        out = []
        for sibling in self._by_stage.get((plan, previous, sum(flags)), ()):
            if sibling == flags or action not in self._decisions[(plan, sibling, previous)]:
                continue
            if any(s and b for s, b in zip(sibling, set_bits)) or any(c and not s for s, c in zip(sibling, cleared)):
                continue  # the step would not change this sibling the same way
            sibling_next = tuple(
                1 if b else 0 if c else s for s, b, c in zip(sibling, set_bits, cleared)
            )
            if not ended and (plan, sibling_next, next_previous) not in self._decisions:
                continue  # the nets never reach that successor
            out.append((sibling, sibling_next))
        return out
