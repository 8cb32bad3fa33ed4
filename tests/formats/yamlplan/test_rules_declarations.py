"""Execution rules are checked against the plan's declarations like steps; a template's
instances make distinct plans; validate is quiet on conflicts no user chose."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers import ROOT, run_cli

HEAD = """plan: r
actions: [goto, say]
conditions: [lowBattery]
outcomes: {fail: [stopped]}
steps:
  - goto
rules:
"""


def validate(tmp_path: Path, text: str, name: str = "r.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path, run_cli("validate", str(path))


@pytest.mark.parametrize(
    "rule, where, needle",
    [
        (
            "  - if: lowBattery\n    during: goto\n    do: [undeclaredThing, skip_action]\n",
            ":10:10:",
            "unknown action 'undeclaredThing'",
        ),
        ("  - if: overheated\n    during: goto\n    do: [say, skip_action]\n", ":8:9:", "unknown condition 'overheated'"),
        ("  - if: lowBattery\n    during: goto\n    do: [say, {fail_plan: exploded}]\n", ":10:15:", "fail outcome 'exploded'"),
        ("  - on_failure: goto\n    do: [say, {goal: home}]\n", ":9:15:", "goal outcome 'home'"),
        (
            "  - if: lowBattery\n    during: goto\n    do: [goto.kitchen, skip_action]\n",
            ":10:10:",
            "'goto.kitchen' is not an action name",
        ),
        ("  - if: lowBattery\n    during: goto\n    do: 'say; fail_plan: exploded'\n", ":10:9:", "fail outcome 'exploded'"),
    ],
    ids=["action", "condition", "fail-outcome", "goal-outcome", "dotted", "er-text"],
)
def test_rules_break_declarations(tmp_path: Path, rule: str, where: str, needle: str) -> None:
    path, res = validate(tmp_path, HEAD + rule)
    assert res.code == 1
    lines = res.out.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{path}{where} error: ") and needle in lines[0], lines


def test_dotted_recovery_without_declarations(tmp_path: Path) -> None:
    text = "plan: r\nsteps: [goto]\nrules:\n  - if: c\n    during: goto\n    do: [goto.kitchen, skip_action]\n"
    path, res = validate(tmp_path, text)
    assert res.code == 1 and "'goto.kitchen' is not an action name" in res.out


def test_rules_within_declarations_pass(tmp_path: Path) -> None:
    rule = "  - if: lowBattery\n    during: goto\n    do: [say, {fail_plan: stopped}]\n"
    _, res = validate(tmp_path, HEAD + rule)
    assert res.code == 0 and res.out == "", res.out


def test_rules_file_is_checked_too(tmp_path: Path) -> None:
    (tmp_path / "r.rules.yaml").write_text("rules:\n  - if: lowBattery\n    during: goto\n    do: [dance, skip_action]\n")
    text = HEAD.replace("rules:\n", "rules_file: r.rules.yaml\n")
    _, res = validate(tmp_path, text)
    assert res.code == 1 and "r.rules.yaml:4:10: error: unknown action 'dance'" in res.out


TEMPLATE = """plan: {name}
parameters: [n]
instances: {{a: {{n: 1}}, b: {{n: 2}}, c: {{n: 3}}, d: {{n: 4}}}}
steps:
  - action: go
    params: {{to: "${{n}}"}}
"""


def test_template_instances_need_distinct_plan_names(tmp_path: Path) -> None:
    path, res = validate(tmp_path, TEMPLATE.format(name="tour"))
    assert res.code == 1
    assert res.out.strip().splitlines() == [
        f"{path}:1:7: error: instances 'a' and 'b' both make plan 'tour': put ${{instance}} in `plan:`"
    ]
    res = run_cli("dry-run", f"{path}#c")
    assert res.code == 1 and "both make plan 'tour'" in res.err


def test_template_with_instance_names_passes(tmp_path: Path) -> None:
    _, res = validate(tmp_path, TEMPLATE.format(name="tour_${instance}"))
    assert res.code == 0, res.out


# -- validate is quiet on what no user chose -------------------------------------------------------


def test_shipped_plans_validate_quietly() -> None:
    res = run_cli("validate", str(ROOT / "plans"))
    assert res.code == 0 and res.out == "", res.out


def test_action_end_against_interrupt_is_not_noted(tmp_path: Path) -> None:
    text = "plan: r\nsteps: [goto]\nrules:\n  - if: c\n    during: goto\n    do: [skip_action]\n"
    path, res = validate(tmp_path, text)
    assert res.code == 0 and res.out == "", res.out
    res = run_cli("validate", "--verbose", str(path))
    assert "no guard decides between t2 [goto.end], rt" in res.out


def test_an_undeclared_conflict_is_still_noted(tmp_path: Path) -> None:
    text = "plan: r\nsteps: [a]\nraw:\n  transitions:\n    - {id: x, label: ''}\n  arcs:\n    - [init, x]\n    - [x, goal]\n"
    path, res = validate(tmp_path, text)
    assert "note: choice point at init" in res.out, res.out
