"""Checks of the values given to the episode store, before any SQL: the store keeps keys
opaque but never half-written, and SQLite would silently store NaN as NULL or refuse numpy
integers."""

from __future__ import annotations

import json
import math
import numbers

__all__ = ["count_arg", "json_arg", "name_arg", "number_arg", "text_arg"]

def text_arg(name: str, value: object) -> str:
    """Check a text argument (the store keeps keys opaque but never half-written)."""
    if not isinstance(value, str):
        raise TypeError(f"{name} must be str, not {type(value).__name__}")
    return value


def name_arg(name: str, value: object) -> str:
    """Check a non-empty text argument such as a plan, policy or outcome."""
    if not text_arg(name, value):
        raise ValueError(f"{name} must not be empty")
    return value  # type: ignore[return-value]


def number_arg(name: str, value: object) -> float:
    """Check a finite real, numpy scalars included (SQLite would store NaN as NULL)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, not {type(value).__name__}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return number


def count_arg(name: str, value: object) -> int:
    """Check a non-negative integer, numpy integers included (sqlite3 cannot bind those)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, not {type(value).__name__}")
    integer = int(value)
    if integer < 0:
        raise ValueError(f"{name} must be >= 0, got {integer}")
    return integer


def json_arg(name: str, value: object) -> str:
    """Encode a JSON value strictly (no NaN/Infinity, which JSON cannot hold)."""
    try:
        return json.dumps(value, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} is not JSON-serialisable: {exc}") from exc
