"""Parametric YAML plans: one definition, several plans (instances), data files, `${...}`,
`for_each` and `use` fragments."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from pnpy.core.diagnostics import PlanError
from pnpy.formats.yamlplan import read_yaml_plan, read_yaml_plans, yaml_plan_instances
from tests.helpers.yamlplan import error_of, plan_of, plans_of, run, shape, write

TOURS = """
parameters: [items]
instances:
  short: {items: [a, b]}
  long: {items: [a, b, c]}
steps:
  - for_each: items
    as: it
    action: show
    params: {item: "${it}"}
  - action: bye
    params: {tour: "${instance}"}
"""


def test_one_definition_gives_one_plan_per_instance_with_its_own_items() -> None:
    short, long = plans_of(TOURS, "tours.yaml")
    assert (short.name, long.name) == ("short", "long")
    assert short.actions == ["show_a", "show_b", "bye_short"]
    assert long.actions == ["show_a", "show_b", "show_c", "bye_long"]
    assert short.meta.instance == "short"
    assert long.meta.parameters == {"items": ["a", "b", "c"]}
    assert run(long, 40)[1] == "goal"


def test_an_instance_is_picked_with_a_hash_and_a_template_needs_one() -> None:
    data = textwrap.dedent(TOURS).encode()
    assert read_yaml_plan(data, "tours.yaml#long").name == "long"
    assert read_yaml_plan(data, "tours.yaml#long").source == "tours.yaml"
    assert [p.name for p in read_yaml_plans(data, "tours.yaml#short")] == ["short"]
    assert yaml_plan_instances(data, "tours.yaml") == ["short", "long"]
    assert yaml_plan_instances(b"steps: [a]", "plain.yaml") == []
    assert error_of(TOURS, "tours.yaml") == (
        "tours.yaml:3:1: this file defines 2 plans (short, long): load one as tours.yaml#NAME"
    )
    with pytest.raises(
        PlanError, match=r"tours.yaml:3:1: no instance 'lon' in this template \(did you mean 'long'\?\)"
    ):
        read_yaml_plan(data, "tours.yaml#lon")
    with pytest.raises(PlanError, match="plain.yaml is not a template"):
        read_yaml_plan(b"steps: [a]", "plain.yaml#x")


def test_a_single_instance_template_is_the_plan() -> None:
    plan = plan_of(
        """
        parameters: {who: world}
        instances:
          only: {}
        steps:
          - action: greet
            params: {who: "${who}"}
        """
    )
    assert plan.name == "only" and plan.actions == ["greet_world"]


def test_parameters_with_defaults_and_no_instances_make_a_plain_plan() -> None:
    plan = plan_of(
        """
        parameters: {room: hall}
        steps:
          - action: goto
            params: {room: "${room}"}
        """,
        "p.yaml",
    )
    assert plan.name == "p" and plan.actions == ["goto_hall"] and plan.meta.instance is None


def test_data_and_instances_files_beside_the_plan(tmp_path: Path) -> None:
    write(tmp_path, "museum.data.yaml", "hello: Welcome\nrooms: {a: 1, b: 2}\n")
    write(tmp_path, "tours.data.yaml", "north: {stops: [a]}\nsouth: {stops: [a, b]}\n")
    path = write(
        tmp_path,
        "tours.yaml",
        """
        data: museum.data.yaml
        parameters: [stops]
        instances: tours.data.yaml
        steps:
          - action: say
            name: say_hello
            params: {text: "${hello}, ${instance} tour"}
          - for_each: stops
            action: goto
            params: {room: "${item}", floor: "${rooms.a}"}
        """,
    )
    north, south = read_yaml_plans(path.read_bytes(), str(path))
    assert south.actions == ["say_hello", "goto_a_1", "goto_b_1"]
    assert north.place_named("say_hello.exec").params == {"text": "Welcome, north tour"}


def test_whole_scalar_substitution_keeps_the_value_and_paths_reach_inside() -> None:
    plan = plan_of(
        """
        data:
          exhibits:
            - {id: 3, title: Sword, secs: 40}
            - {id: 7, title: Helmet, secs: 30}
          price: "$$5, ${cheap}"
        steps:
          - for_each: exhibits
            as: e
            action: show
            params: {id: "${e.id}", title: "${e.title}"}
            timeout: ${e.secs}
          - action: say
            name: say_first
            params: {first: "${exhibits.0.title}", money: "$${x}"}
        """
    )
    assert plan.actions == ["show_3_Sword", "show_7_Helmet", "say_first"]
    assert plan.place_named("show_3_Sword.exec").params == {"id": 3, "title": "Sword", "timeout": 40}
    assert plan.place_named("say_first.exec").params == {"first": "Sword", "money": "${x}"}


def test_for_each_in_options_and_parallel_branches() -> None:
    plan = plan_of(
        """
        data:
          rooms: [r1, r2]
        steps:
          - parallel:
              - for_each: rooms
                do: [{action: light, params: {room: "${item}"}}]
          - choice: where
            options:
              - for_each: rooms
                as: r
                option: go_${r}
                once: true
                do: [{action: goto, params: {room: "${r}"}}]
        """
    )
    assert shape(plan)[0] == ("fork", ("init",), ("p1", "p2"))
    [cp] = plan.choice_points
    assert list(cp.options) == ["go_r1", "go_r2"]
    assert cp.meta.option_actions == {"go_r1": "goto_r1", "go_r2": "goto_r2"}


def test_use_splices_a_fragment_with_extra_variables() -> None:
    plan = plan_of(
        """
        data: {rooms: [a, b]}
        define:
          visitAll:
            - for_each: rooms
              as: r
              option: ${prefix}_${r}
              do: [{action: visit, params: {room: "${r}"}}]
          twice:
            - use: visitAll
              with: {prefix: one}
        steps:
          - choice: first
            options:
              - use: twice
          - choice: second
            options:
              - use: visitAll
                with: {prefix: two}
              - done
        """
    )
    first, second = plan.choice_points
    assert list(first.options) == ["one_a", "one_b"]
    assert list(second.options) == ["two_a", "two_b", "done"]


def test_template_errors_point_at_their_line() -> None:
    assert (
        error_of(
            """
        define:
          a: [{use: b}]
          b: [{use: a}]
        steps:
          - choice: c
            options: [{use: a}]
        """
        )
        == "plan.yaml:4:13: fragment 'a' uses itself (a -> b -> a)"
    )
    assert error_of("steps:\n  - use: vistAll\ndefine: {visitAll: [a]}\n") == (
        "plan.yaml:2:10: no fragment 'vistAll' in `define:` (did you mean 'visitAll'?)"
    )
    assert error_of("data: {rooms: [a]}\nsteps:\n  - action: go\n    params: {r: '${room}'}\n") == (
        "plan.yaml:4:17: undefined variable 'room' (did you mean 'rooms'?)"
    )
    assert error_of("steps:\n  - for_each: 3\n    action: go\n") == (
        "plan.yaml:2:5: for_each needs a list (or the name of a variable holding one), got '3'"
    )


def test_instance_errors_name_the_instance_and_the_parameter() -> None:
    assert (
        error_of(
            """
        parameters: [items]
        instances:
          a: {items: [x]}
          b: {itmes: [y]}
        steps: [go]
        """
        )
        == "plan.yaml:5:6: instance 'b' gives no value to parameter 'items'"
    )
    assert (
        error_of(
            """
        parameters: {items: [x]}
        instances:
          a: {itmes: [y]}
        steps: [go]
        """
        )
        == "plan.yaml:4:7: instance 'a': unknown parameter 'itmes' (did you mean 'items'?)"
    )
    with pytest.raises(PlanError) as info:
        plans_of(
            """
            parameters: [n]
            instances:
              a: {n: 1}
              b: {n: x}
            steps:
              - action: go
                timeout: ${n}
            """
        )
    assert str(info.value) == "plan.yaml:8:14: `timeout:` must be a number of seconds, got 'x' (in instance 'b')"
    assert error_of("instances: {a: {}}\nsteps: [go]\n") == (
        "plan.yaml:1:1: `instances:` gives values to parameters: declare them with `parameters:`"
    )
    with pytest.raises(PlanError, match="^plan.yaml:1:7: instances 'a' and 'b' both make plan 'same'"):
        plans_of("plan: same\nparameters: [n]\ninstances: {a: {n: 1}, b: {n: 2}}\nsteps: [go]\n")
