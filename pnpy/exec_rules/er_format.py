"""PNPgen's execution-rule files (`.er`): one rule a line, `#` comments.

    *if* COND *during* ACTION *do* r1; r2; ...; ENDING

Upstream does not check the words between asterisks; neither do we, except that `*before*`
or `*after*` in the second position make a pnpy before/after rule, and COND `action_failed`
makes a failure rule (`X.fail`). The recovery is split on `;` and blanks, as upstream. A line
that cannot be read is a `PlanError` at its line and column (upstream silently skips it).
"""

from __future__ import annotations

import re

from pnpy.core.diagnostics import Location, PlanError
from pnpy.core.guards import TRUE, Guard, GuardSyntaxError, parse_guard
from pnpy.exec_rules.model import (
    ENDING_WORDS,
    ActionPattern,
    Ending,
    RecoveryAction,
    Rule,
    RuleSyntaxError,
    parse_ending_word,
    parse_recovery_action,
)

_STARRED = re.compile(r"\*([^\s*]*)\*")
_RECOVERY_ITEM = re.compile(r"(?:fail_plan|goal)\s*(?::\s*[^\s;()]+|\(\s*[^\s;()]+\s*\))|[^;\s]+")
"""A recovery item: an ending with its outcome (`fail_plan: stopped`), or a word."""
_COMMENT = re.compile(r"(^|\s)#")

ACTION_FAILED = "action_failed"
"""The upstream condition word that binds a rule to the action's own failure."""


def parse_er(text: str, source: str) -> list[Rule]:
    """All rules of an `.er` file's text; `source` names the file in errors."""
    rules: list[Rule] = []
    for number, line in enumerate(text.splitlines(), start=1):
        rule = parse_er_line(line, source, number)
        if rule is not None:
            rules.append(rule)
    return rules


def parse_er_line(line: str, source: str, number: int) -> Rule | None:
    """One `.er` line: a Rule, None for blank and comment lines, PlanError otherwise."""
    m = _COMMENT.search(line)
    body = line[: m.start()] if m else line
    if not body.strip():
        return None
    try:
        return _parse_body(body, source, number)
    except RuleSyntaxError as exc:
        raise PlanError(exc.message, Location(source, number, exc.column)) from None


def _parse_body(body: str, source: str, number: int) -> Rule:
    """A non-empty `.er` line without its comment."""
    words = _starred_words(body)
    if len(words) != 3:
        raise RuleSyntaxError(
            f"a rule has three parts (*if* ... *during* ... *do* ...), found {len(words)}", words[-1].start() + 1
        )
    segments = [_segment(body, words, i) for i in range(3)]
    (cond_text, cond_col), (action_text, action_col), (recovery_text, recovery_col) = segments
    kind = words[1].group(1).lower()
    kind = kind if kind in ("before", "after") else "during"
    location = Location(source, number, words[0].start() + 1)
    pattern = parse_pattern(action_text, action_col)
    return _rule(kind, cond_text, cond_col, pattern, recovery_text, recovery_col, location)


def parse_inline_rule(body: str, location: Location) -> Rule:
    """An inline rule of a text plan (`*if* COND *do* RECOVERY`, the text between the `!`s).

    It guards the previous action, so it names none; `*before*` or `*after*` as its first
    word makes a before/after rule. Its pattern is `*`: the caller binds it to one place.
    Errors are RuleSyntaxErrors whose column is the 1-based offset in `body`.
    """
    words = _starred_words(body)
    if len(words) != 2:
        raise RuleSyntaxError(
            f"an inline rule has two parts (*if* COND *do* RECOVERY), found {len(words)}", words[-1].start() + 1
        )
    (cond_text, cond_col), (recovery_text, recovery_col) = [_segment(body, words, i) for i in range(2)]
    kind = words[0].group(1).lower()
    kind = kind if kind in ("before", "after") else "during"
    return _rule(kind, cond_text, cond_col, ActionPattern("*"), recovery_text, recovery_col, location)


def _starred_words(body: str) -> list[re.Match[str]]:
    """The `*word*` markers of a rule; the text must start with one."""
    words = list(_STARRED.finditer(body))
    lead = body[: words[0].start()] if words else body
    if not words or lead.strip():
        col = len(lead) - len(lead.lstrip()) + 1
        raise RuleSyntaxError("expected a rule: *if* CONDITION *during* ACTION *do* RECOVERY", col)
    return words


def _rule(
    kind: str,
    cond_text: str,
    cond_col: int,
    pattern: ActionPattern,
    recovery_text: str,
    recovery_col: int,
    location: Location,
) -> Rule:
    """A Rule from its located pieces (shared by `.er` lines and inline rules)."""
    condition: Guard = TRUE
    if cond_text == ACTION_FAILED:
        if kind != "during":
            raise RuleSyntaxError(f"{ACTION_FAILED} cannot go with *{kind}*", cond_col)
        kind = "failure"
    else:
        condition = parse_condition(cond_text, cond_col)
    actions, ending = parse_recovery(recovery_text, recovery_col)
    return Rule(kind, pattern, condition, actions, ending, location)


def _segment(body: str, words: list[re.Match[str]], i: int) -> tuple[str, int]:
    """The stripped text after starred word `i` and its 1-based column (error if empty)."""
    start = words[i].end()
    end = words[i + 1].start() if i + 1 < len(words) else len(body)
    raw = body[start:end]
    text = raw.strip()
    col = start + (len(raw) - len(raw.lstrip())) + 1
    if not text and i < len(words) - 1:
        what = "a condition" if i == 0 else "an action"
        raise RuleSyntaxError(f"*{words[i].group(1)}* must be followed by {what}", words[i].start() + 1)
    return text, col


def parse_condition(text: str, col: int) -> Guard:
    """A guard written in a rule; errors point into the line."""
    if not text:
        raise RuleSyntaxError("empty condition", col)
    try:
        return parse_guard(text)
    except GuardSyntaxError as exc:
        raise RuleSyntaxError(f"condition does not parse: {exc.message}", col + exc.column - 1) from None


def parse_pattern(text: str, col: int) -> ActionPattern:
    """The action a rule guards: one word."""
    if len(text.split()) != 1:
        raise RuleSyntaxError(f"expected one action name or glob, found {text!r}", col)
    try:
        return ActionPattern(text)
    except RuleSyntaxError as exc:
        raise RuleSyntaxError(exc.message, col) from None


def parse_recovery(text: str, col: int) -> tuple[tuple[RecoveryAction, ...], Ending]:
    """`r1; r2; ENDING` -> (actions, ending); `col` is where `text` starts in its line."""
    items = [(m.group(0), col + m.start()) for m in _RECOVERY_ITEM.finditer(text)]
    if not items:
        raise RuleSyntaxError(f"the recovery is empty; it must end with one of {', '.join(ENDING_WORDS)}", col)
    *body, (last, last_col) = items
    actions: list[RecoveryAction] = []
    for item, item_col in body:
        try:
            if parse_ending_word(item) is not None:
                raise RuleSyntaxError(f"{item} ends a recovery: it must come last")
            actions.append(parse_recovery_action(item))
        except RuleSyntaxError as exc:
            raise RuleSyntaxError(exc.message, item_col) from None
    try:
        ending = parse_ending_word(last)
    except RuleSyntaxError as exc:
        raise RuleSyntaxError(exc.message, last_col) from None
    if ending is None:
        raise RuleSyntaxError(
            f"the recovery must end with one of {', '.join(ENDING_WORDS)}, not {last!r}", last_col
        )
    return tuple(actions), ending
