"""Validation helpers every reader of a file shares: the closest known word to a wrong one.

The one home of the "did you mean" suggestion: plan files (`pnpy.formats.yamlplan`), rule
files (`pnpy.exec_rules`) and configuration files ask `closest` for the word and phrase it the
way their messages always have. Checks of located configuration values (unknown keys of a
bindings or ``ros:`` mapping) live with their error type, in `pnpy.runtime.actions.bindings`;
the guard-atom alphabet is `pnpy.core.guards.ATOM_PATTERN`.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = ["closest", "did_you_mean"]

CUTOFF = 0.6
"""How alike a known word must be to be suggested (difflib's ratio)."""


def closest(word: str, choices: Iterable[str]) -> str | None:
    """The known word most like `word`, or None when none is alike enough."""
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=CUTOFF)
    return close[0] if close else None


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """` (did you mean 'x'?)` for the closest choice, or an empty string."""
    close = closest(word, choices)
    return f" (did you mean {close!r}?)" if close is not None else ""
