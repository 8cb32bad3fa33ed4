"""The YAML plan language, construct by construct: the net it compiles to, and how that net
behaves in a dry run (docs/semantics.md §6: actions take 2 steps unless told otherwise)."""

from __future__ import annotations

from pnpy.core.plan_meta import StateSpec
from tests.helpers.yamlplan import plan_of, run, shape


def test_sequence_of_actions_ends_in_the_goal() -> None:
    plan = plan_of(
        """
        steps:
          - greet
          - action: goto
            params: {to: kitchen, speed: 2}
        """
    )
    assert plan.name == "plan"
    assert shape(plan) == [
        ("greet.start", ("init",), ("greet.exec",)),
        ("greet.end", ("greet.exec",), ("p1",)),
        ("goto_kitchen_2.start", ("p1",), ("goto_kitchen_2.exec",)),
        ("goto_kitchen_2.end", ("goto_kitchen_2.exec",), ("goal",)),
    ]
    assert plan.net.initial[plan.place_named("init").index] == 1
    assert plan.place_named("goto_kitchen_2.exec").params == {"to": "kitchen", "speed": 2}
    assert plan.actions == ["greet", "goto_kitchen_2"]
    events, result, outcome = run(plan)
    assert events == {
        "1": [["start", "greet"]],
        "3": [["end", "greet"]],
        "4": [["start", "goto_kitchen_2"]],
        "6": [["end", "goto_kitchen_2"]],
    }
    assert (result, outcome) == ("goal", "goal")


def test_executable_names_take_values_as_written_and_name_overrides() -> None:
    plan = plan_of(
        """
        steps:
          - action: say
            params: {answer: no, n: -1}
          - action: say
            name: say_welcome
            params: {text: "Welcome to the museum"}
            timeout: 20
        """
    )
    assert plan.actions == ["say_no_-1", "say_welcome"]
    assert plan.place_named("say_no_-1.exec").params == {"answer": False, "n": -1}
    assert plan.place_named("say_welcome.exec").params == {"text": "Welcome to the museum", "timeout": 20}


def test_sensing_branches_end_the_action_on_the_first_guard_that_holds() -> None:
    plan = plan_of(
        """
        steps:
          - sense: look
            if: person
            then: [greet]
            else: [{fail: nobody}]
        """
    )
    assert shape(plan) == [
        ("look.start", ("init",), ("look.exec",)),
        ("[person] look.end", ("look.exec",), ("p1",)),
        ("greet.start", ("p1",), ("greet.exec",)),
        ("greet.end", ("greet.exec",), ("goal",)),
        ("[(not person)] look.end", ("look.exec",), ("nobody fail",)),
    ]
    events, result, outcome = run(plan, conditions={"person": [(2, 2)]})
    assert events == {
        "1": [["start", "look"]],
        "2": [["end", "look"]],
        "3": [["start", "greet"]],
        "5": [["end", "greet"]],
    }
    assert (result, outcome) == ("goal", "goal")
    events, result, outcome = run(plan)
    assert events == {"1": [["start", "look"]], "2": [["end", "look"]]}
    assert (result, outcome) == ("fail", "nobody")


def test_cases_are_first_match_with_an_else() -> None:
    plan = plan_of(
        """
        steps:
          - sense: look
            cases:
              - if: red
                then: [r]
              - if: green
                then: [g]
              - else: [other]
        """
    )
    guards = [label for label, _, _ in shape(plan) if label.endswith("look.end")]
    assert guards == [
        "[red] look.end",
        "[(and green (not red))] look.end",
        "[(and (not red) (not green))] look.end",
    ]
    both = {"red": [(1, 9)], "green": [(1, 9)]}
    assert run(plan, conditions=both)[0]["3"] == [["start", "r"]]
    assert run(plan, conditions={"green": [(1, 9)]})[0]["3"] == [["start", "g"]]
    assert run(plan)[0]["3"] == [["start", "other"]]


def test_if_without_else_goes_on_when_the_guard_is_false() -> None:
    plan = plan_of(
        """
        steps:
          - if: obstacle
            then: [wait_a_bit]
          - move
        """
    )
    assert shape(plan) == [
        ("[obstacle]", ("init",), ("p1",)),
        ("wait_a_bit.start", ("p1",), ("wait_a_bit.exec",)),
        ("wait_a_bit.end", ("wait_a_bit.exec",), ("p2",)),
        ("[(not obstacle)]", ("init",), ("p2",)),
        ("move.start", ("p2",), ("move.exec",)),
        ("move.end", ("move.exec",), ("goal",)),
    ]
    assert run(plan)[0] == {"2": [["start", "move"]], "4": [["end", "move"]]}
    assert run(plan, conditions={"obstacle": [(1, 1)]})[0]["2"] == [["start", "wait_a_bit"]]


def test_guards_accept_the_infix_extension_and_print_canonically() -> None:
    plan = plan_of(
        """
        steps:
          - if: "!busy && visitorHere"
            then: [greet]
        """
    )
    assert shape(plan)[0][0] == "[(and (not busy) visitorHere)]"


def test_while_loop_repeats_its_body_while_the_guard_holds() -> None:
    plan = plan_of(
        """
        steps:
          - while: more
            do: [say]
          - done
        """
    )
    assert shape(plan) == [
        ("[more]", ("init",), ("p1",)),
        ("say.start", ("p1",), ("say.exec",)),
        ("say.end", ("say.exec",), ("init",)),
        ("[(not more)]", ("init",), ("p2",)),
        ("done.start", ("p2",), ("done.exec",)),
        ("done.end", ("done.exec",), ("goal",)),
    ]
    events, result, _ = run(plan, conditions={"more": [(1, 4)]})
    assert events == {"2": [["start", "say"]], "4": [["end", "say"]], "6": [["start", "done"]], "8": [["end", "done"]]}
    assert result == "goal"


def test_loop_forever_left_through_a_goal() -> None:
    plan = plan_of(
        """
        steps:
          - loop:
              - patrol
              - if: tired
                then: [{goal: rested}]
        """
    )
    assert shape(plan) == [
        ("patrol.start", ("init",), ("patrol.exec",)),
        ("patrol.end", ("patrol.exec",), ("p1",)),
        ("[tired]", ("p1",), ("rested goal",)),
        ("[(not tired)]", ("p1",), ("init",)),
    ]
    events, result, outcome = run(plan, conditions={"tired": [(8, 8)]})
    assert [e for e in events.values()] == [[["start", "patrol"]], [["end", "patrol"]]] * 2
    assert (result, outcome) == ("goal", "rested")


def test_labels_and_goto_make_loops_without_extra_hops() -> None:
    plan = plan_of(
        """
        steps:
          - label: top
          - a
          - if: again
            then: [{goto: top}]
          - b
        """
    )
    assert shape(plan) == [
        ("", ("init",), ("top",)),
        ("a.start", ("top",), ("a.exec",)),
        ("a.end", ("a.exec",), ("p1",)),
        ("[again]", ("p1",), ("top",)),
        ("[(not again)]", ("p1",), ("p2",)),
        ("b.start", ("p2",), ("b.exec",)),
        ("b.end", ("b.exec",), ("goal",)),
    ]
    top = plan.place_named("top")
    assert top.label.names == ("top",) and top.action is None and plan.meta.labels == {"top": top.id}
    events, _, _ = run(plan, conditions={"again": [(5, 5)]})
    assert events["2"] == [["start", "a"]] and events["6"] == [["start", "a"]] and events["10"] == [["start", "b"]]


def test_goto_may_jump_forward_and_to_init() -> None:
    plan = plan_of(
        """
        steps:
          - if: skip
            then: [{goto: tail}]
          - a
          - if: restart
            then: [{goto: init}]
          - label: tail
          - b
        """
    )
    labels = [label for label, _, _ in shape(plan)]
    assert ("[skip]", ("init",), ("tail",)) in shape(plan)
    assert ("[restart]", ("p2",), ("init",)) in shape(plan)
    assert labels.count("") == 0
    assert run(plan, conditions={"skip": [(1, 1)]})[0] == {"2": [["start", "b"]], "4": [["end", "b"]]}


def test_parallel_branches_fork_and_join() -> None:
    plan = plan_of(
        """
        steps:
          - parallel:
              - [a]
              - [b, c]
          - d
        """
    )
    assert shape(plan) == [
        ("fork", ("init",), ("p1", "p2")),
        ("a.start", ("p1",), ("a.exec",)),
        ("a.end", ("a.exec",), ("p3",)),
        ("b.start", ("p2",), ("b.exec",)),
        ("b.end", ("b.exec",), ("p4",)),
        ("c.start", ("p4",), ("c.exec",)),
        ("c.end", ("c.exec",), ("p5",)),
        ("join", ("p3", "p5"), ("p6",)),
        ("d.start", ("p6",), ("d.exec",)),
        ("d.end", ("d.exec",), ("goal",)),
    ]
    events, result, _ = run(plan, durations={"a": 1})
    assert events == {
        "2": [["start", "a"], ["start", "b"]],
        "3": [["end", "a"]],
        "4": [["end", "b"]],
        "5": [["start", "c"]],
        "7": [["end", "c"]],
        "9": [["start", "d"]],
        "11": [["end", "d"]],
    }
    assert result == "goal"


def test_named_outcomes_share_one_place_each() -> None:
    plan = plan_of(
        """
        outcomes: {goal: [ended], fail: [stopped, abandoned]}
        steps:
          - sense: check
            cases:
              - if: left
                then: [{fail: abandoned}]
              - if: stop
                then: [sorry, {fail: stopped}]
          - if: bored
            then: [{fail: abandoned}]
          - endTour
        """
    )
    outcomes = {p.name: p.outcome for p in plan.places if p.outcome}
    assert outcomes == {"abandoned fail": "abandoned", "stopped fail": "stopped", "ended goal": "ended"}
    assert plan.meta.outcomes == {"goal": ["ended"], "fail": ["stopped", "abandoned"]}
    assert run(plan)[1:] == ("goal", "ended")
    assert run(plan, conditions={"left": [(2, 2)]})[1:] == ("fail", "abandoned")
    assert run(plan, conditions={"stop": [(2, 2)]})[1:] == ("fail", "stopped")
    assert run(plan, conditions={"bored": [(3, 3)]})[1:] == ("fail", "abandoned")


def test_plain_goal_and_fail_steps() -> None:
    plan = plan_of(
        """
        steps:
          - if: ok
            then: [goal]
            else: [fail]
        """
    )
    assert shape(plan) == [("[ok]", ("init",), ("goal",)), ("[(not ok)]", ("init",), ("fail",))]
    assert run(plan)[1:] == ("fail", "fail")


def test_action_timeout_and_failure_handlers() -> None:
    plan = plan_of(
        """
        steps:
          - action: goto
            params: {to: hall}
            timeout: 30
            on_timeout: [apologise]
            on_fail: [{fail: broken}]
          - a
        """
    )
    assert shape(plan)[:6] == [
        ("goto_hall.start", ("init",), ("goto_hall.exec",)),
        ("goto_hall.end", ("goto_hall.exec",), ("p1",)),
        (
            "[(and timeout_goto_hall_30 (not goto_hall.finished))] goto_hall.interrupt",
            ("goto_hall.exec",),
            ("p2",),
        ),
        ("apologise.start", ("p2",), ("apologise.exec",)),
        ("apologise.end", ("apologise.exec",), ("p1",)),
        ("[(and goto_hall.failed (not goto_hall.finished))] goto_hall.fail", ("goto_hall.exec",), ("broken fail",)),
    ]
    assert plan.place_named("goto_hall.exec").params == {"to": "hall", "timeout": 30}
    timed_out = {"timeout_goto_hall_30": [(4, 99)]}
    events, result, _ = run(plan, durations={"goto_hall": 10}, conditions=timed_out)
    assert events == {
        "1": [["start", "goto_hall"]],
        "4": [["interrupt", "goto_hall"]],
        "5": [["start", "apologise"]],
        "7": [["end", "apologise"]],
        "8": [["start", "a"]],
        "10": [["end", "a"]],
    }
    assert result == "goal"
    assert run(plan)[0]["3"] == [["end", "goto_hall"]]


def test_wait_for_a_condition_with_and_without_timeout() -> None:
    plan = plan_of(
        """
        steps:
          - wait: ready
          - wait: arrived
            timeout: 30
            on_timeout: [{fail: abandoned}]
          - a
        """
    )
    assert shape(plan) == [
        ("[ready]", ("init",), ("p1",)),
        ("wait_30.start", ("p1",), ("wait_30.exec",)),
        ("[arrived] wait_30.end", ("wait_30.exec",), ("p2",)),
        ("[(and wait_30.finished (not arrived))] wait_30.end", ("wait_30.exec",), ("abandoned fail",)),
        ("a.start", ("p2",), ("a.exec",)),
        ("a.end", ("a.exec",), ("goal",)),
    ]
    assert plan.place_named("wait_30.exec").params == {"seconds": 30}
    assert run(plan)[0] == {}
    ready = {"ready": [(1, 1)]}
    assert run(plan, conditions=ready)[1:] == ("fail", "abandoned")
    events, result, _ = run(plan, durations={"wait_30": 9}, conditions={**ready, "arrived": [(4, 4)]})
    assert events == {
        "2": [["start", "wait_30"]],
        "4": [["end", "wait_30"]],
        "5": [["start", "a"]],
        "7": [["end", "a"]],
    }
    assert result == "goal"


def test_do_groups_steps() -> None:
    plan = plan_of(
        """
        steps:
          - do: [a, b]
          - do: []
          - c
        """
    )
    assert [label for label, _, _ in shape(plan)] == ["a.start", "a.end", "b.start", "b.end", "c.start", "c.end"]
    events, result, _ = run(plan)
    assert [e for step in events.values() for e in step] == [
        ["start", "a"],
        ["end", "a"],
        ["start", "b"],
        ["end", "b"],
        ["start", "c"],
        ["end", "c"],
    ]
    assert result == "goal"


def test_plan_name_description_and_conditions_go_to_meta() -> None:
    plan = plan_of(
        """
        plan: greeter
        description: Greets whoever comes.
        conditions: [person]
        state:
          places: [waiting]
          conditions: [person]
        steps:
          - label: waiting
          - wait: person
          - greet
        """,
        "some/dir/greeter.v2.yaml",
    )
    assert plan.name == "greeter"
    assert plan.source == "some/dir/greeter.v2.yaml"
    assert plan.meta.description == "Greets whoever comes."
    assert plan.meta.conditions == ["person"]
    assert plan.meta.state == StateSpec(places={"waiting": "waiting"}, conditions=["person"], visited={})
    assert plan_of("steps: [a]", "dir/tour.v2.yaml").name == "tour"


def test_fractional_timeouts_and_the_built_in_time_conditions() -> None:
    plan = plan_of(
        """
        conditions: [ready]
        steps:
          - action: say
            params: {phrase: hi}
            timeout: 2.5
            on_timeout: [{fail: slow}]
          - if: ready and not say_hi.elapsed>9
            then: [go]
        """
    )
    assert plan.place_named("say_hi.exec").params == {"phrase": "hi", "timeout": 2.5}
    assert "[(and timeout_say_hi_2.5 (not say_hi.finished))] say_hi.interrupt" in [t.name for t in plan.transitions]
    assert plan.external_atoms() == {"ready", "timeout_say_hi_2.5", "say_hi.elapsed>9"}
