"""Execution rules of a YAML plan checked against the plan's declarations, as its steps are.

A rule's recovery actions are executables of this plan, so they follow the language's names
(no dots: `goto.kitchen` would make the guard `goto.kitchen.finished`) and, with `actions:`,
must be declared; its condition reads atoms `conditions:` must declare; a named `fail_plan` or
`goal` ending is an outcome `outcomes:` must declare. Each error points at what was written.
"""

from __future__ import annotations

from pnpy.core.diagnostics import Location, PlanError
from pnpy.core.guards import internal_condition
from pnpy.exec_rules.model import RecoveryAction, Rule
from pnpy.formats.yamlplan.nodes import did_you_mean
from pnpy.formats.yamlplan.step_records import Vocabulary
from pnpy.formats.yamlplan.syntax import BUILTIN_ACTIONS, EXECUTABLE, MAX_NAME_LENGTH, clip


def check_rules(rules: list[Rule], vocabulary: Vocabulary) -> None:
    """Raise a located PlanError for the first rule that breaks the plan's declarations."""
    for rule in rules:
        for action in rule.recovery:
            _check_action(action, rule, vocabulary)
        _check_condition(rule, vocabulary)
        _check_ending(rule, vocabulary)


def _check_action(action: RecoveryAction, rule: Rule, vocabulary: Vocabulary) -> None:
    where = action.location or rule.location
    name = action.name
    if len(name) > MAX_NAME_LENGTH:
        raise PlanError(f"recovery action {clip(name)} is longer than {MAX_NAME_LENGTH} characters", where)
    if not EXECUTABLE.fullmatch(name):
        raise PlanError(
            f"recovery action {clip(name)} is not an action name (letters, digits, _ - + @ #; no dots or blanks)",
            where,
        )
    declared = vocabulary.actions
    if declared is None:
        return
    base = name if name in declared else name.split("_", 1)[0]
    if base not in declared and base not in BUILTIN_ACTIONS:
        raise PlanError(f"unknown action {name!r} in a rule's recovery{did_you_mean(name, declared)} (see `actions:`)", where)


def _check_condition(rule: Rule, vocabulary: Vocabulary) -> None:
    declared = vocabulary.conditions
    if declared is None:
        return
    from pnpy.core.builtin_conditions import parse_builtin

    for atom in sorted(rule.condition.atoms()):
        if internal_condition(atom) or atom in declared or parse_builtin(atom) is not None:
            continue
        where = rule.condition_location or rule.location
        raise PlanError(f"unknown condition {atom!r} in a rule{did_you_mean(atom, declared)} (see `conditions:`)", where)


def _check_ending(rule: Rule, vocabulary: Vocabulary) -> None:
    ending = rule.ending
    declared = vocabulary.outcomes
    if declared is None or ending.kind not in ("fail_plan", "goal") or ending.arg is None:
        return
    kind = "goal" if ending.kind == "goal" else "fail"
    known = declared.get(kind, [])
    if ending.arg not in known:
        where: Location = rule.ending_location or rule.location
        raise PlanError(
            f"{kind} outcome {ending.arg!r} of a rule is not declared in `outcomes: {{{kind}: [...]}}`"
            f"{did_you_mean(ending.arg, known)}",
            where,
        )
