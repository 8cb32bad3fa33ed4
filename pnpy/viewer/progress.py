"""A study's progress as the viewer shows it: the weekly figures, kept up tour by tour.

`StudyProgress.add(phase, week, outcome, exhibits, n_exhibits)` takes one finished tour;
`figures()` gives, per week with tours, the tours, the mean of exhibits described and the share
of tours completed (ended after every exhibit of the tour), with the week's phase (the one most
of its tours had), and the same per phase: the definitions of `pnpy.report.metrics`
(`weekly_series`, `phase_table`), counted as the tours finish instead of read from the store.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["StudyProgress"]


@dataclass
class _Tally:
    tours: int = 0
    exhibits: int = 0
    completed: int = 0
    phases: dict[str, int] = field(default_factory=dict)

    def add(self, phase: str, exhibits: int, completed: bool) -> None:
        self.tours += 1
        self.exhibits += exhibits
        self.completed += completed
        self.phases[phase] = self.phases.get(phase, 0) + 1

    def figures(self) -> dict[str, Any]:
        n = self.tours
        if not n:
            return {"tours": 0, "exhibits_mean": None, "completion_rate": None}
        return {"tours": n, "exhibits_mean": self.exhibits / n, "completion_rate": self.completed / n}


class StudyProgress:
    """The weekly and per-phase figures of the tours added so far (see the module docstring)."""

    def __init__(self) -> None:
        self.weeks: dict[int, _Tally] = {}
        self.phases: dict[str, _Tally] = {}
        self.tours = 0

    def add(self, phase: str, week: int, outcome: str | None, exhibits: int, n_exhibits: int | None) -> None:
        """One finished tour: completed when it ended after describing every one of its exhibits."""
        completed = outcome == "ended" and (n_exhibits is None or exhibits >= n_exhibits)
        self.weeks.setdefault(week, _Tally()).add(phase, exhibits, completed)
        self.phases.setdefault(phase, _Tally()).add(phase, exhibits, completed)
        self.tours += 1

    def figures(self) -> dict[str, Any]:
        """JSON-ready: ``weeks`` (in order) and ``phases`` (in the order they began)."""
        weeks = []
        for week in sorted(self.weeks):
            tally = self.weeks[week]
            phase = max(tally.phases, key=lambda p: (tally.phases[p], p))
            weeks.append({"week": week, "phase": phase, **tally.figures()})
        return {"weeks": weeks, "phases": {name: t.figures() for name, t in self.phases.items()}, "tours": self.tours}
