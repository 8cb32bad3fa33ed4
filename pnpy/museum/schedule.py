"""A study's schedule: its phases in order, each with its length and, if it differs, its visitors.

The default study is static → learning → evaluation → verification with the lengths of
`StudyConfig`. A schedule file says more, e.g. visitors that change halfway through learning::

    phases:
      - {phase: static, tours: 2300}
      - {phase: learning, tours: 1250}
      - phase: learning
        name: learning-changed          # its own row in the table (default: the phase)
        tours: 2000
        visitor_model: pnpy.museum.drift:StepChangeVisitorModel
      - {phase: evaluation, tours: 400}

`phase` is what the robot does (static: the plans' default policy; learning: UCBVI, warm-started
from the store at the first learning phase, learning on through the next ones; evaluation: the
learned policy, no exploration; verification: static again); `name` is how the table, the store
and summary.json call it. Read with the project's located-YAML reader: a mistake is one error
naming the file, line and column (docs/museum.md, "A study's schedule").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from pnpy.core.diagnostics import Location, PlanError
from pnpy.core.located_yaml import Node, load_located_file

KINDS = ("static", "learning", "evaluation", "verification")
"""What a phase's tours do (the study's four phases)."""

_KEYS = ("phase", "tours", "name", "visitor_model")


@dataclass(frozen=True)
class SchedulePhase:
    """One phase of a study: `tours` tours of `kind`, called `name`, with `visitor_model` (a
    'module:Class' spec; None: the study's)."""

    kind: str
    tours: int
    name: str = ""
    visitor_model: str | None = None
    where: Location | None = field(default=None, compare=False, repr=False)
    """Where the schedule file wrote `visitor_model` (for errors; None: not from a file)."""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"phase must be one of {', '.join(KINDS)}, got {self.kind!r}")
        if isinstance(self.tours, bool) or not isinstance(self.tours, int) or self.tours < 0:
            raise ValueError(f"tours must be a whole number >= 0, got {self.tours!r}")
        if not self.name:
            object.__setattr__(self, "name", self.kind)


def default_schedule(static: int, learning: int, evaluation: int, verification: int) -> list[SchedulePhase]:
    """The study's four phases in the paper's order, with these lengths."""
    counts = {"static": static, "learning": learning, "evaluation": evaluation, "verification": verification}
    return [SchedulePhase(kind, counts[kind]) for kind in KINDS]


def load_schedule(path: str | Path) -> list[SchedulePhase]:
    """Read a schedule file; one located PlanError for anything wrong in it."""
    root = load_located_file(path, "schedule file")
    if root is None or not root.is_mapping or "phases" not in root.value:
        raise PlanError("a schedule file is a mapping with a list of `phases:`", root.loc if root else Location(str(path)))
    extra = [k for k in root.value if k != "phases"]
    if extra:
        node = root.value[extra[0]]
        raise PlanError(f"unknown key {extra[0]!r} (a schedule has only `phases:`)", node.key_loc or node.loc)
    phases_node = root.value["phases"]
    if not isinstance(phases_node.value, list) or not phases_node.value:
        raise PlanError("`phases:` is a list of phases, at least one", phases_node.loc)
    phases = [_phase(item) for item in phases_node.value]
    _check_names(phases, phases_node.value)
    return phases


def _phase(item: Node) -> SchedulePhase:
    if not item.is_mapping:
        raise PlanError("a phase is a mapping: phase, tours, and optionally name and visitor_model", item.loc)
    fields: dict[str, Node] = item.value
    for key, node in fields.items():
        if key not in _KEYS:
            raise PlanError(f"unknown key {key!r} in a phase (keys are {', '.join(_KEYS)})", node.key_loc or node.loc)
    for key in ("phase", "tours"):
        if key not in fields:
            raise PlanError(f"a phase needs `{key}:`", item.loc)
    kind = fields["phase"].value
    if kind not in KINDS:
        raise PlanError(f"unknown phase {kind!r}; choose one of {', '.join(KINDS)}", fields["phase"].loc)
    tours = fields["tours"].value
    if isinstance(tours, bool) or not isinstance(tours, int) or tours < 0:
        raise PlanError(f"tours must be a whole number >= 0, got {tours!r}", fields["tours"].loc)
    name = fields["name"].value if "name" in fields else kind
    if not isinstance(name, str) or not name.strip() or any(c.isspace() for c in name):
        raise PlanError(f"a phase's name is one word, got {name!r}", fields["name"].loc)
    model = fields["visitor_model"].value if "visitor_model" in fields else None
    if model is not None and (not isinstance(model, str) or ":" not in model):
        raise PlanError(f"visitor_model is 'module:Class' or 'file.py:Class', got {model!r}", fields["visitor_model"].loc)
    where = fields["visitor_model"].loc if "visitor_model" in fields else None
    return SchedulePhase(kind, tours, name, model, where)


def check_models(phases: list[SchedulePhase], exhibits: str | None = None) -> None:
    """Load every phase's visitor model once, so a wrong one fails before any tour, located."""
    from pnpy.museum.visitor import VisitorModelError, visitor_model_for_map

    for phase in phases:
        if phase.visitor_model is None:
            continue
        try:
            visitor_model_for_map(phase.visitor_model, exhibits)
        except VisitorModelError as exc:
            raise PlanError(str(exc), phase.where or Location("schedule")) from None


def _check_names(phases: list[SchedulePhase], nodes: list[Node]) -> None:
    """A name stands for one kind of tours: the table cannot mix static and learned tours in a row."""
    kind_of: dict[str, str] = {}
    for phase, node in zip(phases, nodes):
        if phase.name in KINDS and phase.name != phase.kind:
            raise PlanError(f"a {phase.kind} phase cannot be called {phase.name!r}, the name of another phase", node.loc)
        seen = kind_of.setdefault(phase.name, phase.kind)
        if seen != phase.kind:
            raise PlanError(
                f"phase name {phase.name!r} is already a {seen} phase; give this {phase.kind} phase its own name", node.loc
            )
