"""Weaving rules into nets: every rule kind with every ending, checked on the woven net and
on what a dry run of it does step by step."""

from __future__ import annotations

import pytest

from pnpy.core.diagnostics import Location, PlanError
from pnpy.core.executable import ScriptedExecutable
from pnpy.core.executor import Executor
from pnpy.core.plan import Plan, PlanBuilder
from pnpy.exec_rules import apply_rules, parse_rules_yaml, weave
from pnpy.formats.textplan import read_text_plan
from pnpy.tools.dryrun import DryRunRecord, WindowConditions, dry_run

# go_A 1-3, pre_P 4-6, act_B 7-9, end_C 10-12, goal at 12 (every action takes 2 steps)
BASE = "go_A; LABEL_mid; pre_P; act_B; end_C"


def plan_with(rules: str, text: str = BASE) -> Plan:
    return read_text_plan(text.encode(), "w.plan", sidecar=False, rules=parse_rules_yaml(rules.encode(), "r.yaml"))


def ev(*lines: str) -> dict[str, list[list[str]]]:
    """`"7 start act_B"`... -> the events part of a normal form."""
    out: dict[str, list[list[str]]] = {}
    for line in lines:
        step, kind, action = line.split()
        out.setdefault(step, []).append([kind, action])
    return {k: sorted(v) for k, v in out.items()}


HEAD = ("1 start go_A", "3 end go_A", "4 start pre_P", "6 end pre_P")


def labels(plan: Plan) -> list[tuple[str, list[str], list[str]]]:
    """(label, input place labels, output place labels) of every transition."""
    net = plan.net
    return [
        (
            t.name,
            sorted(plan.places[p].name for p, _ in net.inputs(t.index)),
            sorted(plan.places[p].name for p, _ in net.outputs(t.index)),
        )
        for t in plan.transitions
    ]


def test_base_plan_without_rules() -> None:
    rec = dry_run(plan_with("rules: []"), 30)
    assert rec.normal_form() == {
        "events": ev(*HEAD, "7 start act_B", "9 end act_B", "10 start end_C", "12 end end_C"),
        "result": "goal",
    }


# -- during ---------------------------------------------------------------------------------

DURING_HEAD = (*HEAD, "7 start act_B", "8 interrupt act_B", "9 start fix_R", "11 end fix_R")

DURING_CASES = {
    "skip_action": (("13 start end_C", "15 end end_C"), "goal", None),
    "restart_action": (("13 start act_B", "15 end act_B", "16 start end_C", "18 end end_C"), "goal", None),
    "restart_plan": (
        ("13 start go_A", "15 end go_A", "16 start pre_P", "18 end pre_P", "19 start act_B", "21 end act_B",
         "22 start end_C", "24 end end_C"),
        "goal",
        None,
    ),
    "fail_plan": ((), "fail", "fail"),
    "{fail_plan: stopped}": ((), "fail", "stopped"),
    "goal": ((), "goal", "goal"),
    "{goto: mid}": (
        ("13 start pre_P", "15 end pre_P", "16 start act_B", "18 end act_B", "19 start end_C", "21 end end_C"),
        "goal",
        None,
    ),
}


@pytest.mark.parametrize("ending", list(DURING_CASES))
def test_during_rule_each_ending(ending: str) -> None:
    plan = plan_with(f"rules:\n  - {{if: c, during: act, do: [fix_R, {ending}]}}\n")
    tail, result, outcome = DURING_CASES[ending]
    rec = dry_run(plan, 30, conditions={"c": [(8, 8)]})
    assert rec.normal_form() == {"events": ev(*DURING_HEAD, *tail), "result": result}
    if outcome:
        assert rec.outcome == outcome
    woven = labels(plan)
    assert ("act_B.interrupt [c]", ["act_B.exec"], [p for p in woven if p[0] == "fix_R.start"][0][1]) in woven


def test_during_rule_net_shape() -> None:
    plan = plan_with("rules:\n  - {if: (and c (not d)), during: act*, do: [fix_R, skip_action]}\n")
    (interrupt,) = [t for t in labels(plan) if "interrupt" in t[0]]
    assert interrupt[0] == "act_B.interrupt [(and c (not d))]" and interrupt[1] == ["act_B.exec"]
    entry = interrupt[2]
    assert ("fix_R.start", entry, ["fix_R.exec"]) in labels(plan)
    (end,) = [t for t in labels(plan) if t[0] == "fix_R.end"]
    # skip_action: an unlabelled transition from the recovery's last place to act_B's next place
    after_act = [t[2] for t in labels(plan) if t[0] == "act_B.end"][0]
    assert ("", end[2], after_act) in labels(plan)
    # the rule's transitions come after the plan's, so a finishing act_B ends before it is interrupted
    names = [t.name for t in plan.transitions]
    assert names.index("act_B.end") < names.index("act_B.interrupt [(and c (not d))]")


def test_during_rule_without_recovery_actions() -> None:
    plan = plan_with("rules:\n  - {if: c, during: act, do: skip_action}\n  - {if: d, during: pre, do: fail_plan}\n")
    rec = dry_run(plan, 30, conditions={"c": [(8, 8)]})
    # interrupt at 8 -> I place; its unlabelled transition to the place after act_B at 9
    assert rec.normal_form()["events"] == ev(*HEAD, "7 start act_B", "8 interrupt act_B", "10 start end_C", "12 end end_C")
    rec = dry_run(plan, 30, conditions={"d": [(5, 5)]})
    # fail_plan with nothing to run: the interrupt goes straight into the fail place
    events = ev("1 start go_A", "3 end go_A", "4 start pre_P", "5 interrupt pre_P")
    assert rec.normal_form() == {"events": events, "result": "fail"}


def test_one_fail_place_per_outcome() -> None:
    plan = plan_with(
        "rules:\n"
        "  - {if: a, during: go, do: [say_x, fail_plan]}\n"
        "  - {if: b, during: pre, do: [fail_plan]}\n"
        "  - {if: c, during: act, do: [{fail_plan: stopped}]}\n"
        "  - {if: d, during: end, do: [say_y, {fail_plan: stopped}]}\n"
        "  - {if: e, during: end, do: [goal]}\n"
    )
    fails = sorted(p.name for p in plan.places if p.label.fail)
    assert fails == ["fail", "stopped fail"]
    assert [p.name for p in plan.places if p.label.goal] == ["goal"]
    assert {p.outcome for p in plan.places if p.label.fail} == {"fail", "stopped"}


# -- before ---------------------------------------------------------------------------------

BEFORE_CASES = {
    # act_B would start at 7; c false then -> [(not c)] at 7, fix_R 8-10, back at 11
    "skip_action": (("12 start end_C", "14 end end_C"), "goal"),
    "restart_action": (("12 start act_B", "14 end act_B", "15 start end_C", "17 end end_C"), "goal"),
    "restart_plan": (("12 start go_A", "14 end go_A", "15 start pre_P", "17 end pre_P", "18 start act_B",
                      "20 end act_B", "21 start end_C", "23 end end_C"), "goal"),
    "fail_plan": ((), "fail"),
    "goal": ((), "goal"),
    "{goto: mid}": (("12 start pre_P", "14 end pre_P", "15 start act_B", "17 end act_B", "18 start end_C",
                     "20 end end_C"), "goal"),
}


@pytest.mark.parametrize("ending", list(BEFORE_CASES))
def test_before_rule_each_ending(ending: str) -> None:
    plan = plan_with(f"rules:\n  - {{before: act, require: c, do: [fix_R, {ending}]}}\n")
    tail, result = BEFORE_CASES[ending]
    rec = dry_run(plan, 30, conditions={"c": [(1, 6), (12, 99)]})
    assert rec.normal_form() == {"events": ev(*HEAD, "8 start fix_R", "10 end fix_R", *tail), "result": result}
    woven = labels(plan)
    (start,) = [t for t in woven if t[0] == "act_B.start [c]"]
    (check,) = [t for t in woven if t[0] == "[(not c)]"]
    assert check[1] == start[1]  # the check takes the token act_B's start would take


def test_before_rule_holds_changes_nothing() -> None:
    plan = plan_with("rules:\n  - {before: act, if: busy, do: [fix_R, skip_action]}\n")
    assert dry_run(plan, 30).normal_form() == dry_run(plan_with("rules: []"), 30).normal_form()
    start = [t for t in labels(plan) if t[0].startswith("act_B.start")]
    check = [t for t in labels(plan) if t[0] == "[busy]"]
    assert start[0][0] == "act_B.start [(not busy)]" and check[0][1] == start[0][1]


def test_two_before_rules_on_one_action() -> None:
    plan = plan_with(
        "rules:\n  - {before: act, require: a, do: [fix_R, skip_action]}\n"
        "  - {before: act, require: b, do: [other_O, skip_action]}\n"
    )
    names = [t[0] for t in labels(plan)]
    assert "act_B.start [(and a b)]" in names and "[(not a)]" in names and "[(and a (not b))]" in names
    rec = dry_run(plan, 30, conditions={"a": [(1, 99)]})
    assert ["start", "other_O"] in rec.normal_form()["events"]["8"]


# -- after ----------------------------------------------------------------------------------

AFTER_CASES = {
    # act_B finishes at 9; ok false -> act_B.end into the recovery: fix_R 10-12, back at 13
    "skip_action": (("14 start end_C", "16 end end_C"), "goal"),
    "restart_action": (("14 start act_B", "16 end act_B", "17 start end_C", "19 end end_C"), "goal"),
    "fail_plan": ((), "fail"),
    "goal": ((), "goal"),
}


@pytest.mark.parametrize("ending", list(AFTER_CASES))
def test_after_rule_each_ending(ending: str) -> None:
    plan = plan_with(f"rules:\n  - {{after: act, ensure: ok, do: [fix_R, {ending}]}}\n")
    tail, result = AFTER_CASES[ending]
    rec = dry_run(plan, 30, conditions={"ok": [(10, 99)]})
    assert rec.normal_form() == {
        "events": ev(*HEAD, "7 start act_B", "9 end act_B", "10 start fix_R", "12 end fix_R", *tail),
        "result": result,
    }
    names = [t[0] for t in labels(plan)]
    assert "act_B.end [(and act_B.finished ok)]" in names
    assert "act_B.end [(and act_B.finished (not ok))]" in names


# -- failure --------------------------------------------------------------------------------


class Failing(ScriptedExecutable):
    """Fails one step after it starts."""

    @property
    def failed(self) -> bool:
        return self.steps >= 1

    @property
    def finished(self) -> bool:
        return False


def run_failing(plan: Plan, steps: int = 30, conditions: dict | None = None) -> DryRunRecord:
    rec = DryRunRecord()
    factory = lambda name, place: Failing(name) if name == "act_B" else ScriptedExecutable(name)  # noqa: E731
    Executor(plan, factory, WindowConditions(conditions or {}), observers=[rec]).run(steps)
    return rec


FAILURE_CASES = {
    # act_B starts at 7, fails at 8 -> act_B.fail at 8, fix_R 9-11, back at 12
    "skip_action": (("13 start end_C", "15 end end_C"), "goal"),
    "fail_plan": ((), "fail"),
    "{goal: done}": ((), "goal"),
}


@pytest.mark.parametrize("ending", list(FAILURE_CASES))
def test_failure_rule_each_ending(ending: str) -> None:
    plan = plan_with(f"rules:\n  - {{on_failure: act, do: [fix_R, {ending}]}}\n")
    tail, result = FAILURE_CASES[ending]
    rec = run_failing(plan)
    assert rec.normal_form() == {
        "events": ev(*HEAD, "7 start act_B", "8 fail act_B", "9 start fix_R", "11 end fix_R", *tail),
        "result": result,
    }
    (fail_t,) = [t for t in plan.transitions if t.name == "act_B.fail"]
    assert str(fail_t.guard) == "act_B.failed" and fail_t.default_guard


def test_failure_rule_with_condition_and_er_form() -> None:
    plan = plan_with("rules:\n  - {during: act, on: failure, if: c, do: [restart_action]}\n")
    assert "act_B.fail [(and act_B.failed c)]" in [t.name for t in plan.transitions]
    assert run_failing(plan).normal_form()["result"] == "running"  # c never holds: stuck failed
    er = read_text_plan(b"go_A; act_B ! *if* action_failed *do* fix_R; skip_action !; end_C", "e.plan", sidecar=False)
    assert "act_B.fail" in [t.name for t in er.transitions]


# -- timed actions --------------------------------------------------------------------------

TIMED = "go_A; act_B|5; end_C"


def test_during_rule_on_a_timed_action_takes_the_timer_too() -> None:
    plan = plan_with("rules:\n  - {if: c, during: act, do: [fix_R, skip_action]}\n", TIMED)
    (t,) = [t for t in labels(plan) if t[0] == "act_B.interrupt [c]"]
    assert t[1] == ["act_B.exec", "wait_5.exec"]
    rec = dry_run(plan, 30, {"act_B": 9, "wait_5": 9}, {"c": [(6, 6)]})
    # fork at 4, act_B and wait_5 start at 5, rule at 6 (only act_B is interrupted, as PNPgen;
    # the timer's token is taken too, so the executor releases wait_5 in that step)
    assert rec.normal_form() == {
        "events": ev("1 start go_A", "3 end go_A", "5 start act_B", "5 start wait_5", "6 interrupt act_B",
                     "7 start fix_R", "9 end fix_R", "11 start end_C", "13 end end_C"),
        "result": "goal",
    }
    # (the timer's token is taken without a call, as PNPgen does: the executor still holds
    # wait_5 and ends it with the plan)
    # rules never guard the timer itself
    plan = plan_with("rules:\n  - {if: c, during: '*', do: [skip_action]}\n", TIMED)
    assert not [t for t in plan.transitions if t.name.startswith("wait_5.interrupt [c")]


def test_before_and_after_rules_on_a_timed_action() -> None:
    plan = plan_with("rules:\n  - {before: act, require: c, do: [fix_R, skip_action]}\n", TIMED)
    assert "[c]" in [t.name for t in plan.transitions]  # the fork is guarded
    rec = dry_run(plan, 30)
    assert rec.normal_form()["events"]["5"] == [["start", "fix_R"]]
    plan = plan_with("rules:\n  - {after: act, ensure: ok, do: [fix_R, skip_action]}\n", TIMED)
    (t,) = [t for t in labels(plan) if "not ok" in t[0]]
    assert t[0] == "act_B.end wait_5.interrupt [(and act_B.finished (not ok))]"
    assert t[1] == ["act_B.exec", "wait_5.exec"]
    rec = dry_run(plan, 30, {"wait_5": 9})
    assert rec.normal_form()["events"]["7"] == [["end", "act_B"], ["interrupt", "wait_5"]]


def test_timed_recovery_action() -> None:
    plan = plan_with("rules:\n  - {if: c, during: act, do: [goto_home|3, skip_action]}\n")
    names = [t.name for t in plan.transitions]
    assert "wait_3.start" in names and "goto_home.interrupt []" in names
    rec = dry_run(plan, 30, {"goto_home": 9, "wait_3": 3}, {"c": [(8, 8)]})
    events = rec.normal_form()["events"]
    assert events["10"] == [["start", "goto_home"], ["start", "wait_3"]]
    assert events["13"] == [["end", "wait_3"]] and events["14"] == [["interrupt", "goto_home"]]
    assert events["16"] == [["start", "end_C"]]


# -- recovery actions that are ruled too, and errors -----------------------------------------


def test_star_marks_a_recovery_action_for_the_rules() -> None:
    plan = plan_with(
        "rules:\n  - {if: c, during: act, do: ['fix_R*', skip_action]}\n  - {if: d, during: fix, do: [goal]}\n"
    )
    assert "fix_R.interrupt [d]" in [t.name for t in plan.transitions]
    plain = plan_with("rules:\n  - {if: c, during: act, do: [fix_R, skip_action]}\n  - {if: d, during: fix, do: [goal]}\n")
    assert "fix_R.interrupt [d]" not in [t.name for t in plain.transitions]
    with pytest.raises(PlanError, match="nest more than"):
        plan_with("rules:\n  - {if: c, during: fix, do: ['fix_R*', skip_action]}\n", "fix_A")


def test_goto_an_unknown_label_is_located_at_the_rule() -> None:
    with pytest.raises(PlanError, match="no place is labelled LABEL_nowhere or nowhere") as err:
        plan_with("rules:\n  - {if: c, during: act, do: [{goto: nowhere}]}\n")
    assert (err.value.location.file, err.value.location.line) == ("r.yaml", 2)


def test_goto_a_plain_place_name() -> None:
    plan = plan_with("rules:\n  - {if: c, during: act, do: [{goto: init}]}\n")
    rec = dry_run(plan, 30, conditions={"c": [(8, 8)]})
    assert rec.normal_form()["events"]["10"] == [["start", "go_A"]]


def test_skip_needs_one_place_after() -> None:
    builder = PlanBuilder("s", "s.pnml")
    loc = Location("s.pnml", 1)
    builder.add_place("p0", "init", 1, loc)
    builder.add_place("p1", "sense.exec", 0, loc)
    builder.add_place("p2", "left", 0, loc)
    builder.add_place("p3", "right", 0, loc)
    for tid, label, src, dst in [
        ("t0", "sense.start", "p0", "p1"),
        ("t1", "[a] sense.end", "p1", "p2"),
        ("t2", "[b] sense.end", "p1", "p3"),
    ]:
        builder.add_transition(tid, label, loc)
        builder.add_arc(src, tid, 1, loc)
        builder.add_arc(tid, dst, 1, loc)
    rules = parse_rules_yaml(b"- {if: c, during: sense, do: [skip_action]}", "r.yaml")
    with pytest.raises(PlanError, match="skip_action needs one place"):
        weave(builder, rules)
    rules = parse_rules_yaml(b"- {if: c, during: sense, do: [say_x, restart_action]}", "r.yaml")
    weave(builder, rules)
    plan = builder.build()
    assert "sense.interrupt [c]" in [t.name for t in plan.transitions]
    rec = dry_run(plan, 6, conditions={"c": [(2, 2)], "a": [(9, 9)]})
    assert rec.normal_form()["events"] == ev("1 start sense", "2 interrupt sense", "3 start say_x", "5 end say_x")


def test_a_rule_that_matches_nothing_is_a_warning() -> None:
    plan = plan_with("rules:\n  - {if: c, during: fly, do: [skip_action]}\n")
    (warning,) = plan.warnings
    assert "matches no action" in warning.message and warning.location.line == 2


def test_apply_rules_to_a_built_plan() -> None:
    rules = "rules:\n  - {if: c, during: act, do: [fix_R, restart_action]}\n  - {after: pre, ensure: ok, do: [goal]}\n"
    built = read_text_plan(BASE.encode(), "w.plan", sidecar=False)
    woven = apply_rules(built, parse_rules_yaml(rules.encode(), "r.yaml"))
    direct = plan_with(rules)
    assert [t.name for t in woven.transitions] == [t.name for t in direct.transitions]
    for conditions in ({}, {"c": [(8, 8)]}, {"ok": [(1, 99)], "c": [(7, 12)]}):
        assert dry_run(woven, 40, conditions=conditions).normal_form() == dry_run(direct, 40, conditions=conditions).normal_form()
    assert len(built.transitions) == 8  # the built plan itself is left alone
