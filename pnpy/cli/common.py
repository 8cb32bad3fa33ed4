"""What every `pnpy` command shares: exit statuses, the usage error, NAME=VALUE options."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TypeVar

T = TypeVar("T")

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_PLAN_FAILED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


class UsageError(Exception):
    """A command line that does not make sense (exit 2)."""


def key_values(items: Sequence[str], what: str, convert: Callable[[str], T]) -> dict[str, list[T]]:
    """`NAME=VALUE` options -> {name: [converted values in order]} (UsageError if malformed)."""
    out: dict[str, list[T]] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise UsageError(f"{what} {item!r} is not NAME=VALUE")
        try:
            out.setdefault(name, []).append(convert(value))
        except ValueError as exc:
            raise UsageError(f"{what} {item!r}: {exc}") from None
    return out


def non_negative_int(text: str) -> int:
    """An integer >= 0 (ValueError otherwise)."""
    value = int(text)
    if value < 0:
        raise ValueError("must not be negative")
    return value
