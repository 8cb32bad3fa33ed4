"""A tiny, safe test language over message fields: ``field.path OP literal``.

Topic conditions (``/battery.percentage < 0.2``), result fluents and feedback atoms are written
in it. It is parsed by a regular-expression tokenizer and a fixed grammar; nothing is evaluated
as Python (no ``eval``), and a path can only name public message fields (``[A-Za-z]\\w*``) and
sequence indices, so it cannot reach anything but the message's data.

    test     := path [op literal]
    path     := name ("." name | "[" int "]" | "." int)*
    op       := "<" | "<=" | ">" | ">=" | "==" | "!="
    literal  := number | true | false | 'text' | "text"

Without an operator the field itself must be a boolean. A topic test starts with the topic
name, up to the first dot (ROS names have none): ``/door`` (a ``std_msgs/Bool`` topic: its
``data``), ``/battery.percentage < 0.2``, ``/mode.data == 'tour'``.

A test that cannot be decided on a message (a missing field, text compared with a number) is
unknown (``None``), never an exception.
"""

from __future__ import annotations

import math
import operator
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["ExprError", "FieldTest", "parse_test", "parse_topic_test", "read_path"]

Path = tuple[str | int, ...]

_OPS: dict[str, Callable[[Any, Any], bool]] = {
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
    "==": operator.eq,
    "!=": operator.ne,
}
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
_INDEX = re.compile(r"\[(\d+)\]")
_DIGITS = re.compile(r"\d+")
_OP = re.compile(r"<=|>=|==|!=|<|>")
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?|inf|nan)")
_STRING = re.compile(r"'([^'\\]*)'|\"([^\"\\]*)\"")
_WORD = re.compile(r"true|false|True|False")
_TOPIC = re.compile(r"~?/?[A-Za-z_][A-Za-z0-9_]*(?:/[A-Za-z_][A-Za-z0-9_]*)*")


class ExprError(ValueError):
    """A test that does not parse; ``column`` is 1-based in the text."""

    def __init__(self, message: str, column: int, text: str) -> None:
        super().__init__(f"{message} (column {column} of {text!r})")
        self.message = message
        self.column = column
        self.text = text


@dataclass(frozen=True)
class FieldTest:
    """A parsed test: read ``path`` of a message, compare it with ``literal`` by ``op``."""

    path: Path
    op: str | None = None
    literal: bool | int | float | str | None = None
    text: str = ""

    @property
    def path_text(self) -> str:
        out = ""
        for part in self.path:
            out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
        return out

    def evaluate(self, msg: Any) -> bool | None:
        """True, False, or None when the message cannot answer (see the module docstring)."""
        try:
            value = read_path(msg, self.path) if self.path else msg
        except (AttributeError, IndexError, TypeError):
            return None
        return compare(value, self.op, self.literal)


def compare(value: Any, op: str | None, literal: Any) -> bool | None:
    """``value OP literal`` with no implicit conversions between kinds; None when undecidable."""
    if op is None:
        return value if isinstance(value, bool) else None
    if isinstance(literal, bool) or isinstance(value, bool):
        if not (isinstance(literal, bool) and isinstance(value, bool)) or op not in ("==", "!="):
            return None
    elif isinstance(literal, (int, float)):
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            try:  # numpy scalars
                value = float(value)
            except (TypeError, ValueError):
                return None
        if isinstance(value, float) and math.isnan(value):
            return None
    elif isinstance(literal, str) and not isinstance(value, str):
        return None
    try:
        return bool(_OPS[op](value, literal))
    except TypeError:
        return None


def read_path(msg: Any, path: Path) -> Any:
    """The value at ``path`` (names and indices) of a message; AttributeError/IndexError if none."""
    value = msg
    for part in path:
        if isinstance(part, int):
            value = value[part]
        else:
            if part.startswith("_"):
                raise AttributeError(part)
            value = getattr(value, part)
    return value


def _skip(text: str, i: int) -> int:
    while i < len(text) and text[i] in " \t":
        i += 1
    return i


def _parse_path(text: str, i: int) -> tuple[Path, int]:
    m = _NAME.match(text, i)
    if not m:
        raise ExprError("expected a field name", i + 1, text)
    parts: list[str | int] = [m.group()]
    i = m.end()
    while i < len(text):
        if text[i] == ".":
            m = _NAME.match(text, i + 1)
            if m:
                parts.append(m.group())
            else:
                m = _DIGITS.match(text, i + 1)
                if not m:
                    raise ExprError("expected a field name or an index after '.'", i + 2, text)
                parts.append(int(m.group()))
            i = m.end()
        elif text[i] == "[":
            m = _INDEX.match(text, i)
            if not m:
                raise ExprError("expected an index like [0]", i + 1, text)
            parts.append(int(m.group(1)))
            i = m.end()
        else:
            break
    return tuple(parts), i


def _parse_rest(text: str, i: int, path: Path) -> FieldTest:
    i = _skip(text, i)
    if i == len(text):
        return FieldTest(path, None, None, text)
    m = _OP.match(text, i)
    if not m:
        raise ExprError("expected a comparison (< <= > >= == !=) or the end", i + 1, text)
    op = m.group()
    i = _skip(text, m.end())
    literal: Any
    if (s := _STRING.match(text, i)) is not None:
        literal = s.group(1) if s.group(1) is not None else s.group(2)
        end = s.end()
    elif (w := _WORD.match(text, i)) is not None and not _NAME.match(text, w.end()):
        literal = w.group().lower() == "true"
        end = w.end()
    elif (n := _NUMBER.match(text, i)) is not None:
        raw = n.group()
        literal = float(raw) if any(c in raw for c in ".eEin") else int(raw)
        end = n.end()
    else:
        raise ExprError("expected a number, true, false or a quoted text", i + 1, text)
    if isinstance(literal, bool) and op not in ("==", "!="):
        raise ExprError(f"true/false can only be compared with == or !=, not {op}", i + 1, text)
    end = _skip(text, end)
    if end != len(text):
        raise ExprError("unexpected text after the literal", end + 1, text)
    return FieldTest(path, op, literal, text)


def parse_test(text: str) -> FieldTest:
    """Parse ``field.path [OP literal]``; `ExprError` says where it went wrong."""
    i = _skip(text, 0)
    path, i = _parse_path(text, i)
    return _parse_rest(text, i, path)


def parse_topic_test(text: str) -> tuple[str, FieldTest]:
    """Parse ``TOPIC[.field.path] [OP literal]``; a bare topic tests its ``data`` field."""
    i = _skip(text, 0)
    m = _TOPIC.match(text, i)
    if not m:
        raise ExprError("expected a topic name such as /battery", i + 1, text)
    topic = m.group()
    i = m.end()
    if i < len(text) and text[i] == ".":
        path, i = _parse_path(text, i + 1)
    elif i < len(text) and text[i] == "[":
        raise ExprError("expected '.field' after the topic name", i + 1, text)
    else:
        path = ("data",)
    return topic, _parse_rest(text, i, path)
