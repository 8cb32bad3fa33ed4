"""Choice points in YAML plans: the spec the learning layer reads, the option transitions,
the static default as document order, at-most-once options and `otherwise`."""

from __future__ import annotations

from pnpy.core.executable import scripted_factory
from pnpy.core.executor import Choice, Executor
from pnpy.tools.dryrun import WindowConditions
from tests.helpers.yamlplan import plan_of, run, shape

MORE = """
conditions: [visitorAsked]
steps:
  - describe
  - choice: more
    default:
      if: visitorAsked
      then: describeMore
      else: moveOn
    options:
      - describeMore
      - option: moveOn
        do: [nextExhibit]
      - option: stop
        do: [{fail: stopped}]
"""


def test_choice_spec_names_the_option_transitions_and_the_default_rule() -> None:
    plan = plan_of(MORE)
    [cp] = plan.choice_points
    assert cp.name == "more"
    assert cp.default == "moveOn"
    assert cp.location is not None and (cp.location.line, cp.location.column) == (5, 5)
    assert cp.meta.place == "more"
    assert [(str(r.guard), r.option) for r in cp.meta.default_rules] == [("visitorAsked", "describeMore")]
    assert cp.meta.once_places == {}
    assert cp.meta.option_actions == {"moveOn": "nextExhibit", "describeMore": "describeMore", "stop": None}
    labels = {name: plan.transitions[t].name for name, (t,) in cp.options.items()}
    assert labels == {"moveOn": "nextExhibit.start", "describeMore": "describeMore.start", "stop": "stop"}
    choice_place = plan.place_named("more").index
    for (t,) in cp.options.values():
        assert [p for p, _ in plan.net.inputs(t)] == [choice_place]
        assert plan.transitions[t].guard_text is None


def test_the_unconditional_default_comes_first_so_document_order_is_the_default() -> None:
    plan = plan_of(MORE)
    [cp] = plan.choice_points
    order = sorted(cp.options, key=lambda name: cp.options[name][0])
    assert order == ["moveOn", "describeMore", "stop"]
    events, result, _ = run(plan)
    assert events["4"] == [["start", "nextExhibit"]]
    assert result == "goal"


def test_without_a_default_the_first_listed_option_is_the_default() -> None:
    plan = plan_of(
        """
        steps:
          - choice: pick
            options: [b, a]
        """
    )
    [cp] = plan.choice_points
    assert cp.default == "b"
    assert cp.options["b"][0] < cp.options["a"][0]
    assert run(plan)[0]["1"] == [["start", "b"]]


def test_cases_default_rule() -> None:
    plan = plan_of(
        """
        steps:
          - choice: pick
            default:
              cases:
                - if: tired
                  then: rest
                - if: (and bored (not tired))
                  then: play
                - else: work
            options: [play, rest, work]
        """
    )
    [cp] = plan.choice_points
    assert cp.default == "work"
    assert [(str(r.guard), r.option) for r in cp.meta.default_rules] == [("tired", "rest"), ("(and bored (not tired))", "play")]
    assert sorted(cp.options, key=lambda n: cp.options[n]) == ["work", "play", "rest"]


def test_a_choice_policy_sees_exactly_the_option_transitions() -> None:
    plan = plan_of(MORE)
    [cp] = plan.choice_points
    seen: list[tuple[int, ...]] = []

    class PickStop:
        name = "test"

        def choose(self, choice: Choice) -> int:
            seen.append(choice.candidates)
            return cp.options["stop"][0]

    ex = Executor(plan, scripted_factory({}), WindowConditions({}), policy=PickStop())
    assert ex.run(20) == "fail" and ex.outcome == "stopped"
    assert seen == [tuple(sorted(t for (t,) in cp.options.values()))]


def test_an_option_that_starts_with_a_branch_gets_its_own_option_transition() -> None:
    plan = plan_of(
        """
        steps:
          - choice: c
            options:
              - option: careful
                do:
                  - if: obstacle
                    then: [wait_a_bit]
                  - go
              - go
        """
    )
    [cp] = plan.choice_points
    (t,) = cp.options["careful"]
    assert plan.transitions[t].name == "careful"
    assert shape(plan)[t] == ("careful", ("init",), ("p1",))  # the choice place was already `init`
    assert cp.meta.option_actions["careful"] is None


ONCE = """
steps:
  - label: hall
  - choice: next
    options:
      - option: room1
        once: true
        do: [visit1, {goto: hall}]
      - option: room2
        once: true
        do: [visit2, {goto: hall}]
      - option: leave
        do: [bye]
"""


def test_once_options_consume_an_available_place_and_mark_a_done_place() -> None:
    plan = plan_of(ONCE)
    [cp] = plan.choice_points
    assert cp.meta.once_places == {
        "room1": ("room1_available", "room1_done"),
        "room2": ("room2_available", "room2_done"),
    }
    assert plan.meta.state.visited == {"room1": "room1_done", "room2": "room2_done"}
    (t1,) = cp.options["room1"]
    assert shape(plan)[t1] == ("visit1.start", ("hall", "room1_available"), ("visit1.exec", "room1_done"))
    initial = plan.net.initial
    assert initial[plan.place_named("room1_available").index] == 1
    assert initial[plan.place_named("room1_done").index] == 0


def test_once_options_are_taken_at_most_once_per_run() -> None:
    plan = plan_of(ONCE)
    events, result, _ = run(plan)
    starts = [action for step in events.values() for kind, action in step if kind == "start"]
    assert starts == ["visit1", "visit2", "bye"]
    assert result == "goal"


def test_once_is_plan_wide_per_option_name() -> None:
    plan = plan_of(
        """
        steps:
          - choice: first
            options:
              - {option: a, once: true}
              - {option: b, once: true}
          - choice: second
            options:
              - {option: a, once: true}
              - {option: b, once: true}
        """
    )
    first, second = plan.choice_points
    assert first.meta.once_places == second.meta.once_places
    assert len([p for p in plan.places if p.name.endswith("_available")]) == 2
    events, result, _ = run(plan)
    assert events["1"] == [["start", "a"]] and events["4"] == [["start", "b"]] and result == "goal"


def test_otherwise_fires_only_when_every_once_option_is_used_up() -> None:
    plan = plan_of(
        """
        steps:
          - label: hall
          - choice: next
            options:
              - {option: room1, once: true, do: [visit1, {goto: hall}]}
              - {option: room2, once: true, do: [visit2, {goto: hall}]}
            otherwise: [bye]
        """
    )
    [cp] = plan.choice_points
    assert cp.meta.otherwise is True
    (t,) = cp.options["otherwise"]
    inhibitors = sorted(plan.places[p].name for p, _ in plan.net.inhibitors(t))
    assert inhibitors == ["room1_available", "room2_available"]
    assert plan.warnings == []
    events, result, _ = run(plan)
    starts = [action for step in events.values() for kind, action in step if kind == "start"]
    assert starts == ["visit1", "visit2", "bye"] and result == "goal"


def test_a_choice_that_can_run_out_of_once_options_is_a_warning() -> None:
    plan = plan_of(
        """
        steps:
          - label: hall
          - choice: next
            options:
              - {option: room1, once: true, do: [visit1, {goto: hall}]}
              - {option: room2, once: true, do: [visit2, {goto: hall}]}
        """
    )
    [warning] = plan.warnings
    assert warning.severity == "warning"
    assert "'next'" in warning.message and "otherwise" in warning.message
    assert (warning.location.line, warning.location.column) == (4, 5)
    assert run(plan)[1] == "running"


def test_a_choice_of_once_options_reached_once_is_not_a_warning() -> None:
    plan = plan_of(
        """
        steps:
          - choice: first
            options:
              - {option: a, once: true}
              - {option: b, once: true}
        """
    )
    assert plan.warnings == []


def test_goto_may_name_a_choice_point() -> None:
    plan = plan_of(
        """
        steps:
          - label: start_here
          - choice: again
            options:
              - option: more
                do: [a, {goto: again}]
              - b
        """
    )
    (t,) = plan.choice_points[0].options["more"]
    end_of_a = [tr for tr in plan.transitions if tr.name == "a.end"][0]
    assert [plan.places[p].name for p, _ in plan.net.outputs(end_of_a.index)] == ["start_here"]
    assert plan.choice_points[0].meta.place == "start_here"


WHEN = MORE.replace("      - describeMore\n", "      - option: describeMore\n        when: visitorAsked\n")
"""`MORE` with describing more offered only when the visitor asked."""
assert WHEN != MORE


def test_an_option_with_when_is_guarded_and_the_others_are_not() -> None:
    plan = plan_of(WHEN)
    [cp] = plan.choice_points
    guards = {name: plan.transitions[t].guard_text for name, (t,) in cp.options.items()}
    assert guards == {"describeMore": "visitorAsked", "moveOn": None, "stop": None}


def test_a_policy_is_offered_an_option_with_when_only_while_its_guard_holds() -> None:
    plan = plan_of(WHEN)
    [cp] = plan.choice_points
    more = cp.options["describeMore"][0]

    class Record:
        name = "test"

        def __init__(self) -> None:
            self.seen: list[tuple[int, ...]] = []

        def choose(self, choice: Choice) -> int:
            self.seen.append(choice.candidates)
            return choice.candidates[0]

    for asked, offered in ((False, False), (True, True)):
        policy = Record()
        windows = {"visitorAsked": [(1, 100)]} if asked else {}
        ex = Executor(plan, scripted_factory({}), WindowConditions(windows), policy=policy)
        ex.run(20)
        assert policy.seen and (more in policy.seen[0]) is offered


def test_the_static_default_skips_an_option_whose_when_does_not_hold() -> None:
    plan = plan_of(
        """
        conditions: [visitorAsked]
        steps:
          - choice: more
            default: describeMore
            options:
              - option: describeMore
                when: visitorAsked
              - moveOn
        """
    )
    assert run(plan)[0]["1"] == [["start", "moveOn"]]
    assert run(plan, conditions={"visitorAsked": [(1, 5)]})[0]["1"] == [["start", "describeMore"]]


def test_when_names_only_declared_conditions() -> None:
    from tests.helpers.yamlplan import error_of

    message = error_of(
        """
        conditions: [visitorAsked]
        steps:
          - choice: more
            options:
              - option: describeMore
                when: visitorAskd
              - moveOn
        """
    )
    assert "visitorAskd" in message and "plan.yaml:7:" in message
