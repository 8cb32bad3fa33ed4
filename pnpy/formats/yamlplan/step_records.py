"""Small records shared by the step compiler's modules."""

from __future__ import annotations

from dataclasses import dataclass

import yaml

from pnpy.core.diagnostics import Location
from pnpy.core.guards import Guard
from pnpy.formats.yamlplan.draft_net import IRNet


@dataclass
class Vocabulary:
    """What the plan declares about itself (None = not declared, nothing is checked)."""

    actions: dict[str, list[str] | None] | None = None
    conditions: list[str] | None = None
    outcomes: dict[str, list[str]] | None = None


@dataclass
class Branch:
    """One way out of an `if`, `cases` or sensing step: its (exclusive) guard and steps."""

    guard: Guard
    steps: yaml.Node | None
    location: Location


@dataclass
class Exit:
    """Where several branches meet: the first branch exit found becomes the meeting place."""

    net: IRNet
    location: Location
    place: int | None = None

    def add(self, p: int | None) -> None:
        if p is None:
            return
        if self.place is None:
            self.place = p
        else:
            self.net.join(p, self.place, self.location)

    def target(self) -> int:
        """The meeting place, made now if no branch has reached it yet."""
        if self.place is None:
            self.place = self.net.place("", self.location)
        return self.place
