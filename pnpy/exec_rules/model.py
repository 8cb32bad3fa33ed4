"""The execution-rule model: "if CONDITION during ACTION do RECOVERY" and its pnpy relatives.

A `Rule` says when a recovery runs (its kind and condition), which action places it guards
(an `ActionPattern`), which actions the recovery runs (`RecoveryAction`s) and where the plan
goes afterwards (an `Ending`). Parsers (`.er`, YAML, inline rules of text plans) produce rules;
`weave` turns them into net structure. The model is plain frozen data so both sides stay small.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from fnmatch import fnmatchcase

from pnpy.core.diagnostics import Location
from pnpy.core.guards import FALSE, TRUE, Guard, Not

RULE_KINDS = ("during", "before", "after", "failure")
"""during: interrupt the running action; before: precondition at start; after: postcondition
at its end; failure: the action's own failure (`X.fail`)."""

ENDINGS = ("skip_action", "restart_action", "restart_plan", "fail_plan", "goal", "goto")
"""Where a recovery ends. `goto` is written `GOTO_<label>` (or `{goto: label}` in YAML)."""

ENDING_WORDS = ("skip_action", "restart_action", "restart_plan", "fail_plan", "goal", "GOTO_<label>")
"""The endings as users write them, for messages."""

NAME_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_@#./+^-]*")
"""An executable name in rules and text plans (upstream names: `goto_printer`, `robot_0#go`)."""

OUTCOME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_-]*")
"""A named outcome of `fail_plan` / `goal` (it becomes a place-label token)."""

_PATTERN_RE = re.compile(r"[A-Za-z0-9_@#./+^*?\[\]-]+")
_GLOB_CHARS = frozenset("*?[")


class RuleSyntaxError(ValueError):
    """A piece of a rule that does not read; `column` is 1-based within the piece's text."""

    def __init__(self, message: str, column: int = 1) -> None:
        super().__init__(message)
        self.message = message
        self.column = column


def action_part(executable: str) -> str:
    """The action of an executable by PNP's convention: `robot#goto_A` -> `goto`."""
    _, _, rest = executable.rpartition("#")
    return rest.split("_", 1)[0]


@dataclass(frozen=True)
class ActionPattern:
    """Which action places a rule guards: `*`, a glob (`goto*`) or a name (`goto`, `goto_A`).

    A name matches the whole executable name or its action part (upstream matches only the
    part before the first `_`); a glob is tried on both too.
    """

    text: str

    def __post_init__(self) -> None:
        if not _PATTERN_RE.fullmatch(self.text):
            raise RuleSyntaxError(f"{self.text!r} is not an action name, glob or '*'")

    @property
    def is_glob(self) -> bool:
        return any(c in _GLOB_CHARS for c in self.text)

    def matches(self, executable: str) -> bool:
        """Whether the action place of `executable` is guarded by this pattern."""
        if self.text == "*":
            return True
        candidates = (executable, action_part(executable))
        if self.is_glob:
            return any(fnmatchcase(c, self.text) for c in candidates)
        return self.text in candidates

    def __str__(self) -> str:
        return self.text


@dataclass(frozen=True)
class RecoveryAction:
    """One action of a recovery: an executable, maybe timed (`a|30`), maybe itself ruled (`a*`)."""

    name: str
    timeout: int | None = None
    ruled: bool = False
    """`lookForPerson*`: the rules apply to this recovery action too (PNPgen's marker)."""
    location: Location | None = field(default=None, compare=False)
    """Where it was written, when the reader knows (YAML rules); else the rule's location."""

    def __str__(self) -> str:
        text = self.name + ("*" if self.ruled else "")
        return f"{text}|{self.timeout}" if self.timeout is not None else text


@dataclass(frozen=True)
class Ending:
    """Where a recovery goes when its actions are done; `arg` is an outcome or a label."""

    kind: str
    arg: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in ENDINGS:
            raise RuleSyntaxError(f"unknown ending {self.kind!r}; expected one of {', '.join(ENDING_WORDS)}")
        if self.kind == "goto" and not self.arg:
            raise RuleSyntaxError("GOTO needs a label: GOTO_<label>")

    def __str__(self) -> str:
        if self.kind == "goto":
            return f"GOTO_{self.arg}"
        return f"{self.kind}: {self.arg}" if self.arg else self.kind


@dataclass(frozen=True)
class Rule:
    """One execution rule, located where it was written."""

    kind: str
    action: ActionPattern
    condition: Guard
    """The condition as written (`TRUE` when none: failure rules, or always)."""
    recovery: tuple[RecoveryAction, ...]
    ending: Ending
    location: Location
    negated: bool = False
    """True when `condition` is what must hold (`require:` / `ensure:`): the recovery then
    runs when it does not."""
    name: str | None = None
    condition_location: Location | None = field(default=None, compare=False)
    """Where the condition was written (YAML rules); None: at the rule."""
    ending_location: Location | None = field(default=None, compare=False)
    """Where the ending was written (YAML rules); None: at the rule."""

    def __post_init__(self) -> None:
        if self.kind not in RULE_KINDS:
            raise ValueError(f"unknown rule kind {self.kind!r}")

    @property
    def trigger(self) -> Guard:
        """The guard under which the recovery runs."""
        return negate(self.condition) if self.negated else self.condition

    @property
    def passes(self) -> Guard:
        """The guard under which the guarded step goes on normally (before/after rules)."""
        return self.condition if self.negated else negate(self.condition)

    def describe(self) -> str:
        """A one-line summary for messages: `during goto* if lowbattery`."""
        text = f"{self.kind} {self.action}"
        if self.condition != TRUE:
            text += f" {'unless' if self.negated else 'if'} {self.condition}"
        return self.name or text


def negate(guard: Guard) -> Guard:
    """`not guard`, without double negations or `(not true)`."""
    if guard == TRUE:
        return FALSE
    if guard == FALSE:
        return TRUE
    if isinstance(guard, Not):
        return guard.operand
    return Not(guard)


def parse_recovery_action(text: str) -> RecoveryAction:
    """`say_hello`, `lookForPerson*`, `goto_home|30` -> RecoveryAction (RuleSyntaxError if not)."""
    name, bar, secs = text.partition("|")
    timeout: int | None = None
    if bar:
        if not secs.isdigit() or int(secs) <= 0:
            raise RuleSyntaxError(f"timed action {text!r}: the time after '|' must be a positive integer")
        timeout = int(secs)
    ruled = name.endswith("*")
    if ruled:
        name = name[:-1]
    if not NAME_RE.fullmatch(name):
        raise RuleSyntaxError(f"{text!r} is not an action name")
    return RecoveryAction(name, timeout, ruled)


_ENDING_ARG = re.compile(r"^(fail_plan|goal)\s*(?::\s*|\(\s*)([^\s()]+)\s*\)?$")


def parse_ending_word(text: str) -> Ending | None:
    """An ending as written in `.er`/text plans (`fail_plan`, `fail_plan: stopped`, `GOTO_x`), or None."""
    text = text.strip()
    if text in ("skip_action", "restart_action", "restart_plan", "fail_plan", "goal"):
        return Ending(text)
    if text.startswith("GOTO_"):
        label = text[5:]
        if not NAME_RE.fullmatch(label):
            raise RuleSyntaxError(f"{text!r}: GOTO needs a label name after 'GOTO_'")
        return Ending("goto", label)
    m = _ENDING_ARG.match(text)
    if m:
        return Ending(m.group(1), check_outcome(m.group(1), m.group(2)))
    return None


def check_outcome(kind: str, name: str) -> str | None:
    """A valid outcome name for ending `kind` (None for the plain one); RuleSyntaxError otherwise."""
    plain = "fail" if kind == "fail_plan" else "goal"
    if name == plain:
        return None
    if name in ("fail", "goal"):
        raise RuleSyntaxError(f"{kind} cannot have the outcome {name!r}")
    if not OUTCOME_RE.fullmatch(name):
        raise RuleSyntaxError(f"outcome {name!r} must be a word (letters, digits, '_' or '-')")
    return name
