"""The raw form (alone and mixed with steps), sub-plans by reference, and execution rules
woven into YAML plans."""

from __future__ import annotations

from pathlib import Path

import pytest

from pnpy.core.diagnostics import PlanError
from pnpy.formats.loader import load_plan
from pnpy.formats.yamlplan import read_yaml_plan
from tests.helpers.yamlplan import error_of, plan_of, run, shape, write


def test_a_raw_plan_is_the_net_as_written() -> None:
    plan = plan_of(
        """
        raw:
          places:
            - {id: start, label: init, marking: 1}
            - {id: work, label: sense.exec, params: {range: 3}}
            - {id: yes, label: seen goal}
            - {id: no, label: fail}
          transitions:
            - {id: t_start, label: sense.start}
            - {id: t_yes, label: "[obstacle] sense.end"}
            - {id: t_no, label: "[not obstacle] sense.end"}
          arcs:
            - [start, t_start]
            - [t_start, work]
            - {from: work, to: t_yes}
            - {from: t_yes, to: yes}
            - {from: work, to: t_no, weight: 1}
            - {from: t_no, to: no}
        """
    )
    assert [p.id for p in plan.places] == ["start", "work", "yes", "no"]
    assert [t.id for t in plan.transitions] == ["t_start", "t_yes", "t_no"]
    assert shape(plan) == [
        ("sense.start", ("init",), ("sense.exec",)),
        ("[obstacle] sense.end", ("sense.exec",), ("seen goal",)),
        ("[not obstacle] sense.end", ("sense.exec",), ("fail",)),
    ]
    assert plan.place_named("sense.exec").params == {"range": 3}
    assert run(plan, conditions={"obstacle": [(2, 2)]})[1:] == ("goal", "seen")
    assert run(plan)[1:] == ("fail", "fail")


def test_raw_nodes_mix_with_steps_through_labels_and_gotos() -> None:
    plan = plan_of(
        """
        steps:
          - label: ask
          - say_hello
          - goto: listening
        raw:
          places:
            - {id: listening, label: listen.exec}
            - {id: heard, label: ""}
          transitions:
            - {id: t_hear, label: "[spoke] listen.end"}
            - {id: t_listen, label: listen.start}
            - {id: t_again, label: ""}
            - {id: t_nobody, label: "[silence] listen.interrupt"}
          arcs:
            - [listening, t_hear]
            - [t_hear, heard]
            - [heard, t_again]
            - [t_again, ask]
            - [listening, t_nobody]
            - {from: t_nobody, to: ask}
            - {from: ask, to: t_listen, inhibitor: true}
        """
    )
    s = shape(plan)
    assert ("say_hello.end", ("say_hello.exec",), ("listen.exec",)) in s
    assert ("", ("heard",), ("ask",)) in s
    t_listen = plan.net.transition("t_listen")
    assert [plan.places[p].name for p, _ in plan.net.inhibitors(t_listen)] == ["ask"]
    events, _, _ = run(plan, 12, conditions={"spoke": [(1, 99)]})
    assert events["2"] == [["start", "say_hello"]]


def test_raw_errors_are_located() -> None:
    assert error_of("raw:\n  places:\n    - {id: a}\n    - {id: a}\n") == (
        "plan.yaml:4:12: id 'a' is used twice in `raw:` (first at line 3)"
    )
    assert error_of("raw:\n  places: [{id: a}]\n  transitions: [{id: t}]\n  arcs: [[a, tt]]\n") == (
        "plan.yaml:4:14: arc end 'tt' is no raw place, raw transition, label or place label (did you mean 't'?)"
    )
    assert error_of("raw:\n  places: [{id: a}, {id: b}]\n  arcs: [[a, b]]\n") == (
        "plan.yaml:3:10: an arc joins a place and a transition, not two places"
    )
    assert error_of("raw:\n  places: [{id: a, lable: x}]\n") == (
        "plan.yaml:2:20: unknown key 'lable' in a raw place (did you mean 'label'?)"
    )
    bad_guard = "raw:\n  places: [{id: a, label: x.exec}]\n  transitions: [{id: t, label: '[a b] x.end'}]\n"
    assert error_of(bad_guard).startswith("plan.yaml:3:17: guard [a b] does not parse")


def test_a_subplan_is_an_action_place_named_after_the_plan_it_runs(tmp_path: Path) -> None:
    write(tmp_path, "fetch.yaml", "steps: [grab, {fail: dropped}]\n")
    parent = write(
        tmp_path,
        "main.yaml",
        """
        steps:
          - subplan: fetch
            params: {item: box}
            on_fail: [apologise]
          - done
        """,
    )
    plan = load_plan(parent)
    assert plan.place_named("fetch.exec").params == {"item": "box"}
    assert shape(plan)[:3] == [
        ("fetch.start", ("init",), ("fetch.exec",)),
        ("fetch.end", ("fetch.exec",), ("p1",)),
        ("[(and fetch.failed (not fetch.finished))] fetch.fail", ("fetch.exec",), ("p2",)),
    ]
    assert set(plan.subplans) == {"fetch"}
    events, result, _ = run(plan)
    assert events["2"] == [["start", "grab"]]
    assert [action for step in events.values() for kind, action in step if kind == "start"] == [
        "grab",
        "apologise",
        "done",
    ]
    assert result == "goal"


def test_a_subplan_file_elsewhere_is_recorded_in_meta(tmp_path: Path) -> None:
    (tmp_path / "common").mkdir()
    write(tmp_path, "common/fetch_all.yaml", "steps: [grab]\n")
    parent = write(tmp_path, "main.yaml", "steps:\n  - subplan: fetch\n    file: common/fetch_all.yaml\n")
    plan = read_yaml_plan(parent.read_bytes(), str(parent))
    assert plan.meta.subplan_files == {"fetch": "common/fetch_all.yaml"}
    assert plan.actions == ["fetch"]


def test_unknown_subplans_and_cycles_are_errors(tmp_path: Path) -> None:
    parent = write(tmp_path, "main.yaml", "steps:\n  - subplan: fecth\n")
    with pytest.raises(PlanError, match=r"main.yaml:2:14: no sub-plan 'fecth' beside the plan"):
        read_yaml_plan(parent.read_bytes(), str(parent))
    parent.write_text("steps:\n  - subplan: x\n    file: lib/x.yaml\n")
    with pytest.raises(PlanError, match=r"main.yaml:3:11: no sub-plan file .*lib/x.yaml"):
        read_yaml_plan(parent.read_bytes(), str(parent))
    parent.write_text("steps:\n  - subplan: main\n")
    with pytest.raises(PlanError, match="main.yaml:2:14: plan 'main' cannot run itself as a sub-plan"):
        read_yaml_plan(parent.read_bytes(), str(parent))
    write(tmp_path, "a.yaml", "steps: [{subplan: b}]\n")
    write(tmp_path, "b.yaml", "steps: [{subplan: a}]\n")
    with pytest.raises(PlanError, match=r"sub-plan 'a' includes itself \(a -> b -> a\)"):
        load_plan(tmp_path / "a.yaml")


def test_inline_rules_are_woven_and_the_choice_spec_survives() -> None:
    plan = plan_of(
        """
        steps:
          - choice: next
            options:
              - option: goA
                do: [{action: goto, params: {to: a}}]
              - option: goB
                do: [{action: goto, params: {to: b}}]
          - bye
        rules:
          - if: visitorLeft
            during: goto*
            do: [sorry, {fail_plan: abandoned}]
        """
    )
    [cp] = plan.choice_points
    assert {o: plan.transitions[t].name for o, (t,) in cp.options.items()} == {
        "goA": "goto_a.start",
        "goB": "goto_b.start",
    }
    assert any(t.name == "goto_a.interrupt [visitorLeft]" for t in plan.transitions)
    events, result, outcome = run(plan, conditions={"visitorLeft": [(2, 2)]})
    assert events["2"] == [["interrupt", "goto_a"]] and (result, outcome) == ("fail", "abandoned")


def test_rules_file_beside_the_plan(tmp_path: Path) -> None:
    write(tmp_path, "guard.er", "*if* lowbattery *during* goto *do* dock; fail_plan\n")
    path = write(tmp_path, "p.yaml", "rules_file: guard.er\nsteps:\n  - action: goto\n    params: {to: a}\n")
    plan = read_yaml_plan(path.read_bytes(), str(path))
    assert any("[lowbattery]" in t.name and "goto_a.interrupt" in t.name for t in plan.transitions)
    path.write_text("rules_file: gaurd.er\nsteps: [a]\n")
    with pytest.raises(PlanError, match=r"p.yaml:1:13: no rules file"):
        read_yaml_plan(path.read_bytes(), str(path))


def test_rule_errors_keep_their_location() -> None:
    message = error_of("steps: [a]\nrules:\n  - x\n")
    assert message.startswith("plan.yaml:3:5: ")
