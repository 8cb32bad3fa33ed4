"""The vocabulary of the YAML plan language in one place: which keys each construct takes
and what a name may look like. The compiler, the error messages and the schema test all read
these tables, so the language and its docs cannot drift apart silently.
"""

from __future__ import annotations

import re

from pnpy.core.labels import CALL_KINDS

TOP_LEVEL_KEYS = (
    "plan",
    "description",
    "actions",
    "conditions",
    "outcomes",
    "state",
    "learning",
    "data",
    "parameters",
    "instances",
    "define",
    "steps",
    "raw",
    "rules",
    "rules_file",
    "unhandled_failure",
)
TEMPLATE_KEYS = ("data", "parameters", "instances", "define")
"""Top-level keys read before expansion: `${...}` is not substituted inside them."""

ACTION_MODIFIERS = ("params", "timeout", "name", "on_timeout", "on_fail")
STEP_KEYS: dict[str, tuple[str, ...]] = {
    "action": ("action",) + ACTION_MODIFIERS,
    "sense": ("sense", "params", "timeout", "name", "if", "then", "else", "cases"),
    "subplan": ("subplan", "file", "params", "timeout", "on_timeout", "on_fail"),
    "wait": ("wait", "timeout", "on_timeout"),
    "choice": ("choice", "options", "default", "otherwise"),
    "while": ("while", "do"),
    "cases": ("cases",),
    "if": ("if", "then", "else"),
    "parallel": ("parallel",),
    "loop": ("loop",),
    "label": ("label",),
    "goto": ("goto",),
    "goal": ("goal",),
    "fail": ("fail",),
    "do": ("do",),
}
"""Each construct's head key (the dict key, in the order a step's head is looked for) and
the keys a step with that head may have."""

OPTION_KEYS = ("option", "do", "once", "when")
CASE_KEYS = ("if", "then")
ELSE_KEYS = ("else",)
FOR_EACH_KEYS = ("for_each", "as")
USE_KEYS = ("use", "with")
RAW_KEYS = ("places", "transitions", "arcs")
RAW_PLACE_KEYS = ("id", "label", "marking", "params")
RAW_TRANSITION_KEYS = ("id", "label")
RAW_ARC_KEYS = ("from", "to", "weight", "inhibitor")
OUTCOME_KEYS = ("goal", "fail")
STATE_KEYS = ("places", "conditions", "visited")
LEARNING_KEYS = ("actions", "features", "initial", "horizon", "reward", "choices", "level")
"""`learning:`: the MDP vocabulary (A), the state features (visited flags and declared
conditions), the previous action of an episode's first state, a horizon override, the actions whose measured
engagement is the reward, and the choice points the learner decides (default: all)."""
DEFAULT_KEYS = ("if", "then", "else", "cases")
UNHANDLED_FAILURE = ("fail", "wait")
"""`unhandled_failure:` an action failure nothing handles ends the plan (`fail`) or waits."""

BUILTIN_ACTIONS = ("wait",)
"""Actions the language itself uses (`wait:` runs `wait_<seconds>`): never undeclared."""

RESERVED_NAMES = frozenset({"goal", "fail", "init"})
"""Words a label, option or outcome cannot be (they mean something already)."""
CALL_WORDS = frozenset(CALL_KINDS) | {"interr", "res"}
"""Words that are calls in a transition label, so they cannot name an option."""

MAX_NAME_LENGTH = 255
"""The longest executable name: it also names a sub-plan file, and file names stop at 255."""
EXECUTABLE = re.compile(r"[A-Za-z][A-Za-z0-9_\-+@#]*")
"""An executable name: a guard atom without dots, so `X.finished` stays internal."""
PARAM_WORD = re.compile(r"[A-Za-z0-9_\-+@]+")
"""A parameter value that can be part of an executable name."""
NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*")
"""Labels, choice points, options, outcomes, instances, variables in `${...}`."""
VARIABLE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def clip(word: str, width: int = 40) -> str:
    """A word for a message: quoted, and cut in the middle when it is long."""
    if len(word) <= width:
        return repr(word)
    return repr(word[: width // 2] + "…" + word[-(width // 2) :]) + f" ({len(word)} characters)"


def is_name(word: str) -> bool:
    return NAME.fullmatch(word) is not None and word not in RESERVED_NAMES
