"""Fast construction for the frozen dataclasses that a run makes every step (its events).

A frozen dataclass's generated ``__init__`` sets each field through ``object.__setattr__`` (its
own ``__setattr__`` refuses), a C call per field: the executor and the monitor hub make several
events per step, and that made up a good part of a step's cost. `quick_init` replaces it by an
``__init__`` that writes the fields into the instance's ``__dict__`` (no call per field). The class
stays what ``@dataclass(frozen=True)`` made it: same fields, defaults, ``repr``, ``==``, ``hash``,
``dataclasses.replace``/``asdict``, and assigning an attribute still raises
`dataclasses.FrozenInstanceError`. Only for classes without ``__slots__``, ``__post_init__`` or
``init=False`` fields.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

__all__ = ["quick_init"]

T = TypeVar("T", bound="DataclassInstance")


def quick_init(cls: type[T]) -> type[T]:
    """Give the frozen dataclass ``cls`` a faster ``__init__`` with the same signature."""
    params = getattr(cls, "__dataclass_params__", None)
    if params is None or not params.frozen:
        raise TypeError(f"{cls.__name__}: quick_init is for frozen dataclasses")
    if "__slots__" in cls.__dict__ or hasattr(cls, "__post_init__"):
        raise TypeError(f"{cls.__name__}: quick_init needs a class with an instance dict and no __post_init__")
    env: dict[str, Any] = {}
    args: list[str] = []
    body: list[str] = []
    for f in dataclasses.fields(cls):
        if not f.init:
            raise TypeError(f"{cls.__name__}.{f.name}: quick_init does not handle init=False fields")
        if f.default is not dataclasses.MISSING:
            env[f"_d_{f.name}"] = f.default
            args.append(f"{f.name}=_d_{f.name}")
            body.append(f"    d[{f.name!r}] = {f.name}")
        elif f.default_factory is not dataclasses.MISSING:
            env[f"_f_{f.name}"] = f.default_factory
            env["_MISSING"] = dataclasses.MISSING
            args.append(f"{f.name}=_MISSING")
            body.append(f"    d[{f.name!r}] = _f_{f.name}() if {f.name} is _MISSING else {f.name}")
        else:
            args.append(f.name)
            body.append(f"    d[{f.name!r}] = {f.name}")
    src = f"def __init__(self, {', '.join(args)}) -> None:\n    d = self.__dict__\n" + "\n".join(body or ["    pass"]) + "\n"
    namespace: dict[str, Any] = {}
    exec(src, env, namespace)  # noqa: S102 - source built above from the class's own field names
    init = namespace["__init__"]
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    init.__module__ = cls.__module__
    # Replacing the method is what this decorator does: setattr, as mypy refuses assigning to a method.
    setattr(cls, "__init__", init)  # noqa: B010
    return cls
