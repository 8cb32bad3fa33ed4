"""The example plans in plans/examples/: every plan (every instance of a template) loads,
dry-runs to its goal under the static default, and validates against docs/plan-schema.json;
the schema names exactly the keys the compiler accepts; the tour demonstrator has the shape
of the paper's museum deployment (Table I)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import pytest
import yaml

from pnpy.core.diagnostics import PlanError
from pnpy.formats.loader import load_plan
from pnpy.formats.pnml import read_pnml, write_pnml
from pnpy.formats.yamlplan import read_yaml_plan, read_yaml_plans, yaml_plan_instances
from pnpy.formats.yamlplan.syntax import (
    OPTION_KEYS,
    RAW_ARC_KEYS,
    RAW_KEYS,
    RAW_PLACE_KEYS,
    RAW_TRANSITION_KEYS,
    STATE_KEYS,
    STEP_KEYS,
    TOP_LEVEL_KEYS,
)
from tests.helpers import ROOT
from tests.helpers.yamlplan import run

EXAMPLES = ROOT / "plans" / "examples"
SCHEMA = json.loads((ROOT / "docs" / "plan-schema.json").read_text())
PLAN_FILES = sorted(p for p in EXAMPLES.glob("*.yaml") if not p.name.endswith((".data.yaml", ".bindings.yaml")))
TOUR = EXAMPLES / "tour.yaml"


def _plans(path: Path) -> list[Any]:
    return read_yaml_plans(path.read_bytes(), str(path))


def test_there_are_examples() -> None:
    assert {p.name for p in PLAN_FILES} >= {"tour.yaml", "greeter.yaml", "patrol.yaml"}


@pytest.mark.parametrize("path", PLAN_FILES, ids=lambda p: p.name)
def test_every_example_loads_and_dry_runs_to_its_goal(path: Path) -> None:
    for plan in _plans(path):
        assert plan.warnings == [], plan.warnings
        events, result, outcome = run(
            plan, 400, conditions={"personHere": [(1, 999)], "saidYes": [(1, 999)], "closing": [(30, 999)]}
        )
        assert events, plan.name
        assert result == "goal", (plan.name, result, outcome)


@pytest.mark.parametrize("path", PLAN_FILES, ids=lambda p: p.name)
def test_every_example_validates_against_the_schema(path: Path) -> None:
    jsonschema = pytest.importorskip("jsonschema", reason="needs jsonschema (pip install 'pnpy[dev]')")
    jsonschema.Draft202012Validator.check_schema(SCHEMA)
    jsonschema.Draft202012Validator(SCHEMA).validate(yaml.safe_load(path.read_text()))


def test_the_schema_rejects_unknown_keys() -> None:
    jsonschema = pytest.importorskip("jsonschema", reason="needs jsonschema (pip install 'pnpy[dev]')")
    validator = jsonschema.Draft202012Validator(SCHEMA)
    assert not validator.is_valid({"stpes": ["a"]})
    assert not validator.is_valid({"steps": [{"action": "a", "parmas": {}}]})
    assert not validator.is_valid({"steps": [{"choice": "c", "options": [{"option": "x", "onse": True}]}]})
    assert validator.is_valid({"steps": ["a", {"goal": None}]})


def _step_properties() -> dict[str, set[str]]:
    defs = SCHEMA["$defs"]
    found: dict[str, set[str]] = {}
    for ref in defs["step"]["anyOf"][1:]:
        body = defs[ref["$ref"].rsplit("/", 1)[1]]
        found[body["required"][0]] = set(body["properties"])
    return found


def test_the_schema_names_exactly_the_keys_the_compiler_reads() -> None:
    assert set(SCHEMA["properties"]) == set(TOP_LEVEL_KEYS)
    assert _step_properties() == {head: set(keys) for head, keys in STEP_KEYS.items()}
    defs = SCHEMA["$defs"]
    assert set(defs["option"]["anyOf"][1]["properties"]) == set(OPTION_KEYS)
    assert set(defs["raw"]["properties"]) == set(RAW_KEYS)
    raw = defs["raw"]["properties"]
    assert set(raw["places"]["items"]["properties"]) == set(RAW_PLACE_KEYS)
    assert set(raw["transitions"]["items"]["properties"]) == set(RAW_TRANSITION_KEYS)
    assert set(raw["arcs"]["items"]["anyOf"][1]["properties"]) == set(RAW_ARC_KEYS)
    assert set(SCHEMA["properties"]["state"]["properties"]) == set(STATE_KEYS)


@pytest.mark.parametrize("path", PLAN_FILES, ids=lambda p: p.name)
def test_every_example_is_an_ordinary_pnp_net(path: Path) -> None:
    """Written as PNML and read back, each plan's net behaves exactly as the YAML it came from.

    PNML carries the net, not the choice points' defaults (plan metadata the static policy
    reads), so the YAML plan runs here without its choice points: both go by document order."""
    conditions = {"personHere": [(1, 999)], "saidYes": [(5, 999)], "visitorAsked": [(9, 12)], "closing": [(25, 999)]}
    for plan in _plans(path):
        again = read_pnml(write_pnml(plan).encode(), f"{plan.name}.pnml")
        assert [t.name for t in again.transitions] == [t.name for t in plan.transitions]
        assert not again.choice_points
        net_only = dataclasses.replace(plan, choice_points=[])
        assert run(again, 300, conditions=conditions) == run(net_only, 300, conditions=conditions)


def test_plain_examples_load_through_the_loader_with_their_subplans() -> None:
    patrol = load_plan(EXAMPLES / "patrol.yaml")
    assert set(patrol.subplans) == {"greeter"}
    events, result, outcome = run(
        patrol, 200, conditions={"personHere": [(1, 999)], "saidYes": [(1, 999)], "closing": [(20, 999)]}
    )
    assert (result, outcome) == ("goal", "docked")


# -- the tour demonstrator ----------------------------------------------------------------

TOURS = {"death": 6, "tools": 5, "religion": 5, "art": 5}


def test_one_tour_definition_gives_the_four_tours() -> None:
    data = TOUR.read_bytes()
    assert yaml_plan_instances(data, str(TOUR)) == list(TOURS)
    for plan in _plans(TOUR):
        n = TOURS[plan.name]
        gotos = [a for a in plan.actions if a.startswith("gotoExhibit_")]
        assert gotos == [f"gotoExhibit_{k}" for k in range(1, n + 1)]
        assert plan.meta.instance == plan.name
        assert plan.meta.parameters == {"exhibits": list(range(1, n + 1))}
        assert [cp.name for cp in plan.choice_points] == ["start", "firstExhibit", "afterExhibit", "afterMore"]
        visited = plan.meta.state.visited
        assert visited == {"describeTour": "describeTour_done", **{g: f"{g}_done" for g in gotos}}


def _successors(plan: Any) -> dict[str, list[str]]:
    """Per choice point, the actions its options start (the paper's Table I rows)."""
    return {cp.name: [cp.meta.option_actions[o] for o in cp.options] for cp in plan.choice_points}


def test_loading_the_template_file_alone_asks_for_an_instance() -> None:
    with pytest.raises(PlanError, match=r"tour.yaml:\d+:1: this file defines 4 plans \(death, tools, religion, art\)"):
        load_plan(TOUR)


def test_a_data_file_is_not_taken_for_a_plan() -> None:
    data = EXAMPLES / "tour.data.yaml"
    with pytest.raises(PlanError, match=r"tour.data.yaml:1:1: a data file .*not a plan"):
        load_plan(data)


def test_the_tour_choice_points_are_table_one() -> None:
    death = read_yaml_plan(TOUR.read_bytes(), f"{TOUR}#death")
    gotos = [f"gotoExhibit_{k}" for k in range(1, 7)]
    assert _successors(death) == {
        "start": ["describeTour", "doNothing"],
        "firstExhibit": gotos,
        "afterExhibit": gotos + ["endTour", "describeMoreExhibit"],
        "afterMore": gotos + ["endTour"],
    }
    start, first, after, more = death.choice_points
    assert start.default == "describeTour" and set(start.meta.once_places) == {"describeTour"}
    assert set(after.meta.once_places) == set(gotos)
    assert [(str(r.guard), r.option) for r in after.meta.default_rules] == [("visitorAsked", "describeMoreExhibit")]
    assert death.place_named("gotoExhibit_3.exec").params == {"exhibit": 3}


def test_the_static_default_visits_every_exhibit_once_then_ends_the_tour() -> None:
    tools = read_yaml_plan(TOUR.read_bytes(), f"{TOUR}#tools")
    events, result, outcome = run(tools, 200)
    starts = [a for step in events.values() for kind, a in step if kind == "start"]
    assert starts == ["describeTour"] + [x for k in range(1, 6) for x in (f"gotoExhibit_{k}", "describeExhibit")] + [
        "endTour"
    ]
    assert (result, outcome) == ("goal", "ended")
