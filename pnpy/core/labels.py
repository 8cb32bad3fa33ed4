"""PNP labels: what a place or transition label means (docs/semantics.md §1).

A label is split on blanks, except blanks inside `(...)` or `[...]`. Place labels name action
places (`X.exec`, `X.ex`, legacy `ex.X`) and goal/fail places (`goal`, `goal(n)`, `fail(n)`).
Transition labels carry at most one `[guard]` and calls (`X.start`, `X.end`, `X.interrupt`,
`X.resume`, `X.fail`, or the bare forms that apply to the adjacent action places).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

CALL_KINDS = ("start", "end", "interrupt", "resume", "fail")
"""The calls a transition can make on an executable, in PNP's vocabulary."""

_CALL_ALIASES = {
    "start": "start",
    "end": "end",
    "interrupt": "interrupt",
    "interr": "interrupt",
    "resume": "resume",
    "res": "resume",
    "fail": "fail",
}
_OUTPUT_SIDE = {"start", "resume"}
"""Bare calls of these kinds apply to the action places among a transition's outputs."""

_GOAL_FAIL = re.compile(r"^(goal|fail)(?:\((\d+)\))?$")


class LabelError(ValueError):
    """A label that cannot be read (unbalanced brackets, two guards...)."""


def split_label(text: str) -> list[str]:
    """Split a label on blanks, keeping blanks inside `(...)` and `[...]`."""
    tokens: list[str] = []
    current: list[str] = []
    depth = 0
    for ch in text:
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
            if depth < 0:
                raise LabelError(f"unbalanced {ch!r} in label {text!r}")
        if ch.isspace() and depth == 0:
            if current:
                tokens.append("".join(current))
                current = []
            continue
        current.append(ch)
    if depth != 0:
        raise LabelError(f"unclosed bracket in label {text!r}")
    if current:
        tokens.append("".join(current))
    return tokens


@dataclass(frozen=True)
class PlaceLabel:
    """The meaning of a place label."""

    text: str
    action: str | None = None
    goal: int | None = None
    fail: int | None = None
    names: tuple[str, ...] = ()


def parse_place_label(text: str) -> PlaceLabel:
    """Read a place label: action name, goal and fail markings, plain names."""
    action: str | None = None
    goal: int | None = None
    fail: int | None = None
    names: list[str] = []
    for token in split_label(text):
        m = _GOAL_FAIL.match(token)
        if m:
            n = int(m.group(2)) if m.group(2) else 1
            if m.group(1) == "goal":
                goal = n
            else:
                fail = n
            continue
        found = action_of_place_token(token)
        if found is not None and action is None:
            action = found
        else:
            names.append(token)
    return PlaceLabel(text=text, action=action, goal=goal, fail=fail, names=tuple(names))


def action_of_place_token(token: str) -> str | None:
    """`X.exec`, `X.ex` or `ex.X` -> `X`; anything else -> None."""
    if token.startswith("ex.") and len(token) > 3:
        return token[3:]
    head, dot, tail = token.rpartition(".")
    if dot and head and tail in ("exec", "ex"):
        return head
    return None


@dataclass(frozen=True)
class Call:
    """A call made when a transition fires. `action` None = bare (the adjacent places)."""

    kind: str
    action: str | None

    def __str__(self) -> str:
        return self.kind if self.action is None else f"{self.action}.{self.kind}"

    @property
    def on_outputs(self) -> bool:
        """Whether a bare call of this kind applies to output (vs input) action places."""
        return self.kind in _OUTPUT_SIDE


@dataclass(frozen=True)
class TransitionLabel:
    """The meaning of a transition label: its guard text (None = no guard), calls, names."""

    text: str
    guard: str | None = None
    guard_offset: int = 0
    calls: tuple[Call, ...] = ()
    names: tuple[str, ...] = field(default_factory=tuple)


def parse_transition_label(text: str) -> TransitionLabel:
    """Read a transition label; raises LabelError for two guards or broken brackets."""
    guard: str | None = None
    guard_offset = 0
    calls: list[Call] = []
    names: list[str] = []
    for token in split_label(text):
        if token.startswith("["):
            if not token.endswith("]"):
                raise LabelError(f"guard {token!r} does not end with ']'")
            if guard is not None:
                raise LabelError(f"two guards in label {text!r}")
            guard = token[1:-1]
            guard_offset = text.find(token) + 1
            continue
        call = parse_call(token)
        if call is not None:
            calls.append(call)
        else:
            names.append(token)
    return TransitionLabel(text=text, guard=guard, guard_offset=guard_offset, calls=tuple(calls), names=tuple(names))


def parse_call(token: str) -> Call | None:
    """`X.start` / bare `start` (and aliases) -> Call; other tokens -> None."""
    if token in _CALL_ALIASES:
        return Call(_CALL_ALIASES[token], None)
    head, dot, tail = token.rpartition(".")
    if dot and head and tail in _CALL_ALIASES:
        return Call(_CALL_ALIASES[tail], head)
    return None


def looks_like_call(token: str) -> bool:
    """A dotted token whose suffix is not a known call (`goto.kitchen`): probably a typo."""
    head, dot, tail = token.rpartition(".")
    return bool(dot and head and tail and tail not in _CALL_ALIASES)
