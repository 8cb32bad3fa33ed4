"""Typed action parameters: declared on the action class, checked once at bind time.

An action declares ``params = {"text": str, "speed": Param(float, default=1.0)}``. A plain
type means "required"; `Param` adds a default and a line of documentation. Values come from
YAML (bindings defaults, plan place parameters) or from the executable's name (``goto_A`` gives
``"A"``, PNP's naming convention); text from a name is converted to the declared type, YAML
values must already have it (an ``int`` is accepted for a ``float``). Mistakes are reported
before the run starts, never in the middle of a tour.
"""

from __future__ import annotations

import types
import typing
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["Args", "Param", "ParamError", "REQUIRED", "check_args", "param_specs", "type_name"]


class _Required:
    """Marker: the parameter has no default."""

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()


@dataclass(frozen=True)
class Param:
    """One declared parameter: its type, its default (or `REQUIRED`) and what it is for."""

    type: Any
    default: Any = REQUIRED
    doc: str = ""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


class ParamError(ValueError):
    """A parameter value that does not fit its declaration; ``param`` names it (or None)."""

    def __init__(self, message: str, param: str | None = None) -> None:
        super().__init__(message)
        self.param = param


def param_specs(declared: Mapping[str, Any]) -> dict[str, Param]:
    """Normalise a class's ``params`` declaration to name -> `Param`."""
    specs: dict[str, Param] = {}
    for name, spec in declared.items():
        specs[name] = spec if isinstance(spec, Param) else Param(spec)
    return specs


def type_name(tp: Any) -> str:
    """A readable name for a declared type (``float``, ``str | None``)."""
    if tp is Any or tp is object:
        return "any"
    if isinstance(tp, type) and not typing.get_args(tp):
        return tp.__name__
    return str(tp).replace("typing.", "")


_TRUE = {"true", "yes", "on", "1"}
_FALSE = {"false", "no", "off", "0"}


def _union_members(tp: Any) -> tuple[Any, ...] | None:
    origin = typing.get_origin(tp)
    if origin is typing.Union or (hasattr(types, "UnionType") and isinstance(tp, types.UnionType)):
        return typing.get_args(tp)
    return None


def coerce(value: Any, tp: Any, from_text: bool = False) -> Any:
    """``value`` as type ``tp``, or ValueError saying why not.

    ``from_text``: the value is a piece of an executable's name, so ``"30"`` may become 30.
    """
    members = _union_members(tp)
    if members is not None:
        for member in members:
            try:
                return coerce(value, member, from_text)
            except ValueError:
                continue
        raise ValueError(f"expected {type_name(tp)}, got {value!r}")
    if tp is Any or tp is object:
        return value
    if tp is type(None):
        if value is None or (from_text and str(value).lower() in ("none", "null")):
            return None
        raise ValueError(f"expected None, got {value!r}")
    origin = typing.get_origin(tp) or tp
    if origin is bool:
        if isinstance(value, bool):
            return value
        if from_text and isinstance(value, str) and value.lower() in _TRUE | _FALSE:
            return value.lower() in _TRUE
        raise ValueError(f"expected bool, got {value!r}")
    if origin is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if from_text and isinstance(value, str):
            try:
                return int(value)
            except ValueError:
                pass
        raise ValueError(f"expected int, got {value!r}")
    if origin is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        if from_text and isinstance(value, str):
            try:
                return float(value)
            except ValueError:
                pass
        raise ValueError(f"expected float, got {value!r}")
    if origin is str:
        if isinstance(value, str):
            return value
        raise ValueError(f"expected str, got {value!r} ({type(value).__name__}); quote it in YAML")
    if isinstance(origin, type):
        if isinstance(value, origin):
            return value
        raise ValueError(f"expected {type_name(tp)}, got {value!r}")
    return value  # an exotic annotation: accept, the action checks it itself


def check_args(
    specs: Mapping[str, Param],
    layers: Sequence[tuple[Mapping[str, Any], bool]],
) -> dict[str, Any]:
    """Merge value layers (later wins) over the defaults and check them against ``specs``.

    Each layer is (values, from_text). Raises `ParamError` for an unknown name, a value of the
    wrong type, or a required parameter nobody gave.
    """
    values: dict[str, Any] = {n: p.default for n, p in specs.items() if not p.required}
    for layer, from_text in layers:
        for name, value in layer.items():
            spec = specs.get(name)
            if spec is None:
                known = ", ".join(specs) or "none"
                raise ParamError(f"unknown parameter {name!r} (declared: {known})", name)
            try:
                values[name] = coerce(value, spec.type, from_text)
            except ValueError as exc:
                raise ParamError(f"parameter {name!r}: {exc}", name) from None
    missing = [n for n, p in specs.items() if p.required and n not in values]
    if missing:
        raise ParamError(f"missing required parameter {missing[0]!r} ({type_name(specs[missing[0]].type)})", missing[0])
    return {n: values[n] for n in specs if n in values}


class Args(Mapping[str, Any]):
    """An action instance's checked parameter values: a read-only mapping with attribute access."""

    __slots__ = ("_values",)

    def __init__(self, values: Mapping[str, Any] | None = None) -> None:
        object.__setattr__(self, "_values", dict(values or {}))

    def __getitem__(self, key: str) -> Any:
        return self._values[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __getattr__(self, key: str) -> Any:
        try:
            return self._values[key]
        except KeyError:
            raise AttributeError(f"no parameter {key!r}") from None

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError("action parameters are read-only")

    def __repr__(self) -> str:
        return f"Args({self._values!r})"

    def __reduce__(self) -> tuple[type[Args], tuple[dict[str, Any]]]:
        """Pickled as its values (the step trace carries an action's parameters to a writer)."""
        return (Args, (self._values,))
