"""Helpers for the YAML plan language tests: compile text, read a net's shape, dry-run it."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from pnpy.core.diagnostics import PlanError
from pnpy.core.plan import Plan
from pnpy.formats.yamlplan import read_yaml_plan, read_yaml_plans
from pnpy.tools.dryrun import dry_run

Shape = list[tuple[str, tuple[str, ...], tuple[str, ...]]]


def plan_of(text: str, source: str = "plan.yaml") -> Plan:
    """The plan a YAML text compiles to (`source` names it in locations)."""
    return read_yaml_plan(textwrap.dedent(text).encode(), source)


def plans_of(text: str, source: str = "plan.yaml") -> list[Plan]:
    return read_yaml_plans(textwrap.dedent(text).encode(), source)


def write(directory: Path, name: str, text: str) -> Path:
    path = directory / name
    path.write_text(textwrap.dedent(text))
    return path


def place_name(plan: Plan, index: int) -> str:
    """A place as tests name it: its label, or its id when it has none."""
    p = plan.places[index]
    return p.name or p.id


def shape(plan: Plan) -> Shape:
    """Each transition in document order: (label, input places, output places)."""
    net = plan.net
    return [
        (
            t.name,
            tuple(place_name(plan, p) for p, _ in net.inputs(t.index)),
            tuple(place_name(plan, p) for p, _ in net.outputs(t.index)),
        )
        for t in plan.transitions
    ]


def run(
    plan: Plan,
    steps: int = 60,
    durations: dict[str, int] | None = None,
    conditions: dict[str, list[tuple[int, int]]] | None = None,
) -> tuple[dict[str, list[list[str]]], str, str | None]:
    """A dry run's events per step, its result and its outcome."""
    record = dry_run(plan, steps, durations or {}, conditions or {})
    form = record.normal_form()
    return form["events"], form["result"], record.outcome


def error_of(text: str, source: str = "plan.yaml") -> str:
    """The one-line message of the PlanError a YAML text raises."""
    with pytest.raises(PlanError) as info:
        plan_of(text, source)
    return str(info.value)
