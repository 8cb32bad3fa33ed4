"""Engagement levels: the paper's three bins of an engagement value in [0, 1].

The one home of this fact. The engagement monitor, the learning layer (MDP states, rewards,
the episode store's schema), the museum study and the reports all import it from here; it
depends on nothing, so every layer may.

    LOW     [0, 1/3]
    MEDIUM  (1/3, 2/3]
    HIGH    (2/3, 1]
"""

from __future__ import annotations

from typing import overload

__all__ = ["HIGH", "LEVELS", "LEVEL_BINS", "LOW", "MEDIUM", "level_of"]

LOW, MEDIUM, HIGH = "LOW", "MEDIUM", "HIGH"
LEVELS: tuple[str, ...] = (LOW, MEDIUM, HIGH)
"""The levels, lowest first (their order is the index MDP states and reports use)."""
LEVEL_BINS: dict[str, tuple[float, float]] = {LOW: (0.0, 1 / 3), MEDIUM: (1 / 3, 2 / 3), HIGH: (2 / 3, 1.0)}
"""Each level's interval of engagement values (lower bound open except for LOW's 0)."""


@overload
def level_of(mean: float) -> str: ...
@overload
def level_of(mean: None) -> None: ...
@overload
def level_of(mean: float | None) -> str | None: ...
def level_of(mean: float | None) -> str | None:
    """The level of an engagement value: [0, 1/3] LOW, (1/3, 2/3] MEDIUM, (2/3, 1] HIGH; None stays None."""
    if mean is None:
        return None
    if mean <= 1 / 3:
        return LOW
    if mean <= 2 / 3:
        return MEDIUM
    return HIGH
