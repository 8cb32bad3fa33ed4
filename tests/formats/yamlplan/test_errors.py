"""Every mistake in a YAML plan is one PlanError line, `file:line:col: message`, pointing at
the mistake (1-based), with a did-you-mean where a name is close to a known one."""

from __future__ import annotations

import pytest

from pnpy.core.diagnostics import PlanError
from pnpy.formats.yamlplan import read_yaml_plan
from tests.helpers.yamlplan import error_of

CASES = {
    "yaml syntax": (
        "steps:\n  - a\n - b\n",
        "plan.yaml:3:2: YAML syntax error: expected <block end>, but found '<block sequence start>'"
        " (while parsing a block mapping)",
    ),
    "top level is a list": (
        "- a\n- b\n",
        "plan.yaml:1:1: the top level of a plan must be a mapping (plan:, steps:, ...), got a list",
    ),
    "unknown top-level key": ("stpes: [a]\n", "plan.yaml:1:1: unknown key 'stpes' in the plan (did you mean 'steps'?)"),
    "unknown step": ("steps:\n  - acton: goto\n", "plan.yaml:2:5: unknown step 'acton' (did you mean 'action'?)"),
    "unknown step key": (
        "steps:\n  - action: goto\n    parmas: {to: x}\n",
        "plan.yaml:3:5: unknown key 'parmas' in this `action` step (did you mean 'params'?)",
    ),
    "two constructs": (
        "steps:\n  - action: goto\n    choice: x\n",
        "plan.yaml:3:5: one step, one construct: this step has both `action:` and `choice:`",
    ),
    "timeout type": (
        "steps:\n  - action: goto\n    timeout: soon\n",
        "plan.yaml:3:14: `timeout:` must be a number of seconds, got 'soon'",
    ),
    "once type": (
        "steps:\n  - choice: c\n    options: [{option: a, once: maybe}]\n",
        "plan.yaml:3:33: `once:` must be true or false, got 'maybe'",
    ),
    "params type": (
        "steps:\n  - action: goto\n    params: [a]\n",
        "plan.yaml:3:13: `params:` must be a mapping, got a list",
    ),
    "options type": ("steps:\n  - choice: c\n    options: a\n", "plan.yaml:3:14: `options:` must be a list, got 'a'"),
    "undefined label": (
        "steps:\n  - label: loop1\n  - a\n  - goto: lop1\n",
        "plan.yaml:4:11: no label 'lop1' (did you mean 'loop1'?)",
    ),
    "duplicate label": (
        "steps:\n  - label: x\n  - a\n  - label: x\n",
        "plan.yaml:4:12: label 'x' is defined twice (first at line 2)",
    ),
    "duplicate choice point": (
        "steps:\n  - choice: c\n    options: [a]\n  - choice: c\n    options: [b]\n",
        "plan.yaml:4:13: choice point 'c' is defined twice (first at line 2)",
    ),
    "duplicate option": (
        "steps:\n  - choice: c\n    options: [a, b, a]\n",
        "plan.yaml:3:21: option 'a' is listed twice (first at line 3)",
    ),
    "label and choice share a name": (
        "steps:\n  - label: c\n  - choice: c\n    options: [a]\n",
        "plan.yaml:3:13: 'c' is already a label (line 2); name the choice point otherwise",
    ),
    "duplicate yaml key": (
        "steps:\n  - a\nsteps:\n  - b\n",
        "plan.yaml:3:1: duplicate key 'steps' in the plan (first at line 1)",
    ),
    "unknown action": (
        "actions: [goto, say]\nsteps:\n  - action: gotoo\n",
        "plan.yaml:3:13: unknown action 'gotoo' (did you mean 'goto'?) (see `actions:`)",
    ),
    "unknown action parameter": (
        "actions: {goto: [to]}\nsteps:\n  - action: goto\n    params: {too: x}\n",
        "plan.yaml:4:14: action 'goto' has no parameter 'too' (did you mean 'to'?)",
    ),
    "option naming an unknown action": (
        "actions: [goto, say]\nsteps:\n  - choice: c\n    options: [say, sya]\n",
        "plan.yaml:4:20: unknown action 'sya' (did you mean 'say'?) (see `actions:`)",
    ),
    "default naming no option": (
        "steps:\n  - choice: c\n    default: moveon\n    options: [moveOn, stay]\n",
        "plan.yaml:3:14: no option 'moveon' in this choice point (did you mean 'moveOn'?)",
    ),
    "step after goto": (
        "steps:\n  - goto: init\n  - a\n",
        "plan.yaml:3:5: this step can never run: the step before it never continues (goto, goal, fail or loop);"
        " put a `label:` here if a goto should reach it",
    ),
    "guard syntax": (
        'steps:\n  - if: "(and a b) c"\n    then: [x]\n',
        "plan.yaml:2:20: guard '(and a b) c' does not parse:"
        " expected 'and', 'or' or the end of the guard, found atom 'c'",
    ),
    "unknown condition": (
        "conditions: [visitorAsked]\nsteps:\n  - if: visitorAsekd\n    then: [x]\n",
        "plan.yaml:3:9: unknown condition 'visitorAsekd' (did you mean 'visitorAsked'?) (see `conditions:`)",
    ),
    "unquoted ! guard": (
        "steps:\n  - if: !asked\n    then: [x]\n",
        "plan.yaml:2:9: YAML read '!asked' as a tag: quote it (\"!asked ...\") or write `not asked`"
        " (YAML tags are not part of the plan language)",
    ),
    "parallel branch without join": (
        "steps:\n  - parallel:\n    - [a]\n    - [b, {goto: init}]\n",
        "plan.yaml:4:7: this parallel branch never reaches the join (it ends with goto, goal, fail or loop)"
        " while others do, so the join could never fire",
    ),
    "parameter that cannot be a name": (
        "steps:\n  - action: say\n    params: {text: hello there}\n",
        "plan.yaml:3:20: parameter value 'hello there' cannot be part of an executable name"
        " (letters, digits, _ - + @ only): give the step a `name:`",
    ),
    "option named like a call": (
        "steps:\n  - choice: c\n    options: [end, b]\n",
        "plan.yaml:3:15: option name 'end' must be a word (letters, digits, _ -), and not goal, fail, init"
        " or a call word (start, end, fail...)",
    ),
    "reserved label": (
        "steps:\n  - label: goal\n",
        "plan.yaml:2:12: a label must be a word (letters, digits, _ and -; not goal, fail or init), got 'goal'",
    ),
    "second document": (
        "steps: [a]\n---\nsteps: [b]\n",
        "plan.yaml:2:1: YAML syntax error: a plan file holds one YAML document, found another (`---`)",
    ),
    "merge key": (
        "base: &b {action: a}\nsteps:\n  - <<: *b\n",
        "plan.yaml:3:5: YAML merge keys (<<) are not supported; use `define:` and `use:`",
    ),
    "recursive alias": (
        "a: &a [*a, *a]\nsteps: [x]\n",
        "plan.yaml:1:4: a YAML alias refers to a node that contains it",
    ),
    "empty steps": ("steps: []\n", "plan.yaml:1:8: `steps:` is empty"),
    "no steps": ("plan: x\n", "plan.yaml:1:1: a plan needs `steps:` (or a `raw:` net)"),
    "undeclared outcome": (
        "outcomes: {fail: [stopped]}\nsteps:\n  - fail: stoped\n",
        "plan.yaml:3:11: fail outcome 'stoped' is not declared in `outcomes: {fail: [...]}` (did you mean 'stopped'?)",
    ),
    "otherwise without once": (
        "steps:\n  - choice: c\n    options: [a, b]\n    otherwise: [x]\n",
        "plan.yaml:4:5: `otherwise:` runs when every `once` option is used up, but no option has `once: true`",
    ),
    "on_timeout without timeout": (
        "steps:\n  - wait: x\n    on_timeout: [a]\n",
        "plan.yaml:3:5: `on_timeout:` needs `timeout:`",
    ),
    "sensing without branches": (
        "steps:\n  - sense: look\n",
        "plan.yaml:2:5: a sensing step branches on what it senses: give it `if:`/`then:` or `cases:`",
    ),
    "else case not last": (
        "steps:\n  - cases:\n      - else: [a]\n      - if: b\n        then: [c]\n",
        "plan.yaml:3:9: the `else` case must be the last one",
    ),
    "dotted action name": (
        "steps:\n  - goto.x\n",
        "plan.yaml:2:5: 'goto.x' is not an action name (letters, digits, _ - + @ #; no dots or blanks)",
    ),
    "timeout twice": (
        "steps:\n  - action: go\n    timeout: 5\n    params: {timeout: 3}\n",
        "plan.yaml:3:14: `timeout` is given twice (in `params:` and as `timeout:`)",
    ),
    "wait timeout in whole seconds": (
        "steps:\n  - wait: ready\n    timeout: 2.5\n",
        "plan.yaml:3:14: `timeout:` of a wait (whole seconds) must be a whole number, got '2.5'",
    ),
    "negative timeout": (
        "steps:\n  - action: a\n    timeout: -3\n",
        "plan.yaml:3:14: `timeout:` must be a positive number",
    ),
    "if without then": ("steps:\n  - if: a\n    else: [b]\n", "plan.yaml:2:5: `if:` needs `then:`"),
    "unknown option key": (
        "steps:\n  - choice: c\n    options:\n      - option: a\n        onse: true\n",
        "plan.yaml:5:9: unknown key 'onse' in an option (did you mean 'once'?)",
    ),
}


@pytest.mark.parametrize("text, message", CASES.values(), ids=list(CASES))
def test_mistakes_are_located(text: str, message: str) -> None:
    assert error_of(text).startswith(message)


def test_empty_files_and_binary_data() -> None:
    for data in (b"", b"\n\n", b"# only a comment\n"):
        with pytest.raises(PlanError, match=r"^p.yaml:1:1: empty plan file$"):
            read_yaml_plan(data, "p.yaml")
    with pytest.raises(PlanError, match=r"^p.yaml:2:1: not UTF-8 text$"):
        read_yaml_plan(b"steps: [a]\n\xff\xfe\n", "p.yaml")


def test_an_alias_bomb_is_refused_without_expanding_it() -> None:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 9):
        prev = f"*a{i - 1}"
        lines.append(f"a{i}: &a{i} [{', '.join([prev] * 10)}]")
    lines.append("steps: [go]")
    with pytest.raises(PlanError, match="expands to more than"):
        read_yaml_plan("\n".join(lines).encode(), "p.yaml")


def test_loading_never_runs_code() -> None:
    evil = b"steps:\n  - !!python/object/apply:os.system ['echo pwned']\n"
    with pytest.raises(PlanError, match=r"p.yaml:2:5: YAML tag 'tag:yaml.org,2002:python/object/apply:os.system'"):
        read_yaml_plan(evil, "p.yaml")


def test_a_guard_error_column_points_into_the_guard() -> None:
    message = error_of("steps:\n  - if: (and a\n    then: [x]\n")
    assert message.startswith("plan.yaml:2:10: guard '(and a' does not parse")
