"""Reading execution rules: PNPgen `.er` lines, YAML rule lists, files by extension, errors."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from pnpy.core.diagnostics import PlanError
from pnpy.core.guards import TRUE, parse_guard
from pnpy.exec_rules import (
    ActionPattern,
    Ending,
    RecoveryAction,
    parse_er,
    parse_rules_file,
    parse_rules_node,
    parse_rules_yaml,
    sidecar_rule_files,
)

# -- the model ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "pattern, name, expected",
    [
        ("goto", "goto_printer", True),  # the action part, as upstream
        ("goto", "goto", True),
        ("goto", "gotoExhibit_3", False),
        ("goto_printer", "goto_printer", True),
        ("goto_printer", "goto_home", False),
        ("goto*", "gotoExhibit_3", True),
        ("goto*", "say_hello", False),
        ("*", "anything_at_all", True),
        ("say", "robot_0#say_hello", True),  # the robot prefix is not part of the action
        ("*_home", "goto_home", True),
    ],
)
def test_action_patterns(pattern: str, name: str, expected: bool) -> None:
    assert ActionPattern(pattern).matches(name) is expected


# -- .er ------------------------------------------------------------------------------------

ER_TEXT = """#
# comment lines and blank lines are skipped

*if* (and personhere closetotarget) *during* goto *do* skip_action
*if* (and personhere (not closetotarget)) *during* goto *do* say_MoveAway; waitfor_freespace; restart_action
*if* (not personhere) *during* say *do* lookForPerson*; restart_action
*if* lowbattery *during* goto *do* goto_rechargeStation; fail_plan: stopped
*if* action_failed *during* grasp *do* say_sorry; GOTO_retry
*if* busy *before* gotoExhibit* *do* wait_2; restart_action   # a trailing comment
*if* (not holding) *after* grasp *do* goal
*when* x *while* y *then* ; restart_plan
"""


def test_er_file_reads_every_rule() -> None:
    rules = parse_er(ER_TEXT, "demo.er")
    assert [r.kind for r in rules] == ["during", "during", "during", "during", "failure", "before", "after", "during"]
    first = rules[0]
    assert first.condition == parse_guard("(and personhere closetotarget)")
    assert first.action == ActionPattern("goto")
    assert first.recovery == () and first.ending == Ending("skip_action")
    assert (first.location.file, first.location.line, first.location.column) == ("demo.er", 4, 1)
    assert [a.name for a in rules[1].recovery] == ["say_MoveAway", "waitfor_freespace"]
    assert rules[1].ending == Ending("restart_action")
    assert rules[2].recovery == (RecoveryAction("lookForPerson", ruled=True),)
    assert rules[3].ending == Ending("fail_plan", "stopped")
    assert rules[4].condition == TRUE and rules[4].ending == Ending("goto", "retry")
    assert rules[5].action == ActionPattern("gotoExhibit*") and rules[5].recovery[0].name == "wait_2"
    assert rules[6].condition == parse_guard("not holding") and rules[6].ending == Ending("goal")
    # words between asterisks are not checked (as upstream); an empty recovery item is skipped
    assert rules[7].condition == parse_guard("x") and rules[7].ending == Ending("restart_plan")


@pytest.mark.parametrize(
    "line, column, message",
    [
        ("*if* c *during* goto", 8, "three parts"),
        ("if c during goto do skip_action", 1, "expected a rule"),
        ("*if* (and c *during* goto *do* skip_action", 7, "condition does not parse"),
        ("*if* c *during* goto home *do* skip_action", 17, "one action name"),
        ("*if* c *during* goto *do* say_sorry", 27, "must end with one of"),
        ("*if* c *during* goto *do* skip_action; say_sorry", 27, "must come last"),
        ("*if*  *during* goto *do* skip_action", 1, "must be followed by a condition"),
        ("*if* c *during* goto *do* fail_plan: two words", 27, "must come last"),
        ("*if* c *during* goto *do* GOTO_", 27, "label"),
        ("*if* c *during* goto *do* a|x; skip_action", 27, "positive integer"),
    ],
)
def test_er_errors_are_located(line: str, column: int, message: str) -> None:
    with pytest.raises(PlanError) as err:
        parse_er("# first line\n" + line + "\n", "bad.er")
    loc = err.value.location
    assert (loc.file, loc.line, loc.column) == ("bad.er", 2, column)
    assert message in err.value.message
    assert str(err.value).startswith(f"bad.er:2:{column}: ")


def test_er_fail_plan_outcome_forms() -> None:
    for text in ("fail_plan: stopped", "fail_plan:stopped", "fail_plan(stopped)"):
        (rule,) = parse_er(f"*if* c *during* goto *do* {text}", "x.er")
        assert rule.ending == Ending("fail_plan", "stopped")
    (rule,) = parse_er("*if* c *during* goto *do* fail_plan: fail", "x.er")
    assert rule.ending == Ending("fail_plan")


# -- YAML -----------------------------------------------------------------------------------

YAML_RULES = b"""\
rules:
  - if: lowbattery
    during: goto*
    do: [goto_rechargeStation, {fail_plan: stopped}]
  - before: gotoExhibit*
    require: path_clear
    do: [say_blocked, restart_action]
  - after: grasp
    ensure: holding
    do: [release, {goto: retry}]
  - on_failure: goto
    do: [say_sorry, skip_action]
  - during: goto
    on: failure
    if: (not charging)
    do: restart_plan
  - name: give up
    before: say
    if: noone_here
    do: "say_bye; goal: skipped"
"""


def test_yaml_rules_read() -> None:
    rules = parse_rules_yaml(YAML_RULES, "r.yaml")
    kinds = [(r.kind, str(r.action), r.negated) for r in rules]
    assert kinds == [
        ("during", "goto*", False),
        ("before", "gotoExhibit*", True),
        ("after", "grasp", True),
        ("failure", "goto", False),
        ("failure", "goto", False),
        ("before", "say", False),
    ]
    assert rules[0].ending == Ending("fail_plan", "stopped")
    assert rules[0].recovery == (RecoveryAction("goto_rechargeStation"),)
    assert rules[1].trigger == parse_guard("not path_clear") and rules[1].passes == parse_guard("path_clear")
    assert rules[2].ending == Ending("goto", "retry")
    assert rules[3].condition == TRUE
    assert rules[4].condition == parse_guard("not charging") and rules[4].ending == Ending("restart_plan")
    assert rules[5].name == "give up" and rules[5].ending == Ending("goal", "skipped")
    assert (rules[1].location.line, rules[1].location.column) == (5, 5)


def test_rules_node_from_a_larger_document() -> None:
    doc = yaml.compose("plan: x\nrules:\n  - {if: c, during: a, do: [skip_action]}\n", Loader=yaml.SafeLoader)
    node = dict((k.value, v) for k, v in doc.value)["rules"]
    (rule,) = parse_rules_node(node, "plan.yaml")
    assert rule.kind == "during" and rule.location.line == 3


@pytest.mark.parametrize(
    "text, line, column, message",
    [
        ("rules:\n  - {if: c, durin: a, do: [skip_action]}\n", 2, 13, "did you mean 'during'"),
        ("rules:\n  - {if: c, do: [skip_action]}\n", 2, 5, "exactly one of during"),
        ("rules:\n  - {if: c, during: a, before: a, do: [skip_action]}\n", 2, 5, "during and before"),
        ("rules:\n  - {during: a, do: [skip_action]}\n", 2, 5, "needs 'if:'"),
        ("rules:\n  - {during: a, require: c, do: [skip_action]}\n", 2, 17, "does not go with"),
        ("rules:\n  - {before: a, if: c, require: d, do: [skip_action]}\n", 2, 24, "not both"),
        ("rules:\n  - {if: c, during: a}\n", 2, 5, "needs 'do:'"),
        ("rules:\n  - {if: c, during: a, do: [say_x]}\n", 2, 29, "must end with one of"),
        ("rules:\n  - {if: c, during: a, do: [skip_action, say_x]}\n", 2, 29, "must come last"),
        ("rules:\n  - {if: c, during: a, do: [{fail_plann: x}]}\n", 2, 30, "did you mean 'fail_plan'"),
        ("rules:\n  - {if: c, during: a, do: [{fail_plan: two words}]}\n", 2, 41, "outcome"),
        ("rules:\n  - if: (and c\n    during: a\n    do: [skip_action]\n", 2, 10, "condition does not parse"),
        ("rules:\n  - {if: c, during: 'a b', do: [skip_action]}\n", 2, 21, "not an action name"),
        ("rules:\n  - {if: c, during: a, on: success, do: [skip_action]}\n", 2, 28, "'on:' takes"),
        ("rulez: []\n", 1, 1, "did you mean 'rules'"),
        ("rules:\n  - [1, 2]\n", 2, 5, "a rule is a mapping"),
        ("rules: {if: c}\n", 1, 8, "must be a list"),
        ("rules:\n  - {if: c, if: d}\n", 2, 13, "given twice"),
        ("rules: [\n", 2, 1, "YAML does not parse"),
    ],
)
def test_yaml_errors_are_located(text: str, line: int, column: int, message: str) -> None:
    with pytest.raises(PlanError) as err:
        parse_rules_yaml(text.encode(), "bad.yaml")
    loc = err.value.location
    assert message in err.value.message
    assert (loc.file, loc.line, loc.column) == ("bad.yaml", line, column)


def test_yaml_empty_and_bare_list() -> None:
    assert parse_rules_yaml(b"", "e.yaml") == []
    assert parse_rules_yaml(b"rules:\n", "e.yaml") == []
    (rule,) = parse_rules_yaml(b"- {if: c, during: a, do: goal}\n", "l.yaml")
    assert rule.ending == Ending("goal")


# -- files ----------------------------------------------------------------------------------


def test_rule_files_by_extension(tmp_path: Path) -> None:
    (tmp_path / "p.er").write_text("*if* c *during* a *do* skip_action\n")
    (tmp_path / "p.rules.yaml").write_text("rules:\n  - {if: d, during: b, do: [goal]}\n")
    (tmp_path / "p.txt").write_text("x")
    assert [r.kind for r in parse_rules_file(tmp_path / "p.er")] == ["during"]
    assert str(parse_rules_file(tmp_path / "p.rules.yaml")[0].action) == "b"
    with pytest.raises(PlanError, match="unknown rule file format"):
        parse_rules_file(tmp_path / "p.txt")
    with pytest.raises(PlanError, match="cannot read"):
        parse_rules_file(tmp_path / "missing.er")
    assert [p.name for p in sidecar_rule_files(tmp_path / "p.plan")] == ["p.er", "p.rules.yaml"]
    assert sidecar_rule_files(tmp_path / "q.plan") == []


def test_rule_file_not_utf8(tmp_path: Path) -> None:
    (tmp_path / "bad.er").write_bytes(b"# ok\n*if* \xff *during* a *do* goal\n")
    with pytest.raises(PlanError, match="not UTF-8") as err:
        parse_rules_file(tmp_path / "bad.er")
    assert err.value.location.line == 2
